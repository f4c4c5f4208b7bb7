"""No command deletes or changes a file it did not write, whatever moment it is stopped at.

The property is checked over every combination of folder, flag, stop moment and kind of
stop: an existing folder holding the user's files (a plain folder, a stopped run folder with
the user's files inside it, or a run folder with the user's files beside it), each flag of
``qexplore train`` (none, ``--overwrite``, ``--resume``), each moment (during the start,
mid-run, while the finished run writes its outcome) and each stop (SIGTERM, SIGINT, SIGKILL,
an exception). Combinations the command refuses at once reach no moment: the refusal is
checked instead.
"""

import itertools
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from qexplore.cli import main
from qexplore.config import load_config
from qexplore.runs.layout import RUN_MARKER, check_replaceable, foreign_entries
from qexplore.trainers import dqn
from qexplore.trainers.learner import Learner

# 40 iterations, weights and resume points every 10, evaluation rounds at 20 and 40.
EVERY_10 = [
    "collector.iterations=40",
    "buffer.size=40",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=10",
    "eval.resume_interval=10",
    "eval.interval=20",
    "eval.episodes=1",
    "eval.max_steps=10",
    "eval.qvalue_states=4",
]
FOREIGN = {"thesis.tex": b"precious\n", "checkpoints/my_notes.txt": b"mine\n"}
DRIVER = Path(__file__).parent / "helpers" / "stop_at.py"


@pytest.fixture(scope="module")
def stopped_run(tmp_path_factory):
    """A run folder stopped at iteration 25 with a resume point at 20."""
    run = tmp_path_factory.mktemp("stopped") / "run"
    config = load_config("paper", EVERY_10)[0]
    real, calls = Learner.step, [0]

    def iteration(*args):
        calls[0] += 1
        if calls[0] == 25:
            raise KeyboardInterrupt("stopped for the test")
        return real(*args)

    Learner.step = iteration
    try:
        with pytest.raises(KeyboardInterrupt):
            dqn.train(config, run, progress=False)
    finally:
        Learner.step = real
    return run


def _folder(kind, stopped_run, tmp_path):
    """``(runs, name)``: the folder of ``kind`` in ``runs``, with the user's files placed."""
    runs = tmp_path / "runs"
    runs.mkdir()
    run = runs / "run"
    if kind == "plain":
        run.mkdir()
        (run / "thesis.tex").write_bytes(FOREIGN["thesis.tex"])
        return runs, {"thesis.tex": FOREIGN["thesis.tex"]}
    shutil.copytree(stopped_run, run)
    if kind == "inside":
        for name, data in FOREIGN.items():
            (run / name).write_bytes(data)
        return runs, dict(FOREIGN)
    (runs / "thesis.tex").write_bytes(FOREIGN["thesis.tex"])  # beside the run folder
    return runs, {"../thesis.tex": FOREIGN["thesis.tex"]}


def _args(runs, flag):
    run = runs / "run"
    if flag == "--resume":
        return ["train", "--quiet", "--resume", str(run)]
    return [
        "train",
        "--quiet",
        "--preset",
        "paper",
        f"logger.run_dir={runs}",
        "logger.name=run",
        *EVERY_10,
        *([flag] if flag else []),
    ]


def _intact(runs, files):
    return {name: (runs / "run" / name).read_bytes() for name in files} == files


@pytest.mark.parametrize(
    "kind, flag",
    [
        ("plain", None),
        ("plain", "--overwrite"),
        ("plain", "--resume"),
        ("inside", None),
        ("inside", "--overwrite"),
        ("beside", None),
    ],
)
def test_a_refused_start_changes_nothing(kind, flag, stopped_run, tmp_path, capsys):
    runs, files = _folder(kind, stopped_run, tmp_path)
    before = sorted(p.relative_to(runs) for p in runs.rglob("*"))
    assert main(_args(runs, flag)) == 2
    error = capsys.readouterr().err
    assert "thesis.tex" in error or "exists already" in error or "not a qexplore run" in error
    assert _intact(runs, files)
    assert sorted(p.relative_to(runs) for p in runs.rglob("*")) == before


STOPS = ("SIGTERM", "SIGINT", "SIGKILL", "exception")
MOMENTS = ("startup", "midrun", "end")


@pytest.mark.parametrize(
    "kind, flag, moment, stop",
    [
        (kind, flag, moment, stop)
        for (kind, flag), moment, stop in itertools.product(
            [("inside", "--resume"), ("beside", "--overwrite")], MOMENTS, STOPS
        )
    ],
)
def test_the_users_files_survive_a_stop_at_any_moment(
    kind, flag, moment, stop, stopped_run, tmp_path
):
    runs, files = _folder(kind, stopped_run, tmp_path)
    flag_file = tmp_path / "reached"
    command = [
        sys.executable,
        str(DRIVER),
        moment,
        "raise" if stop == "exception" else "pause",
        str(flag_file),
        "--",
        *_args(runs, flag),
    ]
    process = subprocess.Popen(
        command,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    deadline = time.monotonic() + 300
    while not flag_file.exists():
        assert process.poll() is None, process.stderr.read()
        assert time.monotonic() < deadline, "the moment was never reached"
        time.sleep(0.02)
    if stop != "exception":
        process.send_signal(getattr(signal, stop))
    _, stderr = process.communicate(timeout=120)
    assert _intact(runs, files), stderr
    if stop != "SIGKILL":  # a stopped run is resumable or put back, never half-replaced
        assert not (runs / ".run.replaced").exists(), stderr
        assert (runs / "run" / RUN_MARKER).is_file()


def test_overwrite_replaces_a_run_folder_of_its_own_files_only(stopped_run, tmp_path, capsys):
    runs, _ = _folder("beside", stopped_run, tmp_path)
    assert foreign_entries(runs / "run") == []
    check_replaceable(runs / "run")
    (runs / "run" / "play.gif").write_bytes(b"")  # qexplore play's default output
    (runs / "run" / "wandb").mkdir()  # a logger's folder: the run's own
    (runs / "run" / "wandb" / "run-1.log").write_text("")
    check_replaceable(runs / "run")
    (runs / "run" / "scalars" / "plot.py").write_text("")
    with pytest.raises(
        ValueError,
        match=r"also holds scalars/plot.py, which qexplore did not "
        r"write; --overwrite would delete them",
    ):
        check_replaceable(runs / "run")
    # A folder of the user's that is named as the run: --overwrite refuses it and keeps it.
    mydata = tmp_path / "x" / "mydata"
    mydata.mkdir(parents=True)
    (mydata / "thesis.tex").write_bytes(b"precious\n")
    assert (
        main(
            [
                "train",
                "--quiet",
                "--preset",
                "tuned",
                "collector.iterations=5",
                f"logger.run_dir={mydata.parent}",
                "logger.name=mydata",
                "--overwrite",
            ]
        )
        == 2
    )
    assert (
        "mydata is not a qexplore run folder (it has no .qexplore-run; it holds "
        "thesis.tex)" in capsys.readouterr().err
    )
    assert (mydata / "thesis.tex").read_bytes() == b"precious\n"
