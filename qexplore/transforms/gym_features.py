"""The perception pipeline as a Gymnasium observation wrapper, for Gymnasium-based libraries.

``FeatureObservation(gym.make("qexplore/CircularCorridor-v0", width=160, height=120))``
observes the frozen CNN's flattened 64 x 15 x 20 features instead of depth, computed by the
same ``DepthDownsample`` and ``FrozenCNNFeatures`` as the TorchRL pipeline, so that e.g.
Stable-Baselines3 trains on exactly the observation qexplore's trainer uses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from tensordict import TensorDict

from qexplore.transforms.depth_downsample import DepthDownsample
from qexplore.transforms.frozen_cnn import FrozenCNNFeatures


class FeatureObservation(gym.ObservationWrapper):
    """Replace a corridor env's depth observation by the frozen CNN's flattened features.

    Args:
        env: A qexplore Gymnasium env (depth observation ``(1, H, W)``).
        weights: CNN weights file; ``None`` for the weights shipped with qexplore.
        downsample_mode: ``DepthDownsample`` mode (must match the CNN's training data).

    Raises:
        ValueError: If the weights cannot be loaded or were trained on depth pooled otherwise
            than ``downsample_mode``.

    Examples:
        >>> import gymnasium as gym
        >>> import qexplore
        >>> from qexplore.transforms import FeatureObservation
        >>> env = FeatureObservation(gym.make("qexplore/StraightCorridor-v0", width=160,
        ...                                   height=120))
        >>> features, info = env.reset(seed=0)
        >>> features.shape, features.dtype
        ((19200,), dtype('float32'))
        >>> env.close()
    """

    def __init__(
        self, env: gym.Env, weights: str | Path | None = None, downsample_mode: str = "min"
    ) -> None:
        super().__init__(env)
        self.cnn = FrozenCNNFeatures(weights, flatten=True)
        self.cnn.check_metadata(downsample_mode=downsample_mode)
        self.downsample = DepthDownsample(self.cnn.cnn.input_size, mode=downsample_mode)
        size = int(np.prod(self.cnn.feature_shape))
        self.observation_space = spaces.Box(0.0, np.inf, (size,), np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        """The features of one depth image.

        Args:
            observation: Depth (1, H, W) in metres, as the corridor env observes it.

        Returns:
            The flattened features (64 * 15 * 20 for the default CNN), float32.
        """
        td = TensorDict({"depth": torch.as_tensor(observation)}, [])
        return self.cnn(self.downsample(td))["features"].numpy()
