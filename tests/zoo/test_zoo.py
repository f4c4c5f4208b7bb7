"""The policy zoo: packing a trained run, loading it every way, ``zoo:NAME`` on the command
line, the ONNX graph, and the policies shipped in the package."""

import json
import re

import numpy as np
import pytest
import torch

import qexplore.zoo as zoo
from qexplore.cli import main
from qexplore.config import load_config
from qexplore.evaluation import run_episodes
from qexplore.experiments.loading import load_run
from qexplore.zoo.catalog import SHIPPED, ZOO_ENV, ZooPolicy, file_digest, names
from qexplore.zoo.pack import pack
from tests.helpers.cli import main_in_a_fresh_process
from tests.helpers.driving import greedy_states
from tests.helpers.runs import SHORT

SCORES = {
    "command": "qexplore compare --runs RUN --worlds straight",
    "rows": [
        {
            "group": "straight",
            "noisy": False,
            "survival": [0.5, 0.0],
            "steps": [20.0, 0.0],
            "score": [3.0, 0.0],
            "episodes": 2,
        }
    ],
}
#: Q-values of the ONNX graph against torch's (float32 throughout, summed in other orders).
ONNX_ATOL = 1e-4


@pytest.fixture(scope="module")
def packed(short_run, tmp_path_factory):
    """The session's SHORT run and its policy packed as ``tiny`` into a zoo folder of the
    test's."""
    policy = pack(
        short_run, "tiny", "best", SCORES, folder=tmp_path_factory.mktemp("zoo") / "policies"
    )
    return short_run, policy


@pytest.fixture
def in_zoo(packed, monkeypatch):
    """``zoo:tiny`` resolvable by the command line and ``load_run`` ($QEXPLORE_ZOO)."""
    monkeypatch.setenv(ZOO_ENV, str(packed[1].folder))
    return packed


def test_the_packed_files_hold_float16_weights_config_and_a_card_naming_their_sha256(packed):
    run, policy = packed
    assert names(policy.folder) == ["tiny"]
    meta = json.loads(policy.meta_path.read_text())
    assert meta["sha256"] == file_digest(policy.weights)
    assert meta["dtype"] == "float16" and meta["checkpoint"]["choice"] == "best"
    assert meta["config"]["collector"]["iterations"] == 60
    card = policy.card.read_text()
    assert file_digest(policy.weights) in card
    assert "| straight | clean | 50 | - | 20 | 3 | 2 |" in card  # the scores passed in
    assert "qexplore train --preset paper --world straight --seed 0" in card
    assert "collector.iterations=60" in card and "Known limits" in card
    trained = load_config("paper", SHORT)[0]
    assert policy.config().to_dict() | {"logger": None} == trained.to_dict() | {"logger": None}
    float32 = sum(
        w.numel() * 4
        for w in torch.load(next((run / "checkpoints").glob("*.pt")), weights_only=True)[
            "actor"
        ].values()
    )
    assert policy.weights.stat().st_size < 0.51 * float32  # float16, and a small header


def test_a_changed_weights_file_is_refused(packed, tmp_path):
    _, policy = packed
    copy = ZooPolicy("tiny", tmp_path)
    for path in (policy.weights, policy.meta_path, policy.card):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    data = bytearray(copy.weights.read_bytes())
    data[-1] ^= 1
    copy.weights.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="is corrupt: its SHA-256"):
        zoo.load("tiny", tmp_path)


def test_float16_drives_as_float32_on_test_states_and_in_an_episode(in_zoo):
    run, _ = in_zoo
    _, _, env32, actor32 = load_run(run, seed=3, max_steps=100)
    _, _, env16, actor16 = load_run("zoo:tiny", seed=3, max_steps=100)
    try:
        states, _ = greedy_states(env32, actor32, 60)  # fixed states, visited by float32
        with torch.no_grad():
            same = [
                int(actor16(s.clone())["action"]) == int(actor32(s.clone())["action"])
                for s in states
            ]
        assert all(same)
        # The same episode: same start, same commands, same end.
        ep32 = run_episodes(actor32, env32, 2, 100)
        ep16 = run_episodes(actor16, env16, 2, 100)
        assert [(e.steps, e.cause) for e in ep16] == [(e.steps, e.cause) for e in ep32]
    finally:
        env32.close()
        env16.close()


def test_load_make_env_and_the_gym_callable_agree_with_the_torch_pipeline(packed):
    _, policy = packed
    actor, config = zoo.load("tiny", policy.folder)
    assert not actor.training and next(actor.parameters()).dtype == torch.float32
    assert config.env.world == "straight"
    env = zoo.make_env("tiny", world="circular", folder=policy.folder, keep_depth=True)
    gym_policy = zoo.GymPolicy("tiny", policy.folder)
    try:
        assert env.base_env.world.name == "circular"
        states, commands = greedy_states(env, actor, 40)
    finally:
        env.close()
    # The depth the pipeline downsampled is the camera's 160 x 120 frame itself here.
    frames = np.stack([s["depth"].numpy() for s in states])
    assert [gym_policy(frame) for frame in frames] == commands
    assert list(gym_policy(frames)) == commands  # a batch too
    with torch.no_grad():
        q = np.stack([actor(s.clone())["action_value"].numpy() for s in states])
    np.testing.assert_allclose(gym_policy.q_values(frames), q, rtol=1e-5, atol=1e-5)
    # One line drives the Gymnasium env.
    import gymnasium as gym

    genv = gym.make("qexplore/CircularCorridor-v0", **gym_policy.env_kwargs)
    obs, _ = genv.reset(seed=0)
    obs, *_ = genv.step(gym_policy(obs))
    genv.close()
    assert obs.shape == (1, 120, 160)


