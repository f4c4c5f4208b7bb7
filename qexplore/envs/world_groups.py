"""World lists of the command line (``--worlds``), grouped by table column, without torch.

``qexplore rollout`` drives them with no torch at all, and ``qexplore compare`` refuses a
wrong world before torch loads.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from qexplore.envs.procedural import heldout_worlds
from qexplore.envs.worlds import resolve_world


def _folder_maps(folder: Path) -> list[str]:
    """The ``.map`` files of ``folder``, sorted by name.

    Raises:
        ValueError: If the folder holds none.
    """
    maps = sorted(str(path) for path in folder.glob("*.map"))
    if not maps:
        raise ValueError(
            f"The folder {str(folder)!r} holds no .map file: name a folder of "
            "map files (such as configs/maps/loops) or the files themselves."
        )
    return maps


def world_groups(tokens: Sequence[str]) -> dict[str, list[str]]:
    """Evaluation worlds by table column, from command-line tokens.

    ``straight``, ``circular`` and other built-ins are a column each; ``heldout:N`` is the
    first N held-out procedural networks (never drawn in training), one column; ``.map``
    files share the column ``maps``; a folder's ``.map`` files are a column named after the
    folder (``configs/maps/loops`` gives ``loops``); ``procedural:<seed>`` worlds share
    ``procedural``.

    Raises:
        ValueError: For an unknown world, a bad ``heldout:N`` or a folder with no map.
    """
    groups: dict[str, list[str]] = {}
    for token in tokens:
        if token.startswith("heldout:"):
            count = token.partition(":")[2]
            if not count.isdigit() or int(count) < 1:
                raise ValueError(f"{token!r}: use heldout:N with N >= 1 held-out networks.")
            groups.setdefault(f"held-out x{count}", []).extend(heldout_worlds(int(count)))
            continue
        if Path(token).is_dir():
            maps = _folder_maps(Path(token))
            for path in maps:
                resolve_world(path)  # a bad map fails here, named, before any episode
            groups.setdefault(Path(token).name, []).extend(maps)
            continue
        resolve_world(token)  # raises a clear error for an unknown world or a bad map
        group = (
            "maps"
            if token.endswith(".map")
            else "procedural"
            if token.startswith("procedural:")
            else token
        )
        groups.setdefault(group, []).append(token)
    if not groups:
        raise ValueError("A comparison needs at least one world.")
    return groups
