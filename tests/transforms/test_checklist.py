"""The checklist TorchRL's own transforms pass, for each qexplore transform, on a fake env."""

import functools

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import Compose, ParallelEnv, SerialEnv, TransformedEnv, check_env_specs

from qexplore.models import DepthCNN
from qexplore.transforms import DepthDownsample, DepthNoise, DepthToMetres, FrozenCNNFeatures
from tests.helpers.fake_env import FakeDepthEnv

# Each case: (name, transform factory, env depth size, output key, output shape per item).
CASES = {
    "downsample": (
        lambda **kw: DepthDownsample((30, 40), mode="mean", **kw),
        (60, 80),
        "depth",
        (1, 30, 40),
    ),
    "noise": (lambda **kw: DepthNoise(seed=0, **kw), (60, 80), "depth", (1, 60, 80)),
    "cnn": (lambda **kw: FrozenCNNFeatures(_cnn(), **kw), (120, 160), "features", (64, 15, 20)),
    "metres": (lambda **kw: DepthToMetres(0.001, **kw), (60, 80), "depth", (1, 60, 80)),
}
#: Cases whose env gives integer millimetres, as depth cameras do. Not uint16 here: torch has
#: no index_put for it, so batched envs and replay buffers cannot hold it (the uint16 tests
#: are in test_depth_units.py).
MILLIMETRES = {"metres": torch.int32}


@functools.lru_cache
def _cnn():
    torch.manual_seed(0)
    return DepthCNN()


def make_env(case):
    return TransformedEnv(base_env(case), CASES[case][0]())


def base_env(case):
    return FakeDepthEnv(*CASES[case][1], millimetres=MILLIMETRES.get(case))


def _td(case, batch=()):
    size = CASES[case][1]
    depth = torch.rand(*batch, 1, *size) * 3.5 + 0.5
    depth[..., :3, :3] = 0.0
    if case in MILLIMETRES:
        depth = (depth * 1000).round().to(MILLIMETRES[case])
    return TensorDict({"depth": depth, "other": torch.ones(*batch, 2)}, batch_size=batch)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("batch", [(), (4,), (2, 3)])
def test_alone_on_a_tensordict(case, batch):
    factory, _, key, shape = CASES[case]
    out = factory()(_td(case, batch))
    assert out[key].shape == (*batch, *shape)
    assert torch.equal(out["other"], torch.ones(*batch, 2))  # other keys untouched


@pytest.mark.parametrize("case", CASES)
def test_inside_compose(case):
    factory, _, key, shape = CASES[case]
    out = Compose(factory())(_td(case, (2,)))
    assert out[key].shape == (2, *shape)


@pytest.mark.parametrize("case", CASES)
def test_single_env_specs_reset_and_other_keys(case):
    env = make_env(case)
    _, _, key, shape = CASES[case]
    check_env_specs(env)
    reset = env.reset()
    assert reset[key].shape == shape  # the transform runs on reset too
    assert torch.equal(reset["other"], torch.tensor([1.0, 2.0]))
    assert env.observation_spec[key].shape == shape


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("batched", [SerialEnv, ParallelEnv])
def test_batched_envs_inside_and_outside(case, batched):
    _, _, key, shape = CASES[case]
    factory = CASES[case][0]
    outside = TransformedEnv(batched(2, functools.partial(base_env, case)), factory())
    inside = batched(2, functools.partial(make_env, case))
    try:
        for env in (outside, inside):
            check_env_specs(env)
            assert env.rollout(3)["next", key].shape == (2, 3, *shape)
    finally:
        outside.close()
        inside.close()


@pytest.mark.parametrize("case", CASES)
def test_replay_buffer_transform(case):
    factory, size, key, shape = CASES[case]
    in_keys = ["depth", ("next", "depth")]
    out_keys = [key, ("next", key)]
    rb = TensorDictReplayBuffer(
        storage=LazyTensorStorage(10),
        batch_size=4,
        transform=factory(in_keys=in_keys, out_keys=out_keys),
    )
    data = make_env(case).base_env.rollout(6)
    rb.extend(data)
    sample = rb.sample()
    assert sample[key].shape == (4, *shape) and sample["next", key].shape == (4, *shape)
    assert rb.storage[:2]["depth"].shape == (2, 1, *size)  # storage keeps the raw data


def corridor_env():
    from qexplore.envs import CorridorEnv

    return CorridorEnv("circular", width=160, height=120)


CORRIDOR_CASES = {
    "downsample": (lambda: DepthDownsample((60, 80), mode="min"), "depth", (1, 60, 80)),
    "noise": (lambda: DepthNoise(seed=0), "depth", (1, 120, 160)),
    "cnn": (lambda: FrozenCNNFeatures(), "features", (64, 15, 20)),
}


@pytest.mark.parametrize("case", CORRIDOR_CASES)
def test_checklist_on_the_corridor_env(case):
    factory, key, shape = CORRIDOR_CASES[case]
    single = TransformedEnv(corridor_env(), factory())
    serial = TransformedEnv(SerialEnv(2, corridor_env), factory())
    parallel = TransformedEnv(ParallelEnv(2, corridor_env), factory())
    try:
        for env in (single, serial, parallel):
            check_env_specs(env)
        reset = single.reset()
        assert reset[key].shape == shape
        assert reset["pose"].shape == (3,)  # keys the transform does not own are untouched
        # Random commands may collide within 4 steps; the shape check needs all of them.
        rollout = parallel.rollout(4, break_when_any_done=False)
        assert rollout["next", key].shape == (2, 4, *shape)
        rb = TensorDictReplayBuffer(
            storage=LazyTensorStorage(10), batch_size=3, transform=factory()
        )
        rb.extend(single.base_env.rollout(5))
        assert rb.sample()[key].shape == (3, *shape)
    finally:
        for env in (single, serial, parallel):
            env.close()
