"""A zoo policy's weights: safetensors (no pickle, so loading runs no code), float16 on disk.

The Q-network of the paper's head holds about 4.9 M weights, 19.7 MB in float32; stored in
float16 it takes half, and drives as the float32 original does (``tests/zoo``: the same
commands on fixed test states and the same episodes). Loading gives float32 weights again.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torchrl.envs import TransformedEnv
from torchrl.modules import QValueActor

from qexplore._atomic import atomic_path
from qexplore.config import TrainConfig
from qexplore.pipeline import load_actor, make_actor
from qexplore.zoo.catalog import ZooPolicy

#: What the weights are stored in; floating-point tensors are cast to it.
STORED_DTYPE = torch.float16
_MISSING = (
    "Zoo policies are stored with safetensors, which is not installed: pip install safetensors"
)


def save_policy_weights(path: Path, weights: dict[str, torch.Tensor]) -> Path:
    """Write a state dict as safetensors, floating-point tensors in :data:`STORED_DTYPE`."""
    try:
        from safetensors.torch import save_file
    except ImportError:
        raise ImportError(_MISSING) from None
    stored = {
        key: (value.to(STORED_DTYPE) if value.is_floating_point() else value)
        .detach()
        .cpu()
        .contiguous()
        for key, value in weights.items()
    }
    with atomic_path(path) as partial:
        save_file(
            stored,
            str(partial),
            metadata={"format": "qexplore.zoo-weights", "dtype": str(STORED_DTYPE)},
        )
    return path


def load_policy_weights(path: Path) -> dict[str, torch.Tensor]:
    """The state dict of :func:`save_policy_weights`, floating-point tensors as float32.

    Raises:
        ValueError: If the file is not a safetensors file.
    """
    try:
        from safetensors import SafetensorError
        from safetensors.torch import load_file
    except ImportError:
        raise ImportError(_MISSING) from None
    try:
        weights = load_file(str(path))
    except (SafetensorError, OSError) as err:
        raise ValueError(
            f"{path} is not a readable safetensors file ({err}); reinstall "
            "qexplore, or pack the policy again."
        ) from None
    return {
        key: value.float() if value.is_floating_point() else value for key, value in weights.items()
    }


def load_source_actor(
    checkpoint: Path, config: TrainConfig, policy: ZooPolicy | None, env: TransformedEnv
) -> QValueActor:
    """The actor of a zoo policy, or else of a run's checkpoint, for observations of ``env``.

    ``checkpoint``, ``config`` and ``policy`` are what
    [`resolve()`][qexplore.zoo.catalog.resolve] found.

    Raises:
        ValueError: For damaged weights or weights of another architecture.
    """
    if policy is not None:
        return load_zoo_actor(policy, config, env)
    return load_actor(checkpoint, config, env)


def load_zoo_actor(policy: ZooPolicy, config: TrainConfig, env: TransformedEnv) -> QValueActor:
    """The zoo policy's actor (float32, in eval mode), for observations of ``env``.

    Raises:
        ValueError: If the weights file does not match its SHA-256, cannot be read or is of
            another architecture than ``config``'s model.
    """
    policy.check_digest()
    actor = make_actor(config, env, pretrained=False)
    try:
        actor.load_state_dict(load_policy_weights(policy.weights))
    except RuntimeError as err:
        raise ValueError(
            f"The weights in {policy.weights} are of another architecture than "
            f"the model section of {policy.meta_path.name}: {err}"
        ) from None
    return actor.eval()
