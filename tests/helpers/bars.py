"""Record the progress bars a module draws, to check what they counted."""

import io

from tqdm import tqdm


class Bars(list):
    """Stands in for ``progress_bar``: each bar it makes is kept, drawn into a string."""

    def __call__(self, iterable=None, **kwargs):
        """Make a bar as ``progress_bar`` does, drawn into a string and kept.

        Args:
            iterable: What the bar counts, as tqdm takes it.
            **kwargs: tqdm's options (``desc``, ``total``, ``unit``, ``disable`` ...).

        Returns:
            The tqdm bar, with ``shown`` telling whether it was drawn (not disabled).
        """
        bar = tqdm(iterable, file=io.StringIO(), **kwargs)
        bar.shown = not bar.disable  # close() disables every bar
        self.append(bar)
        return bar

    def named(self, start):
        """The bars shown (not disabled) whose description starts with ``start``.

        Args:
            start: The beginning of the bars' description.

        Returns:
            Those bars, in the order they were made.
        """
        return [bar for bar in self if bar.shown and bar.desc.startswith(start)]


def record_bars(monkeypatch, *modules):
    """Replace ``progress_bar`` in each module by one :class:`Bars`.

    Args:
        monkeypatch: The test's ``monkeypatch`` (or a ``pytest.MonkeyPatch``), which puts
            each module's ``progress_bar`` back afterwards.
        *modules: The modules whose ``progress_bar`` is recorded.

    Returns:
        The :class:`Bars` that records every bar those modules make.
    """
    bars = Bars()
    for module in modules:
        monkeypatch.setattr(module, "progress_bar", bars)
    return bars
