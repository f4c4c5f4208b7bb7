"""The Q-network actor of a run's model for the observations of its env, new or from weights."""

from __future__ import annotations

import math
from pathlib import Path

from torchrl.envs import TransformedEnv
from torchrl.modules import QValueActor

from qexplore.config import TrainConfig
from qexplore.models import make_depth_qvalue_actor, make_qvalue_actor
from qexplore.runs.weights import load_weights


def make_actor(config: TrainConfig, env: TransformedEnv, pretrained: bool = True) -> QValueActor:
    """The Q-network actor of ``model`` for the observations of ``env``.

    Args:
        config: The run's config (``model``, and ``env.cnn_weights`` for fine-tuning).
        env: An env built for the same model (its spec gives the observation's shape).
        pretrained: Start a ``fine_tune`` model from the pre-trained CNN (not needed when a
            checkpoint's weights are loaded next).
    """
    model = config.model
    shape = env.observation_spec[model.observation_key].shape
    if model.kind == "two_stage":
        return make_qvalue_actor(
            env.action_spec,
            model.hidden,
            in_features=math.prod(shape),
            dueling=model.dueling,
            previous_action=model.previous_action,
        )
    weights = (config.env.cnn_weights or True) if model.kind == "fine_tune" and pretrained else None
    return make_depth_qvalue_actor(
        env.action_spec,
        model.hidden,
        model.dueling,
        in_channels=shape[-3],
        pretrained=weights,
        previous_action=model.previous_action,
    )


def load_actor(checkpoint: Path, config: TrainConfig, env: TransformedEnv) -> QValueActor:
    """A Q-network actor with the weights of ``checkpoint``, for observations of ``env``.

    Raises:
        ValueError: If the file is truncated, corrupt, not a qexplore checkpoint, of another
            format version or of another architecture.
    """
    actor = make_actor(config, env, pretrained=False)
    weights = load_weights(checkpoint)
    try:
        actor.load_state_dict(weights)
    except RuntimeError as err:
        raise ValueError(
            f"The weights in {checkpoint} are of another architecture than "
            f"the run's model section {config.model}: {err}"
        ) from None
    return actor
