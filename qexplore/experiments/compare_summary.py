"""The per-group summary of a comparison's episodes: the rows its tables and charts show.

:func:`summarise` gives, per policy, world group and depth, each metric's mean and spread over
the training seeds, survival's 95 % interval and the performance profile
(:mod:`~qexplore.experiments.intervals`); :mod:`~qexplore.experiments.compare_tables` writes
them as Markdown and :mod:`~qexplore.experiments.figures` draws them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from qexplore.experiments.compare_policies import PolicyEpisode
from qexplore.experiments.intervals import profile_intervals, rate_interval

#: Step counts at which the performance profiles (``compare_profiles.png``) are read.
PROFILE_POINTS = 41


def summarise(results: Sequence[PolicyEpisode]) -> list[dict[str, Any]]:
    """Per policy, group and noise: each metric's mean and spread over the seeds.

    Over the seeds x episodes matrix of a row (each seed's episodes in task order, see
    :mod:`~qexplore.experiments.intervals`): ``survival_ci`` is survival's 95 % interval and
    ``steps_profile`` the share of episodes that drove at least each of
    :data:`PROFILE_POINTS` numbers of steps (0 to the longest episode of ``results``), with
    its interval.

    Raises:
        ValueError: If the seeds of one policy drove different numbers of episodes there.
    """
    rows = []
    longest = max((r.episode.steps for r in results), default=0)
    thresholds = np.linspace(0, longest, PROFILE_POINTS) - 0.5  # "more than t - 0.5": ">= t"
    # In order of first appearance: policies as given, world groups as given, clean first.
    labels = list(dict.fromkeys(r.label for r in results))
    groups = list(dict.fromkeys(r.group for r in results))
    keys = sorted(
        {(r.label, r.group, r.episode.noisy) for r in results},
        key=lambda k: (labels.index(k[0]), groups.index(k[1]), k[2]),
    )
    for label, group, noisy in keys:
        chosen = [
            r for r in results if (r.label, r.group, r.episode.noisy) == (label, group, noisy)
        ]
        seeds = sorted({r.seed for r in chosen})
        per_seed = {
            name: [
                float(np.mean([getattr(r.episode, name) for r in chosen if r.seed == s]))
                for s in seeds
            ]
            for name in ("steps", "collided", "score", "distance_m", "coverage_m2")
        }
        row: dict[str, Any] = {
            "policy": label,
            "group": group,
            "noisy": noisy,
            "seeds": len(seeds),
            "episodes": len(chosen),
        }
        for name, values in per_seed.items():
            row[name] = (float(np.mean(values)), float(np.std(values)))
        row["survival"] = (1 - row["collided"][0], row["collided"][1])
        survived = [
            [0.0 if r.episode.collided else 1.0 for r in chosen if r.seed == s] for s in seeds
        ]
        if len({len(episodes) for episodes in survived}) != 1:
            raise ValueError(
                f"{label} drove {[len(e) for e in survived]} episodes in {group} "
                f"with seeds {seeds}: compare them on the same episodes."
            )
        steps = np.array([[r.episode.steps for r in chosen if r.seed == s] for s in seeds], float)
        row["survival_ci"] = rate_interval(np.array(survived))
        share, low, high = profile_intervals(steps, thresholds)
        row["steps_profile"] = {
            "steps": (thresholds + 0.5).tolist(),
            "share": share.tolist(),
            "low": low.tolist(),
            "high": high.tolist(),
        }
        rows.append(row)
    return rows
