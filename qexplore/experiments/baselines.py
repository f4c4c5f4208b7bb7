"""The baselines of ``qexplore compare``, driven on the same episodes as the learned policies.

They are not trained (:data:`~qexplore.experiments.sources.BASELINES`):

- ``expert``: the scripted expert that reads the exact walls (:class:`~qexplore.envs.Expert`),
  a reference for what the worlds allow with three commands rather than a competitor;
- ``bc`` and ``bc-procedural``: the stage-1 CNN used as a policy, the argmax of its command
  head, i.e. behaviour cloning of the expert (the paper's first stage), with the shipped
  ``pretrain`` or ``procedural`` weights (the latter is the CNN under the procedural
  Q-learners);
- ``straight`` and ``random``: the straight command at every step, uniform random commands.

Each drives in the env a run of the ``paper`` preset drives in (160 x 120 depth, pooled with
``min``, its CNN's features), with the seed, world, start jitter and depth noise that compare
gives every policy: the same starts and the same noise as the learned policies beside it.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import NestedKey
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import QValueActor

from qexplore.config import TrainConfig, load_config
from qexplore.envs import ACTIONS
from qexplore.experiments.sources import baseline_name
from qexplore.pipeline import CorridorPipeline, make_driving_env
from qexplore.transforms import FrozenCNNFeatures

#: The shipped CNN weights each behaviour-cloning baseline reads.
BC_WEIGHTS = {"bc": "pretrain", "bc-procedural": "procedural"}


def baseline_config(name: str) -> TrainConfig:
    """The config whose env a baseline drives in: the ``paper`` preset's, with its CNN."""
    weights = BC_WEIGHTS.get(name, "pretrain")
    return load_config("paper", [f"env.cnn_weights={weights}"])[0]


class _Commands(nn.Module):
    """A command per observation: straight always, uniformly random, or the expert's label."""

    def __init__(self, name: str, seed: int) -> None:
        super().__init__()
        self.name = name
        self.generator = torch.Generator().manual_seed(seed)

    def forward(self, pose: torch.Tensor, expert: torch.Tensor | None = None) -> torch.Tensor:
        if expert is not None:  # the expert baseline: its label is the command
            return expert.clone()
        if self.name == "random":
            return torch.randint(len(ACTIONS), pose.shape[:-1], generator=self.generator)
        return torch.full(pose.shape[:-1], ACTIONS.index("straight"), dtype=torch.int64)


def baseline_actor(name: str, env: CorridorPipeline, seed: int = 0) -> TensorDictModule:
    """The actor of baseline ``name`` for observations of ``env`` (see the module docstring).

    Raises:
        ValueError: For an unknown baseline, or a behaviour-cloning baseline in an env
            without the frozen CNN.
    """
    name = baseline_name(name)
    if name in BC_WEIGHTS:
        cnn = next((t.cnn for t in env.transform if isinstance(t, FrozenCNNFeatures)), None)
        if cnn is None:
            raise ValueError(
                f"Baseline {name} reads the frozen CNN's features: drive it in "
                "an env with FrozenCNNFeatures (baseline_env builds one)."
            )
        head = nn.Sequential(nn.Flatten(-3), cnn.classifier)
        return QValueActor(head, in_keys=["features"], spec=env.action_spec).eval()
    in_keys: list[NestedKey] = ["pose", "expert_action"] if name == "expert" else ["pose"]
    return TensorDictModule(_Commands(name, seed), in_keys=in_keys, out_keys=["action"])


def baseline_env(
    name: str, seed: int, max_steps: int, **env_changes: Any
) -> tuple[CorridorPipeline, TensorDictModule]:
    """The env baseline ``name`` drives in, and its actor.

    ``env_changes``: as for [`make_driving_env()`][qexplore.pipeline.make_driving_env]
    (world, noise, start jitter).

    Raises:
        ValueError: For an unknown baseline or a bad env change.
    """
    name = baseline_name(name)
    _, env = make_driving_env(
        baseline_config(name), seed, max_steps, expert_labels=name == "expert", **env_changes
    )
    try:
        return env, baseline_actor(name, env, seed)
    except Exception:
        env.close()
        raise
