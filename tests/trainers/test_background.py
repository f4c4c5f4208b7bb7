"""Evaluation rounds in a worker process: the same episodes as in-process ones, resumable, and
failures that name their cause."""

import json
from pathlib import Path

import pytest
import torch

from qexplore import evaluation, pipeline
from qexplore.config import load_config
from qexplore.trainers import dqn
from qexplore.trainers.testers import BackgroundTests, InProcessTests
from tests.helpers.bars import record_bars
from tests.helpers.runs import RESUMABLE, crash_at_update, same_run

# Resume points at test iterations: the round submitted just before a save is still testing.
BACKGROUND = [*RESUMABLE, "eval.resume_interval=30", "eval.background=true"]


@pytest.fixture
def in_process(resumable_run):
    """The session's RESUMABLE run: its evaluation rounds ran in the training process, and its
    resume points, every 20 iterations rather than 30, change none of its numbers (as
    test_resume.py's resume_interval=25 run shows)."""
    return resumable_run


def test_background_rounds_equal_in_process_rounds(in_process, tmp_path):
    config = load_config("paper", BACKGROUND)[0]
    run = tmp_path / "run"
    summary = dqn.train(config, run, progress=False)
    assert summary["iterations"] == 60
    assert same_run(in_process, run) == (True, True, True)
    assert [t["iteration"] for t in json.loads((run / "tests.json").read_text())] == [30, 60]
    rss = (run / "scalars" / "rss_mb_tests.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in rss] == ["30", "60"]


def test_resume_retests_the_rounds_pending_at_the_resume_point(in_process, tmp_path, monkeypatch):
    config = load_config("paper", BACKGROUND)[0]
    saved_pending = []
    real_state_dict = BackgroundTests.state_dict

    def state_dict(self):
        state = real_state_dict(self)
        saved_pending.append(state["pending"])
        return state

    monkeypatch.setattr(BackgroundTests, "state_dict", state_dict)
    run = tmp_path / "run"
    crash_at_update(monkeypatch, call=40)  # iteration 47: after the resume point at 30
    with pytest.raises(KeyboardInterrupt):
        dqn.train(config, run, progress=False)
    assert saved_pending == [[30]]  # the worker was still starting when round 30 was saved
    monkeypatch.undo()
    dqn.train(config, run, progress=False, resume=True)
    assert same_run(in_process, run) == (True, True, True)


def _tester(tmp_path):
    config = load_config("paper", BACKGROUND)[0]
    env = evaluation.make_eval_env(config)
    state = {"test": env.sim_state()}
    env.close()
    (tmp_path / "checkpoints").mkdir()
    return BackgroundTests(config, tmp_path, state)


def test_a_failing_round_raises_with_the_workers_traceback(tmp_path):
    tester = _tester(tmp_path)
    tester.start()
    try:
        tester.submit(30)  # no checkpoint was saved at iteration 30
        with pytest.raises(
            RuntimeError,
            match="failed in the evaluation round of iteration 30: "
            "ValueError: Cannot read the Q-network checkpoint .*iter_000030.pt",
        ):
            tester.finished(wait=True)
    finally:
        tester.close()


@pytest.mark.parametrize("wait", [True, False])
def test_a_dead_worker_is_reported_with_the_resume_command(tmp_path, wait):
    tester = _tester(tmp_path)
    tester.start()
    try:
        tester._process.kill()
        tester._process.join()
        tester.submit(30)
        # Also between rounds (no wait): training must not go on for hours with a dead worker.
        with pytest.raises(RuntimeError, match="died.*iteration 30.*--resume"):
            tester.finished(wait=wait)
    finally:
        tester.close()


def test_state_is_loaded_before_the_worker_starts(tmp_path):
    tester = _tester(tmp_path)
    with pytest.raises(RuntimeError, match="Start BackgroundTests"):
        tester.submit(30)
    tester.load_state_dict({"env": tester.env_state, "pending": [30, 60]})
    assert tester.state_dict()["pending"] == [30, 60]
    tester.start()
    try:
        with pytest.raises(RuntimeError, match="before starting"):
            tester.load_state_dict(tester.state_dict())
    finally:
        tester.close()


def test_a_training_process_can_yield_the_cpu_to_its_test_worker(tmp_path):
    """reproduce's workers lower their own priority once their test worker runs, so rounds
    are tested as they come instead of piling up until training ends (a core idle then)."""
    import subprocess
    import sys

    code = f"""
import os
import qexplore.trainers.dqn as dqn
from qexplore.config import load_config
from tests.helpers.runs import RESUMABLE
real, seen = dqn._start_tests, []
def spy(tester, yield_to_tests):
    real(tester, yield_to_tests)
    seen.extend([os.getpriority(os.PRIO_PROCESS, tester._process.pid),
                 os.getpriority(os.PRIO_PROCESS, 0)])
dqn._start_tests = spy
config = load_config("paper", [*RESUMABLE, "eval.background=true"])[0]
dqn.train(config, {str(tmp_path / "run")!r}, progress=False, yield_to_tests=True)
print("priorities", *seen)
"""
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=Path(__file__).parents[2],
    )
    assert done.returncode == 0, done.stderr
    (line,) = [line for line in done.stdout.splitlines() if line.startswith("priorities")]
    worker, trainer = map(int, line.split()[1:])
    assert trainer == worker + dqn.YIELD_NICENESS


