"""Exact resume: a stopped run continues with the numbers of a run that never stopped."""

import dataclasses
import json
import os
import pickle
import random
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from qexplore.cli import main
from qexplore.config import load_config
from qexplore.trainers import dqn
from qexplore.trainers import resume as resume_module
from qexplore.trainers.learner import Learner
from qexplore.trainers.resume import resume_iteration, truncate_scalars
from tests.helpers.runs import RESUMABLE, crash_at_update, same_run


@pytest.fixture(scope="module")
def config():
    return load_config("paper", RESUMABLE)[0]


@pytest.fixture
def uninterrupted(resumable_run):
    """The session's RESUMABLE run that never stopped: what a resumed run must end as."""
    return resumable_run


def _crash_at_iteration_52(config, run, monkeypatch):
    """Train ``run`` until its 45th gradient step (iteration 52) raises, as a crash."""
    crash_at_update(monkeypatch, call=45)
    with pytest.raises(KeyboardInterrupt):
        dqn.train(config, run, progress=False)
    monkeypatch.undo()


@pytest.fixture(scope="module")
def crashed_once(config, tmp_path_factory):
    """A run of ``config`` crashed at iteration 52, after its resume point at 40."""
    run = tmp_path_factory.mktemp("crashed") / "run"
    with pytest.MonkeyPatch.context() as monkeypatch:
        _crash_at_iteration_52(config, run, monkeypatch)
    return run


@pytest.fixture
def crashed(crashed_once, tmp_path):
    """A copy of ``crashed_once`` in the test's ``tmp_path / "run"``, to resume or damage."""
    return Path(shutil.copytree(crashed_once, tmp_path / "run"))


def test_crashed_run_resumes_to_identical_parameters(config, uninterrupted, crashed):
    run = crashed  # at iteration 52, after the resume point at 40
    assert resume_iteration(run) == 40
    summary = dqn.train(config, run, progress=False, resume=True)
    assert summary["iterations"] == 60
    assert same_run(uninterrupted, run) == (True, True, True)


def test_resume_points_follow_their_own_interval(config, uninterrupted, tmp_path, monkeypatch):
    # Weights every 20 iterations, resume points every 25: the crash at iteration 52 resumes
    # from 50, which is no weight checkpoint, and still ends identical.
    config = dataclasses.replace(config, eval=dataclasses.replace(config.eval, resume_interval=25))
    run = tmp_path / "run"
    _crash_at_iteration_52(config, run, monkeypatch)
    assert sorted(p.name for p in (run / "resume").glob("checkpoint-*")) == [
        "checkpoint-000000000025",
        "checkpoint-000000000050",
    ]
    assert (run / "checkpoints" / "iter_000040.pt").is_file()
    dqn.train(config, run, progress=False, resume=True)
    assert same_run(uninterrupted, run) == (True, True, True)


def test_resume_points_stay_at_multiples_of_the_interval_after_a_stop_between_them(
    config, uninterrupted, tmp_path, monkeypatch
):
    # A stop at iteration 33 writes a point there; the resumed run's next point is 40, the
    # interval's next multiple, not 20 iterations after the stop.
    real, calls = Learner.gradient_step, [0]

    def update(*args):
        calls[0] += 1
        if calls[0] == 26:  # gradient steps start at iteration 8: this is iteration 33
            signal.raise_signal(signal.SIGINT)
        return real(*args)

    run = tmp_path / "run"
    monkeypatch.setattr(Learner, "gradient_step", update)
    with pytest.raises(dqn.TrainingInterrupted):
        dqn.train(config, run, progress=False)
    monkeypatch.undo()
    assert resume_iteration(run) == 33
    crash_at_update(monkeypatch, call=12)  # iteration 45 of the resumed run
    with pytest.raises(KeyboardInterrupt):
        dqn.train(config, run, progress=False, resume=True)
    monkeypatch.undo()
    assert sorted(p.name for p in (run / "resume").glob("checkpoint-*")) == [
        "checkpoint-000000000033",
        "checkpoint-000000000040",
    ]
    dqn.train(config, run, progress=False, resume=True)
    assert same_run(uninterrupted, run) == (True, True, True)


