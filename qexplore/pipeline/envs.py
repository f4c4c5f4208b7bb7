"""The corridor with its perception pipeline, in one process or in N, as policies drive it.

``make_env`` is one ``CorridorEnv`` with ``DepthDownsample``, optional ``DepthNoise``,
the frozen CNN (two-stage models only: end-to-end ones read the depth) and, for frame
stacking, TorchRL's ``CatFrames``. ``make_training_env(..., num_envs=N)`` with N > 1 runs
N corridor workers in a ``ParallelEnv`` (each with its own PyBullet client, downsampling
and noise in the worker) and the frozen CNN once per step in the main process, on the
stacked depth of all workers: one batched forward pass instead of N, and one copy of the
weights.

Both are :class:`CorridorPipeline` envs, which can save and restore where their simulators
are (for exact resume, :mod:`qexplore.trainers.resume`), across processes too.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import torch
from torchrl.envs import (
    CatFrames,
    Compose,
    ExcludeTransform,
    ParallelEnv,
    Transform,
    TransformedEnv,
)

from qexplore.config import EnvSection, ModelSection, TrainConfig
from qexplore.envs import CorridorEnv
from qexplore.models.cnn import CLASSES
from qexplore.pipeline.workers import CorridorWorkers
from qexplore.transforms import DepthDownsample, DepthNoise, FrozenCNNFeatures, PreviousAction

CNN_INPUT = (120, 160)


class CorridorPipeline(TransformedEnv):
    """A ``TransformedEnv`` over a ``CorridorEnv`` or a ``ParallelEnv`` of them.

    It adds :meth:`sim_state` and :meth:`load_sim_state`: PyBullet cannot serialise its
    solver, so the state is each simulator's episode snapshot (start pose and commands,
    replayed on load, see :meth:`qexplore.envs.core.CorridorSim.snapshot`) and the state of
    each depth-noise generator. For a ``ParallelEnv`` the calls go to each worker. Frame
    stacks (``CatFrames``, in this process) are saved with the first simulator's state.
    """

    def _workers(self) -> ParallelEnv | None:
        return self.base_env if isinstance(self.base_env, ParallelEnv) else None

    def sim_state(self) -> list[dict[str, Any]]:
        """One state per simulator (one for a single env, one per worker)."""
        workers = self._workers()
        if workers is not None:
            # Indexing a ParallelEnv gives a view that talks to that worker alone.
            states = [workers[i].sim_state()[0][0] for i in range(workers.num_workers)]
        else:
            states = [
                {
                    "sim": self.base_env.sim.snapshot(),
                    "noise": [t.generator.get_state() for t in self._noise_transforms()],
                    "noise_active": [t.active for t in self._noise_transforms()],
                }
            ]
        states[0]["stacks"] = [buffer.clone() for buffer in self._stack_buffers()]
        return states

    def load_sim_state(self, states: list[dict[str, Any]]) -> None:
        """Put each simulator (and noise generator) back where :meth:`sim_state` found it.

        Raises:
            ValueError: If the number of states is not the number of simulators.
        """
        workers = self._workers()
        count = workers.num_workers if workers is not None else 1
        if len(states) != count:
            raise ValueError(
                f"The saved state has {len(states)} simulators but this env has "
                f"{count}; resume with the collector.num_envs it was saved with."
            )
        for buffer, saved in zip(self._stack_buffers(), states[0].get("stacks", []), strict=False):
            buffer.copy_(saved)
        if workers is not None:
            workers._pending_reset = None  # the simulators are no longer where it left them
            for i, state in enumerate(states):
                workers[i].load_sim_state([state])
            return
        self.base_env.sim.restore(states[0]["sim"])
        noises = self._noise_transforms()
        for noise, saved, active in zip(
            noises, states[0]["noise"], states[0]["noise_active"], strict=True
        ):
            noise.generator.set_state(saved)
            noise.active = active

    def _noise_transforms(self) -> list[DepthNoise]:
        return [t for t in self.transform if isinstance(t, DepthNoise)]

    def _stack_buffers(self) -> list[torch.Tensor]:
        """The frames each ``CatFrames`` holds (filled once the env has been reset)."""
        return [
            buffer
            for t in self.transform
            if isinstance(t, CatFrames)
            for buffer in t.buffers(recurse=False)
            if not isinstance(buffer, torch.nn.parameter.UninitializedBuffer)
        ]


def _corridor(
    env: EnvSection,
    seed: int,
    max_episode_steps: int | None,
    test_networks: int,
    expert_labels: bool = False,
    **settings: Any,
) -> CorridorEnv:
    """The section's simulator; ``settings`` replace some of its :class:`CorridorConfig`."""
    if max_episode_steps is not None:
        settings["max_episode_steps"] = max_episode_steps
    return CorridorEnv(
        env.world_source(test_networks),
        config=env.simulator,
        seed=seed,
        expert_labels=expert_labels,
        **settings,
    )


def _depth_steps(env: EnvSection, seed: int, noisy: bool = False) -> list[Transform]:
    """Downsampling, then ``DepthNoise`` with ``env.noise`` (in every episode with ``noisy``)."""
    steps: list[Transform] = [DepthDownsample(CNN_INPUT, mode=env.downsample_mode)]
    if env.noise or noisy:
        steps.append(
            DepthNoise(seed=seed, episode_probability=1.0 if noisy else env.noise_probability)
        )
    return steps


