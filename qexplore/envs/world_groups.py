"""World lists of the command line (``--worlds``), grouped by table column, without torch.

``qexplore rollout`` drives them with no torch at all, and ``qexplore compare`` refuses a
wrong world before torch loads.
"""

from __future__ import annotations

from collections.abc import Sequence

from qexplore.envs.worlds import heldout_worlds, resolve_world


def world_groups(tokens: Sequence[str]) -> dict[str, list[str]]:
    """Evaluation worlds by table column, from command-line tokens.

    ``straight``, ``circular`` and other built-ins are a column each; ``heldout:N`` is the
    first N held-out procedural networks (never drawn in training), one column; ``.map``
    files share the column ``maps``; ``procedural:<seed>`` worlds share ``procedural``.

    Raises:
        ValueError: For an unknown world or a bad ``heldout:N``.
    """
    groups: dict[str, list[str]] = {}
    for token in tokens:
        if token.startswith("heldout:"):
            count = token.partition(":")[2]
            if not count.isdigit() or int(count) < 1:
                raise ValueError(f"{token!r}: use heldout:N with N >= 1 held-out networks.")
            groups.setdefault(f"held-out x{count}", []).extend(heldout_worlds(int(count)))
            continue
        resolve_world(token)  # raises a clear error for an unknown world or a bad map
        group = ("maps" if token.endswith(".map") else
                 "procedural" if token.startswith("procedural:") else token)
        groups.setdefault(group, []).append(token)
    if not groups:
        raise ValueError("A comparison needs at least one world.")
    return groups
