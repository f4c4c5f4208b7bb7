"""The Markdown of a comparison: the tables and text of ``compare.md``.

Each function reads :func:`~qexplore.experiments.compare_summary.summarise` rows; a cell is a
mean ± spread over the training seeds, survival a rate with its 95 % interval.
"""

from __future__ import annotations

from typing import Any


def _cell(value: tuple[float, float], scale: float = 1.0, digits: int = 0) -> str:
    return f"{value[0] * scale:.{digits}f} ± {value[1] * scale:.{digits}f}"


def survival_cell(row: dict[str, Any]) -> str:
    """A row's survival in %, with its 95 % interval: ``78 (66-88)``."""
    low, high = row["survival_ci"]
    return f"{100 * row['survival'][0]:.0f} ({100 * low:.0f}-{100 * high:.0f})"


def _survival_table(rows: list[dict[str, Any]]) -> list[str]:
    """Survival % per policy (rows) and world group (columns), clean / noisy in each cell."""
    groups = list(dict.fromkeys(row["group"] for row in rows))
    found = {(row["policy"], row["group"], row["noisy"]): row for row in rows}
    lines = [
        "Survival to the step cap, % with its 95 % interval (clean / noisy depth):",
        "",
        "| policy | " + " | ".join(groups) + " |",
        "|---|" + "---:|" * len(groups),
    ]
    for label in dict.fromkeys(row["policy"] for row in rows):
        cells = [
            " / ".join(
                survival_cell(found[(label, g, n)]) for n in (False, True) if (label, g, n) in found
            )
            for g in groups
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def report_lines(rows: list[dict[str, Any]], command: str, wall_time_s: float) -> list[str]:
    """The lines of ``compare.md``: the command, the survival table and the table of every row."""
    lines = [
        f"Command: `{command}` ({wall_time_s / 60:.1f} min). Mean ± spread over training "
        "seeds; each seed's value is the mean over the group's worlds and episodes. "
        "Survival: episodes that reached the step cap without a collision, with its 95 % "
        "interval (stratified bootstrap over seeds and episodes; Wilson's score interval "
        "where every episode agreed). Score: the paper's "
        "reward.",
        "",
        *_survival_table(rows),
        "",
        "| policy | worlds | depth | survival % (95 % interval) | steps before collision | "
        "score | distance m | coverage m² | seeds x episodes |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        lines.append(
            f"| {row['policy']} | {row['group']} | {'noisy' if row['noisy'] else 'clean'} | "
            f"{survival_cell(row)} | {_cell(row['steps'])} | {_cell(row['score'])} | "
            f"{_cell(row['distance_m'], digits=1)} | {_cell(row['coverage_m2'], digits=1)} | "
            f"{row['seeds']} x {row['episodes'] // max(1, row['seeds'])} |"
        )
    return lines