def _observation_steps(
    env: EnvSection, model: ModelSection, keep_depth: bool, device: torch.device | str
) -> list[Transform]:
    """After the depth steps: the frozen CNN (two-stage), frame stacking, the last command."""
    steps: list[Transform] = []
    if model.kind == "two_stage":
        cnn = FrozenCNNFeatures(env.cnn_weights)
        cnn.check_metadata(downsample_mode=env.downsample_mode)
        cnn.cnn.to(device)  # the network only: the env and its specs stay on the CPU
        # Without the depth the replay buffer stores features only.
        steps += [cnn] if keep_depth else [cnn, ExcludeTransform("depth")]
    if model.frame_stack > 1:
        steps.append(CatFrames(model.frame_stack, dim=-3, in_keys=[model.observation_key]))
    if model.previous_action:
        steps.append(PreviousAction(reset_action=CLASSES.index("straight")))
    return steps


def make_worker_env(env: EnvSection, seed: int, expert_labels: bool = False) -> CorridorPipeline:
    """One parallel worker: corridor, downsampling and noise, no CNN (the main process runs it).

    Module-level so that ``ParallelEnv`` can send it to a spawned process with
    ``functools.partial``; the PyBullet client is built inside the worker.
    """
    return CorridorPipeline(
        _corridor(env, seed, None, 0, expert_labels), Compose(*_depth_steps(env, seed))
    )


def make_env(
    env: EnvSection,
    seed: int,
    max_episode_steps: int | None = None,
    keep_depth: bool = False,
    device: torch.device | str = "cpu",
    model: ModelSection | None = None,
    test_networks: int = 0,
    expert_labels: bool = False,
    noisy: bool = False,
    **settings: Any,
) -> CorridorPipeline:
    """The corridor env with the perception pipeline; raw depth is dropped after the CNN.

    Args:
        env: The env section of the config.
        seed: Seed of the start jitter and of the depth noise.
        max_episode_steps: Overrides ``env.max_episode_steps`` (test episodes use the cap).
        keep_depth: Keep the downsampled depth in the output (for videos).
        device: Where the CNN runs (the simulator always runs on the CPU).
        model: The model section: what the Q-network reads (default: the paper's).
        test_networks: For a run's evaluation rounds: with ``env.world=procedural`` they cycle
            through this many validation networks (never trained on, never held out).
        expert_labels: Add the scripted expert's command to each observation
            (``expert_action``, for ``loss.expert_margin_weight``).
        noisy: Noisy depth in every episode, whatever ``env.noise`` says.
        **settings: :class:`~qexplore.envs.CorridorConfig` fields that replace the section's
            (an evaluation round's start jitter).
    """
    steps = _observation_steps(env, model or ModelSection(), keep_depth, device)
    corridor = _corridor(env, seed, max_episode_steps, test_networks, expert_labels, **settings)
    return CorridorPipeline(corridor, Compose(*_depth_steps(env, seed, noisy), *steps))


def make_training_env(
    env: EnvSection,
    seed: int,
    num_envs: int = 1,
    device: torch.device | str = "cpu",
    in_workers: bool | None = None,
    model: ModelSection | None = None,
    expert_labels: bool = False,
) -> CorridorPipeline:
    """``num_envs`` corridors stepped together, features computed once per step for all.

    Worker ``i`` is seeded with ``seed + i``, so a seed gives the same data for a given
    ``num_envs``.

    Args:
        env: The env section of the config.
        seed: Seed of the first corridor.
        num_envs: Corridors stepped together.
        device: Where the CNN runs.
        in_workers: Run the corridors in worker processes; by default only when
            ``num_envs > 1`` (one corridor runs in this process, as :func:`make_env`).
        model: The model section (default: the paper's).
        expert_labels: Add the scripted expert's command to each observation.

    Raises:
        ValueError: If ``num_envs < 1``.
    """
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}.")
    if not (num_envs > 1 if in_workers is None else in_workers):
        return make_env(env, seed, device=device, model=model, expert_labels=expert_labels)
    workers = CorridorWorkers(
        num_envs,
        [functools.partial(make_worker_env, env, seed + i, expert_labels) for i in range(num_envs)],
        metadata_from_workers=True,
    )  # no extra PyBullet client in the parent
    steps = _observation_steps(env, model or ModelSection(), False, device)
    return CorridorPipeline(workers, Compose(*steps))


def make_driving_env(
    config: TrainConfig,
    seed: int,
    max_steps: int,
    keep_depth: bool = False,
    expert_labels: bool = False,
    **env_changes: Any,
) -> tuple[EnvSection, CorridorPipeline]:
    """The env a trained policy of ``config`` drives in, and the env section it was built from.

    ``evaluate``, ``play``, ``compare`` and the zoo drive policies in it; ``expert_labels``
    adds the scripted expert's command (``compare``'s expert baseline drives by it).

    ``env_changes`` replace fields of the run's env section; ``None`` values keep the run's.
    ``noise=True`` means noisy depth in every episode, whatever share of episodes the run
    trained with (``env.noise_probability``), unless ``noise_probability`` is given too.
    """
    changes = {key: value for key, value in env_changes.items() if value is not None}
    if changes.get("noise"):
        changes.setdefault("noise_probability", 1.0)
    env_section = dataclasses.replace(config.env, **changes)
    return env_section, make_env(
        env_section,
        seed,
        max_episode_steps=max_steps,
        keep_depth=keep_depth,
        model=config.model,
        expert_labels=expert_labels,
    )
