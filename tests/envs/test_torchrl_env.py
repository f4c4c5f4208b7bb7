import functools
import math

import pytest
import torch
from torchrl.envs import ParallelEnv, SerialEnv, check_env_specs

from qexplore.envs import CorridorEnv
from tests.helpers.envs import SMALL

WORLDS = ["straight", "circular", "pretrain", "procedural:0"]


@pytest.mark.parametrize("world", WORLDS)
def test_check_env_specs_builtin_and_procedural(world):
    env = CorridorEnv(world, **SMALL)
    try:
        check_env_specs(env)
    finally:
        env.close()


def test_check_env_specs_map_file(map_path):
    env = CorridorEnv(str(map_path), **SMALL)
    try:
        check_env_specs(env)
    finally:
        env.close()


def test_default_resolution_is_kinect_native():
    env = CorridorEnv("straight")
    try:
        assert env.observation_spec["depth"].shape == (1, 480, 640)
        assert env.reset()["depth"].shape == (1, 480, 640)
    finally:
        env.close()


@pytest.mark.parametrize("batched", [SerialEnv, ParallelEnv])
def test_batched_rollouts_each_worker_has_its_own_client(batched):
    make = functools.partial(CorridorEnv, "circular", **SMALL)
    env = batched(2, make)
    try:
        td = env.rollout(50, break_when_any_done=False)
        assert td.batch_size == (2, 50)
        # Same world and start in both workers: identical first observations.
        assert torch.equal(td["depth"][0, 0], td["depth"][1, 0])
        assert td["next", "done"].any()  # driving randomly in the ring ends episodes
    finally:
        env.close()


def _rollout(seed, actions):
    env = CorridorEnv("circular", seed=seed, start_jitter_xy=0.1, start_jitter_yaw=0.2, **SMALL)
    try:
        td = env.rollout(len(actions), policy=_Replay(actions), break_when_any_done=False)
    finally:
        env.close()
    return td


class _Replay:
    """A policy replaying a fixed list of actions."""

    def __init__(self, actions):
        self.actions = list(actions)
        self.i = 0

    def __call__(self, td):
        td["action"] = torch.tensor(self.actions[self.i])
        self.i += 1
        return td


def test_same_seed_same_actions_bitwise_identical_for_200_steps():
    gen = torch.Generator().manual_seed(0)
    actions = torch.multinomial(torch.tensor([0.2, 0.6, 0.2]), 200, True, generator=gen).tolist()
    a, b = _rollout(5, actions), _rollout(5, actions)
    assert a["next", "done"].sum() >= 1  # resets happen inside the 200 steps
    for key in ["depth", "pose", ("next", "reward"), ("next", "depth"), ("next", "pose")]:
        assert torch.equal(a[key], b[key]), key
    other = _rollout(6, actions)
    assert not torch.equal(a["pose"][0], other["pose"][0])  # the seed reaches the jitter


@pytest.mark.parametrize("along", [None, 0.0, 0.02])
def test_start_jitter_along_the_start_heading(along):
    # circular starts on the x axis heading +y: along the heading is world y, across it x.
    env = CorridorEnv(
        "circular",
        seed=0,
        start_jitter_xy=0.1,
        start_jitter_yaw=0.1,
        start_jitter_along=along,
        **SMALL,
    )
    try:
        poses = torch.stack([env.reset()["pose"] for _ in range(20)]).double()
        x0, y0, yaw0 = env.world.start
    finally:
        env.close()
    assert (y0, yaw0) == (0.0, math.pi / 2)
    across, forward = (poses[:, 0] - x0).abs(), (poses[:, 1] - y0).abs()
    assert across.max() <= 0.1 + 1e-6 and across.max() > 0.05  # the full width across
    assert (poses[:, 2] - yaw0).abs().max() <= 0.1 + 1e-6
    assert forward.max() <= (0.1 if along is None else along) + 1e-6
    assert (forward.max() > 0.05) == (along is None)  # world axes: both jittered alike


@pytest.mark.parametrize("action", [3, -1])
def test_out_of_range_action_is_a_clear_error(action):
    env = CorridorEnv("straight", **SMALL)
    try:
        env.reset()
        with pytest.raises(ValueError, match=r"action must be 0 \(left\), 1 \(straight\)"):
            env.step(env.reset().set("action", torch.tensor(action)))
    finally:
        env.close()


def test_unknown_setting_is_a_type_error_naming_it_and_the_valid_ones():
    with pytest.raises(TypeError, match="unexpected keyword argument 'widht'.*'width'"):
        CorridorEnv("straight", widht=160)


def test_a_bad_value_of_a_known_setting_stays_a_value_error():
    with pytest.raises(ValueError, match="width must be a positive integer, got 0"):
        CorridorEnv("straight", width=0)


def test_close_is_idempotent_and_use_after_close_fails():
    env = CorridorEnv("straight", **SMALL)
    env.close()
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.sim.reset()