def test_a_process_yields_once_however_many_runs_it_trains():
    import subprocess
    import sys

    code = """
import os
import qexplore.trainers.dqn as dqn
from qexplore.trainers.testers import BackgroundTests
class Started(BackgroundTests):
    def __init__(self):
        pass
    def start(self):
        pass
before = os.nice(0)
for _ in range(3):  # a pool worker reused for three runs
    dqn._start_tests(Started(), yield_to_tests=True)
print("lowered by", os.nice(0) - before)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"lowered by {dqn.YIELD_NICENESS}" in done.stdout


def test_an_in_process_round_shows_a_bar_of_its_steps(monkeypatch):
    """The training bar stands still during an in-process round: a bar of its steps moves."""
    config = load_config("paper", [*BACKGROUND, "eval.background=false"])[0]
    envs = evaluation.make_eval_envs(config)
    try:
        tester = InProcessTests(pipeline.make_actor(config, envs["test"]), envs, config)
        bars = record_bars(monkeypatch, evaluation.episodes)
        tester.submit(30, progress=True)
        (test,) = tester.finished()
        tester.submit(60)
    finally:
        for env in envs.values():
            env.close()
    (bar, quiet) = bars
    cap = config.eval.episodes * config.eval.max_steps
    # Episodes that end early count their steps left out: the bar ends full.
    assert (bar.shown, bar.unit, bar.n, bar.total) == (True, "step", cap, cap)
    assert len(test["episodes"]) == config.eval.episodes and not quiet.shown


def test_waiting_for_background_rounds_shows_a_bar_whose_clock_runs(tmp_path, monkeypatch):

    from qexplore.trainers import testers

    tester = _tester(tmp_path)
    env = evaluation.make_eval_env(tester.config)
    actor = pipeline.make_actor(tester.config, env)
    states = torch.zeros((2, *env.observation_spec[tester.config.model.observation_key].shape))
    env.close()
    dqn._checkpoint(actor, states, 30, tmp_path)  # the weights the round drives
    bars = record_bars(monkeypatch, testers)
    tester.start()
    try:
        tester.submit(30)
        (test,) = tester.finished(wait=True, progress=True)
    finally:
        tester.close()
    (bar,) = bars.named("waiting for the evaluation rounds")
    assert (bar.n, bar.total, test["iteration"]) == (1, 1, 30)
    # The worker takes seconds to start: the polls meanwhile redraw the bar's clock.
    assert bar.fp.getvalue().count("\r") >= 3
