"""The ``buffer``, ``optim`` and ``loss`` sections: what the learner does with the data."""

from __future__ import annotations

from dataclasses import dataclass

from qexplore.config.value_checks import expect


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
        expect(
            1 <= self.batch_size <= self.size,
            "buffer.batch_size",
            self.batch_size,
            f"must be between 1 and buffer.size ({self.size})",
        )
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
        expect(
            self.optimizer in OPTIMIZERS,
            "optim.optimizer",
            self.optimizer,
            f"one of {list(OPTIMIZERS)}",
        )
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
        expect(
            self.expert_margin_weight >= 0,
            "loss.expert_margin_weight",
            self.expert_margin_weight,
            "must be >= 0 (0 turns the expert's margin off)",
        )
        expect(self.expert_margin > 0, "loss.expert_margin", self.expert_margin, "must be > 0")
        expect(
            0 <= self.target_epsilon <= 1,
            "loss.target_epsilon",
            self.target_epsilon,
            "must be in [0, 1]",
        )
        expect(0 <= self.gamma < 1, "loss.gamma", self.gamma, "must be in [0, 1)")
        expect(
            self.loss_function in LOSS_FUNCTIONS,
            "loss.loss_function",
            self.loss_function,
            f"one of {list(LOSS_FUNCTIONS)}",
        )
        expect(
            self.target_update in TARGET_UPDATES,
            "loss.target_update",
            self.target_update,
            f"one of {list(TARGET_UPDATES)}",
        )
        expect(
            not self.double_dqn or self.target_update != "none",
            "loss.double_dqn",
            self.double_dqn,
            "needs loss.target_update 'hard' or 'soft' (a target network)",
        )
        expect(
            self.target_update_interval >= 1,
            "loss.target_update_interval",
            self.target_update_interval,
            "must be >= 1",
        )
        expect(0 < self.tau <= 1, "loss.tau", self.tau, "must be in (0, 1]")
