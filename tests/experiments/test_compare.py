"""``qexplore compare``: planned policies trained once, evaluated on worlds x depth noise."""

import dataclasses
import json
import shutil
from pathlib import Path

import pytest
import yaml

from qexplore.cli import main
from qexplore.envs.world_groups import world_groups
from qexplore.evaluation import Episode
from qexplore.experiments.compare import compare, evaluate
from qexplore.experiments.compare_policies import Policy, PolicyEpisode, policies_from_runs
from qexplore.experiments.plans import read_plan
from qexplore.experiments.sources import label_of
from qexplore.runs.records import best_checkpoint, best_checkpoints
from tests.helpers.runs import SHORT, fake_ranked_run, tiny_plan


def test_compare_trains_a_plan_once_and_writes_table_chart_and_episodes(tmp_path, capsys):
    plan, out = tiny_plan(tmp_path / "plan.yaml"), tmp_path / "cmp"
    args = [
        "compare",
        "--plan",
        str(plan),
        "--out",
        str(out),
        "--episodes",
        "1",
        "--max-steps",
        "15",
        "--quiet",
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    for group in ("straight", "held-out x2", "maps"):
        for depth in ("clean", "noisy"):
            assert f"| tiny | {group} | {depth} |" in printed
    assert "| 2 x 1 |" in printed and "| 2 x 2 |" in printed  # seeds x episodes per seed
    assert "| policy | straight | held-out x2 | maps |" in printed  # the survival summary
    episodes = json.loads((out / "compare.json").read_text())["episodes"]
    assert len(episodes) == 2 * 4 * 2  # seeds x worlds x clean/noisy
    assert {e["world"] for e in episodes} == {
        "straight",
        "procedural:1000000",
        "procedural:1000001",
        "tests/data/square_loop.map",
    }
    assert all(0 < e["steps"] <= 15 and e["distance_m"] > 0 for e in episodes)
    assert all(
        e["score"] == (e["steps"] - 51 if e["cause"] else e["steps"]) for e in episodes
    )  # the paper's reward
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trained = (out / "runs" / "tiny_seed1" / "summary.json").stat().st_mtime_ns
    cached = out / "episodes" / "tiny_seed0" / "straight_clean.json"
    driven = cached.stat().st_mtime_ns
    assert main([*args, "--noise", "clean"]) == 0  # reuses the trained runs and the episodes
    assert (out / "runs" / "tiny_seed1" / "summary.json").stat().st_mtime_ns == trained
    assert cached.stat().st_mtime_ns == driven
    before = json.loads(cached.read_text())
    cached.write_text('{"key": [')  # a damaged cache file is driven again, not an error
    assert main([*args, "--noise", "clean"]) == 0
    assert json.loads(cached.read_text()) == before  # the same episodes, driven again
    driven = cached.stat().st_mtime_ns
    assert main([*args, "--noise", "clean", "--max-steps", "10"]) == 0  # a new setting: driven
    assert cached.stat().st_mtime_ns != driven
    assert all(e["steps"] <= 10 for e in json.loads((out / "compare.json").read_text())["episodes"])
    # Loading the same folders as runs gives the same policy label.
    runs = policies_from_runs(sorted((out / "runs").iterdir()))
    assert {p.label for p in runs} == {"tiny"}
    # Worker processes (no cache) drive the same episodes as this process did.
    pooled = evaluate(
        runs[:1], {"straight": ["straight"]}, episodes=1, max_steps=15, workers=2, progress=False
    )
    assert [e.to_json() for e in pooled] == [
        e for e in episodes if e["seed"] == 0 and e["world"] == "straight"
    ]
    assert {e["checkpoint"] for e in episodes} == {"iter_000040.pt"}  # the newest
    run = out / "runs" / "tiny_seed0"
    assert (
        main(
            [
                "compare",
                "--runs",
                str(run),
                "--checkpoint",
                "best",
                "--out",
                str(tmp_path / "best"),
                "--episodes",
                "1",
                "--max-steps",
                "15",
                "--quiet",
                "--noise",
                "clean",
                "--worlds",
                "straight",
            ]
        )
        == 0
    )
    best = json.loads((tmp_path / "best" / "compare.json").read_text())["episodes"]
    assert [e["checkpoint"] for e in best] == [best_checkpoint(run)[0].name]
    assert (
        main(
            [
                "compare",
                "--runs",
                str(run),
                "--checkpoint",
                "best:2",
                "--out",
                str(tmp_path / "ensemble"),
                "--episodes",
                "1",
                "--max-steps",
                "15",
                "--quiet",
                "--noise",
                "clean",
                "--worlds",
                "straight",
            ]
        )
        == 0
    )
    both = json.loads((tmp_path / "ensemble" / "compare.json").read_text())["episodes"]
    assert [e["checkpoint"] for e in both] == [
        "+".join(path.name for path, _, _ in best_checkpoints(run, 2))
    ]
    assert (
        main(
            [
                "compare",
                "--runs",
                str(run),
                "--mirror",
                "both",
                "--out",
                str(tmp_path / "mirror"),
                "--episodes",
                "1",
                "--max-steps",
                "15",
                "--quiet",
                "--noise",
                "clean",
                "--worlds",
                "straight",
            ]
        )
        == 0
    )
    assert "| tiny+mirror | straight | clean |" in capsys.readouterr().out
    mirror = json.loads((tmp_path / "mirror" / "compare.json").read_text())["episodes"]
    assert [e["label"] for e in mirror] == ["tiny", "tiny+mirror"]
    assert mirror[0] == next(
        e for e in episodes if e["seed"] == 0 and e["world"] == "straight" and not e["noisy"]
    )  # as trained: the same episode as before
    assert (
        tmp_path / "mirror" / "episodes" / "tiny+mirror_seed0" / "straight_clean.json"
    ).is_file()
    with pytest.raises(ValueError, match=r"mirror must be one of \['off', 'on', 'both'\]"):
        compare(tmp_path / "mirror", runs=[run], worlds=["straight"], mirror="yes")


def test_the_best_checkpoint_is_the_best_test_rounds(tmp_path):
    run, names = fake_ranked_run(tmp_path)

    assert names("final") == ["iter_000040.pt"]
    assert names("best") == ["iter_000020.pt"]
    assert names("best:2") == ["iter_000020.pt", "iter_000040.pt"]  # best first
    with pytest.raises(ValueError, match="2 evaluation rounds, fewer than the 3"):
        names("best:3")
    (run / "tests.json").unlink()
    with pytest.raises(ValueError, match="no tests.json"):
        names("best")
    for wrong in ("worst", "best:0", "best:", "final:2"):
        with pytest.raises(ValueError, match=r"checkpoint must be one of \['final', 'best', "):
            Policy("p", 0, run, wrong)
    with pytest.raises(ValueError, match="checkpoint must be one of"):
        compare(tmp_path / "out", worlds=["straight"], checkpoint="worst")


def test_compare_refuses_a_folder_trained_with_another_config(short_run, tmp_path, capsys):
    out = tmp_path / "cmp"
    args = [
        "--out",
        str(out),
        "--episodes",
        "1",
        "--max-steps",
        "5",
        "--quiet",
        "--noise",
        "clean",
        "--worlds",
        "straight",
    ]
    # The plan's run of its policy: the session's run of the same config, which compare reuses.
    shutil.copytree(short_run, out / "runs" / "short_seed0")
    policy = {"preset": "paper", "world": "straight", "overrides": SHORT}
    plan = _policies_plan(tmp_path / "a.yaml", {"short": policy})
    assert main(["compare", "--plan", str(plan), *args]) == 0
    capsys.readouterr()
    changed = _policies_plan(
        tmp_path / "b.yaml", {"short": {**policy, "overrides": [*SHORT, "optim.lr=1e-2"]}}
    )
    assert main(["compare", "--plan", str(changed), *args]) == 2
    assert "trained with another config" in capsys.readouterr().err


@pytest.mark.parametrize(
    "tokens, message",
    [
        (["moon"], "Unknown world 'moon'"),
        (["heldout:x"], "heldout:N with N >= 1"),
        ([], "at least one world"),
        (["tests"], "holds no .map file"),
    ],
)
def test_bad_worlds_are_clear_errors(tokens, message):
    with pytest.raises(ValueError, match=message):
        world_groups(tokens)


def test_a_folder_of_maps_is_a_column_named_after_it(tmp_path):
    maps = Path(__file__).parents[2] / "configs" / "maps"
    groups = world_groups([str(maps / "loops"), str(maps / "long_loop.map"), "straight"])
    assert list(groups) == ["loops", "maps", "straight"]
    assert groups["loops"] == sorted(str(p) for p in (maps / "loops").glob("*.map"))
    assert len(groups["loops"]) >= 5
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "a.map").write_text("@cell 0.5\n###\n#.#\n###\n")
    with pytest.raises(ValueError, match="a.map"):
        world_groups([str(tmp_path / "bad")])


