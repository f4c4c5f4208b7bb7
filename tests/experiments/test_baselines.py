"""compare's baselines: the expert, behaviour cloning with the stage-1 CNN, straight, random."""

import json

import pytest
import torch

from qexplore.cli import main
from qexplore.experiments.baselines import baseline_actor, baseline_config, baseline_env
from qexplore.experiments.plans import read_plan
from qexplore.pipeline import make_driving_env
from tests.helpers.cli import main_in_a_fresh_process
from tests.helpers.driving import greedy_states

JITTER = {"start_jitter_xy": 0.1, "start_jitter_yaw": 0.1}


def test_behaviour_cloning_takes_the_argmax_of_the_stage1_cnns_command_head():
    _, env = make_driving_env(
        baseline_config("bc-procedural"), 0, 50, keep_depth=True, world="procedural:5", **JITTER
    )
    try:
        actor = baseline_actor("bc-procedural", env)
        tds, commands = greedy_states(env, actor, 30)
        cnn = next(t.cnn for t in env.transform if hasattr(t, "cnn"))
        with torch.no_grad():
            expected = [int(cnn(td["depth"][None]).argmax()) for td in tds]
    finally:
        env.close()
    assert commands == expected
    assert len(set(commands)) > 1  # it steers


def test_the_expert_straight_and_random_baselines_command_as_they_say():
    env, expert = baseline_env("expert", 0, 60, world="circular", **JITTER)
    try:
        tds, commands = greedy_states(env, expert, 40)
        assert commands == [int(td["expert_action"]) for td in tds]
    finally:
        env.close()
    env, straight = baseline_env("straight", 0, 60, world="circular")
    try:
        assert set(greedy_states(env, straight, 10)[1]) == {1}
        draws = [greedy_states(env, baseline_actor("random", env, seed=3), 30)[1] for _ in range(2)]
    finally:
        env.close()
    assert draws[0] == draws[1] and len(set(draws[0])) == 3  # seeded, and all three commands


def test_baselines_start_where_a_learned_policy_does(tmp_path):
    from qexplore.config import load_config

    learned = load_config("tuned", ["env.world=procedural"])[0]
    starts = []
    for config in (learned, baseline_config("random")):
        _, env = make_driving_env(config, 7, 50, world="procedural:9", noise=True, **JITTER)
        try:
            td = env.reset()
            starts.append(td["pose"].clone())
        finally:
            env.close()
    assert torch.equal(starts[0], starts[1])  # the same jittered start


def test_compare_drives_baselines_from_the_command_line_and_from_a_plan(tmp_path, capsys):
    plan = tmp_path / "plan.yaml"
    plan.write_text(
        "seeds: [0]\nworlds: [straight]\npolicies:\n  wall_reader: {baseline: expert}\n"
    )
    out = tmp_path / "cmp"
    assert (
        main(
            [
                "compare",
                "--plan",
                str(plan),
                "--baselines",
                "straight",
                "random",
                "--episodes",
                "2",
                "--max-steps",
                "40",
                "--noise",
                "clean",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    # The end wall, every time: 0 of its 2 episodes, whose Wilson interval reaches 66 %.
    assert "| straight | straight | clean | 0 (0-66) |" in printed
    episodes = json.loads((out / "compare.json").read_text())["episodes"]
    assert {e["label"] for e in episodes} == {"straight", "random", "wall_reader"}
    assert {e["checkpoint"] for e in episodes if e["label"] == "straight"} == {"baseline:straight"}


def test_an_unknown_baseline_is_refused_before_torch_loads(tmp_path, capsys):
    done = main_in_a_fresh_process(["compare", "--runs", "baseline:exprt"], cwd=tmp_path)
    assert done.split("\n")[0] == "2 False"
    assert "Unknown baseline 'exprt' (did you mean 'expert'?)" in done
    with pytest.raises(SystemExit):
        main(["compare", "--baselines", "exprt"])
    assert "invalid choice: 'exprt'" in capsys.readouterr().err


def test_a_baseline_plan_entry_takes_no_other_keys(tmp_path):
    plan = tmp_path / "plan.yaml"
    plan.write_text("seeds: [0]\npolicies:\n  e: {baseline: expert, world: circular}\n")
    with pytest.raises(
        ValueError,
        match=r"policy 'e' names a baseline policy, .* give only "
        r"baseline: NAME",
    ):
        read_plan(plan, tmp_path)


def test_a_depth_blind_baseline_drives_its_noisy_episodes_once(monkeypatch):
    from qexplore.experiments import compare
    from qexplore.experiments.compare_policies import policies_from_runs

    policies = policies_from_runs(["baseline:random", "baseline:expert"])
    settings = {
        "groups": {"circular": ["circular"]},
        "episodes": 2,
        "max_steps": 30,
        "progress": False,
    }
    driven_noisy = compare.evaluate(policies, noise="noisy", **settings)
    drives = []
    drive = compare._drive
    monkeypatch.setattr(compare, "_drive", lambda task: drives.append(task.noisy) or drive(task))
    both = compare.evaluate(policies, noise="both", **settings)
    assert drives == [False, False]  # one clean task per baseline, no noisy one
    assert [e for e in both if e.episode.noisy] == driven_noisy  # what driving them gives
    assert len(both) == 2 * len(driven_noisy)
