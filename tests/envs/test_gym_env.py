import shutil
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import qexplore  # noqa: F401  (registers the ids)
from qexplore.envs import GYM_IDS, CorridorEnv, CorridorGymEnv
from tests.helpers.envs import SMALL


@pytest.mark.parametrize("env_id", sorted(GYM_IDS))
def test_check_env_with_warnings_as_errors(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, **SMALL)
        try:
            check_env(env.unwrapped)
        finally:
            env.close()


def test_registered_ids_have_a_time_limit():
    env = gym.make("qexplore/StraightCorridor-v0", **SMALL)
    try:
        assert env.spec.max_episode_steps == 1000
        assert env.unwrapped.world.name == "straight"
    finally:
        env.close()


def test_corridor_id_takes_world_keyword(map_path):
    env = gym.make("qexplore/Corridor-v0", world=str(map_path), **SMALL)
    try:
        assert env.unwrapped.world.name == "square_loop"
    finally:
        env.close()


def test_unknown_keyword_is_a_type_error_in_pythons_wording_with_the_valid_names():
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'frameskip'.*'width'"):
        gym.make("qexplore/StraightCorridor-v0", frameskip=4, **SMALL)
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'widht'"):
        CorridorGymEnv("straight", widht=80)


def test_a_bad_value_to_gym_make_stays_a_value_error():
    with pytest.raises(ValueError, match="collision_depth must be > 0"):
        gym.make("qexplore/StraightCorridor-v0", collision_depth=-1.0, **SMALL)


@pytest.mark.parametrize("env_id", sorted(GYM_IDS))
def test_torchrl_gym_env_builds_each_id_checks_its_specs_and_rolls_out(env_id):
    # TorchRL's GymEnv passes frameskip= first and drops it only on Python's wording of an
    # unknown keyword, so this fails while unknown keywords raise anything else.
    from torchrl.envs import GymEnv, check_env_specs

    env = GymEnv(env_id, **SMALL)
    try:
        check_env_specs(env)
        td = env.rollout(4, break_when_any_done=False)  # 4 steps whatever its random commands hit
    finally:
        env.close()
    assert td["next", "observation"].shape == (4, 1, SMALL["height"], SMALL["width"])


def test_torchrl_gym_wrapper_of_a_made_env_checks_its_specs_and_rolls_out():
    from torchrl.envs import GymWrapper, check_env_specs

    env = GymWrapper(gym.make("qexplore/CircularCorridor-v0", **SMALL))
    try:
        check_env_specs(env)
        td = env.rollout(4, break_when_any_done=False)  # 4 steps whatever its random commands hit
    finally:
        env.close()
    assert td["next", "reward"].shape == (4, 1)


def test_reset_with_seed_twice_gives_identical_observations():
    env = gym.make(
        "qexplore/CircularCorridor-v0", start_jitter_xy=0.1, start_jitter_yaw=0.3, **SMALL
    )
    try:
        a, info_a = env.reset(seed=3)
        env.step(1)
        b, info_b = env.reset(seed=3)
        c, info_c = env.reset(seed=4)
    finally:
        env.close()
    assert np.array_equal(a, b) and np.array_equal(info_a["pose"], info_b["pose"])
    assert not np.array_equal(info_a["pose"], info_c["pose"])


@pytest.mark.parametrize("split", ["heldout", "train"])
def test_a_seeded_reset_repeats_the_procedural_network_after_other_episodes(split):
    from qexplore.envs.procedural import ProceduralCorridors

    env = gym.make(
        "qexplore/Corridor-v0", world=ProceduralCorridors(split, new_world_every=2), **SMALL
    )
    try:
        names = []
        for _ in range(2):
            env.reset(seed=5)
            names.append(
                [env.unwrapped.world.name]
                + [(env.reset(), env.unwrapped.world.name)[1] for _ in range(4)]
            )
    finally:
        env.close()
    assert names[0] == names[1] and len(set(names[0])) == 3  # a network every 2 episodes


