import json

import numpy as np
import pytest

from qexplore.config import load_config
from qexplore.experiments import figures as plots
from qexplore.experiments import video
from qexplore.experiments.figures import plot_comparison, plot_trajectories, plural, smooth
from qexplore.experiments.video import write_video
from tests.helpers.bars import record_bars


def test_smooth_is_a_trailing_mean():
    values = np.array([1.0, 3.0, 5.0, 7.0])
    assert np.allclose(smooth(values, 2), [1.0, 2.0, 4.0, 6.0])
    assert np.allclose(smooth(values, 10), [1.0, 2.0, 3.0, 4.0])
    assert smooth(np.zeros(0), 3).shape == (0,)


def _fake_run(run, preset):
    """A finished run's files that plot_comparison reads: scalars and summary.json."""
    (run / "scalars").mkdir(parents=True)
    for name in ("loss", "q_left", "q_straight", "q_right", "test_score"):
        (run / "scalars" / f"{name}.csv").write_text("10,1.0\n20,2.0\n")
    (run / "summary.json").write_text(json.dumps({"preset": preset}))
    return run


@pytest.mark.parametrize(
    ("preset", "prefix"), [("paper", "paper"), ("tuned", "tuned"), ("configs/mine.yaml", "mine")]
)
def test_comparison_figures_are_named_after_the_preset(tmp_path, preset, prefix):
    runs = {_fake_run(tmp_path / world, preset): world for world in ("straight", "circular")}
    written = plot_comparison(runs, tmp_path)
    assert [p.name for p in written] == [
        f"{prefix}_fig4_loss.png",
        f"{prefix}_fig5_qvalues.png",
        f"{prefix}_fig6_scores.png",
    ]
    assert all(p.stat().st_size > 0 for p in written)


def test_plural():
    assert [plural(n, "step") for n in (0, 1, 2)] == ["0 steps", "1 step", "2 steps"]


def test_the_trajectories_legend_sits_below_the_map_and_counts_steps(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, plt: figures.append(fig) or path)
    env = load_config("paper")[0].env
    episodes = [
        {"path": [[0.6, 0.0, 0.0], [0.7, 0.0, 0.0]], "steps": 1, "score": -49.0, "cause": 1},
        {
            "path": [[0.6, 0.1, 0.0], [0.8, 0.1, 0.0], [1.0, 0.1, 0.0]],
            "steps": 2,
            "score": 2.0,
            "cause": 0,
        },
    ]
    plot_trajectories({"iteration": 30, "episodes": episodes}, env, tmp_path / "t.png")
    (fig,) = figures
    (ax,) = fig.axes
    assert ax.get_legend() is None and len(fig.legends) == 1  # a figure legend, not the map's
    fig.canvas.draw()
    legend, map_box = fig.legends[0].get_window_extent(), ax.get_window_extent()
    assert legend.y1 <= map_box.y0 + 1  # below the map, not over it
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "episode 1: 1 step, score -49",
        "episode 2: 2 steps, score 2",
    ]


@pytest.mark.parametrize("name", ["v.gif", "v.mp4"])
def test_writing_a_video_shows_a_bar_of_its_frames(tmp_path, monkeypatch, name):
    if name.endswith(".mp4"):
        pytest.importorskip("imageio_ffmpeg", reason="pip install imageio-ffmpeg for MP4 videos")
    bars = record_bars(monkeypatch, video)
    frames = [np.full((20, 30, 3), i * 40, np.uint8) for i in range(5)]
    assert write_video(frames, tmp_path / name, fps=10, progress=True).stat().st_size > 0
    (bar,) = bars.named(f"writing {name}")
    assert (bar.n, bar.total, bar.unit) == (5, 5, "frame")
    write_video(frames, tmp_path / name, fps=10)
    assert not bars[-1].shown  # none without progress
