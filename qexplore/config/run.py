"""A whole run's config (`TrainConfig`): its sections, and the checks across them."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any

from qexplore.config.collection import CollectorSection, ExplorationSection, RaySection
from qexplore.config.env import EnvSection
from qexplore.config.evaluation import EvalSection
from qexplore.config.learning import BufferSection, LossSection, OptimSection
from qexplore.config.logger import LoggerSection
from qexplore.config.model import ModelSection
from qexplore.config.value_checks import expect
from qexplore.envs.procedural import HELDOUT_SEED_START, is_test_network


@dataclass(frozen=True)
class TrainConfig:
    """A whole Q-learning run. Defaults are the paper's Table II.

    Each section checks its own values when it is built, and this class the values that
    depend on several sections. [`load_config()`][qexplore.config.load_config] builds
    one from a preset and overrides; ``config.yaml`` in a run folder is
    [`to_dict()`][qexplore.config.TrainConfig.to_dict] written as YAML.

    Attributes:
        seed: Seed of the networks, exploration, sampling and the envs.
        device: Where the Q-network, the frozen CNN and the loss run: ``"cpu"``, ``"cuda"``
            or ``"cuda:N"``. The simulators and the replay buffer stay on the CPU.
        env: The corridor and its perception pipeline
            ([`EnvSection`][qexplore.config.EnvSection]).
        model: The Q-network ([`ModelSection`][qexplore.config.ModelSection]).
        collector: Data collection
            ([`CollectorSection`][qexplore.config.CollectorSection]).
        exploration: Epsilon-greedy exploration
            ([`ExplorationSection`][qexplore.config.ExplorationSection]).
        buffer: Experience replay ([`BufferSection`][qexplore.config.BufferSection]).
        optim: Optimizer and schedule ([`OptimSection`][qexplore.config.OptimSection]).
        loss: The DQN loss ([`LossSection`][qexplore.config.LossSection]).
        eval: Checkpoints and evaluation rounds ([`EvalSection`][qexplore.config.EvalSection]).
        logger: Run folders and loggers ([`LoggerSection`][qexplore.config.LoggerSection]).
        ray: The Ray cluster of ``collector.backend=ray``
            ([`RaySection`][qexplore.config.RaySection]).

    Raises:
        ValueError: ``Invalid config value key=value: what is allowed.``, for a value out of
            range or values that contradict each other (e.g. training on held-out networks).

    Examples:
        >>> from qexplore.config import TrainConfig, OptimSection
        >>> config = TrainConfig(seed=1, optim=OptimSection(lr=1e-4))
        >>> config.to_dict()["optim"]["lr"], config.loss.gamma
        (0.0001, 0.85)
        >>> TrainConfig(device="gpu")
        Traceback (most recent call last):
        ...
        ValueError: Invalid config value device='gpu': 'cpu', 'cuda' or 'cuda:N'.
    """

    seed: int = 0
    device: str = "cpu"
    env: EnvSection = field(default_factory=EnvSection)
    model: ModelSection = field(default_factory=ModelSection)
    collector: CollectorSection = field(default_factory=CollectorSection)
    exploration: ExplorationSection = field(default_factory=ExplorationSection)
    buffer: BufferSection = field(default_factory=BufferSection)
    optim: OptimSection = field(default_factory=OptimSection)
    loss: LossSection = field(default_factory=LossSection)
    eval: EvalSection = field(default_factory=EvalSection)
    logger: LoggerSection = field(default_factory=LoggerSection)
    ray: RaySection = field(default_factory=RaySection)

    def __post_init__(self) -> None:
        expect(
            re.fullmatch(r"cpu|cuda(:\d+)?", self.device) is not None,
            "device",
            self.device,
            "'cpu', 'cuda' or 'cuda:N'",
        )
        expect(
            0 <= self.seed < 2**32,
            "seed",
            self.seed,
            "must be in [0, 2**32 - 1] (numpy's seed range)",
        )
        # Evaluation drives those networks by replacing a loaded run's env section, never here.
        expect(
            not is_test_network(self.env.world),
            "env.world",
            self.env.world,
            f"the held-out ('procedural:heldout') and validation ('procedural:validation') "
            f"networks, seeds from {HELDOUT_SEED_START:,} on, are for testing and for "
            f"choosing checkpoints, so that scores on them measure generalisation; train on "
            f"'procedural' (a new training network every episode) or 'procedural:<seed>' "
            f"with a seed below {HELDOUT_SEED_START:,}, and drive the held-out ones with "
            f"qexplore compare (worlds heldout:N) or qexplore evaluate --world",
        )
        expect(
            not (self.eval.noisy_too and self.env.noise),
            "eval.noisy_too",
            True,
            "adds noisy test episodes to a run trained on clean depth, but with env.noise=true "
            "the test episodes are noisy already (in env.noise_probability of them); drop "
            "one of the two",
        )

    @property
    def test_seed(self) -> int:
        """The seed of the run's test env: past the training envs', seeded ``seed + i``."""
        return self.seed + self.collector.envs_per_iteration

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples as lists), as written to ``config.yaml``."""

        def plain(value: Any) -> Any:
            if isinstance(value, tuple):
                return list(value)
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            return value

        return plain(dataclasses.asdict(self))
