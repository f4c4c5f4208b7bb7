"""The survival chart writes each bar's rate on it, so that a 0 % bar is seen too."""

import pytest

from qexplore.experiments import figures
from tests.helpers.figures import record_figure_texts


def _row(policy, group, rate):
    return {
        "policy": policy,
        "group": group,
        "noisy": False,
        "survival": (rate, 0.0),
        "survival_ci": (max(0.0, rate - 0.1), min(1.0, rate + 0.1)),
    }


def test_every_bar_is_labelled_with_its_rate_zero_included(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    drawn = record_figure_texts(monkeypatch)
    rows = [_row("a", "straight", 0.0), _row("a", "circular", 1.0), _row("b", "straight", 0.6)]
    figures.plot_survival(rows, tmp_path / "s.png")
    assert sorted(drawn[0]) == sorted(["0", "100", "60", ""])  # b drove no circular
    assert (tmp_path / "s.png").stat().st_size > 0
