"""Reward variants and training on a distribution of procedural corridors."""

import math

import numpy as np
import pytest

from qexplore.config import EnvSection
from qexplore.envs import CorridorEnv
from qexplore.envs.config import CorridorConfig
from qexplore.envs.core import CorridorSim
from qexplore.envs.procedural import (
    HELDOUT_SEED_START,
    VALIDATION_SEED_START,
    ProceduralCorridors,
    heldout_worlds,
)
from qexplore.envs.rewards import WallAxes, clearance_shortfall, paper_score, progress_fraction
from qexplore.envs.worlds import resolve_source, resolve_world
from qexplore.pipeline import make_env

SMALL = CorridorConfig(width=80, height=60)


def _rewards(reward, actions, world="straight", **settings):
    """The rewards of ``actions`` from a reset; ``None`` among them resets again."""
    sim = CorridorSim(world, CorridorConfig(width=80, height=60, reward=reward, **settings))
    try:
        sim.reset()
        rewards = []
        for action in actions:
            if action is None:
                sim.reset()
            else:
                rewards.append(sim.step(action).reward)
        return rewards
    finally:
        sim.close()


def test_progress_reward_pays_motion_along_the_corridor():
    # Full speed along the corridor from the first step (which starts from rest; the end
    # wall close behind the start does not count more than the two side walls).
    assert _rewards("progress", [1] * 6) == pytest.approx([1.0] * 6, abs=0.05)
    # Two left turns point the robot 0.4 rad off the axis: the straight step after pays
    # about cos(0.4) of a step.
    turning = _rewards("progress", [1, 0, 0, 1])
    assert turning[-1] == pytest.approx(math.cos(0.4), abs=0.03)
    assert _rewards("paper", [1, 0, 0, 1]) == [1.0] * 4  # the paper's reward ignores heading


def test_turn_penalty_is_taken_from_turning_steps_only():
    rewards = _rewards("paper", [1, 0, 2, 1], turn_penalty=0.25)
    assert rewards == [1.0, 0.75, 0.75, 1.0]


def test_flip_penalty_is_taken_from_turns_the_other_way_only():
    # left, left, right (a flip), straight, right, left (a flip); the first step has no
    # command before it
    rewards = _rewards("paper", [0, 0, 2, 1, 2, 0], flip_penalty=0.5)
    assert rewards == [1.0, 1.0, 0.5, 1.0, 1.0, 0.5]
    both = _rewards("paper", [0, 2], turn_penalty=0.25, flip_penalty=0.5)
    assert both == [0.75, 0.25]
    # a reset forgets the last command: a turn after it is the episode's first
    assert _rewards("paper", [2, None, 0], flip_penalty=0.5)[-1] == 1.0


def test_collision_reward_is_unchanged_by_the_reward_variant():
    rewards = _rewards("progress", [1] * 40, turn_penalty=0.5)
    assert rewards[-1] == -50.0 or -50.0 in rewards


def test_nearest_wall_axis_in_the_circular_world_is_the_tangent():
    axes = WallAxes(resolve_world("circular"))
    for angle in (0.3, 2.0, 4.1):
        point = 2.5 * np.array([math.cos(angle), math.sin(angle)])
        tangent = np.array([-math.sin(angle), math.cos(angle)])
        assert abs(np.dot(axes.axis(point), tangent)) > 0.99
    assert progress_fraction(np.array([0.1, 0.0]), np.array([0.0, 1.0]), 0.12) == 0.0
    assert progress_fraction(np.array([0.5, 0.0]), np.array([1.0, 0.0]), 0.12) == 1.0


def test_clearance_is_the_distance_to_the_nearest_wall_face():
    axes = WallAxes(resolve_world("straight"))  # 5 m x 1.5 m, its end walls at x=0 and x=5
    assert axes.clearance(np.array([2.5, 0.0])) == pytest.approx(0.75)
    assert axes.clearance(np.array([2.5, 0.5])) == pytest.approx(0.25)
    assert axes.clearance(np.array([0.3, 0.0])) == pytest.approx(0.3)  # the end wall is nearer
    assert [clearance_shortfall(gap, 0.4) for gap in (0.6, 0.4, 0.3, 0.0, -0.1)] == pytest.approx(
        [0.0, 0.0, 0.25, 1.0, 1.0]
    )


def test_clearance_penalty_follows_the_gap_to_the_nearest_wall():
    config = CorridorConfig(width=80, height=60, clearance_penalty=0.8, clearance_margin=0.6)
    sim = CorridorSim("straight", config)
    axes = WallAxes(sim.world)
    try:
        sim.reset()
        rewards, expected = [], []
        for action in [1, 1, 1, 0, 0] + [1] * 30:  # turn left, then drive into the side wall
            result = sim.step(action)
            if result.terminated:
                break
            gap = axes.clearance(result.pose[:2]) - config.base_radius
            rewards.append(result.reward)
            expected.append(1.0 - 0.8 * clearance_shortfall(gap, 0.6))
    finally:
        sim.close()
    assert result.terminated and result.reward == -50.0  # the collision's reward is unchanged
    assert rewards == pytest.approx(expected)
    assert rewards[2] > rewards[-1] + 0.2  # less and less as the robot nears the wall
    assert _rewards("paper", [1, 1, 1, 0, 0] + [1] * 3) == [1.0] * 8  # off by default


def test_paper_score_of_an_episode():
    assert paper_score(30, terminated=True) == -21.0
    assert paper_score(1000, terminated=False) == 1000.0


