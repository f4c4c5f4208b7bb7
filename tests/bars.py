"""Record the progress bars a module draws, to check what they counted."""

import io

from tqdm import tqdm


class Bars(list):
    """Stands in for ``progress_bar``: each bar it makes is kept, drawn into a string."""

    def __call__(self, iterable=None, **kwargs):
        bar = tqdm(iterable, file=io.StringIO(), **kwargs)
        bar.shown = not bar.disable  # close() disables every bar
        self.append(bar)
        return bar

    def named(self, start):
        """The bars shown (not disabled) whose description starts with ``start``."""
        return [bar for bar in self if bar.shown and bar.desc.startswith(start)]


def record_bars(monkeypatch, *modules):
    """Replace ``progress_bar`` in each module by one :class:`Bars`, returned."""
    bars = Bars()
    for module in modules:
        monkeypatch.setattr(module, "progress_bar", bars)
    return bars
