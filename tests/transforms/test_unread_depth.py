"""NaN and inf depth pixels (ROS ``32FC1``'s no reading) read as no reading in every transform."""

import warnings

import pytest
import torch
from tensordict import TensorDict

from qexplore.transforms import DepthDownsample, DepthNoise, DepthToMetres, FrozenCNNFeatures
from qexplore.transforms.depth_units import finite_depth

NAN, INF = float("nan"), float("inf")


def _frames(height=120, width=160):
    """A depth frame with NaN, inf and -inf pixels, and the same frame with 0 there."""
    depth = torch.linspace(0.5, 3.5, height * width).reshape(1, 1, height, width)
    unread = depth.clone()
    unread[..., :10, :] = NAN
    unread[..., 10:20, :40] = INF
    unread[..., 10:20, 40:80] = -INF
    zeros = torch.where(torch.isfinite(unread), unread, torch.zeros(()))
    return unread, zeros


@pytest.mark.parametrize("mode", ["min", "mean", "nearest"])
@pytest.mark.parametrize("size", [(120, 160), (480, 640)])
def test_downsample_reads_non_finite_pixels_as_no_reading(mode, size):
    unread, zeros = _frames(*size)
    pool = DepthDownsample((120, 160), mode=mode)
    out = pool._apply_transform(unread)
    assert torch.isfinite(out).all()
    torch.testing.assert_close(out, pool._apply_transform(zeros), rtol=0, atol=0)


def test_the_cnn_features_of_a_frame_with_nan_pixels_are_those_of_no_reading():
    unread, zeros = _frames()
    cnn = FrozenCNNFeatures()
    features = cnn._apply_transform(unread)
    assert torch.isfinite(features).all()
    torch.testing.assert_close(features, cnn._apply_transform(zeros), rtol=0, atol=0)


def test_depth_noise_leaves_unread_pixels_unread():
    unread, zeros = _frames()
    noisy = DepthNoise(seed=3)._apply_transform(unread)
    assert torch.isfinite(noisy).all()
    torch.testing.assert_close(noisy, DepthNoise(seed=3)._apply_transform(zeros))


def test_depth_to_metres_reads_non_finite_sensor_depth_as_no_reading():
    td = TensorDict({"depth": torch.tensor([[[NAN, INF, 1500.0, 0.0]]])}, [])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # float millimetres: no warning
        metres = DepthToMetres(scale=0.001)(td)["depth"]
    torch.testing.assert_close(metres, torch.tensor([[[0.0, 0.0, 1.5, 0.0]]]))


def test_depth_to_metres_warns_of_float_depth_that_is_metres_already():
    td = TensorDict({"depth": torch.tensor([[[0.0, 0.8, 3.5, NAN]]])}, [])
    with pytest.warns(UserWarning, match=r"reads at most 3.5: metres already\?"):
        DepthToMetres(scale=0.001)(td)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DepthToMetres(scale=1.0)(td)  # the scale for metres: nothing to say


def test_the_cnn_names_the_units_of_a_kinect_millimetre_frame_before_its_size():
    frame = torch.full((1, 1, 480, 640), 1800, dtype=torch.uint16)
    with pytest.raises(ValueError, match=r"floating-point depth in metres.*DepthToMetres"):
        FrozenCNNFeatures()._apply_transform(frame)
    with pytest.raises(ValueError, match=r"millimetres\?.*DepthToMetres"):
        FrozenCNNFeatures()._apply_transform(frame.float())


def test_negative_depth_is_refused():
    with pytest.raises(ValueError, match="values down to -0.5"):
        FrozenCNNFeatures()._apply_transform(torch.full((1, 1, 120, 160), -0.5))


def test_finite_depth_keeps_every_finite_value():
    depth = torch.tensor([0.0, 0.3, 4.0, 99.0, NAN, -INF])
    torch.testing.assert_close(finite_depth(depth), torch.tensor([0.0, 0.3, 4.0, 99.0, 0, 0]))
    torch.testing.assert_close(
        finite_depth(depth, invalid_value=-1.0)[-2:], torch.tensor([-1.0, -1.0])
    )
