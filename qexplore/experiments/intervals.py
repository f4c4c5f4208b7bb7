"""95 % intervals of a comparison's survival rates, by stratified bootstrap (rliable).

Survival is 0 or 1 per episode. For one policy, world group and depth, the episodes form a
matrix of training seeds x episodes (each of the group's worlds with its episodes, in the same
order for every seed). The interval is rliable's ``get_interval_estimates`` of the mean with
``task_bootstrap=True``: each bootstrap sample draws the episodes' columns with replacement
and, within each, the seeds with replacement (Agarwal et al., "Deep Reinforcement Learning at
the Edge of the Statistical Precipice", 2021), so the interval holds both the spread between
seeds and the luck of the networks and starts. Resampling the seeds within each column on
their own is that stratified bootstrap's choice: a seed that fails everywhere counts as
failures spread over the columns, so with few seeds that disagree throughout, the interval
is narrower than one drawn over whole seeds. The generator is seeded: a table computed again
gives the same interval.
"""

from __future__ import annotations

import warnings

import numpy as np

#: The interval's coverage, and the bootstrap samples it is estimated from.
CONFIDENCE = 0.95
REPS = 2000


def rate_interval(outcomes: np.ndarray, reps: int = REPS, seed: int = 0) -> tuple[float, float]:
    """The 95 % stratified-bootstrap interval of the mean of ``outcomes`` (seeds x episodes).

    Raises:
        ValueError: For anything but a non-empty two-dimensional array.
    """
    from rliable import library as rly

    outcomes = np.asarray(outcomes, dtype=float)
    if outcomes.ndim != 2 or not outcomes.size:
        raise ValueError(f"outcomes must be seeds x episodes, got shape {outcomes.shape}.")
    # rliable draws its resamples from numpy's global generator (its random_state argument
    # does not reach them): seed that for the call and put its state back after.
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch's notice about RandomState, which rliable passes
            warnings.simplefilter("ignore", FutureWarning)
            _, intervals = rly.get_interval_estimates(
                {"rate": outcomes}, lambda scores: np.array([scores.mean()]), reps=reps,
                task_bootstrap=True, confidence_interval_size=CONFIDENCE)
    finally:
        np.random.set_state(state)
    low, high = intervals["rate"][:, 0]
    return float(low), float(high)
