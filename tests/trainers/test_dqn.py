import json
import os
import signal
from pathlib import Path

import pytest
import torch

from qexplore.cli import main
from qexplore.config import load_config, load_run_config
from qexplore.models import make_qvalue_actor
from qexplore.pipeline import make_env
from qexplore.runs.layout import RUN_MARKER
from qexplore.trainers.dqn import train
from qexplore.trainers.learner import make_loss
from qexplore.trainers.startup import kept_if_start_fails
from tests.helpers.runs import SHORT


def test_short_run_writes_the_run_folder(short_training):
    config, _ = load_config("paper", SHORT)
    run, summary = short_training  # train(config, run, "paper"), once per session
    assert summary["iterations"] == 60
    losses = (run / "scalars" / "loss.csv").read_text().splitlines()
    assert len(losses) == 60 - 8 + 1  # one loss per iteration once the buffer holds a batch
    # The weights of each evaluation round (eval.keep_weights=tested): those the commands drive.
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [
        "iter_000030.pt",
        "iter_000060.pt",
    ]
    tests = json.loads((run / "tests.json").read_text())
    assert [t["iteration"] for t in tests] == [30, 60] and len(tests[0]["episodes"]) == 2
    starts = [e["path"][0] for e in tests[0]["episodes"]]
    assert starts[0] != starts[1]  # jittered test starts: the episodes differ ...
    # ... across the corridor only (eval.start_jitter_along=0): the end wall as far every time.
    assert [s[0] for s in starts] == pytest.approx([0.6, 0.6], abs=1e-6)
    assert len((run / "scalars" / "q_left.csv").read_text().splitlines()) == 4
    memory = [float(r.split(",")[1]) for r in (run / "scalars" / "rss_mb.csv").read_text().split()]
    assert len(memory) == 4 and all(100 < mb < 24000 for mb in memory)
    assert load_config(run / "config.yaml")[0] == config
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    with pytest.raises(ValueError, match="exists already and is not empty; resume it"):
        train(config, run, "paper", progress=False)  # the Python API refuses it as the CLI does
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before


def test_a_run_on_a_map_file_keeps_a_copy_and_evaluates_from_anywhere(
    tmp_path, monkeypatch, capsys
):
    """Its episodes name the map by its stem, which is no world name: the report draws the
    run's own world; and the run keeps a copy of its map, so that the folder moved to another
    machine, without the original map, still evaluates."""
    maps = tmp_path / "maps"
    maps.mkdir()
    (maps / "loop.map").write_text(
        (Path(__file__).parents[1] / "data" / "square_loop.map").read_text()
    )
    monkeypatch.chdir(tmp_path)
    assert (
        main(
            [
                "train",
                "--quiet",
                "--world",
                "maps/loop.map",
                "logger.run_dir=runs",
                "logger.name=loop",
                *SHORT,
            ]
        )
        == 0
    )
    run = tmp_path / "runs" / "loop"
    pytest.importorskip("matplotlib")
    assert (run / "trajectories.png").is_file() and (run / "results.md").is_file()
    assert (run / "loop.map").read_bytes() == (maps / "loop.map").read_bytes()
    assert load_config(run / "config.yaml")[0].env.world == str(run / "loop.map")
    (maps / "loop.map").write_text("# edited after training: not the run's map any more\n")
    (tmp_path / "elsewhere").mkdir()
    moved = run.rename(tmp_path / "elsewhere" / "loop")
    monkeypatch.chdir(moved.parent)
    assert load_run_config(moved).env.world == str(moved / "loop.map")
    capsys.readouterr()
    assert main(["evaluate", str(moved), "--episodes", "1", "--max-steps", "3", "--quiet"]) == 0
    assert "loop" in capsys.readouterr().out
    # A copy edited in the folder is no longer the run's map: refused, and left as it is.
    copied = (moved / "loop.map").read_bytes()
    (moved / "loop.map").write_bytes(copied.replace(b".", b"#", 1))
    with pytest.raises(
        ValueError,
        match=r"loop\.map is not the map this run trained on.*"
        r"put the original bytes back",
    ):
        load_run_config(moved)
    assert main(["evaluate", str(moved), "--episodes", "1", "--max-steps", "3", "--quiet"]) == 2
    assert "is not the map this run trained on" in capsys.readouterr().err
    (moved / "loop.map").write_bytes(copied)
    # Nor is a copy whose digest is gone: nothing tells it from an edited one.
    digest = moved / "loop.map.sha256"
    kept = digest.read_bytes()
    digest.unlink()
    with pytest.raises(ValueError, match=r"loop\.map has no loop\.map\.sha256 beside it"):
        load_run_config(moved)
    digest.write_bytes(kept)
    # Its config.yaml is a preset too, also to train the run again in its own folder, whose
    # copy of the map --overwrite sets aside with it.
    assert (
        main(
            [
                "train",
                "--quiet",
                "--preset",
                str(moved / "config.yaml"),
                "--overwrite",
                f"logger.run_dir={moved.parent}",
                "logger.name=loop",
            ]
        )
        == 0
    )
    assert (moved / "loop.map").read_bytes() == copied


