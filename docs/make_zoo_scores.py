"""Write the scores table of docs/zoo.md from the model cards of the shipped policies.

python docs/make_zoo_scores.py       # rewrites the table between the page's markers

``tests/zoo/test_zoo.py`` checks that the page holds what this writes, so the page cannot
drift from the cards (whose scores ``qexplore zoo build configs/zoo.yaml`` measured).
"""

from __future__ import annotations

from pathlib import Path

from qexplore.zoo.catalog import SHIPPED, ZooPolicy, names

PAGE = Path(__file__).parent / "zoo.md"
BEGIN, END = "<!-- zoo scores: begin -->", "<!-- zoo scores: end -->"


def _cell(row: dict) -> str:
    low, high = row["survival_ci"]
    return f"{100 * row['survival'][0]:.0f} ({100 * low:.0f}-{100 * high:.0f})"


def table() -> str:
    """The scores of every shipped policy: survival %, 95 % interval, per world group and depth."""
    policies = [ZooPolicy(name, SHIPPED) for name in names(SHIPPED)]
    rows = {p.name: p.meta()["scores"]["rows"] for p in policies}
    groups = list(dict.fromkeys(r["group"] for found in rows.values() for r in found))
    lines = ["| policy | " + " | ".join(groups) + " |", "|---|" + "---:|" * len(groups)]
    for name, found in rows.items():
        cells = {(r["group"], r["noisy"]): _cell(r) for r in found}
        lines.append(
            f"| `{name}` | "
            + " | ".join(
                " / ".join(cells[(g, noisy)] for noisy in (False, True) if (g, noisy) in cells)
                for g in groups
            )
            + " |"
        )
    episodes = {r["group"]: r["episodes"] for found in rows.values() for r in found}
    lines += [
        "",
        "Episodes per policy, group and depth: "
        + ", ".join(f"{group} {count}" for group, count in episodes.items())
        + ".",
    ]
    return "\n".join(lines)


def page() -> str:
    """docs/zoo.md with its scores table written from the cards."""
    text = PAGE.read_text()
    before, _, rest = text.partition(BEGIN)
    _, _, after = rest.partition(END)
    return f"{before}{BEGIN}\n{table()}\n{END}{after}"


if __name__ == "__main__":
    PAGE.write_text(page())
    print(f"wrote {PAGE}")