def test_reward_settings_are_checked():
    with pytest.raises(ValueError, match="reward must be one of"):
        CorridorConfig(reward="speed")
    with pytest.raises(ValueError, match="turn_penalty must be >= 0"):
        CorridorConfig(turn_penalty=-1)
    with pytest.raises(ValueError, match="flip_penalty must be >= 0"):
        CorridorConfig(flip_penalty=-1)
    with pytest.raises(ValueError, match="clearance_penalty must be >= 0"):
        CorridorConfig(clearance_penalty=-0.5)
    with pytest.raises(ValueError, match="clearance_margin must be > 0 metres"):
        CorridorConfig(clearance_margin=0.0)
    with pytest.raises(ValueError, match="env.clearance_margin"):
        EnvSection(clearance_margin=-1.0)


@pytest.mark.parametrize(
    "name", ["start_jitter_xy", "max_range", "turn_penalty", "clearance_margin"]
)
@pytest.mark.parametrize("value", [math.inf, math.nan])
def test_no_setting_takes_an_infinite_or_undefined_number(name, value):
    # inf passes the ">= 0" checks, and an infinite jitter overflowed numpy at the first reset
    with pytest.raises(ValueError, match=f"{name} must be a finite number, got {value}"):
        CorridorConfig(**{name: value})


def test_trainer_env_hands_the_reward_settings_to_the_simulator():
    section = EnvSection(
        reward="progress",
        turn_penalty=0.1,
        flip_penalty=0.3,
        clearance_penalty=0.5,
        clearance_margin=0.6,
    )
    env = make_env(section, seed=0)
    try:
        config = env.base_env.sim.config
        assert (
            config.reward,
            config.turn_penalty,
            config.flip_penalty,
            config.clearance_penalty,
            config.clearance_margin,
        ) == ("progress", 0.1, 0.3, 0.5, 0.6)
    finally:
        env.close()


def test_procedural_training_draws_a_new_unseen_network_every_n_episodes():
    sim = CorridorSim(ProceduralCorridors(new_world_every=2), SMALL)
    try:
        sim.seed(0)
        names = []
        for _ in range(6):
            sim.reset()
            names.append(sim.world.name)
        assert names[0] == names[1] and names[2] == names[3] and names[4] == names[5]
        assert len(set(names)) == 3
        assert all(int(n.split(":")[1]) < HELDOUT_SEED_START for n in names)
        sim.seed(0)
        again = []
        for _ in range(6):
            sim.reset()
            again.append(sim.world.name)
        assert again == names  # one seed, one sequence of networks
    finally:
        sim.close()


def _networks_drawn(source, resets):
    sim = CorridorSim(source, SMALL)
    try:
        names = []
        for _ in range(resets):
            sim.reset()
            names.append(sim.world.name)
        return names
    finally:
        sim.close()


def test_heldout_split_cycles_through_the_heldout_networks():
    names = _networks_drawn("procedural:heldout", 22)
    assert names[:20] == heldout_worlds(20) and names[20:] == heldout_worlds(2)


def test_procedural_test_rounds_drive_the_same_validation_networks():
    # A run's test env (3 episodes a round): validation seeds, the same 3 every round.
    names = _networks_drawn(EnvSection(world="procedural").world_source(test_networks=3), 6)
    seeds = [int(name.split(":")[1]) for name in names]
    assert seeds == [VALIDATION_SEED_START + k for k in (0, 1, 2, 0, 1, 2)]
    assert not set(names) & set(heldout_worlds(20))
    assert EnvSection(world="procedural").world_source() == ProceduralCorridors()
    # Training's new_world_every is training's: evaluation rounds still take one network an episode.
    every_2 = EnvSection(world="procedural", new_world_every=2)
    assert _networks_drawn(every_2.world_source(test_networks=3), 6) == names
    assert every_2.world_source().new_world_every == 2


def test_a_procedural_runs_episodes_are_drawn_in_its_own_networks():
    # trajectories.png rebuilds an episode's network from its name with the run's settings.
    narrow = EnvSection(world="procedural", procedural_widths=(1.3, 2.0))
    name = f"procedural:{VALIDATION_SEED_START}"
    own = ProceduralCorridors(width_range=(1.3, 2.0)).world(VALIDATION_SEED_START)
    assert narrow.episode_world(name).walls == own.walls
    assert narrow.episode_world(name).walls != resolve_source(name).walls  # default widths
    assert EnvSection(world="circular").episode_world("circular").name == "circular"


def test_a_snapshot_brings_back_the_procedural_network_and_the_moment():
    sim = CorridorSim("procedural", SMALL)
    other = CorridorSim("procedural", SMALL)
    try:
        sim.seed(3)
        for _ in range(3):
            sim.reset()
        for _ in range(5):
            result = sim.step(1)
        restored = other.restore(sim.snapshot())
        assert other.world.name == sim.world.name
        assert np.array_equal(restored.depth, result.depth)
        sim.reset()
        other.reset()
        assert other.world.name == sim.world.name  # the same next draw
    finally:
        sim.close()
        other.close()


def test_procedural_sources_resolve_and_bad_settings_are_clear():
    assert resolve_source("procedural") == ProceduralCorridors()
    assert resolve_source("procedural:heldout").split == "heldout"
    assert resolve_source("procedural:validation").name == "procedural:validation"
    for split in ("heldout", "validation"):
        with pytest.raises(ValueError, match="set of worlds"):
            resolve_world(f"procedural:{split}")
    with pytest.raises(ValueError, match="width_range"):
        ProceduralCorridors(width_range=(3.0, 3.5))
    with pytest.raises(ValueError, match="new_world_every"):
        ProceduralCorridors(new_world_every=0)


def test_torchrl_env_on_the_procedural_distribution(tmp_path):
    env = CorridorEnv("procedural", width=80, height=60, seed=0)
    try:
        first = env.world.name
        env.rollout(3)
        env.reset()
        assert env.world.name != first
    finally:
        env.close()
