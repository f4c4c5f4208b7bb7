"""The paper's reference numbers (Tai & Liu 2016, Sec. IV.B, Fig. 6), which every table cites."""

from __future__ import annotations

#: The paper's test scores (Fig. 6): which statistic, its value, and what it means.
PAPER = {
    "straight": ("final", -20.0, "30 steps, then the end wall"),
    "circular": ("best", 80.0, "130 steps (about one lap), then a collision"),
}

#: The step cap of the paper's test episodes (the ``paper`` preset's ``eval.max_steps``).
PAPER_STEP_CAP = 1000

#: The worlds the paper trains and tests on, which ``qexplore reproduce`` trains by default.
PAPER_WORLDS = ("straight", "circular")