def test_checkpoint_weights_load_into_a_fresh_actor(short_run):
    config, _ = load_config("paper", SHORT)
    env = make_env(config.env, seed=0)
    try:
        actor = make_qvalue_actor(env.action_spec, config.model.hidden)
        state = torch.load(short_run / "checkpoints" / "iter_000060.pt", weights_only=True)
        actor.load_state_dict(state["actor"])
        assert actor(env.reset())["action"].item() in (0, 1, 2)
    finally:
        env.close()


@pytest.mark.parametrize("update", ["none", "hard", "soft"])
def test_target_network_switch(update):
    config, _ = load_config("paper", [f"loss.target_update={update}"])
    env = make_env(config.env, seed=0)
    try:
        loss, updater = make_loss(config, make_qvalue_actor(env.action_spec))
    finally:
        env.close()
    assert (updater is None) == (update == "none")
    assert loss.delay_value == (update != "none")
    assert loss.value_estimator.gamma == pytest.approx(0.85)


def test_train_command_refuses_to_overwrite(tmp_path, capsys):
    args = ["train", "--world", "straight", "--quiet", f"logger.run_dir={tmp_path}", *SHORT]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "final test score" in out
    assert "figures: fig4_loss.png, fig5_qvalues.png, fig6_scores.png, trajectories.png" in out
    run = next(tmp_path.iterdir())
    for name in ("fig4_loss.png", "fig5_qvalues.png", "fig6_scores.png", "trajectories.png"):
        assert (run / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(args) == 2
    assert "exists already; pass --overwrite" in capsys.readouterr().err
    assert main([*args, "--overwrite"]) == 0
    finished = (run / "summary.json").read_bytes()
    # A replacement that cannot start is refused before the finished run is deleted.
    assert main([*args, f"env.cnn_weights={tmp_path / 'none.pt'}", "--overwrite"]) == 2
    assert "none.pt' does not exist" in capsys.readouterr().err
    assert (run / "summary.json").read_bytes() == finished
    # One that fails only while the run is built (the shipped CNN was made with min
    # downsampling) puts the old folder back, every file of it.
    files = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert main([*args, "env.downsample_mode=mean", "--overwrite"]) == 2
    assert "downsample_mode='min' but this pipeline uses 'mean'" in capsys.readouterr().err
    assert {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file()} == files
    assert sorted(p.name for p in tmp_path.iterdir()) == [run.name]  # nothing set aside left


def test_a_run_that_fails_to_start_leaves_its_folder_as_it_was(tmp_path):
    run = tmp_path / "run"
    with pytest.raises(RuntimeError), kept_if_start_fails(run):  # a new folder: removed
        (run / "checkpoints").mkdir(parents=True)
        raise RuntimeError("the start failed")
    assert not run.exists()
    run.mkdir()  # an empty folder made beforehand: emptied again, and kept
    with pytest.raises(RuntimeError), kept_if_start_fails(run):
        (run / "checkpoints").mkdir()
        (run / "config.yaml").write_text("new")
        raise RuntimeError("the start failed")
    assert run.is_dir() and not any(run.iterdir())
    (run / "summary.json").write_text("old")
    (run / RUN_MARKER).write_text("")
    with pytest.raises(KeyboardInterrupt), kept_if_start_fails(run, replace=True):
        assert not run.exists()  # set aside while the new run is built
        run.mkdir()
        (run / "config.yaml").write_text("new")
        raise KeyboardInterrupt
    assert sorted(p.name for p in run.iterdir()) == [RUN_MARKER, "summary.json"]  # put back
    with kept_if_start_fails(run, replace=True):
        run.mkdir()
        (run / "config.yaml").write_text("new")
        (run / RUN_MARKER).write_text("")
    assert sorted(p.name for p in run.iterdir()) == [RUN_MARKER, "config.yaml"]  # old deleted
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    handler = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt), kept_if_start_fails(run, replace=True):
        run.mkdir()
        os.kill(os.getpid(), signal.SIGTERM)  # reproduce stops its workers so
    assert sorted(p.name for p in run.iterdir()) == [RUN_MARKER, "config.yaml"]  # put back
    assert signal.getsignal(signal.SIGTERM) is handler  # and the handler with it
    (tmp_path / ".run.replaced").mkdir()  # left by a start that was killed: maybe the only copy
    for replace in (True, False):
        with pytest.raises(
            ValueError,
            match=r"\.run\.replaced holds the run that an "
            r"--overwrite of .* set aside",
        ):
            with kept_if_start_fails(run, replace=replace):
                pass
    assert (tmp_path / ".run.replaced").is_dir() and (run / "config.yaml").is_file()


