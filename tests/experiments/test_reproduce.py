"""``qexplore reproduce`` end to end on tiny settings: runs, figures, tables, reuse."""

import concurrent.futures
import dataclasses
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time

import pytest

from qexplore.cli import main
from qexplore.config import dump_config, load_config
from qexplore.experiments import jobs as jobs_module
from qexplore.experiments.jobs import train_jobs
from qexplore.experiments.plans import Job, refuse_other_config
from qexplore.experiments.reproduce import plan
from qexplore.runs.layout import RUN_MARKER
from qexplore.runs.maps import keep_map_copy
from qexplore.runs.records import best_checkpoint, read_summary, read_tests
from qexplore.trainers.resume import resume_iteration
from tests.helpers.bars import record_bars
from tests.helpers.runs import TINY


def test_reproduce_writes_both_worlds_and_reuses_finished_runs(tmp_path, capsys):
    out = tmp_path / "repro"
    assert main(["reproduce", "--out", str(out), "--quiet", *TINY]) == 0
    printed = capsys.readouterr().out
    assert "| straight | final -20" in printed and "| circular | best 80" in printed
    for world in ("straight", "circular"):
        run = out / f"{world}_seed0"
        assert json.loads((run / "summary.json").read_text())["world"] == world
        assert (run / "best.gif").stat().st_size > 0 and (run / "results.md").is_file()
        assert "| paper (Fig. 6) |" in (run / "results.md").read_text()
    for figure in ("paper_fig4_loss.png", "paper_fig5_qvalues.png", "paper_fig6_scores.png"):
        assert (out / figure).stat().st_size > 0
    # Finished: only the end state is kept, to train longer from.
    assert [p.name for p in (out / "straight_seed0" / "resume").iterdir()] == [
        "checkpoint-000000000040"
    ]
    finished = (out / "straight_seed0" / "summary.json").stat().st_mtime_ns
    assert main(["reproduce", "--out", str(out), "--quiet", *TINY]) == 0  # reuses both runs
    assert (out / "straight_seed0" / "summary.json").stat().st_mtime_ns == finished


