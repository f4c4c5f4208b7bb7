"""Top-down maps give their scale: a labelled bar on trajectory plots, 1 m grid in worlds --draw."""

import pytest

from qexplore.cli import main
from qexplore.config import load_run_config
from qexplore.experiments import figures
from qexplore.runs.records import read_tests
from tests.helpers.figures import record_figure_texts


def test_the_trajectory_plot_has_a_labelled_scale_bar(short_run, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    drawn = record_figure_texts(monkeypatch)
    env = load_run_config(short_run).env
    figures.plot_trajectories(read_tests(short_run)[-1], env, tmp_path / "t.png")
    assert [t for t in drawn[0] if t.endswith(" m")] == ["1 m"]  # straight: 1 m in its quarter


def test_worlds_draw_says_how_far_apart_the_grid_lines_are(tmp_path, capsys):
    assert main(["worlds", "--draw", "circular", "--out", str(tmp_path)]) == 0
    assert "Grid lines are 1 m apart." in capsys.readouterr().out
