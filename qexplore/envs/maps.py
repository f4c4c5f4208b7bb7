"""The ``.map`` text format of worlds (docs/simulator.md#the-map-format), parsed into a grid.

Example::

    ; comment
    @cell 0.5
    @wall_height 1.0
    #######
    #>....#
    #######

Every violation raises ``ValueError`` naming the line and column (both 1-based).
"""

from __future__ import annotations

import codecs
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Start markers and the heading (yaw, radians; x east, y north) they stand for.
START_MARKERS = {">": 0.0, "^": math.pi / 2, "<": math.pi, "v": -math.pi / 2}
WALL, FREE = "#", "."
HEADERS = {"cell": 0.5, "wall_height": 1.0}
#: Grids larger than this are refused: they would take minutes to build and render.
MAX_CELLS = 250_000
#: Largest ``@cell`` and ``@wall_height`` in metres (a corridor is 1-3 m wide).
MAX_SIZE = 10.0


@dataclass(frozen=True)
class GridMap:
    """A parsed map: an occupancy grid plus the start cell and heading.

    Attributes:
        walls: Boolean array (rows, cols), True for wall cells; row 0 is north.
        start: (row, col) of the start marker.
        start_yaw: Start heading in radians (0 = east, counter-clockwise positive).
        cell: Cell size in metres.
        wall_height: Wall height in metres.
        name: Where the map came from (file name or generator), for messages and plots.
    """

    walls: np.ndarray
    start: tuple[int, int]
    start_yaw: float
    cell: float = 0.5
    wall_height: float = 1.0
    name: str = "map"

    def to_text(self) -> str:
        """Write the map back in the ``.map`` format (round-trips through `parse_map()`)."""
        marker = {v: k for k, v in START_MARKERS.items()}[self.start_yaw]
        rows = []
        for r, row in enumerate(self.walls):
            chars = [WALL if w else FREE for w in row]
            if r == self.start[0]:
                chars[self.start[1]] = marker
            rows.append("".join(chars))
        header = f"@cell {self.cell}\n@wall_height {self.wall_height}\n"
        return header + "\n".join(rows) + "\n"


def _error(source: str, line: int, col: int, message: str) -> ValueError:
    return ValueError(f"{source}: line {line}, column {col}: {message}")


def _parse_header(
    line: str, number: int, headers: dict[str, float], seen: set[str], source: str
) -> None:
    """Read one ``@key value`` line into ``headers``."""
    col = line.index("@") + 1
    key, _, value = line.strip()[1:].partition(" ")
    if key not in HEADERS:
        raise _error(
            source,
            number,
            col,
            f"unknown header '@{key}'; valid headers: {', '.join('@' + k for k in HEADERS)}.",
        )
    if key in seen:
        raise _error(source, number, col, f"header '@{key}' given twice.")
    seen.add(key)
    value_col = col + len(key) + 2
    try:
        size = float(value.strip())
    except ValueError:
        raise _error(
            source, number, value_col, f"'@{key}' needs a number in metres, got {value.strip()!r}."
        ) from None
    if not 0 < size <= MAX_SIZE:  # also refuses nan; kilometre cells hang the simulator
        raise _error(
            source,
            number,
            value_col,
            f"'@{key}' must be a size in metres in (0, {MAX_SIZE:g}], got {value.strip()}.",
        )
    headers[key] = size


def _parse_grid(
    rows: list[str], row_lines: list[int], source: str
) -> tuple[np.ndarray, tuple[int, int], float]:
    """Wall array, start cell and start heading of the grid rows."""
    width = len(rows[0])
    if len(rows) * width > MAX_CELLS:
        raise _error(
            source,
            row_lines[0],
            1,
            f"the grid has {len(rows)} x {width} cells, more than the {MAX_CELLS} "
            "allowed; use a larger @cell size.",
        )
    walls = np.zeros((len(rows), width), dtype=bool)
    start: tuple[int, int] | None = None
    start_yaw = 0.0
    for r, (row, number) in enumerate(zip(rows, row_lines, strict=True)):
        if len(row) != width:
            raise _error(
                source,
                number,
                min(len(row), width) + 1,
                f"ragged row: {len(row)} cells where the first row has {width}; "
                "all rows must have the same length.",
            )
        for c, char in enumerate(row):
            if char == WALL:
                walls[r, c] = True
            elif char in START_MARKERS:
                if start is not None:
                    raise _error(
                        source,
                        number,
                        c + 1,
                        f"a second start marker '{char}'; the first is at line "
                        f"{row_lines[start[0]]}, column {start[1] + 1}. Keep exactly one.",
                    )
                start, start_yaw = (r, c), START_MARKERS[char]
            elif char != FREE:
                raise _error(
                    source,
                    number,
                    c + 1,
                    f"unknown character {char!r}; use '#' (wall), '.' (floor) or a "
                    "start marker (> < ^ v).",
                )
            if not walls[r, c] and (r in (0, len(rows) - 1) or c in (0, width - 1)):
                raise _error(
                    source,
                    number,
                    c + 1,
                    "free cell on the outer border (open boundary); close the map with '#' walls.",
                )
    if start is None:
        raise _error(
            source, row_lines[0], 1, "no start marker; put exactly one of > < ^ v on a free cell."
        )
    return walls, start, start_yaw


def parse_map(text: str, source: str = "<map>") -> GridMap:
    """Parse the text of a ``.map`` file.

    Args:
        text: The file's contents.
        source: A name used in error messages (usually the path).

    Returns:
        The parsed [`GridMap`][qexplore.envs.GridMap].

    Raises:
        ValueError: On any violation of the format, naming the line and column.
    """
    headers = dict(HEADERS)
    seen: set[str] = set()
    rows: list[str] = []
    row_lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].rstrip()
        if not line.strip():
            continue
        if line.lstrip().startswith("@"):
            if rows:
                raise _error(
                    source, number, line.index("@") + 1, "header lines must come before the grid."
                )
            _parse_header(line, number, headers, seen, source)
        elif line != line.lstrip():
            raise _error(source, number, 1, "grid rows must not be indented.")
        else:
            rows.append(line)
            row_lines.append(number)
    if not rows:
        raise _error(
            source, len(text.splitlines()) or 1, 1, "the map has no grid rows (empty grid)."
        )
    walls, start, start_yaw = _parse_grid(rows, row_lines, source)
    return GridMap(
        walls=walls,
        start=start,
        start_yaw=start_yaw,
        cell=headers["cell"],
        wall_height=headers["wall_height"],
        name=source,
    )


def load_map(path: str | Path) -> GridMap:
    """Read and parse a ``.map`` file.

    Args:
        path: Path of a UTF-8 text file in the ``.map`` format.

    Returns:
        The parsed [`GridMap`][qexplore.envs.GridMap], named after the path.

    Raises:
        ValueError: If the file is missing, not UTF-8 text, or not a valid map.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{str(path)!r} is a folder, not a map file.")
    if not path.is_file():
        raise ValueError(f"Map file {str(path)!r} does not exist.")
    data = path.read_bytes()
    mark = len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0  # as editors write
    try:
        text = data[mark:].decode("utf-8")
    except UnicodeDecodeError as err:
        where = mark + err.start
        line = data[:where].count(b"\n") + 1
        raise ValueError(
            f"{path}: line {line}: the file is not UTF-8 text (byte {where}); .map files "
            "are plain text."
        ) from None
    return parse_map(text, source=str(path))
