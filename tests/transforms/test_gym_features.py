"""FeatureObservation: the Gymnasium env observes exactly the TorchRL pipeline's features."""

import gymnasium as gym
import numpy as np
import torch

from qexplore.config import EnvSection
from qexplore.envs.registration import register_envs
from qexplore.pipeline import make_env
from qexplore.transforms import FeatureObservation


def test_gym_features_equal_the_torchrl_pipeline():
    register_envs()
    env = FeatureObservation(gym.make("qexplore/CircularCorridor-v0", width=160, height=120))
    torchrl_env = make_env(EnvSection(world="circular"), seed=0)
    try:
        observation, _ = env.reset(seed=0)
        td = torchrl_env.reset()
        assert env.observation_space.shape == (64 * 15 * 20,)
        assert env.observation_space.contains(observation)
        np.testing.assert_array_equal(observation, td["features"].flatten().numpy())
        for action in (1, 0, 2):
            observation, *_ = env.step(action)
            td = torchrl_env.step(td.set("action", torch.tensor(action)))["next"]
            np.testing.assert_array_equal(observation, td["features"].flatten().numpy())
    finally:
        env.close()
        torchrl_env.close()
