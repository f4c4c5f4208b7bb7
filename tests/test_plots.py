import numpy as np

from qexplore.plots import smooth


def test_smooth_is_a_trailing_mean():
    values = np.array([1.0, 3.0, 5.0, 7.0])
    assert np.allclose(smooth(values, 2), [1.0, 2.0, 4.0, 6.0])
    assert np.allclose(smooth(values, 10), [1.0, 2.0, 3.0, 4.0])
    assert smooth(np.zeros(0), 3).shape == (0,)
