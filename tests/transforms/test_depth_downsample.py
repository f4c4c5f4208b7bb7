import pytest
import torch
from tensordict import TensorDict

from qexplore.transforms import DepthDownsample

# A 4 x 4 depth image with invalid (0.0) pixels, pooled to 2 x 2.
IMAGE = torch.tensor(
    [[1.0, 2.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0], [4.0, 4.0, 1.5, 3.0], [4.0, 4.0, 0.0, 2.0]]
).reshape(1, 4, 4)


def _run(mode, image=IMAGE, size=(2, 2)):
    return DepthDownsample(size, mode=mode)(TensorDict({"depth": image.clone()}, []))["depth"]


def test_mean_ignores_invalid_pixels():
    expected = torch.tensor([[2.0, 0.0], [4.0, 6.5 / 3]]).reshape(1, 2, 2)
    assert torch.allclose(_run("mean"), expected)


def test_min_ignores_invalid_pixels():
    expected = torch.tensor([[1.0, 0.0], [4.0, 1.5]]).reshape(1, 2, 2)
    assert torch.equal(_run("min"), expected)


def test_nearest_picks_one_pixel_per_cell():
    expected = torch.tensor([[1.0, 0.0], [4.0, 1.5]]).reshape(1, 2, 2)
    assert torch.equal(_run("nearest"), expected)


def test_non_integer_ratio_and_kinect_size():
    depth = torch.full((1, 480, 640), 2.0)
    assert torch.equal(_run("mean", depth, (120, 160)), torch.full((1, 120, 160), 2.0))
    odd = _run("min", torch.full((1, 7, 9), 3.0), (3, 4))
    assert torch.equal(odd, torch.full((1, 3, 4), 3.0))


def test_same_size_is_identity():
    assert torch.equal(_run("mean", IMAGE, (4, 4)), IMAGE)


def test_bad_arguments():
    with pytest.raises(ValueError, match="mode must be one of"):
        DepthDownsample(mode="median")
    with pytest.raises(ValueError, match="size must be"):
        DepthDownsample(size=(0, 10))
    with pytest.raises(ValueError, match=r"expects \(\.\.\., 1, H, W\)"):
        _run("mean", torch.ones(3, 4, 4))