def test_overwrite_refuses_what_it_cannot_set_aside_safely(tmp_path, monkeypatch):
    run = tmp_path / "run"
    run.mkdir()
    (run / RUN_MARKER).write_text("")
    (tmp_path / "link").symlink_to(run)
    with pytest.raises(
        ValueError, match="link is a symbolic link; --overwrite replaces run folders only"
    ):
        with kept_if_start_fails(tmp_path / "link", replace=True):
            pass
    monkeypatch.chdir(run)
    with pytest.raises(ValueError, match="the command runs inside it"):
        with kept_if_start_fails(Path("."), replace=True):
            pass
    with kept_if_start_fails(Path(".")):  # a resume from inside the run folder
        pass
    assert run.is_dir() and (tmp_path / "link").is_symlink()


def test_train_command_rejects_bad_config_before_work(tmp_path, capsys):
    assert main(["train", "--quiet", f"logger.run_dir={tmp_path}", "optim.lr=-1"]) == 2
    assert "optim.lr=-1" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_evaluate_command(short_run_copy, tmp_path, capsys):
    run = short_run_copy  # tmp_path / "run": its checkpoints and config are damaged below
    assert (
        main(["evaluate", str(run), "--world", "circular", "--episodes", "2", "--max-steps", "15"])
        == 0
    )
    out = capsys.readouterr().out
    assert "iter_000060.pt in circular" in out and "| episode | steps | score | end |" in out
    assert "of 2 episodes reached the step cap" in out
    assert (
        main(["evaluate", str(run), "--episodes", "1", "--max-steps", "5", "--jitter-along", "0"])
        == 0
    )
    assert main(["evaluate", str(run), "--episodes", "1", "--max-steps", "5", "--mirror"]) == 0
    assert "iter_000060.pt, mirrored in straight" in capsys.readouterr().out
    assert main(["evaluate", str(run), "--episodes", "1", "--jitter-along", "-1"]) == 2
    assert "start_jitter_along=-1.0: must be >= 0" in capsys.readouterr().err
    checkpoint = run / "checkpoints" / "iter_000030.pt"
    assert main(["evaluate", str(checkpoint), "--episodes", "1", "--max-steps", "5"]) == 0
    checkpoint.write_bytes(checkpoint.read_bytes()[:100])  # truncate it
    assert main(["evaluate", str(checkpoint), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "Cannot read the Q-network checkpoint" in err
    assert "Give another checkpoint of the run" in err and "checkpoints/iter_*.pt" in err
    assert main(["evaluate", str(tmp_path)]) == 2
    latest = run / "checkpoints" / "iter_000060.pt"
    copied = tmp_path / "copied.pt"  # an intact checkpoint, away from its run's config.yaml
    copied.write_bytes(latest.read_bytes())
    capsys.readouterr()
    assert main(["evaluate", str(copied), "--episodes", "1"]) == 2
    assert "is not inside a run folder" in capsys.readouterr().err
    assert main(["play", str(tmp_path / "missing"), "--out", str(tmp_path / "x.gif")]) == 2
    assert "missing' does not exist; give a run folder" in capsys.readouterr().err
    payload = torch.load(latest, weights_only=True)
    for damage, message in [
        ({"version": 2}, "format version 2"),
        ({"format": "x"}, "not a qex"),
        ({"sha256": "0"}, "is corrupt"),
    ]:
        torch.save({**payload, **damage}, checkpoint)
        assert main(["evaluate", str(checkpoint), "--episodes", "1"]) == 2
        assert message in capsys.readouterr().err
    flipped = bytearray(latest.read_bytes())
    flipped[len(flipped) // 2] ^= 1  # torch.load reads this without an error
    checkpoint.write_bytes(bytes(flipped))
    assert main(["evaluate", str(checkpoint), "--episodes", "1"]) == 2
    assert "corrupt" in capsys.readouterr().err
    config_file = run / "config.yaml"
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "1", "--max-steps", "3", "--noise"]) == 0
    assert "noisy depth in 100% of episodes" in capsys.readouterr().out
    config_file.write_text(config_file.read_text().replace("  noise: false\n", "  noise: true\n"))
    assert main(["evaluate", str(run), "--episodes", "1", "--max-steps", "3"]) == 0
    assert "noisy depth" in capsys.readouterr().out  # as the run (now) trained
    assert main(["evaluate", str(run), "--episodes", "1", "--max-steps", "3", "--no-noise"]) == 0
    assert "clean depth" in capsys.readouterr().out
    # the run's weights no longer fit its architecture
    config_file.write_text(config_file.read_text().replace("- 256", "- 512"))
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "1"]) == 2
    assert "another architecture" in capsys.readouterr().err


