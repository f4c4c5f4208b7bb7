"""Metric depth, the reward of Table I and every termination cause, in built situations."""

import pytest
import torch

from qexplore.envs import INVALID_DEPTH, Box, CorridorEnv, TerminationCause, World
from qexplore.envs.calibration import measure
from tests.helpers.envs import SMALL

CAMERA_FORWARD = 0.04  # CorridorConfig.camera_forward: optical centre ahead of the base


def wall_ahead(distance: float) -> World:
    """A flat wall whose face is ``distance`` metres in front of the camera."""
    face = CAMERA_FORWARD + distance
    return World("wall", (Box(face + 0.05, 0.0, 0.1, 20.0, 3.0),), (0.0, 0.0, 0.0))


@pytest.mark.parametrize("distance", [0.8, 1.5, 3.0])
def test_depth_is_metric(distance):
    env = CorridorEnv(wall_ahead(distance))  # Kinect-native 640 x 480
    try:
        depth = env.reset()["depth"][0]
    finally:
        env.close()
    centre = depth[240, 320].item()
    assert abs(centre - distance) < 0.01, centre
    # z-depth of a plane facing the camera is the same across the image, not the ray length.
    assert abs(depth[240, 5].item() - distance) < 0.01


def test_beyond_max_range_reads_the_invalid_value():
    env = CorridorEnv(wall_ahead(5.0), **SMALL)
    try:
        td = env.reset()
    finally:
        env.close()
    assert td["depth"][0, 30, 40].item() == INVALID_DEPTH == 0.0
    # The floor is visible in the lower half, within range.
    assert (td["depth"][0, -1] > 0.5).all()


def _step(env, td, action):
    return env.step(td.set("action", torch.tensor(action)))["next"]


def test_normal_step_gives_plus_one():
    env = CorridorEnv("straight", **SMALL)
    try:
        out = _step(env, env.reset(), 1)
    finally:
        env.close()
    assert out["reward"].item() == 1.0
    assert not out["done"].item() and out["termination_cause"].item() == 0


def _drive_until_done(env, action=1, limit=200):
    td = env.reset()
    for _ in range(limit):
        td = _step(env, td, action)
        if td["done"].item():
            return td
    raise AssertionError("episode did not end")


def _assert_terminal(td, cause):
    assert td["termination_cause"].item() == cause
    assert td["reward"].item() == -50.0
    assert td["terminated"].item() and not td["truncated"].item() and td["done"].item()


def test_depth_threshold_termination():
    env = CorridorEnv("straight", **SMALL)
    try:
        td = _drive_until_done(env)
    finally:
        env.close()
    _assert_terminal(td, TerminationCause.DEPTH)
    assert td["min_depth"].item() < 0.6


def test_contact_termination_with_an_obstacle_below_the_camera_view():
    # A 10 cm kerb 0.45 m ahead is under the Kinect's view (its lower edge meets the floor
    # 0.76 m ahead), so only the contact test can end the episode.
    kerb = Box(0.475, 0.0, 0.05, 2.0, 0.1)
    far_wall = Box(6.0, 0.0, 0.1, 10.0, 1.0)
    env = CorridorEnv(World("kerb", (kerb, far_wall), (0.0, 0.0, 0.0)), **SMALL)
    try:
        td = _drive_until_done(env)
    finally:
        env.close()
    _assert_terminal(td, TerminationCause.CONTACT)
    assert td["min_depth"].item() >= 0.6


def test_stuck_termination():
    env = CorridorEnv("circular", linear_speed=0.0, stuck_window=5, **SMALL)
    try:
        td = env.reset()
        for step in range(1, 6):
            td = _step(env, td, 1)
            assert td["done"].item() == (step == 5)
    finally:
        env.close()
    _assert_terminal(td, TerminationCause.STUCK)


def test_time_limit_truncates_without_terminating():
    env = CorridorEnv("straight", max_episode_steps=3, **SMALL)
    try:
        td = _drive_until_done(env)
    finally:
        env.close()
    assert td["truncated"].item() and td["done"].item() and not td["terminated"].item()
    assert td["reward"].item() == 1.0 and td["termination_cause"].item() == 0


def test_wall_jumping_inside_the_near_limit_still_terminates():
    # The sensor blanks pixels under 0.5 m, but the reward uses the rendered depth.
    env = CorridorEnv(wall_ahead(0.3), **SMALL)
    try:
        td = env.reset()
        assert (td["depth"][0, 20:40] == INVALID_DEPTH).all()
        assert td["min_depth"].item() == pytest.approx(0.3, abs=0.01)
        out = _step(env, td, 1)
    finally:
        env.close()
    _assert_terminal(out, TerminationCause.DEPTH)


def test_calibration_matches_the_paper_step_counts(capsys):
    result = measure()
    with capsys.disabled():
        print(
            f"\ncalibration: straight end in {result.straight_steps} steps, "
            f"circular lap in {result.circular_lap_steps} steps"
        )
    # 30 rewarded steps, then the end: the score -20 of the paper's Fig. 6.
    assert result.straight_steps == 31 and result.straight_cause == TerminationCause.DEPTH
    assert result.circular_lap_steps is not None and 120 <= result.circular_lap_steps <= 140


@pytest.mark.parametrize("action", [0, 2])
def test_circling_on_the_spot_hits_a_wall(action):
    env = CorridorEnv("circular", **SMALL)
    try:
        td = _drive_until_done(env, action=action, limit=1000)
    finally:
        env.close()
    assert td["terminated"].item()


def _egl_loads() -> bool:
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    from qexplore.envs.camera import load_egl

    client = BulletClient(connection_mode=pybullet.DIRECT)
    try:
        return load_egl(client)
    finally:
        client.disconnect()


def test_egl_renderer_agrees_with_tinyrenderer_or_fails_clearly():
    world = wall_ahead(1.5)
    if not _egl_loads():
        with pytest.raises(RuntimeError, match="EGL plugin did not load"):
            CorridorEnv(world, renderer="egl", **SMALL)
        pytest.skip("EGL does not load on this machine; the clear error was checked")
    depths = {}
    for renderer in ("tiny", "egl"):
        env = CorridorEnv(world, renderer=renderer, **SMALL)
        try:
            assert env.sim.camera.renderer_name == renderer
            depths[renderer] = env.reset()["depth"][0]
        finally:
            env.close()
    assert abs(depths["egl"][30, 40].item() - 1.5) < 0.01
    assert (depths["egl"] - depths["tiny"]).abs()[:25].max() < 0.01


def test_creating_a_simulator_prints_nothing_on_stdout(capfd):
    from qexplore.envs import CorridorConfig, CorridorSim

    capfd.readouterr()
    sim = CorridorSim("straight", CorridorConfig(**SMALL))  # PyBullet's C code prints argv[0]=
    sim.close()
    print("after")  # stdout works again afterwards
    assert capfd.readouterr().out == "after\n"