def test_the_comparison_detects_a_resume_without_the_simulators(
    config, uninterrupted, crashed, monkeypatch
):
    # Resuming with fresh simulators (episode, noise and jitter state lost) must be caught.
    run = crashed
    monkeypatch.setattr(resume_module.SimulatorState, "load_state_dict", lambda self, state: None)
    dqn.train(config, run, progress=False, resume=True)
    assert same_run(uninterrupted, run)[0] is False


def test_resume_refuses_folders_without_a_resume_point_or_finished(config, uninterrupted, tmp_path):
    with pytest.raises(ValueError, match="no complete resume point"):
        dqn.train(config, tmp_path / "empty", progress=False, resume=True)
    # A finished run keeps its end state only: one point, at its last iteration.
    assert [p.name for p in (uninterrupted / "resume").glob("checkpoint-*")] == [
        "checkpoint-000000000060"
    ]
    with pytest.raises(
        ValueError,
        match=r"has trained 60 iterations already, as many as "
        r"collector.iterations=60 asks; to train it longer",
    ):
        dqn.train(config, uninterrupted, progress=False, resume=True)
    dropped = dataclasses.replace(
        config, eval=dataclasses.replace(config.eval, keep_resume_point=False)
    )
    run = tmp_path / "dropped"
    dqn.train(dropped, run, progress=False)
    assert not (run / "resume").exists()
    with pytest.raises(
        ValueError,
        match=r"has finished and kept no resume point "
        r"\(eval.keep_resume_point=false\)",
    ):
        dqn.train(dropped, run, progress=False, resume=True)


def test_a_finished_run_trains_longer_as_if_it_had_never_stopped(
    config, uninterrupted, tmp_path, capsys
):
    # qexplore train --resume RUN collector.iterations=N: 30 iterations, then 30 more, give
    # the numbers of one 60-iteration run.
    short = dataclasses.replace(
        config, collector=dataclasses.replace(config.collector, iterations=30)
    )
    run = tmp_path / "run"
    assert dqn.train(short, run, progress=False)["iterations"] == 30
    assert main(["train", "--resume", str(run), "--quiet", "seed=1"]) == 2
    assert "takes only collector.iterations=N" in capsys.readouterr().err
    assert main(["train", "--resume", str(run), "collector.iterations=60", "--quiet"]) == 0
    assert json.loads((run / "summary.json").read_text())["iterations"] == 60
    assert load_config(run / "config.yaml")[0].collector.iterations == 60
    assert same_run(uninterrupted, run) == (True, True, True)


def test_only_tested_weights_are_kept_by_default(tmp_path):
    config = load_config("paper", [o for o in RESUMABLE if not o.startswith("eval.keep")])[0]
    dqn.train(config, tmp_path / "run", progress=False)
    # Tests at 30 and 60; the weights of 20 and 40 went, their Fig. 5 Q-values stay.
    assert sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir()) == [
        "iter_000030.pt",
        "iter_000060.pt",
    ]
    q = (tmp_path / "run" / "scalars" / "q_left.csv").read_text().split()
    assert [int(row.split(",")[0]) for row in q] == [20, 30, 40, 60]


def test_truncate_scalars_drops_rows_after_the_resume_point_and_cut_rows(tmp_path):
    (tmp_path / "scalars").mkdir()
    path = tmp_path / "scalars" / "loss.csv"
    path.write_text("1,0.5\n2,0.4\n3,0.3\n4,0.")
    truncate_scalars(tmp_path, 2)
    assert path.read_text() == "1,0.5\n2,0.4\n"
    # A round still testing at the resume point is tested again: each of its scores goes.
    for name in ("test_score", "test_score_clean", "test_score_noisy", "loss"):
        (tmp_path / "scalars" / f"{name}.csv").write_text("1,5\n2,6\n")
    truncate_scalars(tmp_path, 2, retested=[2])
    assert [
        (tmp_path / "scalars" / f"{name}.csv").read_text()
        for name in ("test_score", "test_score_clean", "test_score_noisy", "loss")
    ] == ["1,5\n"] * 3 + ["1,5\n2,6\n"]
    path.write_text("1,0.5\ngarbage\n3,0.3\n")  # edited by hand: refused, and left as it is
    with pytest.raises(ValueError, match=r"loss.csv, line 2: 'garbage' is not a 'step,value' row"):
        truncate_scalars(tmp_path, 2)
    assert path.read_text() == "1,0.5\ngarbage\n3,0.3\n"