def test_best_checkpoint_is_the_latest_of_the_best_test_rounds(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    for iteration in (10, 20, 30):
        (tmp_path / "checkpoints" / f"iter_{iteration:06d}.pt").write_bytes(b"")
    rounds = [
        {"iteration": i, "episodes": [{"score": s}]} for i, s in ((10, -40.0), (20, 5.0), (30, 5.0))
    ]
    (tmp_path / "tests.json").write_text(json.dumps(rounds))
    path, iteration, score = best_checkpoint(tmp_path)
    assert (path.name, iteration, score) == ("iter_000030.pt", 30, 5.0)


def test_reproduce_validates_every_config_before_work(tmp_path):
    with pytest.raises(ValueError, match="optim.lr"):
        plan(tmp_path, overrides=["optim.lr=-1"])
    with pytest.raises(ValueError, match="env.world"):
        plan(tmp_path, worlds=["nowhere"])


def test_reproduce_resumes_a_stopped_run(tmp_path, monkeypatch):
    from qexplore.trainers import dqn
    from qexplore.trainers.learner import Learner

    out = tmp_path / "repro"
    job = plan(out, worlds=["straight"], overrides=TINY)[0]
    real, calls = Learner.gradient_step, [0]

    def crash(*args):
        calls[0] += 1
        if calls[0] == 25:  # iteration 32, after the resume point at 20
            raise KeyboardInterrupt("stopped")
        return real(*args)

    monkeypatch.setattr(Learner, "gradient_step", crash)
    with pytest.raises(KeyboardInterrupt):
        dqn.train(job.config, job.run_dir, "paper", progress=False)
    monkeypatch.undo()
    assert main(["reproduce", "--out", str(out), "--worlds", "straight", "--quiet", *TINY]) == 0
    steps = [
        int(r.split(",")[0]) for r in (job.run_dir / "scalars" / "loss.csv").read_text().split()
    ]
    assert steps == list(range(8, 41))  # resumed at 20: no step lost or logged twice


def test_reproduce_pretrain_trains_on_its_own_cnn(tmp_path, monkeypatch):
    import shutil

    from qexplore.config import load_config
    from qexplore.models import default_weights_path
    from qexplore.trainers import pretrain

    calls = []

    def fake_pretrain(plan, out, **kwargs):  # stage 1 itself is tested in test_dataset_pretrain.py
        calls.append(str(out))
        shutil.copy(default_weights_path(), out)
        return {}

    monkeypatch.setattr(pretrain, "run_pretrain", fake_pretrain)
    out = tmp_path / "repro"
    assert (
        main(
            ["reproduce", "--pretrain", "--out", str(out), "--worlds", "straight", "--quiet", *TINY]
        )
        == 0
    )
    weights = out / "pretrain" / "depth_cnn.pt"
    assert calls == [str(weights)]
    config, _ = load_config(out / "straight_seed0" / "config.yaml")
    assert config.env.cnn_weights == str(weights)


def test_reproduce_names_runs_after_the_world_and_refuses_doubles(tmp_path, map_path):
    jobs = plan(tmp_path, worlds=[str(map_path), "procedural:3"], overrides=TINY)
    assert [job.run_dir for job in jobs] == [
        tmp_path / f"{map_path.stem}_seed0",
        tmp_path / "procedural_3_seed0",
    ]  # inside --out
    with pytest.raises(ValueError, match="name the run straight_seed0 twice"):
        plan(tmp_path, worlds=["straight", "straight"])
    with pytest.raises(ValueError, match="name the run circular_seed1 twice"):
        plan(tmp_path, worlds=["circular"], seeds=[1, 1])


def test_reproduce_refuses_a_run_of_another_config_and_keeps_it(tmp_path):
    job = plan(tmp_path, worlds=["straight"], overrides=TINY)[0]
    job.run_dir.mkdir(parents=True)
    dump_config(job.config, job.run_dir / "config.yaml")
    (job.run_dir / "summary.json").write_text("{}")  # a finished run
    (job.run_dir / RUN_MARKER).write_text("")
    assert plan(tmp_path, worlds=["straight"], overrides=TINY)  # the same config: reused
    other = [*TINY, "optim.lr=0.5"]
    with pytest.raises(
        ValueError,
        match=r"another config than this one "
        r"\(optim.lr: 1e-06 -> 0.5\); pass --overwrite",
    ):
        plan(tmp_path, worlds=["straight"], overrides=other)
    assert plan(tmp_path, worlds=["straight"], overrides=other, overwrite=True)
    # --overwrite with a run that cannot start: refused before the finished run is deleted.
    broken = plan(
        tmp_path,
        worlds=["straight"],
        overwrite=True,
        overrides=[*TINY, f"env.cnn_weights={tmp_path / 'none.pt'}"],
    )
    with pytest.raises(ValueError, match="none.pt' does not exist"):
        train_jobs(broken, overwrite=True, progress=False)
    assert (job.run_dir / "summary.json").read_text() == "{}"
    # One that fails only in its worker, while the run is built: the worker puts it back.
    broken = plan(
        tmp_path, worlds=["straight"], overwrite=True, overrides=[*TINY, "env.downsample_mode=mean"]
    )
    with pytest.raises(ValueError, match="this pipeline uses 'mean'"):
        train_jobs(broken, overwrite=True, progress=False)
    assert sorted(p.name for p in job.run_dir.iterdir()) == [
        RUN_MARKER,
        "config.yaml",
        "summary.json",
    ]
    assert (job.run_dir / "summary.json").read_text() == "{}"


_TRAIN_FOREVER = [
    "collector.iterations=1000000",
    "buffer.size=40",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=1000000",
    "eval.resume_interval=1000000",
    "eval.interval=1000000",
    "eval.qvalue_states=8",
]


def _wait(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.5)


def _loss_rows(run):
    path = run / "scalars" / "loss.csv"
    return len(path.read_text().splitlines()) if path.is_file() else 0


@pytest.mark.parametrize("signal_name", ["SIGTERM", "SIGKILL"])
def test_a_signal_to_the_parent_saves_and_stops_every_run(tmp_path, signal_name):
    """SIGTERM (or Ctrl-C) reaches the parent alone and is passed on; SIGKILL leaves the
    workers orphaned, and they notice. Either way each run saves a resume point and stops."""
    parent = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "qexplore.cli",
            "reproduce",
            "--quiet",
            "--workers",
            "2",
            "--out",
            str(tmp_path),
            *_TRAIN_FOREVER,
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    runs = [tmp_path / "straight_seed0", tmp_path / "circular_seed0"]
    try:
        _wait(lambda: all(_loss_rows(run) > 5 for run in runs), 240, "both runs to train")
        os.kill(parent.pid, getattr(signal, signal_name))
        _, stderr = parent.communicate(timeout=120)  # EOF once the workers, sharing it, exit
        _wait(lambda: all(resume_iteration(run) > 0 for run in runs), 60, "resume points")
    finally:
        parent.kill()
    if signal_name == "SIGTERM":
        assert parent.returncode == 130, stderr
        assert "the same command again resumes them all" in stderr
    rows = [_loss_rows(run) for run in runs]
    time.sleep(3)
    assert [_loss_rows(run) for run in runs] == rows  # no worker trains on, orphaned


def test_a_signal_after_one_run_finished_still_saves_the_running_one(tmp_path):
    """The parent signals every worker, idle ones too: an idle worker killed by it broke the
    pool, which killed the busy worker's save with a second signal (BrokenProcessPool)."""
    import yaml

    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(
        yaml.safe_dump(
            {
                "seeds": [0],
                "worlds": ["straight"],
                "policies": {
                    "quick": {"preset": "paper", "world": "straight", "overrides": TINY},
                    "forever": {
                        "preset": "paper",
                        "world": "straight",
                        "overrides": _TRAIN_FOREVER,
                    },
                },
            }
        )
    )
    parent = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "qexplore.cli",
            "compare",
            "--quiet",
            "--plan",
            str(plan_file),
            "--workers",
            "2",
            "--out",
            str(tmp_path / "cmp"),
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    quick, forever = (
        tmp_path / "cmp" / "runs" / f"{label}_seed0" for label in ("quick", "forever")
    )
    try:
        _wait(
            lambda: (quick / "summary.json").is_file() and _loss_rows(forever) > 5,
            240,
            "one run to finish while the other trains",
        )
        time.sleep(2)  # the finished run's worker is idle now
        os.kill(parent.pid, signal.SIGTERM)
        _, stderr = parent.communicate(timeout=120)
    finally:
        parent.kill()
    assert parent.returncode == 130, stderr
    assert "BrokenProcessPool" not in stderr
    assert "the same command again resumes them all" in stderr
    assert resume_iteration(forever) > 0


def test_a_signal_also_stops_the_runs_queued_behind_the_running_ones(tmp_path):
    """The pool hands each worker a job ahead: after a stop, no worker may start it."""
    parent = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "qexplore.cli",
            "reproduce",
            "--quiet",
            "--workers",
            "2",
            "--seeds",
            "0",
            "1",
            "--out",
            str(tmp_path),
            *_TRAIN_FOREVER,
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait(
            lambda: sum(_loss_rows(run) > 5 for run in tmp_path.glob("*_seed*")) == 2,
            240,
            "two runs to train",
        )
        os.kill(parent.pid, signal.SIGTERM)
        _, stderr = parent.communicate(timeout=120)  # a queued run trained forever before
    finally:
        parent.kill()
    runs = sorted(tmp_path.glob("*_seed*"))
    assert parent.returncode == 130, stderr
    assert sum(resume_iteration(run) > 0 for run in runs) == 2  # the two that ran saved
    assert sum(_loss_rows(run) > 0 for run in runs) == 2  # the two queued never started


def test_a_damaged_tests_or_summary_file_is_named_with_the_fix(tmp_path):
    (tmp_path / "tests.json").write_text('[{"iteration": 1')  # cut short
    with pytest.raises(
        ValueError,
        match=r"tests.json cannot be read .* train the run again "
        r"with --overwrite",
    ):
        read_tests(tmp_path)
    (tmp_path / "summary.json").write_bytes(b"\xff{}")
    with pytest.raises(ValueError, match=r"summary.json cannot be read \('utf-8' codec"):
        read_summary(tmp_path)


def test_a_planned_run_on_a_map_is_the_folder_that_keeps_a_copy_of_that_map(tmp_path, map_path):
    # Reusing or resuming a planned run compares its config with the folder's, whose map is
    # the folder's own copy: the same bytes are the same world, other bytes another one.
    source = tmp_path / "loop.map"
    source.write_bytes(map_path.read_bytes())
    config = load_config("paper", [f"env.world={source}", *TINY])[0]
    job = Job(str(source), 0, config, tmp_path / "runs" / "loop_seed0")
    job.run_dir.mkdir(parents=True)
    copy = keep_map_copy(config.env.world, job.run_dir)
    kept = dataclasses.replace(config, env=dataclasses.replace(config.env, world=copy))
    dump_config(kept, job.run_dir / "config.yaml")
    assert (job.run_dir / "loop.map").read_bytes() == source.read_bytes()
    refuse_other_config(job, "fix")
    source.write_text(map_path.read_text().replace("@cell 0.5", "@cell 0.6"))
    with pytest.raises(ValueError, match=r"another config than this one \(env.world: "):
        refuse_other_config(job, "fix")


def test_a_worker_signalled_while_it_starts_up_keeps_the_pool_alive():
    # A spawned worker imports torch for seconds before its initializer installs a handler;
    # a SIGTERM then (reproduce stops every worker alike) used to kill it and break the pool.
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(
        1, mp_context=context, initializer=jobs_module._start_worker
    ) as pool:
        with jobs_module._sigterm_held():
            future = pool.submit(os.getpid)
        (worker,) = multiprocessing.active_children()
        os.kill(worker.pid, signal.SIGTERM)  # while it starts up
        assert future.result(timeout=120) == worker.pid


# Shorter than the replay memory's first batch (32): no loss row is ever logged.
BEFORE_LEARNING = [
    "collector.iterations=20",
    "eval.checkpoint_interval=20",
    "eval.interval=20",
    "eval.episodes=1",
    "eval.max_steps=5",
    "eval.qvalue_states=8",
]


@pytest.fixture(scope="module")
def run_before_learning(tmp_path_factory):
    """A 20-iteration reproduction of straight, its bars recorded."""
    job = plan(tmp_path_factory.mktemp("short"), worlds=["straight"], overrides=BEFORE_LEARNING)[0]
    with pytest.MonkeyPatch.context() as monkeypatch:
        bars = record_bars(monkeypatch, jobs_module)
        train_jobs([job], progress=True)
    return job, bars


def test_the_bars_of_a_run_shorter_than_a_batch_count_its_iterations(run_before_learning):
    job, bars = run_before_learning
    (bar,) = bars.named("straight_seed0")
    assert (bar.n, bar.total) == (20, 20)  # read from loss.csv, they stood at 0 throughout
    assert not (job.run_dir / "scalars" / "loss.csv").exists()
    rows = (job.run_dir / "scalars" / "epsilon.csv").read_text().split()
    assert [int(row.split(",")[0]) for row in rows] == list(range(1, 21))


def test_progress_reads_the_iteration_of_a_run_still_collecting(tmp_path):
    (tmp_path / "scalars").mkdir()
    (tmp_path / "scalars" / "epsilon.csv").write_text(
        "".join(f"{i},{1 - i / 1000}\n" for i in range(1, 8))
    )
    assert jobs_module._progress(tmp_path) == (7, {"loss": "-", "test": "-"})
    (tmp_path / "scalars" / "loss.csv").write_text("7,0.25\n")
    (tmp_path / "scalars" / "epsilon.csv").write_text(
        "".join(f"{i},0.5\n" for i in range(1, 400)) + "400,0."
    )  # a row being written
    (tmp_path / "summary.json").write_text("{}")
    assert jobs_module._progress(tmp_path) == (
        399,
        {"loss": "0.25", "test": "-", "now": "figures and video"},
    )


def test_results_show_bars_of_the_video_driven_and_written(run_before_learning, monkeypatch):
    from qexplore.evaluation import episodes
    from qexplore.experiments import report, video

    job, _ = run_before_learning
    bars = record_bars(monkeypatch, episodes, video)
    report.write_results(job.run_dir, video_steps=5, progress=True)
    (driven,) = bars.named("driving iter_000020.pt")
    (written,) = bars.named("writing best.gif")
    assert driven.unit == "step" and driven.n > 0 and written.n == written.total > 0
    report.write_results(job.run_dir, video_steps=5)
    assert not any(bar.shown for bar in bars[2:])  # none by default (reproduce's workers)
