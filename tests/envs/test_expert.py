import pytest
import torch

from qexplore.envs import CorridorConfig, CorridorSim, TerminationCause
from qexplore.envs.expert import ClearanceField, Expert
from qexplore.envs.worlds import resolve_world

# The expert reads geometry, not depth: a tiny image keeps these long drives fast.
TINY_VIEW = dict(width=16, height=12, start_jitter_xy=0.15, start_jitter_yaw=0.2)


def _episodes(world, n=5, max_steps=1000):
    sim = CorridorSim(world, CorridorConfig(max_episode_steps=max_steps, **TINY_VIEW))
    sim.seed(0)
    expert, results = Expert(sim), []
    try:
        for _ in range(n):
            result, steps = sim.reset(), 0
            while not (result.terminated or result.truncated):
                result = sim.step(expert.act(result.pose))
                steps += 1
            results.append((steps, result.cause, result.pose))
    finally:
        sim.close()
    return results


@pytest.mark.parametrize("world", ["pretrain", "circular"])
def test_expert_survives_1000_steps_in_5_of_5_episodes(world, capsys):
    results = _episodes(world)
    with capsys.disabled():
        print(f"\nexpert in {world}: steps per episode {[r[0] for r in results]}")
    assert all(steps == 1000 and cause == TerminationCause.NONE for steps, cause, _ in results)


def test_expert_reaches_the_end_of_straight(capsys):
    results = _episodes("straight")
    with capsys.disabled():
        print(
            f"\nexpert in straight: steps {[r[0] for r in results]}, final x "
            f"{[round(float(r[2][0]), 2) for r in results]}"
        )
    length = 5.0
    for _steps, cause, pose in results:
        assert cause == TerminationCause.DEPTH and pose[0] > length - 0.9  # at the end wall


def test_clearance_field_is_exact_for_a_box():
    world = resolve_world("straight")  # side walls' faces at y = +-0.75
    field = ClearanceField(world)
    import numpy as np

    points = np.array([[2.0, 0.0], [2.0, 0.5], [2.0, 0.8]])
    assert field(points) == pytest.approx([0.75, 0.25, 0.0])


def test_env_expert_labels_are_the_experts_command_in_the_current_network():
    from torchrl.envs import check_env_specs

    from qexplore.envs import CorridorEnv

    env = CorridorEnv("procedural", expert_labels=True, seed=0, **TINY_VIEW)
    plain = CorridorEnv("straight", **TINY_VIEW)
    try:
        check_env_specs(env)
        assert "expert_action" in env.observation_spec.keys()
        assert "expert_action" not in plain.observation_spec.keys()

        def follow(td):  # the expert's own drive goes far into each network
            return td.set("action", td["expert_action"])

        worlds, labels = set(), []
        for _ in range(3):  # a new network every episode: the labels must follow it
            td = env.rollout(150, follow, break_when_any_done=True)
            worlds.add(env.sim.world_seed)
            expert = Expert(env.sim)
            poses = torch.cat([td["pose"], td["next", "pose"][-1:]]).numpy()
            given = torch.cat([td["expert_action"], td["next", "expert_action"][-1:]])
            assert given.tolist() == [expert.act(pose) for pose in poses]
            labels += given.tolist()
        assert len(worlds) == 3 and set(labels) == {0, 1, 2}
    finally:
        env.close()
        plain.close()
