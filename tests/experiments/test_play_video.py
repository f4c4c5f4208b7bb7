"""``qexplore play``: captioned frames (step, command, Q-values) at a chosen playback speed."""

import numpy as np
import pytest

from qexplore.cli import main
from qexplore.experiments.report import drive
from qexplore.experiments.video import CAPTION_HEIGHT, caption


def test_a_caption_strip_goes_under_each_frame_and_says_the_step_and_command():
    pytest.importorskip("PIL")
    frame = np.zeros((40, 120, 3), np.uint8)
    shown = caption(frame, 7, 2, [1.0, 2.0, 3.5])
    assert shown.shape == (40 + CAPTION_HEIGHT, 120, 3)
    assert (shown[:40] == frame).all() and shown[40:].any()  # text drawn in the strip only
    assert not (caption(frame, 7, 0, [1.0, 2.0, 3.5])[40:] == shown[40:]).all()  # left != right


def test_drive_plays_faster_at_a_higher_speed_and_captions_every_frame():
    pytest.importorskip("PIL")
    real, fast = (drive("zoo:procedural", 4, world="circular", speed=s) for s in (1.0, 4.0))
    assert fast.fps == pytest.approx(4 * real.fps) and real.fps == pytest.approx(2.5)
    assert len(fast.frames) == fast.episode.steps == 4
    assert all((a == b).all() for a, b in zip(real.frames, fast.frames, strict=True))
    assert fast.frames[0].shape[0] > CAPTION_HEIGHT and fast.frames[0][-CAPTION_HEIGHT:].any()
    with pytest.raises(ValueError, match="speed must be > 0"):
        drive("zoo:procedural", 4, speed=0)


def test_play_refuses_a_speed_that_is_not_positive(tmp_path, capsys):
    assert main(["play", "zoo:procedural", "--speed", "-1", "--out", str(tmp_path / "p.gif")]) == 2
    assert "--speed must be > 0" in capsys.readouterr().err
    assert not (tmp_path / "p.gif").exists()
