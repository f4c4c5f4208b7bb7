"""The 95 % intervals of compare's survival rates (stratified bootstrap, rliable)."""

import numpy as np
import pytest

from qexplore.experiments.intervals import profile_intervals, rate_interval, wilson_interval


def test_the_interval_of_60_episodes_at_78_percent_is_about_ten_points_each_way():
    outcomes = np.array([[1.0] * 47 + [0.0] * 13])  # one seed, 47 of 60 episodes
    low, high = rate_interval(outcomes)
    assert low < 47 / 60 < high
    assert 0.15 < high - low < 0.25
    assert rate_interval(outcomes) == (low, high)  # seeded: the same table twice


def test_more_episodes_narrow_the_interval_and_it_follows_the_rate():
    few = np.array([[1.0] * 6 + [0.0] * 4])
    many = np.tile([1.0] * 6 + [0.0] * 4, (1, 10))
    low_few, high_few = rate_interval(few)
    low_many, high_many = rate_interval(many)
    assert high_many - low_many < 0.5 * (high_few - low_few)
    assert low_many < 0.6 < high_many
    worse = many.copy()
    worse[0, :50] = 0.0  # 30 % survive
    assert rate_interval(worse)[1] < low_many


def test_a_rate_every_episode_agrees_on_keeps_a_width_that_shrinks_with_the_episodes():
    # The bootstrap's would be 100-100: Wilson's score interval of all the episodes instead.
    assert rate_interval(np.ones((1, 3))) == wilson_interval(3, 3)
    assert rate_interval(np.ones((3, 10))) == wilson_interval(30, 30)
    assert rate_interval(np.zeros((1, 4))) == wilson_interval(0, 4)
    low3, high3 = rate_interval(np.ones((1, 3)))
    low60, _ = rate_interval(np.ones((3, 20)))
    assert high3 == 1.0 and round(low3, 2) == 0.44 and round(low60, 2) == 0.94
    low0, high0 = rate_interval(np.zeros((1, 3)))
    assert low0 == 0.0 and round(high0, 2) == 0.56


def test_wilson_matches_its_formula_and_refuses_impossible_counts():
    low, high = wilson_interval(7, 20)  # p = 0.35, z = 1.96: the textbook 0.181-0.567
    assert (round(low, 3), round(high, 3)) == (0.181, 0.567)
    for successes, trials in ((4, 3), (-1, 3), (0, 0)):
        with pytest.raises(ValueError, match="successes <= trials"):
            wilson_interval(successes, trials)


@pytest.mark.parametrize("outcomes", [np.ones(5), np.ones((0, 3)), np.ones((2, 2, 2))])
def test_anything_but_a_seeds_by_episodes_matrix_is_refused(outcomes):
    with pytest.raises(ValueError, match="outcomes must be seeds x episodes"):
        rate_interval(outcomes)


def test_a_performance_profile_is_the_share_of_episodes_past_each_step_count():
    steps = np.array([[10.0, 50, 50, 200], [200, 200, 30, 80]])
    thresholds = np.array([0, 20, 60, 150, 199.5])
    share, low, high = profile_intervals(steps, thresholds)
    np.testing.assert_allclose(share, [1, 7 / 8, 4 / 8, 3 / 8, 3 / 8])
    assert np.all(low <= share) and np.all(share <= high)
    assert low[0] == high[0] == 1.0  # every episode drove more than 0 steps
