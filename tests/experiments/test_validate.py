"""``qexplore validate``: a finished run's evaluation rounds driven again, to choose its weights."""

import json
import shutil

import pytest
import torch
import yaml

from qexplore.cli import main
from qexplore.config import load_config
from qexplore.envs.procedural import VALIDATION_SEED_START
from qexplore.experiments import validate as validate_module
from qexplore.experiments.compare import compare
from qexplore.experiments.compare_policies import Policy
from qexplore.experiments.validate import validate
from qexplore.runs.records import VALIDATION_FILE, best_checkpoint, mean_score, read_validation
from qexplore.trainers.dqn import train
from tests.helpers.runs import TINY, fake_ranked_run, tiny_plan


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny run on procedural corridors with evaluation rounds at iterations 20 and 40."""
    config, _ = load_config("paper", [*TINY, "env.world=procedural"])
    run = tmp_path_factory.mktemp("validate") / "proc_seed0"
    train(config, run, progress=False)
    return run


@pytest.fixture
def run(trained, tmp_path):
    copy = tmp_path / trained.name
    shutil.copytree(trained, copy)
    return copy


def test_every_round_drives_the_same_networks_from_the_same_starts(run):
    rounds = validate([run], episodes=3, max_steps=15, progress=False)[run]
    assert [r["iteration"] for r in rounds] == [20, 40]  # the evaluation rounds of tests.json
    networks = [f"procedural:{VALIDATION_SEED_START + k}" for k in range(3)]
    starts = []
    for r in rounds:
        assert [e["world"] for e in r["episodes"]] == networks  # never a held-out one
        assert [e["noisy"] for e in r["episodes"]] == [False] * 3  # as the run's eval.noisy_too
        starts.append([e["path"][0] for e in r["episodes"]])
    assert starts[0] == starts[1]  # fresh envs per round: each checkpoint gets the same starts
    assert len(set(map(tuple, starts[0]))) == 3  # and the episodes' starts differ
    settings, saved = read_validation(run)
    assert (settings.episodes, settings.noisy_too, settings.max_steps) == (3, False, 15)
    assert saved == rounds
    # The training's own evaluation rounds drove 2 episodes from the test env's running state.
    tests = json.loads((run / "tests.json").read_text())
    assert [len(t["episodes"]) for t in tests] == [2, 2]


def test_validation_continues_where_it_stopped_and_refuses_other_settings(run, monkeypatch):
    first = validate([run], episodes=2, rounds=1, max_steps=10, progress=False)[run]
    assert [r["iteration"] for r in first] == [best_checkpoint(run)[1]]  # the best evaluation round
    driven = []
    real = validate_module._validate_round

    def counting(run_dir, settings, iteration):
        driven.append(iteration)
        return real(run_dir, settings, iteration)

    monkeypatch.setattr(validate_module, "_validate_round", counting)
    both = validate([run], episodes=2, max_steps=10, progress=False)[run]
    assert driven == [r["iteration"] for r in both if r["iteration"] != first[0]["iteration"]]
    assert first[0] in both  # kept, not driven again
    driven.clear()
    validate([run], episodes=2, max_steps=10, progress=False)
    assert driven == []
    with pytest.raises(
        ValueError,
        match=rf"{VALIDATION_FILE} was driven with --episodes 2 "
        "--no-noisy-too --max-steps 10, not --episodes 3 .*move it away",
    ):
        validate([run], episodes=3, max_steps=10, progress=False)
    (run / VALIDATION_FILE).write_text('{"settings": {"episodes": 2}')
    with pytest.raises(ValueError, match="not a validation file qexplore wrote"):
        validate([run], episodes=2, max_steps=10, progress=False)


def test_a_failed_round_keeps_the_rounds_before_it(run, monkeypatch):
    real = validate_module._validate_round

    def failing(run_dir, settings, iteration):
        if iteration == 40:
            raise ValueError("damaged checkpoint")
        return real(run_dir, settings, iteration)

    monkeypatch.setattr(validate_module, "_validate_round", failing)
    with pytest.raises(ValueError, match="damaged checkpoint"):
        validate([run], episodes=1, max_steps=8, progress=False)
    assert [r["iteration"] for r in read_validation(run)[1]] == [20]
    monkeypatch.undo()
    assert [
        r["iteration"] for r in validate([run], episodes=1, max_steps=8, progress=False)[run]
    ] == [20, 40]


def test_a_file_of_rounds_driven_on_other_episodes_is_not_added_to(run):
    # As if an earlier version had drawn the validation episodes otherwise: the saved round
    # started elsewhere. The next round driven is refused, and the file left as it was.
    validate([run], episodes=2, rounds=1, max_steps=8, progress=False)
    saved = json.loads((run / VALIDATION_FILE).read_text())
    saved["rounds"][0]["episodes"][1]["path"][0][1] += 0.05
    (run / VALIDATION_FILE).write_text(json.dumps(saved))
    before = (run / VALIDATION_FILE).read_bytes()
    with pytest.raises(
        ValueError,
        match=r"drove other episodes \(worlds, start poses\) than "
        "the rounds saved there.*Move it away and validate anew",
    ):
        validate([run], episodes=2, max_steps=8, progress=False)
    assert (run / VALIDATION_FILE).read_bytes() == before


def test_deleted_checkpoints_are_skipped_with_a_warning(run):
    (run / "checkpoints" / "iter_000020.pt").unlink()
    with pytest.warns(UserWarning, match=r"iterations \[20\] have no checkpoint"):
        rounds = validate([run], episodes=1, max_steps=8, progress=False)[run]
    assert [r["iteration"] for r in rounds] == [40]
    with (
        pytest.raises(ValueError, match="1 evaluation rounds, fewer than the 2"),
        pytest.warns(UserWarning),
    ):
        validate([run], episodes=1, rounds=2, max_steps=8, progress=False)


def test_bad_runs_and_noise_on_noisy_runs_are_clear_errors(run, tmp_path):
    with pytest.raises(ValueError, match="not a qexplore run folder"):
        validate([tmp_path / "nothing"], progress=False)
    (run / "summary.json").rename(run / "summary.moved")
    with pytest.raises(ValueError, match="has not finished training"):
        validate([run], progress=False)
    (run / "summary.moved").rename(run / "summary.json")
    config = yaml.safe_load((run / "config.yaml").read_text())
    config["env"]["noise"] = True
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(ValueError, match=r"trained on noisy depth .*drop --noisy-too"):
        validate([run], noisy_too=True, progress=False)


def test_each_episode_meets_the_same_noise_whatever_the_episodes_before_it():
    from qexplore.evaluation import make_eval_envs, run_episodes

    config, _ = load_config("paper", ["env.noise=true", "eval.episodes=2"])
    env = make_eval_envs(config)["test"]
    seen = []

    def forward(td):  # records every observation and drives straight on
        seen.append(td["features"].clone())
        td["action"] = env.action_spec.encode(torch.tensor(0))
        return td

    second = {}
    try:
        for noise_seed in (7, None):
            for cap in (2, 9):  # first episodes of other lengths before the second
                seen.clear()
                env.base_env.set_seed(0)  # the same start poses
                episodes = run_episodes(forward, env, 2, cap, noise_seed=noise_seed)
                second[noise_seed, cap] = seen[episodes[0].steps]  # the second's first view
    finally:
        env.close()
    assert torch.equal(second[7, 2], second[7, 9])
    assert not torch.equal(second[None, 2], second[None, 9])  # without it, the noise drifts


def test_noisy_too_and_workers_drive_the_same_rounds(run, tmp_path):
    other = tmp_path / "other" / run.name
    shutil.copytree(run, other)
    here = validate([run], episodes=1, noisy_too=True, max_steps=12, progress=False)[run]
    pooled = validate([other], episodes=1, noisy_too=True, max_steps=12, workers=2, progress=False)[
        other
    ]
    assert here == pooled
    assert all([e["noisy"] for e in r["episodes"]] == [False, True] for r in here)


def test_compare_validated_evaluates_the_best_validated_round(tmp_path):
    run, names = fake_ranked_run(tmp_path)

    with pytest.raises(ValueError, match="no validated rounds.*qexplore validate"):
        names("validated")
    with pytest.raises(ValueError, match="no validated rounds"):  # before any work
        compare(tmp_path / "out", runs=[run], worlds=["straight"], checkpoint="validated")
    rounds = [
        {"iteration": 20, "episodes": [{"score": 50.0}, {"score": -40.0}]},
        {"iteration": 40, "episodes": [{"score": 300.0}, {"score": 200.0}]},
    ]
    (run / VALIDATION_FILE).write_text(
        json.dumps(
            {"settings": {"episodes": 2, "noisy_too": False, "max_steps": 1000}, "rounds": rounds}
        )
    )
    assert names("best") == ["iter_000020.pt"]  # tests.json's ranking
    assert names("validated") == ["iter_000040.pt"]  # validation.json's
    assert names("validated:2") == ["iter_000040.pt", "iter_000020.pt"]
    assert mean_score(rounds[1]) == 250.0
    with pytest.raises(ValueError, match=r"2 validated rounds, fewer than the 3 .*--rounds 3"):
        names("validated:3")
    for wrong in ("validated:0", "valid"):
        with pytest.raises(ValueError, match="checkpoint must be one of"):
            Policy("p", 0, run, wrong)


def test_the_command_prints_each_round_and_marks_the_best(run, capsys):
    args = ["validate", str(run), "--episodes", "2", "--max-steps", "10", "--quiet"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    rounds = read_validation(run)[1]
    best = max(rounds, key=lambda r: (mean_score(r), r["iteration"]))
    assert f"| {best['iteration']} (best) | " in printed
    assert printed.count("(best)") == 1 and "of 2 |" in printed
    assert (
        main(["validate", str(run), "--episodes", "3", "--max-steps", "10", "--quiet"]) == 2
    )  # other settings than the file's: a clear error
    assert "was driven with" in capsys.readouterr().err
    assert main(["validate", str(run.parent / "missing"), "--quiet"]) == 2
    assert "is not a qexplore run folder (no config.yaml)" in capsys.readouterr().err


def test_compare_refuses_validated_before_training_atiny_plan(tmp_path):
    plan = tiny_plan(tmp_path / "plan.yaml")
    with pytest.raises(ValueError, match="is not trained yet: train the plan first"):
        compare(tmp_path / "cmp", plan=plan, checkpoint="validated", progress=False)
    assert not (tmp_path / "cmp" / "runs").exists()
