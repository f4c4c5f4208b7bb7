import warnings

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, TransformedEnv, check_env_specs

from qexplore.models.cnn import load_cnn
from qexplore.transforms import DepthDownsample, DepthNoise, DepthToMetres, FrozenCNNFeatures
from tests.helpers.fake_env import FakeDepthEnv


def millimetres(height=120, width=160):
    """uint16 millimetres, 0 for no reading, as a depth camera's driver gives them."""
    depth = torch.randint(500, 4000, (1, height, width), generator=torch.Generator().manual_seed(0))
    depth[..., :4, :4] = 0
    return depth.to(torch.uint16)


def test_depth_to_metres_converts_uint16_millimetres_and_keeps_no_reading_invalid():
    depth = torch.tensor([[[0, 600, 3500, 65535]]], dtype=torch.uint16)
    out = DepthToMetres(scale=0.001)(TensorDict({"depth": depth}, []))["depth"]
    assert out.dtype == torch.float32
    assert torch.allclose(out, torch.tensor([[[0.0, 0.6, 3.5, 65.535]]]))


def test_a_uint16_env_through_depth_to_metres_declares_float_metres():
    env = TransformedEnv(FakeDepthEnv(60, 80, millimetres=torch.uint16), DepthToMetres())
    check_env_specs(env)
    spec = env.observation_spec["depth"]
    assert spec.dtype == torch.float32 and float(spec.space.high.max()) == pytest.approx(4.0)
    assert env.reset()["depth"].max() <= 4.0


@pytest.mark.parametrize(
    "make",
    [
        lambda: DepthDownsample((60, 80), mode="mean"),
        lambda: DepthDownsample((60, 80), mode="min"),
        lambda: DepthNoise(seed=0),
        lambda: FrozenCNNFeatures(),
    ],
    ids=["downsample-mean", "downsample-min", "noise", "cnn"],
)
def test_uint16_depth_is_refused_naming_the_conversion(make):
    td = TensorDict({"depth": millimetres()}, [])
    with pytest.raises(
        ValueError,
        match=r"expects floating-point depth in metres, got "
        r"torch.uint16.*DepthToMetres\(scale=0.001\)",
    ):
        make()(td)


def test_a_uint16_env_is_refused_when_the_env_is_built():
    env = TransformedEnv(FakeDepthEnv(60, 80, millimetres=torch.uint16), DepthDownsample((30, 40)))
    with pytest.raises(ValueError, match="DepthDownsample expects floating-point depth"):
        check_env_specs(env)


@pytest.mark.parametrize(
    "make", [lambda: DepthNoise(seed=0), lambda: FrozenCNNFeatures()], ids=["noise", "cnn"]
)
def test_float_millimetres_are_refused_not_read_as_metres(make):
    # Millimetres all lie beyond the noise model's 4 m range, so every pixel went invalid.
    td = TensorDict({"depth": millimetres().to(torch.float32)}, [])
    with pytest.raises(
        ValueError,
        match=r"expects depth in metres, got values up to 399\d, "
        r"beyond 100 m: millimetres\?",
    ):
        make()(td)


def test_a_uint16_pipeline_gives_the_features_of_the_same_depth_in_metres():
    raw = millimetres(240, 320)
    metres = torch.where(raw == 0, 0.0, raw.to(torch.float32) * 0.001)
    pipeline = Compose(DepthToMetres(), DepthDownsample(), FrozenCNNFeatures())
    reference = Compose(DepthDownsample(), FrozenCNNFeatures())
    out = pipeline(TensorDict({"depth": raw}, []))["features"]
    assert torch.equal(out, reference(TensorDict({"depth": metres}, []))["features"])


def test_depth_to_metres_bad_scale():
    with pytest.raises(ValueError, match="scale is metres per sensor unit and must be > 0"):
        DepthToMetres(scale=0)


def test_downsample_defaults_to_the_mode_the_shipped_cnns_were_trained_on():
    for name in ("pretrain", "procedural"):
        assert DepthDownsample().mode == load_cnn(name)[1]["downsample_mode"] == "min"


def test_the_cnn_warns_when_a_downsample_before_it_pools_unlike_its_weights():
    env = TransformedEnv(
        FakeDepthEnv(240, 320), Compose(DepthDownsample(mode="mean"), FrozenCNNFeatures())
    )
    with pytest.warns(
        UserWarning,
        match=r"DepthDownsample\(mode='mean'\) feeds CNN weights "
        r"trained on depth pooled with mode='min'",
    ):
        check_env_specs(env)
    matching = TransformedEnv(
        FakeDepthEnv(240, 320), Compose(DepthDownsample(mode="min"), FrozenCNNFeatures())
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env_specs(matching)