def test_evaluate_play_zoo_and_zoo_show_take_zoo_names(in_zoo, tmp_path, capsys):
    assert (
        main(
            [
                "evaluate",
                "zoo:tiny",
                "--world",
                "procedural:123",
                "--episodes",
                "1",
                "--max-steps",
                "10",
                "--quiet",
            ]
        )
        == 0
    )
    assert "episodes reached the step cap" in capsys.readouterr().out
    out = tmp_path / "lap.gif"
    assert main(["play", "zoo:tiny", "--out", str(out), "--max-steps", "5", "--quiet"]) == 0
    assert out.stat().st_size > 0 and "-> " in capsys.readouterr().out
    assert main(["zoo"]) == 0
    assert capsys.readouterr().out.startswith("tiny ")
    assert main(["zoo", "show", "tiny"]) == 0
    assert capsys.readouterr().out == in_zoo[1].card.read_text()


def test_compare_drives_a_zoo_policy_beside_its_run_on_the_same_episodes(in_zoo, tmp_path, capsys):
    run, _ = in_zoo
    plan = tmp_path / "plan.yaml"
    plan.write_text("seeds: [0]\nworlds: [straight]\npolicies:\n  packed: {zoo: tiny}\n")
    assert (
        main(
            [
                "compare",
                "--plan",
                str(plan),
                "--runs",
                str(run),
                "zoo:tiny",
                "--episodes",
                "2",
                "--max-steps",
                "30",
                "--noise",
                "clean",
                "--checkpoint",
                "best",
                "--out",
                str(tmp_path / "cmp"),
                "--quiet",
            ]
        )
        == 0
    )
    assert "| zoo:tiny |" in capsys.readouterr().out
    episodes = json.loads((tmp_path / "cmp" / "compare.json").read_text())["episodes"]
    by_label = {}
    for e in episodes:
        by_label.setdefault(e["label"], []).append((e["world"], e["steps"], e["cause"] != 0))
    assert sorted(by_label) == ["packed", "run", "zoo:tiny"]
    # The packed policy is the run's best checkpoint in float16: the same episodes.
    assert by_label["packed"] == by_label["zoo:tiny"] == by_label["run"]
    assert {e["checkpoint"] for e in episodes if e["label"] != "run"} == {"tiny.safetensors"}


@pytest.mark.parametrize(
    "policies, message",
    [
        ("{p: {zoo: tinny}}", r"policy 'p': Unknown zoo policy 'tinny' \(did you mean 'tiny'"),
        ("{p: {zoo: tiny, world: circular}}", r"policy 'p' names a zoo policy, .* give only zoo"),
        ("{p: {zoo: tiny}, q: {extends: p}}", r"policy 'q' extends 'p', a zoo policy"),
    ],
)
def test_a_bad_zoo_entry_of_a_compare_plan_is_refused_before_torch_loads(
    in_zoo, tmp_path, policies, message
):
    plan = tmp_path / "plan.yaml"
    plan.write_text(f"seeds: [0]\nworlds: [straight]\npolicies: {policies}\n")
    done = main_in_a_fresh_process(["compare", "--plan", str(plan)], cwd=tmp_path)
    assert done.split("\n")[0] == "2 False"
    assert re.search(message, done), done


@pytest.mark.parametrize(
    "command",
    [
        ["evaluate", "zoo:tinny"],
        ["play", "zoo:tinny"],
        ["export", "zoo:tinny", "--onnx", "p.onnx"],
        ["compare", "--runs", "zoo:tinny"],
        ["zoo", "show", "tinny"],
    ],
)
def test_an_unknown_zoo_name_is_refused_before_torch_loads(in_zoo, command, tmp_path):
    done = main_in_a_fresh_process(command, cwd=tmp_path)
    assert done.split("\n")[0] == "2 False"
    assert "Unknown zoo policy 'tinny' (did you mean 'tiny'?)" in done
    assert "holds: tiny" in done


