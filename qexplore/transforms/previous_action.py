"""The command taken last as part of the observation: a one-step memory for a policy.

A policy that reads only its current view has to choose between two turns at a wall ahead
anew at every step; where both look alike it can flip between them until the wall is too
near (qexplore's procedural policies did so before most of their held-out collisions,
docs/beyond.md#what-we-learned). With the last command in its observation it can go on
with the turn it began. The robot knows what it was told to do, so this adds no sensor.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite, OneHot, TensorSpec
from torchrl.envs.transforms import Transform

from qexplore.models.qnet import PREVIOUS_ACTION_KEY

__all__ = ["PREVIOUS_ACTION_KEY", "PreviousAction"]


class PreviousAction(Transform):
    """Write the action of each step into the next observation (``previous_action``).

    After a reset it holds ``reset_action`` (straight: the robot was not turning). The entry
    is the class index (int64) whether the env's actions are indices (``Categorical``) or
    one-hot (``OneHot``). In a batched env only the envs that reset start again.

    Args:
        reset_action: The index held after a reset.
        action_key: The env's action entry.
        out_key: The observation entry written.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from qexplore.envs import CorridorEnv
        >>> env = TransformedEnv(CorridorEnv("circular", width=64, height=48), PreviousAction())
        >>> td = env.rand_step(env.reset())
        >>> bool(td["next", "previous_action"] == td["action"])
        True
    """

    def __init__(
        self, reset_action: int = 1, action_key: str = "action", out_key: str = PREVIOUS_ACTION_KEY
    ) -> None:
        super().__init__(in_keys=[], out_keys=[out_key])
        if reset_action < 0:
            raise ValueError(f"reset_action must be a command index >= 0, got {reset_action}.")
        self.reset_action = int(reset_action)
        self.action_key = action_key
        self.out_key = out_key

    def _action_spec(self) -> TensorSpec:
        if self.parent is None:
            raise RuntimeError(
                "PreviousAction reads the action spec of its env: use it in a TransformedEnv."
            )
        spec = self.parent.full_action_spec[self.action_key]
        if not isinstance(spec, (Categorical, OneHot)):
            raise ValueError(
                f"PreviousAction needs discrete actions (Categorical or OneHot); "
                f"the env's {self.action_key!r} is {type(spec).__name__}."
            )
        if self.reset_action >= spec.space.n:
            raise ValueError(
                f"reset_action {self.reset_action} is not one of the env's {spec.space.n} commands."
            )
        return spec

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        """Add ``out_key``: a ``Categorical`` over the env's commands, one per env."""
        spec = self._action_spec()
        shape = spec.shape[:-1] if isinstance(spec, OneHot) else spec.shape
        observation_spec[self.out_key] = Categorical(
            spec.space.n, shape=shape, dtype=torch.int64, device=spec.device
        )
        return observation_spec

    def _index(self, action: torch.Tensor) -> torch.Tensor:
        if isinstance(self._action_spec(), OneHot):
            return action.argmax(-1)
        return action.to(torch.int64)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set(self.out_key, self._index(tensordict.get(self.action_key)).clone())
        return next_tensordict

    def _reset(
        self, tensordict: TensorDictBase | None, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        # Every env of a batch gets the reset command here; after a partial reset TorchRL
        # keeps only the entries of the envs that did reset.
        tensordict_reset.set(
            self.out_key,
            torch.full(
                tensordict_reset.batch_size,
                self.reset_action,
                dtype=torch.int64,
                device=tensordict_reset.device,
            ),
        )
        return tensordict_reset

    def __repr__(self) -> str:
        return f"{type(self).__name__}(reset_action={self.reset_action}, out_key={self.out_key!r})"
