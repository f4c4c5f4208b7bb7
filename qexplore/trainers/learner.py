"""Stage 2's learner: the DQN loss, target network, expert margin, optimizer and LR schedule.

[`Learner`][qexplore.trainers.learner.Learner] holds what Algorithm 1 learns with and takes
one iteration's gradient steps from the replay memory; `make_loss` and `make_optimizer` build
its parts from the run's config, for other projects to reuse one by one.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import TensorDictReplayBuffer
from torchrl.modules import QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate, ValueEstimators

from qexplore.config import TrainConfig
from qexplore.trainers.losses import (
    EpsilonGreedyTD0,
    EuclideanDQNLoss,
    ExpertMarginLoss,
    uses_expert,
)


class Learner:
    """What one iteration of Algorithm 1 learns with, and its gradient steps.

    Built from the run's config: the DQN loss (`make_loss`), its target updater
    (``loss.target_update``; ``None`` bootstraps from the online network, as the paper does),
    DQfD's expert margin with ``loss.expert_margin_weight > 0`` (else ``None``), the optimizer
    and its step schedule (`make_optimizer`).

    Args:
        config: The run's config.
        actor: The Q-network actor to train.

    Attributes:
        loss: The ``DQNLoss`` (it holds the online and target parameters).
        target_updater: The target network's ``HardUpdate`` or ``SoftUpdate``, or ``None``.
        margin: The ``ExpertMarginLoss``, or ``None``.
        optimizer: The optimizer of ``optim``, over the loss's parameters.
        scheduler: The learning rate's ``StepLR``, stepped once per iteration that learns.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Categorical, LazyTensorStorage, TensorDictReplayBuffer
        >>> from qexplore.config import TrainConfig
        >>> from qexplore.models import make_qvalue_actor
        >>> config = TrainConfig()  # batches of 32, one gradient step per iteration
        >>> learner = Learner(config, make_qvalue_actor(Categorical(3)))
        >>> buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=32)
        >>> learner.step(buffer)  # no batch yet: nothing learnt, nothing to log
        {}
        >>> no = torch.zeros(32, 1, dtype=torch.bool)
        >>> transitions = TensorDict({
        ...     "features": torch.rand(32, 64, 15, 20), "action": torch.randint(3, (32,)),
        ...     "next": {"features": torch.rand(32, 64, 15, 20), "reward": torch.rand(32, 1),
        ...              "done": no, "terminated": no}}, [32])
        >>> len(buffer.extend(transitions))
        32
        >>> scalars = learner.step(buffer)  # one gradient step
        >>> list(scalars), scalars["loss"] > 0  # the TD loss; no expert margin in this config
        (['loss'], True)
        >>> sorted(learner.checkpointed())  # the resume point's names for its parts
        ['loss', 'optimizer', 'scheduler']
    """

    def __init__(self, config: TrainConfig, actor: QValueActor) -> None:
        self.loss, self.target_updater = make_loss(config, actor)
        self.margin = (
            ExpertMarginLoss(actor, config.loss.expert_margin_weight, config.loss.expert_margin)
            if uses_expert(config)
            else None
        )
        self.optimizer, self.scheduler = make_optimizer(config, self.loss.parameters())
        self.batch_size = config.buffer.batch_size
        self.updates_per_iteration = config.collector.updates_per_iteration
        self.prioritized = config.buffer.prioritized
        self.device = torch.device(config.device)

    def ready(self, buffer: TensorDictReplayBuffer) -> bool:
        """Whether ``buffer`` holds a batch, so that `step()` learns from it."""
        return len(buffer) >= self.batch_size

    def step(self, buffer: TensorDictReplayBuffer) -> dict[str, float]:
        """One iteration's learning: ``collector.updates_per_iteration`` gradient steps.

        Each samples a batch from ``buffer`` (which then updates its priorities, with
        ``buffer.prioritized``); the LR schedule, which counts iterations that learn, steps
        once after them. Nothing happens until the buffer holds ``buffer.batch_size``
        transitions.

        Returns:
            The scalars the run logs for the iteration: the last gradient step's TD loss
            (``loss``, Fig. 4) and, with an expert margin, its term (``expert_margin``); none
            before the buffer holds a batch.
        """
        if not self.ready(buffer):
            return {}
        td_loss = margin = math.nan
        for _ in range(self.updates_per_iteration):
            batch = buffer.sample()
            if self.device.type != "cpu":  # a no-op move still rebuilds the tensordict
                batch = batch.to(self.device)
            td_loss, margin = self.gradient_step(batch)
            if self.prioritized:  # the loss wrote each transition's td_error
                buffer.update_tensordict_priority(batch)
        self.scheduler.step()
        scalars = {"loss": td_loss}
        if self.margin is not None:
            scalars["expert_margin"] = margin
        return scalars

    def gradient_step(self, batch: TensorDictBase) -> tuple[float, float]:
        """One gradient step on ``batch``, then the target update.

        Returns:
            The TD loss and the expert-margin term (NaN without an expert margin).
        """
        td_loss = self.loss(batch)["loss"]
        margin = self.margin(batch) if self.margin is not None else None
        self.optimizer.zero_grad()
        (td_loss if margin is None else td_loss + margin).backward()
        self.optimizer.step()
        if self.target_updater is not None:
            self.target_updater.step()
        return float(td_loss.detach()), math.nan if margin is None else float(margin.detach())

    def checkpointed(self) -> dict[str, Any]:
        """What a resume point keeps of the learner, by its component names."""
        parts: dict[str, Any] = dict(
            loss=self.loss, optimizer=self.optimizer, scheduler=self.scheduler
        )
        if self.target_updater is not None:
            parts["target_updater"] = self.target_updater
        return parts


def make_optimizer(
    config: TrainConfig, parameters: Any
) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.StepLR]:
    """The optimizer of ``optim`` and its step schedule (stepped once per iteration)."""
    o = config.optim
    if o.optimizer == "sgd":
        optimizer: torch.optim.Optimizer = torch.optim.SGD(
            parameters, lr=o.lr, momentum=o.momentum, weight_decay=o.weight_decay
        )
    else:
        # The fused kernel updates each weight in one pass instead of a loop of tensor ops:
        # the tuned gradient step 37.6 -> 15.1 ms with the 19200 x 256 first layer
        # (benchmarks/train_throughput.py --preset tuned). SGD's loop measured within 5 % of
        # its fused kernel and stays, which keeps the paper preset's numbers.
        optimizer = torch.optim.Adam(parameters, lr=o.lr, weight_decay=o.weight_decay, fused=True)
    return optimizer, torch.optim.lr_scheduler.StepLR(optimizer, o.lr_step, o.lr_gamma)


def make_loss(
    config: TrainConfig, actor: QValueActor
) -> tuple[DQNLoss, HardUpdate | SoftUpdate | None]:
    """``DQNLoss`` with the discount set through ``make_value_estimator``, and its updater."""
    c = config.loss
    euclidean = c.loss_function == "euclidean"
    mixed = c.target_epsilon > 0  # EpsilonGreedyTD0 then picks double DQN's command itself
    loss = (EuclideanDQNLoss if euclidean else DQNLoss)(
        actor,
        loss_function="l2" if euclidean else c.loss_function,
        delay_value=c.target_update != "none",
        double_dqn=c.double_dqn and not mixed,
    )
    if mixed:
        keys = loss.tensor_keys
        estimator = EpsilonGreedyTD0(
            epsilon=c.target_epsilon,
            action_value_key=keys.action_value,
            gamma=c.gamma,
            value_network=loss.value_network,
            online_params=loss.value_network_params if c.double_dqn else None,
        )
        estimator.set_keys(
            value=keys.value, reward=keys.reward, done=keys.done, terminated=keys.terminated
        )
        loss.make_value_estimator(estimator)
    else:
        loss.make_value_estimator(ValueEstimators.TD0, gamma=c.gamma)
    updater: HardUpdate | SoftUpdate | None = None
    if c.target_update == "hard":
        updater = HardUpdate(loss, value_network_update_interval=c.target_update_interval)
    elif c.target_update == "soft":
        updater = SoftUpdate(loss, tau=c.tau)
    return loss, updater