def test_bad_plans_and_runs_are_clear_errors(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("seeds: [0]\npolicies: {p: {preset: paper, lr: 1}}\n")
    assert main(["compare", "--plan", str(bad), "--worlds", "straight"]) == 2
    assert "policy 'p' has unknown keys ['lr']" in capsys.readouterr().err
    assert main(["compare", "--runs", str(tmp_path), "--worlds", "straight"]) == 2
    assert "is not a trained run folder" in capsys.readouterr().err


@pytest.mark.parametrize(
    "text",
    [
        "5\n",
        "seeds: 3\npolicies: {p: {}}\n",
        "seeds: [0]\nworlds: straight\npolicies: {p: {}}\n",
        "seeds: [zero]\npolicies: {p: {}}\n",
    ],
)
def test_a_plan_of_the_wrong_shape_says_what_a_plan_needs(tmp_path, text):
    plan = tmp_path / "plan.yaml"
    plan.write_text(text)
    with pytest.raises(
        ValueError,
        match=r"needs 'seeds' \(a list of whole numbers\), 'worlds' "
        r"\(a list of worlds\) and 'policies'",
    ):
        read_plan(plan, tmp_path / "out")


def _policies_plan(path, policies):
    path.write_text(yaml.safe_dump({"seeds": [0], "worlds": ["straight"], "policies": policies}))
    return path


def test_extends_inherits_a_policy_and_its_own_overrides_win(tmp_path):
    plan = _policies_plan(
        tmp_path / "plan.yaml",
        {
            "base": {
                "preset": "paper",
                "world": "straight",
                "overrides": ["optim.lr=1e-3", "buffer.size=400"],
            },
            "child": {"extends": "base", "overrides": ["optim.lr=2e-3"]},
            "grandchild": {"extends": "child", "world": "circular"},
        },
    )
    jobs = {job.run_dir.name: job for job in read_plan(plan, tmp_path / "out")[0]}
    child, grandchild = jobs["child_seed0"].config, jobs["grandchild_seed0"].config
    assert jobs["base_seed0"].config.optim.lr == 1e-3
    assert (child.optim.lr, child.buffer.size, child.env.world) == (2e-3, 400, "straight")
    assert (grandchild.optim.lr, grandchild.env.world) == (2e-3, "circular")
    assert child.optim.optimizer == grandchild.optim.optimizer == "sgd"  # the paper preset's


@pytest.mark.parametrize(
    "policies, message",
    [
        ({"a": {"extends": "b"}}, r"policy 'a' extends 'b', which is not a policy of the plan"),
        ({"a": {"extends": "b"}, "b": {"extends": "a"}}, r"cycle: a -> b -> a"),
        ({"a": {"extends": "a"}}, r"cycle: a -> a"),
        ({"a": {"overrides": "optim.lr=1"}}, r"overrides must be a list"),
        ({"a": "tuned"}, r"policy 'a' must be a mapping"),
        ({"a": {"extends": ["b"]}, "b": {}}, r"policy 'a': extends must be one name"),
        ({"a": {"preset": 123}}, r"policy 'a': preset must be one name .* got 123"),
    ],
)
def test_bad_extends_and_overrides_are_clear_errors(tmp_path, policies, message):
    with pytest.raises(ValueError, match=message):
        read_plan(_policies_plan(tmp_path / "plan.yaml", policies), tmp_path / "out")


def test_policies_picks_plan_entries_and_rejects_unknown_labels(tmp_path, capsys):
    plan = _policies_plan(tmp_path / "plan.yaml", {"a": {"preset": "paper"}, "b": {"extends": "a"}})
    assert [j.run_dir.name for j in read_plan(plan, tmp_path, ["b"])[0]] == ["b_seed0"]
    assert main(["compare", "--plan", str(plan), "--policies", "c", "--quiet"]) == 2
    assert "has no policies ['c']; it has ['a', 'b']" in capsys.readouterr().err
    assert main(["compare", "--policies", "a", "--worlds", "straight", "--quiet"]) == 2
    assert "give the plan with --plan" in capsys.readouterr().err


def test_the_shipped_plan_resolves_every_policy(tmp_path):
    jobs, worlds, _ = read_plan("configs/plans/compare.yaml", tmp_path)
    configs = {j.run_dir.name: j.config for j in jobs}
    noise, decay = configs["procedural_noise_seed0"], configs["procedural_decay_seed0"]
    assert noise.env.noise and not decay.env.noise
    assert (
        dataclasses.replace(noise, env=decay.env, logger=decay.logger, seed=decay.seed) == decay
    )  # only the noise differs
    gamma, gamma_noise = configs["procedural_gamma_seed0"], configs["procedural_gamma_noise_seed0"]
    assert (gamma.loss.gamma, gamma.loss.target_update_interval) == (0.95, 250)
    assert dataclasses.replace(gamma, loss=decay.loss, logger=decay.logger) == decay
    assert dataclasses.replace(gamma_noise, env=gamma.env, logger=gamma.logger) == gamma
    short, batch64 = configs["procedural_short_seed0"], configs["procedural_batch64_seed0"]
    assert (short.env.max_episode_steps, short.eval.max_steps) == (200, 1000)
    assert dataclasses.replace(short, env=decay.env, logger=decay.logger) == decay
    assert batch64.buffer.batch_size == 64
    assert dataclasses.replace(batch64, buffer=decay.buffer, logger=decay.logger) == decay
    clearance = configs["procedural_clearance_seed0"]
    for name, penalty in (("procedural_clearance", 0.5), ("procedural_clearance_x2", 1.0)):
        env = configs[f"{name}_seed0"].env
        assert (env.clearance_penalty, env.clearance_margin) == (penalty, 0.6)
    assert dataclasses.replace(clearance, env=decay.env, logger=decay.logger) == decay
    for name, eps_end in (("procedural_eps30", 0.3), ("procedural_eps50", 0.5)):
        explore = configs[f"{name}_seed0"]
        assert explore.exploration.eps_end == eps_end
        assert (
            dataclasses.replace(explore, exploration=decay.exploration, logger=decay.logger)
            == decay
        )
    eps30, eps30_b64 = configs["procedural_eps30_seed0"], configs["procedural_eps30_b64_seed0"]
    assert eps30_b64.buffer.batch_size == 64
    assert dataclasses.replace(eps30_b64, buffer=eps30.buffer, logger=eps30.logger) == eps30
    stack2 = configs["procedural_stack2_seed0"]
    assert stack2.model.frame_stack == 2
    assert dataclasses.replace(stack2, model=decay.model, logger=decay.logger) == decay
    vnoise = configs["procedural_eps30_b64_vnoise_seed0"]
    assert vnoise.eval.noisy_too and not eps30_b64.eval.noisy_too
    assert dataclasses.replace(vnoise, eval=eps30_b64.eval, logger=eps30_b64.logger) == eps30_b64
    assert len(worlds) == 6


def test_labels_come_from_the_folder_names(tmp_path):
    assert label_of(tmp_path / "double_dueling_seed2") == ("double_dueling", 2)


def test_the_tables_are_written_without_matplotlib_with_a_note(tmp_path, monkeypatch):
    from qexplore.experiments import compare as compare_module

    def no_matplotlib(*args):
        raise ImportError("Figures need matplotlib: pip install 'qexplore[plots]'")

    monkeypatch.setattr(compare_module, "plot_survival", no_matplotlib)
    results = [
        PolicyEpisode(
            "p", 0, "straight", Episode(-20.0, 30, 1, "straight", distance_m=3.6, coverage_m2=2.0)
        )
    ]
    table = compare_module.write_report(results, tmp_path, "qexplore compare", 1.0)
    text = table.read_text()
    assert "| p | straight | clean |" in text and "No chart: Figures need matplotlib" in text
    assert (tmp_path / "compare.json").is_file() and not (tmp_path / "compare.png").exists()


@pytest.mark.parametrize(
    "overrides, why",
    [
        (["model.previous_action=true"], "reads its last command"),
        (["model.frame_stack=2"], "stacks 2 frames of CNN features"),
    ],
)
def test_mirror_refuses_an_unmirrorable_plan_entry_before_training(
    tmp_path, monkeypatch, overrides, why
):
    from qexplore.experiments import compare as compare_module

    monkeypatch.setattr(compare_module, "train_jobs", lambda *a, **k: pytest.fail("trained"))
    plan = _policies_plan(
        tmp_path / "plan.yaml",
        {"memory": {"preset": "paper", "world": "straight", "overrides": overrides}},
    )
    with pytest.raises(
        ValueError, match=f"--mirror on: memory cannot be driven mirrored \\(it {why}"
    ):
        compare(tmp_path / "out", plan=plan, mirror="on")


def test_the_tables_are_written_before_the_chart(tmp_path, monkeypatch):
    from qexplore.experiments import compare as compare_module

    def disk_full(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(compare_module, "plot_survival", disk_full)
    results = [
        PolicyEpisode(
            "p", 0, "straight", Episode(-20.0, 30, 1, "straight", distance_m=3.6, coverage_m2=2.0)
        )
    ]
    with pytest.raises(OSError):
        compare_module.write_report(results, tmp_path, "qexplore compare", 1.0)
    assert "| p | straight | clean |" in (tmp_path / "compare.md").read_text()


def test_the_headline_plan_is_sized_for_intervals_and_its_seed_0_is_the_zoo(tmp_path):
    from qexplore.zoo.catalog import find

    plan = read_plan(Path(__file__).parents[2] / "configs" / "plans" / "headline.yaml", tmp_path)
    seeds = {job.seed for job in plan.jobs}
    assert len(seeds) >= 5
    assert "heldout:40" in plan.worlds
    assert set(plan.fixed) == {"expert", "bc", "bc-procedural", "straight", "random"}
    zoo = {"paper": "paper-circular", "tuned": "circular", "procedural": "procedural"}
    for job in plan.jobs:
        if job.seed == 0:
            label = job.run_dir.name.removesuffix("_seed0")
            ours, shipped = job.config, find(zoo.pop(label)).config()
            assert dataclasses.replace(ours, logger=shipped.logger) == shipped, label
    assert not zoo
