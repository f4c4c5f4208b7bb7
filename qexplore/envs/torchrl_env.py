"""TorchRL adapter of the corridor simulator."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from qexplore.envs.config import CorridorConfig, make_config
from qexplore.envs.core import CorridorSim, StepResult
from qexplore.envs.expert import Expert
from qexplore.envs.geometry import World
from qexplore.envs.procedural import ProceduralCorridors


class CorridorEnv(EnvBase):
    """A Turtlebot 2 with a Kinect exploring a corridor, as a TorchRL environment.

    ## Action Space
    ``Categorical(3)``, an int64 scalar: 0 = turn left, 1 = straight, 2 = turn right. Every
    command drives forward at ``linear_speed``; left/right add ``+/- angular_speed``.

    ## Observation Space
    ``depth`` (1, H, W) float32 metric z-depth in metres, 0.0 where out of the 0.5-4.0 m
    range; ``pose`` (3,) x, y, yaw; ``min_depth`` (1,) minimum rendered depth before range
    limits; ``termination_cause`` (1,) int64: 0 none, 1 depth threshold, 2 contact, 3 stuck.
    With ``expert_labels=True`` also ``expert_action``, an int64 scalar: the command the
    scripted `Expert` (which reads the exact walls) gives at
    this pose, a training signal that a policy must not read as an input.

    ## Rewards
    +1 per step that keeps moving; -50 on the terminating step (Table I of the paper).

    ## Episode End
    ``terminated`` when the minimum depth is below 0.6 m, on wall contact, or when the robot
    moved less than ``stuck_distance`` over ``stuck_window`` steps. ``truncated`` after
    ``max_episode_steps`` (default 1000).

    ## Version History
    - v0: initial version.

    Args:
        world: ``"straight"``, ``"circular"``, ``"pretrain"``, a ``.map`` path,
            ``"procedural:<seed>"`` or a [`World`][qexplore.envs.World].
        config: A [`CorridorConfig`][qexplore.envs.CorridorConfig]; defaults if ``None``.
        device: Device of the output tensors.
        seed: Optional seed of the env's generator (start-pose jitter, procedural networks).
        gui: Open the PyBullet GUI (needs a display).
        expert_labels: Add the expert's command (``expert_action``) to every observation.
        **overrides: Fields of [`CorridorConfig`][qexplore.envs.CorridorConfig] to override, e.g.
            ``width=160``.

    Raises:
        TypeError: If a keyword is not a field of [`CorridorConfig`][qexplore.envs.CorridorConfig].
        ValueError: If a value or the world is invalid.
        RuntimeError: If ``gui=True`` and there is no display.

    Examples:
        >>> from qexplore.envs import CorridorEnv
        >>> env = CorridorEnv("circular", width=160, height=120)
        >>> td = env.rollout(5, break_when_any_done=False)  # random commands may hit a wall
        >>> td["next", "depth"].shape
        torch.Size([5, 1, 120, 160])
        >>> env.close()
    """

    batch_locked = True

    def __init__(
        self,
        world: str | Path | World | ProceduralCorridors = "straight",
        *,
        config: CorridorConfig | None = None,
        device: torch.device | str = "cpu",
        seed: int | None = None,
        gui: bool = False,
        expert_labels: bool = False,
        **overrides: Any,
    ) -> None:
        super().__init__(device=device, batch_size=torch.Size([]))
        self.config = make_config(config, overrides)
        self.sim = CorridorSim(world, self.config, gui=gui)
        self.is_closed = False
        cfg, dev = self.config, self.device
        self.observation_spec = Composite(
            depth=Bounded(
                0.0,
                cfg.max_range,
                shape=(1, cfg.height, cfg.width),
                dtype=torch.float32,
                device=dev,
            ),
            pose=Unbounded(shape=(3,), dtype=torch.float32, device=dev),
            min_depth=Unbounded(shape=(1,), dtype=torch.float32, device=dev),
            termination_cause=Categorical(4, shape=(1,), dtype=torch.int64, device=dev),
            shape=(),
            device=dev,
        )
        self._expert: Expert | None = None
        self.expert_labels = expert_labels
        if expert_labels:
            self.observation_spec["expert_action"] = Categorical(
                3, shape=(), dtype=torch.int64, device=dev
            )
        self.action_spec = Categorical(3, shape=(), dtype=torch.int64, device=dev)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32, device=dev)
        flag = Categorical(2, shape=(1,), dtype=torch.bool, device=dev)
        self.full_done_spec = Composite(
            done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(), device=dev
        )
        if seed is not None:
            self.set_seed(seed)

    @property
    def world(self) -> World:
        """The world being simulated."""
        return self.sim.world

    def _output(self, result: StepResult, with_reward: bool) -> TensorDictBase:
        dev = self.device
        values = {
            "depth": torch.from_numpy(result.depth),
            "pose": torch.from_numpy(result.pose),
            "min_depth": torch.tensor([result.min_depth], dtype=torch.float32),
            "termination_cause": torch.tensor([result.cause], dtype=torch.int64),
            "terminated": torch.tensor([result.terminated]),
            "truncated": torch.tensor([result.truncated]),
            "done": torch.tensor([result.terminated or result.truncated]),
        }
        if self.expert_labels:
            values["expert_action"] = torch.tensor(self._expert_action(result.pose))
        if with_reward:
            values["reward"] = torch.tensor([result.reward], dtype=torch.float32)
        out = TensorDict(values, batch_size=(), device=None)
        return out if dev == torch.device("cpu") else out.to(dev)

    def _expert_action(self, pose: Any) -> int:
        # A procedural run loads a new network now and then: the expert reads the current one.
        if self._expert is None or self._expert.world is not self.sim.world:
            self._expert = Expert(self.sim)
        return self._expert.act(pose)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        return self._output(self.sim.reset(), with_reward=False)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        if action.numel() != 1:
            raise ValueError(
                f"CorridorEnv takes one categorical action (0, 1 or 2) per step, got a tensor "
                f"of shape {tuple(action.shape)}; one-hot actions are not supported."
            )
        return self._output(self.sim.step(int(action.item())), with_reward=True)

    def _set_seed(self, seed: int | None) -> None:
        self.sim.seed(seed)

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Release the PyBullet client. Safe to call more than once."""
        sim = getattr(self, "sim", None)
        if sim is not None:
            sim.close()
        if not self.is_closed:
            super().close(raise_if_closed=False)