def test_the_onnx_graph_gives_the_torch_pipeline_commands_on_full_frames(packed, tmp_path):
    ort = pytest.importorskip("onnxruntime", reason="the export extra is not installed")
    _, policy = packed
    path = tmp_path / "policy.onnx"
    assert main(["export", "zoo:tiny", "--onnx", str(path)]) != 0  # not in $QEXPLORE_ZOO
    zoo.export_onnx("zoo:tiny", path, frame=(480, 640), folder=policy.folder)
    actor, _ = zoo.load("tiny", policy.folder)
    env = zoo.make_env("tiny", world="circular", folder=policy.folder, keep_depth=True)
    try:
        states, commands = greedy_states(env, actor, 30)
    finally:
        env.close()
    session = ort.InferenceSession(str(path))
    got, q_onnx = [], []
    for state in states:
        # The camera's full frame: each pixel of the 160 x 120 frame as a 4 x 4 block, which
        # min-pooling turns back into the frame the pipeline read.
        small = state["depth"].numpy()
        full = np.repeat(np.repeat(small, 4, axis=-2), 4, axis=-1)[None].astype(np.float32)
        assert full.shape == (1, 1, 480, 640)
        command, q = session.run(["command", "q_values"], {"depth": full})
        got.append(int(command[0]))
        q_onnx.append(q[0])
    assert got == commands
    with torch.no_grad():
        q_torch = np.stack([actor(s.clone())["action_value"].numpy() for s in states])
    np.testing.assert_allclose(np.stack(q_onnx), q_torch, rtol=1e-5, atol=ONNX_ATOL)


def test_pack_refuses_a_bad_name_or_checkpoint(packed):
    run, policy = packed
    with pytest.raises(ValueError, match="lower case letters"):
        pack(run, "My Policy", folder=policy.folder)
    with pytest.raises(ValueError, match="no checkpoint of iteration 7"):
        pack(run, "other", 7, folder=policy.folder)


def test_every_shipped_policy_has_a_card_naming_its_weights_sha256():
    shipped = names(SHIPPED)
    total = 0
    for name in shipped:
        policy = ZooPolicy(name, SHIPPED)
        digest = file_digest(policy.weights)
        assert policy.meta()["sha256"] == digest, name
        assert digest in policy.card.read_text(), name
        total += policy.weights.stat().st_size
    assert total <= 30e6  # the wheel's budget for all shipped policies
    assert sorted(p.stem for p in SHIPPED.glob("*.md")) == shipped if SHIPPED.is_dir() else True


def test_the_zoo_plan_names_each_shipped_policy_and_how_to_train_it():
    from qexplore.experiments.plans import read_plan
    from qexplore.experiments.zoo_build import read_zoo_plan

    settings, entries = read_zoo_plan("configs/zoo.yaml")
    by_name = {e.name: e for e in entries}
    assert sorted(by_name) == ["circular", "paper-circular", "procedural"]
    planned = next(
        j
        for j in read_plan(
            "configs/plans/compare.yaml", settings["out"], ["procedural_eps30_b64_vnoise"]
        )[0]
        if j.seed == 0
    )
    assert by_name["procedural"].job.config == planned.config
    assert by_name["procedural"].checkpoint == "best"
    circular = by_name["circular"].job
    assert (circular.preset, circular.world, circular.seed) == ("tuned", "circular", 0)
    paper = by_name["paper-circular"].job
    assert (paper.preset, paper.world, paper.seed) == ("paper", "circular", 0)
    assert all("heldout:20" in e.worlds for e in entries)


def test_a_bad_zoo_plan_entry_is_refused(tmp_path):
    from qexplore.experiments.zoo_build import read_zoo_plan

    plan = tmp_path / "zoo.yaml"
    plan.write_text("policies:\n  x:\n    preset: tunned\n")
    with pytest.raises(ValueError, match="policy 'x': Unknown preset 'tunned'"):
        read_zoo_plan(plan)
    plan.write_text("policies:\n  x:\n    preset: tuned\n    checkpoint: best:3\n")
    with pytest.raises(ValueError, match="checkpoint must be best or final"):
        read_zoo_plan(plan)


def test_zoo_build_trains_scores_and_packs_a_plan(tmp_path):
    overrides = ", ".join(f'"{o}"' for o in SHORT)
    plan = tmp_path / "zoo.yaml"
    plan.write_text(
        f"out: {tmp_path / 'out'}\nworlds: [straight]\nepisodes: 1\nmax_steps: 20\n"
        f"noise: clean\npolicies:\n  small:\n    preset: paper\n    world: straight\n"
        f"    overrides: [{overrides}]\n    seed: 0\n    checkpoint: final\n"
    )
    folder = tmp_path / "policies"
    from qexplore.experiments.zoo_build import build

    cards = build(plan, folder=folder, progress=False)
    assert cards == [folder / "small.md"]
    card = cards[0].read_text()
    assert "Measured with `qexplore compare --runs" in card and "--checkpoint final" in card
    assert "| straight | clean |" in card and "| 1 |" in card
    assert ZooPolicy("small", folder).meta()["checkpoint"]["iteration"] == 60


def test_the_zoo_page_shows_the_scores_of_the_shipped_cards():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[2] / "docs" / "make_zoo_scores.py"
    spec = importlib.util.spec_from_file_location("make_zoo_scores", path)
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    assert make.PAGE.read_text() == make.page(), (
        "docs/zoo.md's scores are stale: run python docs/make_zoo_scores.py"
    )
    for name in names(SHIPPED):
        assert f"| `{name}` |" in make.table()
