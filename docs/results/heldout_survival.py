"""Draw heldout_survival.png, the chart of docs/beyond.md (pip install qexplore[plots]).

python docs/results/heldout_survival.py

The numbers are those of the page's comparison table (`qexplore compare`, 20 held-out
procedural networks, one episode per network and training seed, 3 seeds: 60 episodes per
bar). The error bars are 95 % Wilson intervals for 60 episodes; they treat the episodes as
independent, which they are not quite (each seed's 20 share one policy), so the true
uncertainty is wider still.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
EPISODES = 60

#: (label, held-out survival % with clean depth, with noisy depth), copied from the table.
ROWS = [
    ("paper", 15, 7),
    ("tuned", 17, 28),
    ("double_dueling", 7, 22),
    ("end_to_end", 0, 0),
    ("procedural_dd", 18, 22),
    ("procedural_hard", 42, 18),
    ("procedural_cnn", 58, 55),
    ("procedural_decay", 73, 55),
    ("procedural_eps30_b64", 82, 67),
    ("procedural_eps30_b64_vnoise", 78, 73),
    ("procedural_b128", 83, 52),
]


def wilson(percent: float, n: int = EPISODES, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson interval of a survival rate, in percent below and above it."""
    p = percent / 100
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / (1 + z * z / n)
    return 100 * (p - (centre - half)), 100 * (centre + half - p)


def draw(path: Path = HERE / "heldout_survival.png") -> Path:
    """Bars of held-out survival, clean beside noisy depth, with 95 % intervals."""
    fig, ax = plt.subplots(figsize=(9, 4.6), constrained_layout=True)
    ys = range(len(ROWS))
    height = 0.38
    for offset, column, name in ((-height / 2, 1, "clean depth"), (height / 2, 2, "noisy depth")):
        values = [row[column] for row in ROWS]
        below, above = zip(*(wilson(v) for v in values), strict=True)
        ax.barh([y + offset for y in ys], values, height=height, label=name,
                xerr=[below, above], capsize=2, error_kw={"elinewidth": 0.8})
    ax.set_yticks(list(ys), [row[0] for row in ROWS])
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel(f"survival to the 1000-step cap, % ({EPISODES} episodes per bar, 95 % interval)")
    ax.set_title("20 held-out procedural networks, 3 training seeds")
    ax.legend(loc="upper right")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(draw())
