"""95 % intervals of a comparison's figures, by stratified bootstrap (rliable).

For one policy, world group and depth, an episode's figure (survived: 0 or 1; steps before a
collision) forms a matrix of training seeds x episodes (each of the group's worlds with its
episodes, in the same order for every seed). The intervals are rliable's: of the survival
rate (``get_interval_estimates`` of the mean) and of the performance profile of the steps
(the share of episodes that drove more than each number of steps,
``create_performance_profile``), both with ``task_bootstrap=True``: each bootstrap
sample draws the episodes' columns with replacement and, within each, the seeds with
replacement (Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical
Precipice", 2021), so the interval holds both the spread between seeds and the luck of the
networks and starts. Resampling the seeds within each column on
their own is that stratified bootstrap's choice: a seed that fails everywhere counts as
failures spread over the columns, so with few seeds that disagree throughout, the interval
is narrower than one drawn over whole seeds. The generator is seeded: a table computed again
gives the same interval.

Where every episode agrees (all survived, or none), no resample differs and the bootstrap has
no width: three episodes would read as certainty. A survival rate then gets Wilson's score
interval of the proportion over all its episodes instead (`wilson_interval()`), which keeps a
width that shrinks with their number.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

import numpy as np

#: The interval's coverage, and the bootstrap samples it is estimated from: fewer for a
#: profile's band, drawn in a chart, whose 41 points cost as much as 41 intervals.
CONFIDENCE = 0.95
REPS = 2000
PROFILE_REPS = 500


@contextlib.contextmanager
def _seeded(seed: int) -> Iterator[None]:
    """Seed NumPy's global generator for the block, and put its state back after.

    rliable draws its resamples from it: its ``random_state`` argument does not reach them.
    """
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch's notice about RandomState, which rliable passes
            warnings.simplefilter("ignore", FutureWarning)
            yield
    finally:
        np.random.set_state(state)


def _matrix(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or not values.size:
        raise ValueError(f"outcomes must be seeds x episodes, got shape {values.shape}.")
    return values


def _interval(
    values: np.ndarray,
    aggregate,
    reps: int,
    seed: int,  # type: ignore[no-untyped-def]
) -> tuple[float, float]:
    from rliable import library as rly

    with _seeded(seed):
        _, intervals = rly.get_interval_estimates(
            {"x": _matrix(values)},
            lambda scores: np.array([aggregate(scores)]),
            reps=reps,
            task_bootstrap=True,
            confidence_interval_size=CONFIDENCE,
        )
    low, high = intervals["x"][:, 0]
    return float(low), float(high)


def rate_interval(outcomes: np.ndarray, reps: int = REPS, seed: int = 0) -> tuple[float, float]:
    """The 95 % interval of the mean of 0/1 ``outcomes`` (seeds x episodes).

    rliable's stratified bootstrap; where every outcome is the same, Wilson's score interval
    over all of them (`wilson_interval()`), since the bootstrap's would have no width.

    Raises:
        ValueError: For anything but a non-empty two-dimensional array.
    """
    values = _matrix(outcomes)
    if np.all(values == values.flat[0]):
        return wilson_interval(float(values.sum()), values.size)
    return _interval(values, np.mean, reps, seed)


def wilson_interval(
    successes: float, trials: int, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """Wilson's score interval of a proportion: ``successes`` of ``trials``.

    Unlike the normal approximation it stays inside [0, 1] and keeps a width when every trial
    agrees (3 of 3: 0.44-1).

    Raises:
        ValueError: If ``trials`` < 1 or ``successes`` is outside [0, trials].

    Examples:
        >>> low, high = wilson_interval(3, 3)
        >>> round(low, 2), high
        (0.44, 1.0)
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(
            f"need 0 <= successes <= trials and trials >= 1, got {successes} of {trials}."
        )
    from statistics import NormalDist

    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p, n = successes / trials, trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return float(low), float(high)


def profile_intervals(
    values: np.ndarray, thresholds: np.ndarray, reps: int = PROFILE_REPS, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A performance profile: the share of episodes above each threshold, with 95 % intervals.

    ``values`` are seeds x episodes; rliable's ``create_performance_profile`` does the work.

    Returns:
        The profile, its lower and its upper bounds, one value per threshold.

    Raises:
        ValueError: For anything but a non-empty two-dimensional array.
    """
    from rliable import library as rly

    with _seeded(seed):
        profiles, intervals = rly.create_performance_profile(
            {"x": _matrix(values)},
            np.asarray(thresholds, dtype=float),
            reps=reps,
            task_bootstrap=True,
            confidence_interval_size=CONFIDENCE,
        )
    return profiles["x"], intervals["x"][0], intervals["x"][1]
