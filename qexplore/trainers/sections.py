"""The typed config tree of a run (`TrainConfig`): each section checks its values."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any

from qexplore.envs.worlds import HELDOUT_SEED_START, is_test_network
from qexplore.runs.layout import check_run_name
from qexplore.trainers.checks import expect, expect_jitters
from qexplore.trainers.env_section import EnvSection

BACKENDS = ("local", "ray")


MODEL_KINDS = ("two_stage", "end_to_end", "fine_tune")


@dataclass(frozen=True)
class ModelSection:
    """The Q-network (``model=end_to_end`` is short for ``model.kind=end_to_end``).

    Attributes:
        kind: ``two_stage`` (the paper: frozen pre-trained CNN features -> Fig. 2's
            network), ``end_to_end`` (the CNN's convolutions trained with the Q-network,
            from scratch, on the downsampled depth) or ``fine_tune`` (the same, starting from
            the pre-trained CNN, ``env.cnn_weights``).
        hidden: Widths of the three fully connected hidden layers.
        dueling: Dueling head (value and advantage streams, TorchRL's ``DuelingMlpDQNet``).
        frame_stack: Observations stacked on the channel axis (TorchRL's ``CatFrames``);
            the replay memory grows by the same factor.
        previous_action: The Q-network also reads the command it took last (one-hot, from
            ``qexplore.transforms.PreviousAction``), a one-step memory.
    """

    kind: str = "two_stage"
    hidden: tuple[int, ...] = (256, 128, 64)
    dueling: bool = False
    frame_stack: int = 1
    previous_action: bool = False

    def __post_init__(self) -> None:
        expect(self.kind in MODEL_KINDS, "model.kind", self.kind, f"one of {list(MODEL_KINDS)}")
        expect(len(self.hidden) == 3 and all(h >= 1 for h in self.hidden), "model.hidden",
               list(self.hidden), "three positive layer widths")
        expect(self.frame_stack >= 1, "model.frame_stack", self.frame_stack, "must be >= 1")
        expect(self.kind != "fine_tune" or self.frame_stack == 1, "model.frame_stack",
               self.frame_stack, "must be 1 with model.kind=fine_tune (the pre-trained CNN "
               "reads one depth image)")

    @property
    def observation_key(self) -> str:
        """What the Q-network reads: ``features`` (two-stage) or ``depth``."""
        return "features" if self.kind == "two_stage" else "depth"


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
        for name in ("iterations", "frames_per_iteration", "updates_per_iteration", "num_envs",
                     "num_workers"):
            expect(getattr(self, name) >= 1, f"collector.{name}", getattr(self, name),
                   "must be >= 1")
        expect(self.init_random_frames >= 0, "collector.init_random_frames",
               self.init_random_frames, "must be >= 0")
        expect(self.backend in BACKENDS, "collector.backend", self.backend,
               f"one of {list(BACKENDS)}")
        expect(self.backend == "local" or self.num_envs == 1, "collector.num_envs",
               self.num_envs, "must be 1 with collector.backend=ray (set collector.num_workers)")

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
            expect(0 <= getattr(self, name) <= 1, f"exploration.{name}", getattr(self, name),
                   "a probability in [0, 1]")
        expect(self.eps_end <= self.eps_init, "exploration.eps_end", self.eps_end,
               f"must not exceed exploration.eps_init ({self.eps_init})")
        expect(self.annealing_iterations >= 1, "exploration.annealing_iterations",
               self.annealing_iterations, "must be >= 1")


@dataclass(frozen=True)
class BufferSection:
    """Experience replay.

    Attributes:
        size: Replay memory size (Table II: 5000).
        batch_size: Transitions per gradient step (Table II: 32).
        prioritized: Prioritized replay (TorchRL's ``PrioritizedSampler``, priorities from
            the TD errors, importance weights in the loss). Needs TorchRL's compiled
            extension, which loads with torch >= 2.14; checked at start-up.
        alpha: Priority exponent.
        beta: Importance-weight exponent.
    """

    size: int = 5000
    batch_size: int = 32
    prioritized: bool = False
    alpha: float = 0.6
    beta: float = 0.4

    def __post_init__(self) -> None:
        expect(self.size >= 1, "buffer.size", self.size, "must be >= 1")
        expect(1 <= self.batch_size <= self.size, "buffer.batch_size", self.batch_size,
               f"must be between 1 and buffer.size ({self.size})")
        expect(self.alpha > 0, "buffer.alpha", self.alpha, "must be > 0")
        expect(0 <= self.beta <= 1, "buffer.beta", self.beta, "must be in [0, 1]")


OPTIMIZERS = ("sgd", "adam")


@dataclass(frozen=True)
class OptimSection:
    """Optimizer and learning-rate schedule (Table II: SGD, lr 1e-6, momentum 0.9, x0.1 at 10000).

    Attributes:
        optimizer: ``"sgd"`` or ``"adam"``.
        lr: Learning rate.
        momentum: SGD momentum (ignored by Adam).
        weight_decay: L2 weight decay: ``weight_decay * w`` is added to each gradient
            before the step (torch's coupled decay in SGD and Adam, not AdamW's).
        lr_step: Iterations with a gradient step after which the learning rate is multiplied
            by ``lr_gamma`` (the first comes once the memory holds a batch: the paper
            preset's decay comes at iteration 10031, 31 iterations without a step first).
        lr_gamma: Learning-rate factor of the step schedule.
    """

    optimizer: str = "sgd"
    lr: float = 1e-6
    momentum: float = 0.9
    weight_decay: float = 0.0
    lr_step: int = 10000
    lr_gamma: float = 0.1

    def __post_init__(self) -> None:
        expect(self.optimizer in OPTIMIZERS, "optim.optimizer", self.optimizer,
               f"one of {list(OPTIMIZERS)}")
        expect(self.lr > 0, "optim.lr", self.lr, "must be > 0")
        expect(0 <= self.momentum < 1, "optim.momentum", self.momentum, "must be in [0, 1)")
        expect(self.weight_decay >= 0, "optim.weight_decay", self.weight_decay, "must be >= 0")
        expect(self.lr_step >= 1, "optim.lr_step", self.lr_step, "must be >= 1")
        expect(0 < self.lr_gamma <= 1, "optim.lr_gamma", self.lr_gamma, "must be in (0, 1]")


LOSS_FUNCTIONS = ("euclidean", "l2", "l1", "smooth_l1")
TARGET_UPDATES = ("none", "hard", "soft")


@dataclass(frozen=True)
class LossSection:
    """The DQN loss (Algorithm 1 uses the online network for targets: no target network).

    Attributes:
        gamma: Discount factor (Table II: 0.85), set through ``make_value_estimator``.
        loss_function: ``"euclidean"`` (the paper's: Caffe's Euclidean loss, half the squared
            TD error), ``"l2"`` (the squared TD error: twice the gradient), ``"l1"`` or
            ``"smooth_l1"``.
        double_dqn: Double-DQN targets (needs a target network).
        target_update: ``"none"`` (paper), ``"hard"`` or ``"soft"``.
        target_update_interval: Gradient steps between hard target copies
            (``collector.updates_per_iteration`` of them in each iteration).
        tau: Soft target update rate.
        n_steps: Steps of the n-step return (TorchRL's ``MultiStepTransform`` in the replay
            buffer); 1 is Algorithm 1's one-step target.
        target_epsilon: The policy the target bootstraps with: epsilon-greedy with this
            epsilon (expected SARSA: (1 - e) Q'(s', a*) + e mean Q'(s', .)); ``0`` is
            Algorithm 1's max (Q-learning), ``1`` values the uniformly random policy.
        expert_margin_weight: Weight of a large-margin loss on the scripted expert's command
            at each stored state (DQfD's supervised loss, `qexplore.trainers.losses`),
            added to the TD loss; ``0`` (paper) is off. The expert reads the exact walls
            during training only: the policy still sees only depth.
        expert_margin: How far (in Q-value) every other command must lie below the expert's.
    """

    gamma: float = 0.85
    loss_function: str = "euclidean"
    double_dqn: bool = False
    target_update: str = "none"
    target_update_interval: int = 1000
    tau: float = 0.005
    n_steps: int = 1
    target_epsilon: float = 0.0
    expert_margin_weight: float = 0.0
    expert_margin: float = 0.8

    def __post_init__(self) -> None:
        expect(self.n_steps >= 1, "loss.n_steps", self.n_steps, "must be >= 1")
        expect(self.expert_margin_weight >= 0, "loss.expert_margin_weight",
               self.expert_margin_weight, "must be >= 0 (0 turns the expert's margin off)")
        expect(self.expert_margin > 0, "loss.expert_margin", self.expert_margin, "must be > 0")
        expect(0 <= self.target_epsilon <= 1, "loss.target_epsilon", self.target_epsilon,
               "must be in [0, 1]")
        expect(0 <= self.gamma < 1, "loss.gamma", self.gamma, "must be in [0, 1)")
        expect(self.loss_function in LOSS_FUNCTIONS, "loss.loss_function", self.loss_function,
               f"one of {list(LOSS_FUNCTIONS)}")
        expect(self.target_update in TARGET_UPDATES, "loss.target_update", self.target_update,
               f"one of {list(TARGET_UPDATES)}")
        expect(not self.double_dqn or self.target_update != "none", "loss.double_dqn",
               self.double_dqn, "needs loss.target_update 'hard' or 'soft' (a target network)")
        expect(self.target_update_interval >= 1, "loss.target_update_interval",
               self.target_update_interval, "must be >= 1")
        expect(0 < self.tau <= 1, "loss.tau", self.tau, "must be in (0, 1]")


KEPT_WEIGHTS = ("tested", "all")


@dataclass(frozen=True)
class EvalSection:
    """The paper's evaluation (Sec. IV.B, Figs. 5 and 6).

    Attributes:
        checkpoint_interval: Iterations between checkpoints and test-set Q-values (paper: 300).
        resume_interval: Iterations between resume points (``<run>/resume/``). Each holds the
            whole replay buffer (about 200 MB for the paper preset), so they are rarer than
            the weight checkpoints; a stop by Ctrl-C or SIGTERM writes one at once, only a
            hard kill loses the iterations since the last one.
        test_interval: Iterations between greedy test episodes (paper: 1000).
        test_episodes: Test episodes each time (paper: 5).
        test_max_steps: Step cap of a test episode.
        qvalue_states: Size of the fixed test set of states for Fig. 5.
        start_jitter_xy: Start position jitter of test episodes (metres). The simulator is
            deterministic, so without jitter the test episodes would all be the same one.
        start_jitter_yaw: Start heading jitter of test episodes (radians).
        start_jitter_along: Start jitter of test episodes along the start heading (metres),
            ``start_jitter_xy`` then being the jitter across it. ``0`` (the default) tests
            from the start's distance along the corridor, as the paper tests from "the start
            position": on a dead end, the score then measures the policy, not where the
            jitter put the start. ``None`` jitters both world axes by ``start_jitter_xy``.
        background: Drive the test rounds in a worker process while training goes on
            (`qexplore.trainers.testers`): the same episodes, number for number, and
            a core that would idle does the testing. The worker holds its own torch, test env
            and Q-network (about 0.5 GB); ``qexplore reproduce`` turns it on.
        noisy_too: Drive each test round's episodes twice, on clean depth and with
            ``DepthNoise`` at its default strength (a second test env seeded like the first:
            every validation network once per round in both). The round's score, which
            ``compare --checkpoint best`` selects on, is then the mean of both, so the weights
            chosen are those that drive well with the noise the comparison also tests. Only
            for runs trained on clean depth (``env.noise=false``).
        keep_weights: Which Q-network weight files (19.8 MB each for the paper's networks)
            ``checkpoints/`` keeps: ``"tested"`` (the default) those of the test rounds, which
            ``evaluate``, ``play``, ``validate`` and ``compare --checkpoint
            best/ensemble/validated`` drive (Fig. 5's Q-values are logged at every
            ``checkpoint_interval`` all the same); ``"all"`` every ``checkpoint_interval``
            too.
        keep_resume_point: A finished run keeps one resume point, its end state, so that
            ``qexplore train --resume RUN collector.iterations=N`` trains it longer (about
            200 MB for the paper preset: the replay buffer); ``false`` deletes it.
    """

    checkpoint_interval: int = 300
    resume_interval: int = 1000
    test_interval: int = 1000
    test_episodes: int = 5
    test_max_steps: int = 1000
    qvalue_states: int = 64
    start_jitter_xy: float = 0.1
    start_jitter_yaw: float = 0.1
    start_jitter_along: float | None = 0.0
    background: bool = False
    noisy_too: bool = False
    keep_weights: str = "tested"
    keep_resume_point: bool = True

    def __post_init__(self) -> None:
        expect(self.keep_weights in KEPT_WEIGHTS, "eval.keep_weights", self.keep_weights,
               f"one of {list(KEPT_WEIGHTS)}")
        for name in ("checkpoint_interval", "resume_interval", "test_interval", "test_episodes",
                     "test_max_steps", "qvalue_states"):
            expect(getattr(self, name) >= 1, f"eval.{name}", getattr(self, name),
                   "must be >= 1")
        expect_jitters(self, "eval")


LOGGERS = ("csv", "tensorboard", "wandb")
WANDB_MODES = ("offline", "online")


@dataclass(frozen=True)
class LoggerSection:
    """Where and how a run is logged.

    Attributes:
        backend: ``"csv"`` (always written), plus ``"tensorboard"`` or ``"wandb"``.
        run_dir: Parent folder of run folders.
        name: Run folder name, one path component inside ``run_dir``; ``None`` for
            ``<world>_<preset>_seed<seed>``.
        project: W&B project.
        wandb_mode: ``"offline"`` (files in the run folder; ``wandb sync`` uploads them) or
            ``"online"``.
    """

    backend: str = "csv"
    run_dir: str = "runs"
    name: str | None = None
    project: str = "qexplore"
    wandb_mode: str = "offline"

    def __post_init__(self) -> None:
        expect(self.backend in LOGGERS, "logger.backend", self.backend,
               f"one of {list(LOGGERS)}")
        expect(self.wandb_mode in WANDB_MODES, "logger.wandb_mode", self.wandb_mode,
               f"one of {list(WANDB_MODES)}")
        if self.name is not None:
            check_run_name(self.name)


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
        expect(self.address in ("local", "auto") or self.address.startswith("ray://")
               or ":" in self.address, "ray.address", self.address,
               "'local', 'auto', 'ray://host:port' or 'host:port'")
        expect(self.cpus_per_worker > 0, "ray.cpus_per_worker", self.cpus_per_worker,
               "must be > 0")
        expect(self.weight_update_interval >= 1, "ray.weight_update_interval",
               self.weight_update_interval, "must be >= 1")
        expect(self.memory_per_worker_mb >= 100, "ray.memory_per_worker_mb",
               self.memory_per_worker_mb, "must be >= 100")


@dataclass(frozen=True)
class TrainConfig:
    """A whole Q-learning run. Defaults are the paper's Table II.

    Each section checks its own values when it is built, and this class the values that
    depend on several sections. [`load_config()`][qexplore.trainers.config.load_config] builds
    one from a preset and overrides; ``config.yaml`` in a run folder is
    [`to_dict()`][qexplore.trainers.config.TrainConfig.to_dict] written as YAML.

    Attributes:
        seed: Seed of the networks, exploration, sampling and the envs.
        device: Where the Q-network, the frozen CNN and the loss run: ``"cpu"``, ``"cuda"``
            or ``"cuda:N"``. The simulators and the replay buffer stay on the CPU.
        env: The corridor and its perception pipeline
            ([`EnvSection`][qexplore.trainers.config.EnvSection]).
        model: The Q-network ([`ModelSection`][qexplore.trainers.config.ModelSection]).
        collector: Data collection
            ([`CollectorSection`][qexplore.trainers.config.CollectorSection]).
        exploration: Epsilon-greedy exploration
            ([`ExplorationSection`][qexplore.trainers.config.ExplorationSection]).
        buffer: Experience replay ([`BufferSection`][qexplore.trainers.config.BufferSection]).
        optim: Optimizer and schedule ([`OptimSection`][qexplore.trainers.config.OptimSection]).
        loss: The DQN loss ([`LossSection`][qexplore.trainers.config.LossSection]).
        eval: Checkpoints and test rounds ([`EvalSection`][qexplore.trainers.config.EvalSection]).
        logger: Run folders and loggers ([`LoggerSection`][qexplore.trainers.config.LoggerSection]).
        ray: The Ray cluster of ``collector.backend=ray``
            ([`RaySection`][qexplore.trainers.config.RaySection]).

    Raises:
        ValueError: ``Invalid config value key=value: what is allowed.``, for a value out of
            range or values that contradict each other (e.g. training on held-out networks).

    Examples:
        >>> from qexplore.trainers.config import TrainConfig, OptimSection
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
        expect(re.fullmatch(r"cpu|cuda(:\d+)?", self.device) is not None, "device", self.device,
               "'cpu', 'cuda' or 'cuda:N'")
        expect(0 <= self.seed < 2**32, "seed", self.seed, "must be in [0, 2**32 - 1] (numpy's "
               "seed range)")
        # Evaluation drives those networks by replacing a loaded run's env section, never here.
        expect(not is_test_network(self.env.world), "env.world", self.env.world,
               f"the held-out ('procedural:heldout') and validation ('procedural:validation') "
               f"networks, seeds from {HELDOUT_SEED_START:,} on, are for testing and for "
               f"choosing checkpoints, so that scores on them measure generalisation; train on "
               f"'procedural' (a new training network every episode) or 'procedural:<seed>' "
               f"with a seed below {HELDOUT_SEED_START:,}, and drive the held-out ones with "
               f"qexplore compare (worlds heldout:N) or qexplore evaluate --world")
        expect(not (self.eval.noisy_too and self.env.noise), "eval.noisy_too", True,
               "adds noisy test episodes to a run trained on clean depth, but with env.noise=true "
               "the test episodes are noisy already (in env.noise_probability of them); drop "
               "one of the two")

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
