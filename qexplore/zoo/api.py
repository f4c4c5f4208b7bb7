"""Zoo policies from Python: the TorchRL actor, its env, and a callable on raw depth.

- :func:`load` gives the TorchRL actor (float32, eval mode) and the config it was trained
  with (``config.env`` is the env section it needs).
- :func:`make_env` builds the matching TorchRL pipeline (corridor, downsampling, frozen CNN).
- :class:`GymPolicy` is ``policy(obs) -> action`` on the raw depth observation of a
  ``gym.make("qexplore/...")`` env: downsampling, frozen CNN and Q-head inside.
- :class:`DepthPolicy` is the same as one ``torch.nn.Module`` from depth to Q-values, which
  :mod:`qexplore.zoo.export` writes as one ONNX graph.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torchrl.modules import QValueActor

from qexplore.config import TrainConfig
from qexplore.pipeline import CNN_INPUT, CorridorPipeline, make_driving_env
from qexplore.transforms import DepthDownsample, FrozenCNNFeatures
from qexplore.transforms.depth_units import MAX_METRIC_DEPTH, check_metres
from qexplore.zoo.catalog import PREFIX, find, is_zoo_name, resolve
from qexplore.zoo.weights import load_source_actor, load_zoo_actor


def load(name: str, folder: str | Path | None = None) -> tuple[QValueActor, TrainConfig]:
    """A zoo policy's TorchRL actor and the config it was trained with.

    Args:
        name: The policy (``procedural`` or ``zoo:procedural``).
        folder: The zoo folder (default: ``$QEXPLORE_ZOO``, else the shipped policies).

    Returns:
        The greedy ``QValueActor`` (float32, eval mode), reading what the env of
        :func:`make_env` observes, and the run's config.

    Raises:
        ValueError: For an unknown name (the message lists the zoo's) or damaged files.
    """
    policy = find(name, folder)
    config = policy.config()
    _, env = make_driving_env(config, seed=0, max_steps=1)  # the observations the actor reads
    try:
        return load_zoo_actor(policy, config, env), config
    finally:
        env.close()


def make_env(
    name: str,
    world: str | None = None,
    seed: int = 0,
    max_steps: int = 1000,
    folder: str | Path | None = None,
    keep_depth: bool = False,
    **env_changes: Any,
) -> CorridorPipeline:
    """The TorchRL env a zoo policy drives in: its training env, in ``world`` if given.

    Args:
        name: The policy.
        world: A built-in world, ``.map`` path or ``procedural:<seed>`` (default: the
            world it trained on).
        seed: Seed of the start jitter and depth noise.
        max_steps: Step cap of an episode.
        folder: The zoo folder.
        keep_depth: Keep the downsampled depth in the observations.
        **env_changes: Other fields of the env section (``noise=True``, ``start_jitter_xy``).

    Raises:
        ValueError: For an unknown name or a bad world or setting.
    """
    config = find(name, folder).config()
    return make_driving_env(config, seed, max_steps, keep_depth, world=world, **env_changes)[1]


class DepthPolicy(nn.Module):
    """A policy's whole perception and Q-head: raw depth in metres to Q-values.

    ``DepthDownsample`` to the CNN's 160 x 120 (the policy's pooling mode), the frozen CNN's
    feature layers (two-stage policies) and the Q-network, as one module; its Q-values are
    those the TorchRL pipeline gives its actor.

    Args:
        actor: The policy's actor (:func:`load`).
        config: Its config.
        cnn: The frozen CNN of a two-stage policy (default: loaded from
            ``config.env.cnn_weights``).

    Raises:
        ValueError: For a policy that reads more than one frame (frame stacking, the
            previous command): it needs its env's memory.
    """

    def __init__(
        self, actor: QValueActor, config: TrainConfig, cnn: FrozenCNNFeatures | None = None
    ) -> None:
        super().__init__()
        model = config.model
        if model.frame_stack > 1 or model.previous_action:
            raise ValueError(
                "This policy reads more than the current frame (model.frame_stack"
                f"={model.frame_stack}, model.previous_action="
                f"{model.previous_action}); drive it in its TorchRL env "
                "(qexplore.zoo.make_env), which keeps that memory."
            )
        self.downsample = DepthDownsample(CNN_INPUT, mode=config.env.downsample_mode)
        if model.kind == "two_stage" and cnn is None:
            cnn = FrozenCNNFeatures(config.env.cnn_weights)
            cnn.check_metadata(downsample_mode=config.env.downsample_mode)
        self.features = cnn.cnn.features if model.kind == "two_stage" and cnn else None
        self.qnetwork = actor.module[0].module
        self.eval().requires_grad_(False)

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        """Q-values (B, 3) of depth frames (B, 1, H, W) in metres, 0 for no reading."""
        small = self.downsample._apply_transform(depth)
        # A cell without a valid pixel pools to inf in torch, which DepthDownsample marks
        # invalid; ONNX Runtime's MaxPool starts from the lowest finite float instead, so
        # there it comes out as 3.4e38. No depth camera reads past MAX_METRIC_DEPTH: the
        # same cells are marked in both (a no-op in torch).
        small = torch.where(small > MAX_METRIC_DEPTH, self.downsample.invalid_value, small)
        return self.qnetwork(small if self.features is None else self.features(small))


def depth_policy(
    source: str | Path, folder: str | Path | None = None
) -> tuple[DepthPolicy, TrainConfig]:
    """The :class:`DepthPolicy` of a zoo policy (``zoo:NAME``), run folder or checkpoint.

    Raises:
        ValueError: As :func:`load` and :class:`DepthPolicy` do.
    """
    if is_zoo_name(source):
        actor, config = load(str(source), folder)
        return DepthPolicy(actor, config), config
    checkpoint, config, policy = resolve(source)
    _, env = make_driving_env(config, seed=0, max_steps=1)
    try:  # the pipeline's own CNN
        actor = load_source_actor(checkpoint, config, policy, env)
        cnn = next((t for t in env.transform if isinstance(t, FrozenCNNFeatures)), None)
        return DepthPolicy(actor, config, cnn), config
    finally:
        env.close()


class GymPolicy:
    """A zoo policy as ``policy(obs) -> action`` for the Gymnasium env's depth observation.

    Args:
        name: The policy (``procedural`` or ``zoo:procedural``), or a run folder or
            checkpoint of one's own.
        folder: The zoo folder.

    Attributes:
        config: The config the policy was trained with.
        env_kwargs: ``gym.make`` keywords for the camera it was trained with (its width and
            height; any other size is pooled to the CNN's input too).

    Examples:
        >>> import gymnasium as gym
        >>> import qexplore.zoo
        >>> policy = qexplore.zoo.GymPolicy("procedural")  # shipped with the package
        >>> policy.env_kwargs
        {'width': 160, 'height': 120}
        >>> env = gym.make("qexplore/Corridor-v0", **policy.env_kwargs)
        >>> obs, info = env.reset(seed=0)
        >>> policy.q_values(obs).shape  # left, straight, right
        (3,)
        >>> action = policy(obs)
        >>> action in (0, 1, 2)
        True
        >>> obs, reward, terminated, truncated, info = env.step(action)
        >>> env.close()
    """

    def __init__(self, name: str, folder: str | Path | None = None) -> None:
        run = Path(name).is_dir() or Path(name).suffix == ".pt"
        source = name if is_zoo_name(name) or run else PREFIX + name
        self.net, self.config = depth_policy(source, folder)
        self.env_kwargs = {"width": self.config.env.width, "height": self.config.env.height}

    def q_values(self, obs: Any) -> np.ndarray:
        """The Q-values (left, straight, right) of one observation ``(1, H, W)`` or a batch.

        ``obs`` is depth in metres, 0 for no reading; NaN and +-inf pixels read as no
        reading too, as in the TorchRL pipeline and the ONNX graph.

        Raises:
            ValueError: For integer depth, or depth beyond 100 m or below 0 (millimetres,
                say), naming the conversion (``qexplore.transforms.DepthToMetres``).
        """
        depth = torch.as_tensor(np.asarray(obs))
        check_metres(depth, "GymPolicy")
        depth = depth.to(torch.float32)
        single = depth.ndim == 3
        with torch.no_grad():
            q = self.net(depth[None] if single else depth)
        return (q[0] if single else q).numpy()

    def __call__(self, obs: Any) -> int | np.ndarray:
        """The greedy command of one observation (an int), or of a batch (an array)."""
        q = self.q_values(obs)
        return int(q.argmax()) if q.ndim == 1 else q.argmax(-1)
