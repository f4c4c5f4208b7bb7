"""The ``collector``, ``exploration`` and ``ray`` sections: how a run gathers its data."""

from __future__ import annotations

from dataclasses import dataclass

from qexplore.config.value_checks import expect

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class CollectorSection:
    """Data collection (Algorithm 1: one env step and one gradient step per iteration).

    Attributes:
        iterations: Training iterations.
        frames_per_iteration: Env steps collected per iteration.
        updates_per_iteration: Gradient steps per iteration.
        init_random_frames: Frames of uniformly random commands before learning starts.
        num_envs: Corridors stepped together in worker processes (``local`` backend); an
            iteration collects ``frames_per_iteration`` steps of each. The frozen CNN runs
            once per step on all of them, in the main process.
        backend: ``local`` (this machine, ``num_envs`` workers) or ``ray`` (TorchRL's
            ``RayCollector``: ``num_workers`` Ray actors, each with its own corridor and CNN).
        num_workers: Ray collector actors (``backend=ray``); each collects
            ``frames_per_iteration`` steps per iteration.
    """

    iterations: int = 15000
    frames_per_iteration: int = 1
    updates_per_iteration: int = 1
    init_random_frames: int = 0
    num_envs: int = 1
    backend: str = "local"
    num_workers: int = 2

    def __post_init__(self) -> None:
        for name in (
            "iterations",
            "frames_per_iteration",
            "updates_per_iteration",
            "num_envs",
            "num_workers",
        ):
            expect(
                getattr(self, name) >= 1, f"collector.{name}", getattr(self, name), "must be >= 1"
            )
        expect(
            self.init_random_frames >= 0,
            "collector.init_random_frames",
            self.init_random_frames,
            "must be >= 0",
        )
        expect(
            self.backend in BACKENDS, "collector.backend", self.backend, f"one of {list(BACKENDS)}"
        )
        expect(
            self.backend == "local" or self.num_envs == 1,
            "collector.num_envs",
            self.num_envs,
            "must be 1 with collector.backend=ray (set collector.num_workers)",
        )

    @property
    def envs_per_iteration(self) -> int:
        """How many corridors each iteration steps (``num_envs`` or ``num_workers``)."""
        return self.num_workers if self.backend == "ray" else self.num_envs


@dataclass(frozen=True)
class ExplorationSection:
    """Epsilon-greedy exploration, annealed linearly ("randomness less and less").

    Attributes:
        eps_init: Initial probability of a random command.
        eps_end: Final probability of a random command.
        annealing_iterations: Iterations over which epsilon goes from eps_init to eps_end.
    """

    eps_init: float = 1.0
    eps_end: float = 0.1
    annealing_iterations: int = 10000

    def __post_init__(self) -> None:
        for name in ("eps_init", "eps_end"):
            expect(
                0 <= getattr(self, name) <= 1,
                f"exploration.{name}",
                getattr(self, name),
                "a probability in [0, 1]",
            )
        expect(
            self.eps_end <= self.eps_init,
            "exploration.eps_end",
            self.eps_end,
            f"must not exceed exploration.eps_init ({self.eps_init})",
        )
        expect(
            self.annealing_iterations >= 1,
            "exploration.annealing_iterations",
            self.annealing_iterations,
            "must be >= 1",
        )


@dataclass(frozen=True)
class RaySection:
    """The Ray cluster used by ``collector.backend=ray``.

    Attributes:
        address: ``local`` (start a Ray instance on this machine for the run), ``auto`` (join
            the cluster started with ``ray start --head``) or a ``ray://host:port`` address.
        cpus_per_worker: CPUs Ray reserves for each collector actor.
        memory_per_worker_mb: Memory Ray reserves for each collector actor.
        weight_update_interval: Iterations between sending the Q-network's weights to the
            actors (about 20 MB each time); they act with weights at most this old.
    """

    address: str = "local"
    cpus_per_worker: float = 1.0
    memory_per_worker_mb: int = 1500
    weight_update_interval: int = 10

    def __post_init__(self) -> None:
        expect(
            self.address in ("local", "auto")
            or self.address.startswith("ray://")
            or ":" in self.address,
            "ray.address",
            self.address,
            "'local', 'auto', 'ray://host:port' or 'host:port'",
        )
        expect(self.cpus_per_worker > 0, "ray.cpus_per_worker", self.cpus_per_worker, "must be > 0")
        expect(
            self.weight_update_interval >= 1,
            "ray.weight_update_interval",
            self.weight_update_interval,
            "must be >= 1",
        )
        expect(
            self.memory_per_worker_mb >= 100,
            "ray.memory_per_worker_mb",
            self.memory_per_worker_mb,
            "must be >= 100",
        )