def test_rgb_array_render_draws_the_network_of_the_episode():
    from qexplore.envs.topdown import TopDownRenderer

    env = gym.make(
        "qexplore/Corridor-v0", world="procedural:heldout", render_mode="rgb_array", **SMALL
    )
    try:
        env.reset(seed=0)
        env.render()
        env.reset()  # the next held-out network
        env.step(1)
        frame = env.render()
        sim = env.unwrapped
        expected = TopDownRenderer(sim.world).draw(sim._path[-1], np.stack(sim._path))
    finally:
        env.close()
    assert np.array_equal(frame, expected)


def test_gym_and_torchrl_adapters_give_identical_trajectories():
    actions = [1, 1, 0, 0, 1, 2, 2, 1, 1, 0] * 4
    kw = dict(start_jitter_xy=0.05, start_jitter_yaw=0.1, **SMALL)
    genv = CorridorGymEnv("circular", **kw)
    tenv = CorridorEnv("circular", **kw)
    try:
        obs, info = genv.reset(seed=11)
        tenv.set_seed(11)
        td = tenv.reset()
        assert np.array_equal(obs, td["depth"].numpy())
        for action in actions:
            obs, reward, terminated, truncated, info = genv.step(action)
            td = tenv.step(td.set("action", torch.tensor(action)))["next"]
            assert np.array_equal(obs, td["depth"].numpy())
            assert np.array_equal(info["pose"], td["pose"].numpy())
            assert reward == td["reward"].item()
            assert terminated == td["terminated"].item()
            if terminated or truncated:
                obs, info = genv.reset()
                td = tenv.reset()
    finally:
        genv.close()
        tenv.close()


def test_rgb_array_render_shows_the_robot():
    env = gym.make("qexplore/CircularCorridor-v0", render_mode="rgb_array", **SMALL)
    try:
        env.reset(seed=0)
        env.step(1)
        frame = env.render()
    finally:
        env.close()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert (frame == (40, 110, 220)).all(-1).sum() > 20


def test_human_mode_without_display_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        CorridorGymEnv("straight", render_mode="human", **SMALL)
    with pytest.raises(RuntimeError, match="needs a display"):  # not gym's pygame wrapper
        gym.make("qexplore/StraightCorridor-v0", render_mode="human", **SMALL)


def test_bad_action_is_a_clear_error():
    env = CorridorGymEnv("straight", **SMALL)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="action must be 0"):
            env.step(5)
    finally:
        env.close()


def test_two_made_envs_reset_with_the_same_seed_agree():
    observations = []
    for _ in range(2):
        env = gym.make("qexplore/CircularCorridor-v0", start_jitter_xy=0.1, **SMALL)
        try:
            observations.append(env.reset(seed=21)[0])
        finally:
            env.close()
    assert np.array_equal(*observations)


GUI_SCRIPT = """
import numpy as np, gymnasium as gym, qexplore
from qexplore.envs import CorridorGymEnv
gui = gym.make("qexplore/StraightCorridor-v0", render_mode="human", width=80, height=60)
direct = CorridorGymEnv("straight", width=80, height=60)
a, _ = gui.reset(seed=0)
b, _ = direct.reset(seed=0)
same = np.array_equal(a, b)
for _ in range(5):
    a = gui.step(1)[0]
    b = direct.step(1)[0]
    same &= np.array_equal(a, b)
gui.close()
direct.close()
print("GUI_MATCHES_DIRECT", bool(same))
"""


@pytest.mark.skipif(
    shutil.which("xvfb-run") is None,
    reason="needs xvfb-run (apt-get install xvfb) for a virtual display",
)
def test_human_mode_opens_the_gui_on_a_virtual_display():
    # In a subprocess: a failing PyBullet GUI connection kills the interpreter.
    result = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-c", GUI_SCRIPT],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "GUI_MATCHES_DIRECT True" in result.stdout, result.stdout[-2000:] + result.stderr[-2000:]