def test_a_resume_point_that_cannot_be_deleted_is_a_warning_not_a_failure(tmp_path, monkeypatch):
    (tmp_path / "resume" / "checkpoint-000000000040").mkdir(parents=True)

    def refuse(path):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(resume_module.shutil, "rmtree", refuse)
    with pytest.warns(UserWarning, match="Could not delete the finished run's resume points"):
        resume_module.discard_resume_points(tmp_path)
    monkeypatch.undo()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resume_module.discard_resume_points(tmp_path)
        assert not (tmp_path / "resume").exists()
        resume_module.discard_resume_points(tmp_path)  # none left: nothing to say


def _train_command(runs, *extra):
    return [
        sys.executable,
        "-m",
        "qexplore.cli",
        "train",
        "--quiet",
        "logger.name=run",
        f"logger.run_dir={runs}",
        *RESUMABLE,
        *extra,
    ]


def _wait_for_resume_point(process, run, timeout=300):
    deadline = time.monotonic() + timeout
    while resume_iteration(run) == 0:
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.05)


def test_sigkill_at_a_random_moment_then_resume_gives_identical_parameters(uninterrupted, tmp_path):
    run = tmp_path / "runs" / "run"
    process = subprocess.Popen(
        _train_command(tmp_path / "runs"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    _wait_for_resume_point(process, run)
    # A seeded moment after the first resume point (iteration 20) and before the end (60):
    # wait for a logged iteration, then a seeded fraction of an iteration more.
    rng = random.Random(0)
    target, delay = rng.randint(21, 55), rng.uniform(0.0, 0.05)
    loss_log = run / "scalars" / "loss.csv"
    while int(loss_log.read_text().splitlines()[-1].split(",")[0]) < target:
        assert process.poll() is None, process.stderr.read()
        time.sleep(0.005)
    time.sleep(delay)
    process.kill()
    process.wait(timeout=30)
    resumed = subprocess.run(
        _train_command(tmp_path / "runs")[:5] + ["--resume", str(run)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert same_run(uninterrupted, run) == (True, True, True)


def test_sigint_stops_cleanly_and_the_cli_resumes(tmp_path):
    run = tmp_path / "runs" / "run"
    command = _train_command(
        tmp_path / "runs",
        "collector.iterations=200",
        "eval.interval=100",
        "eval.checkpoint_interval=50",
        "eval.resume_interval=50",
    )
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    _wait_for_resume_point(process, run)
    process.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, stderr = process.communicate(timeout=60)
    assert time.monotonic() - sent < 10, "SIGINT took more than 10 s to stop the run"
    assert process.returncode == 130, stderr
    assert "qexplore train --resume" in stderr
    stopped_at = resume_iteration(run)
    assert 50 <= stopped_at < 200
    resumed = subprocess.run(
        [sys.executable, "-m", "qexplore.cli", "train", "--quiet", "--resume", str(run)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads((run / "summary.json").read_text())["iterations"] == 200
    assert (run / "results.md").is_file()


def test_the_stop_survives_the_trip_back_from_a_worker_process(tmp_path):
    # qexplore reproduce trains in worker processes, which hand their exception back pickled.
    stop = pickle.loads(pickle.dumps(dqn.TrainingInterrupted(tmp_path / "run", 42)))
    assert (stop.run_dir, stop.iteration) == (tmp_path / "run", 42)
    assert f"--resume {tmp_path / 'run'}" in str(stop)


def _folder_bytes(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("damage", ["truncated", "corrupted"])
def test_damaged_resume_point_is_a_clear_error_and_changes_nothing(damage, config, crashed):
    run = crashed
    newest = run / "resume" / "checkpoint-000000000040"
    state = next(newest.rglob("*loss*/**/*.memmap"))
    data = state.read_bytes()
    state.write_bytes(data[:7] if damage == "truncated" else bytes([data[0] ^ 1]) + data[1:])
    before = _folder_bytes(run)
    with pytest.raises(
        ValueError,
        match=r"cannot be loaded.*delete it to resume from "
        r"checkpoint-000000000020",
    ):
        dqn.train(config, run, progress=False, resume=True)
    assert _folder_bytes(run) == before


def test_unwritable_run_folder_is_a_clear_error(config, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ValueError, match="Cannot write the run folder"):
        dqn.train(config, blocker / "run", progress=False)


def test_an_edited_config_is_refused_at_resume_naming_the_keys(config, crashed, capsys):
    run = crashed
    saved = run / "config.yaml"
    trained = saved.read_text()
    before = _folder_bytes(run)
    saved.write_text(
        trained.replace("lr: 0.001", "lr: 0.01").replace("world: straight", "world: circular")
    )
    assert main(["train", "--resume", str(run), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "env.world: 'straight' -> 'circular'; optim.lr: 0.001 -> 0.01" in err
    assert "put those values back" in err and "cannot be loaded" not in err
    assert {p: b for p, b in _folder_bytes(run).items() if p.name != "config.yaml"} == {
        p: b for p, b in before.items() if p.name != "config.yaml"
    }
    # Training longer is the one change of what is trained that a resume takes.
    saved.write_text(trained.replace("iterations: 60", "iterations: 70"))
    assert dqn.train(load_config(saved)[0], run, progress=False, resume=True)["iterations"] == 70


def test_a_run_folder_on_a_map_resumes_moved_without_the_original_map(
    config, tmp_path, monkeypatch, map_path
):
    # config.yaml names the map by its absolute path in the run folder, gone once the folder
    # moves: the resume reads the folder's own copy and takes it for the map it trained on.
    source = tmp_path / "maps" / "loop.map"
    source.parent.mkdir()
    source.write_bytes(map_path.read_bytes())
    on_map = dataclasses.replace(config, env=dataclasses.replace(config.env, world=str(source)))
    run, other = tmp_path / "run", tmp_path / "other"
    _crash_at_iteration_52(on_map, run, monkeypatch)
    _crash_at_iteration_52(on_map, other, monkeypatch)
    source.unlink()
    moved = run.rename(tmp_path / "moved")
    assert main(["train", "--resume", str(moved), "--quiet"]) == 0
    assert json.loads((moved / "summary.json").read_text())["iterations"] == 60
    assert {
        e["world"] for t in json.loads((moved / "tests.json").read_text()) for e in t["episodes"]
    } == {"loop"}
    # The name alone does not make a map the run's: another loop.map is refused, as any
    # edited config is.
    elsewhere = tmp_path / "elsewhere" / "loop.map"
    elsewhere.parent.mkdir()
    elsewhere.write_text(map_path.read_text().replace("@cell 0.5", "@cell 0.6"))
    edited = dataclasses.replace(on_map, env=dataclasses.replace(on_map.env, world=str(elsewhere)))
    with pytest.raises(ValueError, match=r"env.world: .*/other/loop.map' -> .*/elsewhere/"):
        dqn.train(edited, other, progress=False, resume=True)
    # The same map under another path and name is the run's map (a plan names its own file,
    # which qexplore compare resumes its stopped runs with).
    renamed = elsewhere.with_name("ring.map")
    renamed.write_bytes(map_path.read_bytes())
    planned = dataclasses.replace(on_map, env=dataclasses.replace(on_map.env, world=str(renamed)))
    assert dqn.train(planned, other, progress=False, resume=True)["iterations"] == 60
