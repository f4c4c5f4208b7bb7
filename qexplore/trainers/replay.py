"""The replay memory of a run: TorchRL's ``TensorDictReplayBuffer`` and its transforms.

Built from the config: feature maps (or depth images) kept once in half precision
(:class:`~qexplore.trainers.shared_frames.SharedFrames`), n-step returns with TorchRL's
``MultiStepTransform`` (``loss.n_steps``), and prioritized replay with TorchRL's
``PrioritizedSampler`` (``buffer.prioritized``), whose compiled extension is checked before
any work starts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, PrioritizedSampler, TensorDictReplayBuffer
from torchrl.envs import Compose, Transform
from torchrl.envs.transforms import MultiStepTransform

from qexplore.config import TrainConfig
from qexplore.trainers.losses import EXPERT_KEY
from qexplore.trainers.shared_frames import FlattenSteps, KeepKeys, SharedFrames, ring_size
from qexplore.transforms import PREVIOUS_ACTION_KEY


class ResumableMultiStep(MultiStepTransform):
    """TorchRL's ``MultiStepTransform``, with two changes for this task.

    - TorchRL leaves each transition's one-step done flags, so a transition whose n-step
      window reaches a collision would bootstrap from the collision's observation. Here the
      flags are those of the window's last step: a window that ends in a collision is
      ``terminated`` and its target is the discounted rewards alone (Algorithm 1's rule for
      collisions, n steps long); a window cut by the time limit still bootstraps.
    - The steps held back for the next extend (the last ``n_steps`` of each stream, a plain
      attribute in TorchRL) are part of the module's ``state_dict``, so a resume point
      keeps them.
    """

    def _append_tensordict(self, data: TensorDictBase) -> TensorDictBase:
        self._window = super()._append_tensordict(data)  # the steps returns are computed on
        return self._window

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase | None:
        out = super()._inv_call(tensordict)
        if out is None:
            return None
        time_dim = out.ndim - 1
        last = (torch.arange(out.shape[-1]) + out.get("steps_to_next_obs") - 1).unsqueeze(-1)
        for key in self.done_keys:
            flags = self._window.get(("next", key))
            out.set(
                ("next", key),
                flags.gather(time_dim, last.expand(*last.shape[:-1], flags.shape[-1])),
            )
        return out

    def get_extra_state(self) -> dict[str, Any]:
        """The held-back steps, as plain tensors."""
        held = self._buffer
        return {} if held is None else {"data": held.to_dict(), "shape": list(held.shape)}

    def set_extra_state(self, state: dict[str, Any]) -> None:
        """Put back the steps :meth:`get_extra_state` saved."""
        self._buffer = TensorDict(state["data"], batch_size=state["shape"]) if state else None


def check_prioritized(config: TrainConfig) -> None:
    """Refuse ``buffer.prioritized`` before any work when TorchRL's extension does not load.

    Raises:
        ValueError: Naming the torch build and what enables the sampler.
    """
    if not config.buffer.prioritized:
        return
    try:
        PrioritizedSampler(2, config.buffer.alpha, config.buffer.beta)
    except Exception as err:  # ImportError or RuntimeError, depending on the build
        import torch

        raise ValueError(
            f"buffer.prioritized=true needs TorchRL's compiled extension (segment trees), "
            f"which does not load with torch {torch.__version__}: {err}. Install torch>=2.14 "
            "(pip install 'torch>=2.14'), or train with buffer.prioritized=false."
        ) from None


def make_replay_buffer(config: TrainConfig, frame_shape: Sequence[int]) -> TensorDictReplayBuffer:
    """The replay memory: transitions in a ``LazyTensorStorage``, observations stored once.

    Only what the loss reads is stored (observation, action, and the next observation,
    reward and done flags: :class:`~qexplore.trainers.shared_frames.KeepKeys`). Each observation (a
    64 x 15 x 20 feature map, or a depth image for end-to-end models) is kept once, in half
    precision, in the ring of :class:`~qexplore.trainers.shared_frames.SharedFrames` (the paper
    preset's 5000 transitions: about 192 MB instead of 768 MB for float32 observations and
    next observations); sampled batches have float32 observations and next observations as
    usual. Extend it with collector batches as they come (``[envs, steps]``). With
    ``loss.n_steps > 1`` the sampled transitions carry n-step discounted rewards, the
    observation n steps later and ``steps_to_next_obs``, which ``DQNLoss``'s TD(0) estimator
    uses as the discount's power. With ``buffer.prioritized``, sampled batches carry
    ``priority_weight``; update the priorities from the loss's ``td_error`` with
    ``update_tensordict_priority``.
    """
    c = config.collector
    n_steps, key = config.loss.n_steps, config.model.observation_key
    frames = SharedFrames(
        ring_size(
            config.buffer.size,
            c.envs_per_iteration,
            c.frames_per_iteration,
            config.env.max_episode_steps,
            delay=n_steps - 1,
        ),
        frame_shape,
        streams=c.envs_per_iteration,
        key=key,
    )
    # A replay-buffer transform runs inv() on extend (last to first) and forward() on sample;
    # KeepKeys, last, drops the entries nothing reads before any other transform sees them.
    steps: list[Transform] = [FlattenSteps()]
    if n_steps > 1:
        steps.append(ResumableMultiStep(n_steps, config.loss.gamma))
    # The expert's command, where the env labels states (loss.expert_margin_weight), and the
    # command before, where the Q-network reads it (model.previous_action).
    steps += [
        frames,
        KeepKeys(
            [
                key,
                "action",
                EXPERT_KEY,
                PREVIOUS_ACTION_KEY,
                *(
                    ("next", name)
                    for name in (
                        key,
                        PREVIOUS_ACTION_KEY,
                        "reward",
                        "done",
                        "terminated",
                        "truncated",
                    )
                ),
            ]
        ),
    ]
    sampler = (
        PrioritizedSampler(config.buffer.size, config.buffer.alpha, config.buffer.beta)
        if config.buffer.prioritized
        else None
    )
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(config.buffer.size),
        sampler=sampler,
        priority_key="td_error",
        batch_size=config.buffer.batch_size,
        transform=Compose(*steps),
    )
