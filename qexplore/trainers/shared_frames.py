"""Replay memory that stores each observation once.

A transition's next observation is the following transition's observation, so storing both
(as ``TensorDictReplayBuffer`` does by default) keeps every 64 x 15 x 20 feature map twice.
:class:`SharedFrames` is a replay-buffer transform that keeps the feature maps in one ring of
frames, in half precision, and puts two frame numbers in each transition instead; sampling
gathers them back as float32 ``features`` and ``("next", "features")``.

Frames are written per stream (one stream per env worker): the first observation of an
episode, then each next observation. A terminated transition's next observation is never
written: its target is the reward alone (Algorithm 1), so its ``("next", "features")`` is
filled with its own observation, which the loss multiplies by zero. Truncated transitions
keep their real next observation, which bootstraps.

The ring holds every frame a transition in the buffer can point to: at most one new frame per
stored transition, plus one per truncated episode and per stream (see :func:`ring_size`). A
sampled frame that was overwritten all the same raises an error rather than train on it.

The next frame number is stored under ``"next"``, so TorchRL's ``MultiStepTransform`` placed
after it (n-step returns) moves it to the observation n steps later like any next entry;
:class:`FlattenSteps` then makes the ``[streams, steps]`` batch one row per transition.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from tensordict import NestedKey, TensorDictBase
from torchrl.envs import Transform

OBS_FRAME, NEXT_FRAME = "obs_frame", "next_frame"


def ring_size(
    transitions: int, streams: int, frames_per_stream: int, max_episode_steps: int, delay: int = 0
) -> int:
    """Frames the ring needs so that no stored transition loses its frames.

    Args:
        transitions: Replay buffer capacity.
        streams: Env workers whose steps arrive together.
        frames_per_stream: Steps of each stream per extend.
        max_episode_steps: The only truncation: episodes longer than this are cut.
        delay: Steps per stream a later transform holds back (n-step returns: n).
    """
    truncations = math.ceil((transitions + delay * streams) / max_episode_steps) + streams
    # + the frames of one extend that precede the oldest stored transition, + episode starts.
    return transitions + truncations + streams * (2 * frames_per_stream + 1) + 2 * delay * streams


class SharedFrames(Transform):
    """Replay-buffer transform: observations stored once, in a ring of ``dtype`` frames.

    Extend with collector batches as they come, shaped ``[streams, steps]`` (or ``[steps]``
    for one env); it returns ``[streams, steps]`` (follow it with :class:`FlattenSteps`).
    Its state (ring, counters) is part of the
    buffer's ``state_dict`` and of ``dumps``, so an exact resume keeps it.

    Args:
        capacity: Frames in the ring (:func:`ring_size`).
        frame_shape: Shape of one observation.
        streams: Env workers per batch.
        key: Observation key (also read and written under ``"next"``).
        dtype: Storage dtype of the frames.
    """

    def __init__(
        self,
        capacity: int,
        frame_shape: Sequence[int],
        streams: int = 1,
        key: NestedKey = "features",
        dtype: torch.dtype = torch.float16,
    ) -> None:
        super().__init__(in_keys=[], out_keys=[])
        self.key, self.capacity = key, capacity
        self.register_buffer("frames", torch.zeros(capacity, *frame_shape, dtype=dtype))
        # Which frame number each slot holds (-1: none yet), to catch an overwritten frame.
        self.register_buffer("slot_frame", torch.full((capacity,), -1, dtype=torch.int64))
        self.register_buffer("written", torch.zeros((), dtype=torch.int64))
        self.register_buffer("last_next", torch.zeros(streams, dtype=torch.int64))
        self.register_buffer("starts_episode", torch.ones(streams, dtype=torch.bool))

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        """On extend: write the batch's new frames; return it with frame numbers instead."""
        data = tensordict if tensordict.ndim == 2 else tensordict.unsqueeze(0)
        streams, steps = data.shape
        if streams != self.last_next.shape[0]:
            raise ValueError(
                f"SharedFrames was made for {self.last_next.shape[0]} stream(s), "
                f"got a batch of shape {tuple(tensordict.shape)}."
            )
        observations, next_observations = data.get(self.key), data.get(("next", self.key))
        terminated = data.get(("next", "terminated")).reshape(streams, steps).tolist()
        done = data.get(("next", "done")).reshape(streams, steps).tolist()
        # The bookkeeping is a few Python ints per transition, and the new frames go into the
        # ring in one write: per-transition tensor ops cost more than the copy (one env step
        # per iteration extends with a single transition).
        last_next, starts = self.last_next.tolist(), self.starts_episode.tolist()
        first = written = int(self.written)
        sources: list[torch.Tensor] = []
        obs_numbers = [[0] * steps for _ in range(streams)]
        next_numbers = [[0] * steps for _ in range(streams)]
        for step in range(steps):  # in time order: a frame is written before reuse
            for s in range(streams):
                obs_numbers[s][step] = last_next[s]
                if starts[s]:
                    obs_numbers[s][step] = written
                    written += 1
                    sources.append(observations[s, step])
            for s in range(streams):
                # A terminated transition's next frame is never read (the loss multiplies it
                # by zero): it points at its own observation.
                next_numbers[s][step] = obs_numbers[s][step]
                if not terminated[s][step]:
                    next_numbers[s][step] = written
                    written += 1
                    sources.append(next_observations[s, step])
                last_next[s], starts[s] = next_numbers[s][step], done[s][step]
        if sources:
            numbers = torch.arange(first, written)
            slots = numbers % self.capacity
            self.frames.index_copy_(0, slots, torch.stack(sources).to(self.frames.dtype))
            self.slot_frame[slots] = numbers
        self.written.fill_(written)
        self.last_next.copy_(torch.tensor(last_next))
        self.starts_episode.copy_(torch.tensor(starts))
        out = data.exclude(self.key, ("next", self.key))
        out.set(OBS_FRAME, torch.tensor(obs_numbers))
        out.set(("next", NEXT_FRAME), torch.tensor(next_numbers))
        return out

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """On sample: gather the sampled transitions' frames back as float32 features."""
        numbers = torch.cat([tensordict.get(OBS_FRAME), tensordict.get(("next", NEXT_FRAME))])
        slots = numbers % self.capacity
        if not torch.equal(self.slot_frame[slots], numbers):
            raise RuntimeError(
                "A sampled transition's frame was overwritten in the ring; "
                "ring_size() was too small for this data (a bug: please "
                "report it with the config)."
            )
        # index_select gathers 2.5x faster than advanced indexing (2 x batch frames a sample).
        obs, nxt = self.frames.index_select(0, slots).float().chunk(2)
        out = tensordict.exclude(OBS_FRAME, ("next", NEXT_FRAME))
        out.set(self.key, obs)
        out.set(("next", self.key), nxt)
        return out

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(capacity={self.capacity}, "
            f"frame_shape={tuple(self.frames.shape[1:])}, dtype={self.frames.dtype})"
        )


class KeepKeys(Transform):
    """Replay-buffer transform: on extend, keep only the entries the loss reads.

    A collector batch carries 19 entries per transition (poses, depth margins, the
    policy's Q-values, trajectory ids, ...); each stored entry costs a write on extend and a
    gather on sample, which one env step and one gradient step per iteration pay every
    iteration. Keys absent from a batch are skipped.

    Args:
        keys: The entries to store.
    """

    def __init__(self, keys: Sequence[NestedKey]) -> None:
        super().__init__(in_keys=[], out_keys=[])
        self.keys = list(keys)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.select(*self.keys, strict=False)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Sampled transitions hold the kept entries already."""
        return tensordict


class FlattenSteps(Transform):
    """Replay-buffer transform: ``[streams, steps]`` batches become one row per transition.

    ``None``, what ``MultiStepTransform`` returns while it fills up, passes through.
    """

    def __init__(self) -> None:
        super().__init__(in_keys=[], out_keys=[])

    def _inv_call(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        return None if tensordict is None else tensordict.reshape(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Sampled transitions are rows already."""
        return tensordict
