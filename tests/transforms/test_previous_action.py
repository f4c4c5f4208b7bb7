"""PreviousAction: the next observation holds the command just taken; resets hold straight."""

import pytest
import torch
from torchrl.envs import GymEnv, SerialEnv, TransformedEnv, check_env_specs

from qexplore.config import load_config
from qexplore.envs import CorridorEnv
from qexplore.pipeline import make_training_env
from qexplore.transforms import PreviousAction


def test_each_observation_holds_the_command_of_the_step_before_and_resets_hold_straight():
    env = TransformedEnv(CorridorEnv("circular", width=64, height=48, seed=0), PreviousAction())
    check_env_specs(env)
    # Turning left all the way ends the episode at the wall within 40 steps; the rollout
    # goes on in the next episode.
    rollout = env.rollout(
        40, policy=lambda td: td.set("action", torch.tensor(0)), break_when_any_done=False
    )
    done = rollout["next", "done"].view(-1)
    assert done.any()
    assert torch.equal(rollout["next", "previous_action"], rollout["action"])
    assert rollout["previous_action"][0] == 1  # straight: the robot was not turning
    after_reset = torch.nonzero(done).view(-1)[0] + 1
    assert rollout["previous_action"][after_reset] == 1
    assert (rollout["previous_action"][1:after_reset] == 0).all()
    env.close()


def test_one_hot_actions_are_stored_as_indices_and_continuous_ones_are_refused():
    env = TransformedEnv(
        GymEnv("CartPole-v1", categorical_action_encoding=False), PreviousAction(reset_action=0)
    )
    check_env_specs(env)
    rollout = env.rollout(5)
    assert torch.equal(rollout["next", "previous_action"], rollout["action"].argmax(-1))
    with pytest.raises(ValueError, match="discrete actions"):
        TransformedEnv(GymEnv("Pendulum-v1"), PreviousAction()).reset()
    with pytest.raises(ValueError, match="reset_action 5 is not one of the env's 2 commands"):
        TransformedEnv(GymEnv("CartPole-v1"), PreviousAction(reset_action=5)).reset()
    with pytest.raises(ValueError, match="reset_action must be a command index"):
        PreviousAction(reset_action=-1)


def test_in_parallel_workers_only_the_corridor_that_resets_starts_again():
    config, _ = load_config("tuned", ["env.world=circular", "model.previous_action=true"])
    env = make_training_env(config.env, 0, num_envs=2, model=config.model)
    try:
        td = env.reset()
        assert td["previous_action"].tolist() == [1, 1]
        for t in range(100):  # corridor 0 turns left into the wall; corridor 1 weaves
            td.set("action", torch.tensor([0, 2 if t % 2 == 0 else 0]))
            step, td = env.step_and_maybe_reset(td)
            if step["next", "done"].any():
                break
        assert step["next", "done"].view(-1).tolist() == [True, False]
        assert step["next", "previous_action"].tolist() == [0, 2 if t % 2 == 0 else 0]
        assert td["previous_action"].tolist() == [1, 2 if t % 2 == 0 else 0]
    finally:
        env.close()


def _cartpole():
    return TransformedEnv(GymEnv("CartPole-v1"), PreviousAction(reset_action=0))


def test_batched_envs_inside_and_outside():
    outside = TransformedEnv(
        SerialEnv(2, lambda: GymEnv("CartPole-v1")), PreviousAction(reset_action=0)
    )
    inside = SerialEnv(2, _cartpole)
    try:
        for env in (outside, inside):
            check_env_specs(env)
            rollout = env.rollout(3)  # one-hot actions (GymEnv's default)
            assert torch.equal(rollout["next", "previous_action"], rollout["action"].argmax(-1))
            assert (rollout["previous_action"][:, 0] == 0).all()
    finally:
        outside.close()
        inside.close()