def test_play_writes_a_gif_and_an_mp4(short_run, tmp_path, capsys, monkeypatch):
    from qexplore.experiments import report

    out = tmp_path / "play.gif"
    assert (
        main(["play", str(short_run), "--world", "circular", "--max-steps", "6", "--out", str(out)])
        == 0
    )
    from PIL import Image

    with Image.open(out) as gif:
        assert gif.n_frames >= 2 and gif.size[0] > 160  # depth beside the top-down view
    capsys.readouterr()
    # evaluate's options: noisy depth, mirrored, from the start position, no bar
    assert (
        main(
            [
                "play",
                str(short_run),
                "--max-steps",
                "4",
                "--noise",
                "--mirror",
                "--jitter",
                "0",
                "0",
                "--quiet",
                "--out",
                str(tmp_path / "noisy.gif"),
            ]
        )
        == 0
    )
    assert f"-> {tmp_path / 'noisy.gif'}" in capsys.readouterr().out
    real_drive = report.drive
    monkeypatch.setattr(report, "drive", lambda *a, **k: pytest.fail("drove before the check"))
    assert main(["play", str(short_run), "--out", str(tmp_path / "x.avi")]) == 2
    assert "Videos are written as .gif or .mp4, got 'x.avi'" in capsys.readouterr().err
    monkeypatch.setattr(report, "drive", real_drive)
    pytest.importorskip("imageio_ffmpeg", reason="pip install imageio-ffmpeg for MP4 videos")
    import imageio_ffmpeg

    mp4 = tmp_path / "play.mp4"
    assert main(["play", str(short_run), "--max-steps", "6", "--out", str(mp4)]) == 0
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    assert meta["size"][0] % 16 == 0 and sum(1 for _ in reader) >= 2


def test_the_progress_bar_does_not_flood_a_log_file(tmp_path):
    """Into a file, tqdm draws each refresh on a line of its own: not one per iteration."""
    import subprocess
    import sys

    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "qexplore",
            "train",
            f"logger.run_dir={tmp_path}",
            "logger.name=run",
            *SHORT,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    bar = [
        line
        for line in done.stderr.replace("\r", "\n").splitlines()
        if line.startswith("train straight")
    ]
    assert 1 <= len(bar) <= 4, bar  # 60 iterations: the start and the end
