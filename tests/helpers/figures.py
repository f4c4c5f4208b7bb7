"""The text a figure of ``qexplore.experiments.figures`` drew, read as it is saved."""

from qexplore.experiments import figures


def record_figure_texts(monkeypatch):
    """Keep the texts of each figure saved from now on, one list per figure; returns the list.

    The figures are still written: only their text is read on the way.
    """
    drawn = []
    real = figures._save

    def save(fig, path, plt):
        drawn.append([t.get_text() for ax in fig.axes for t in ax.texts])
        return real(fig, path, plt)

    monkeypatch.setattr(figures, "_save", save)
    return drawn
