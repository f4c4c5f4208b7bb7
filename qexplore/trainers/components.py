"""The pieces of a Q-learning run, one factory each: actor, exploration, loss, optimizer.

Each takes the run's config, so that other projects can build and reuse them one by one;
:func:`~qexplore.trainers.dqn.train` assembles them in this order.
"""

from __future__ import annotations

from typing import Any

import torch
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate, ValueEstimators

from qexplore.config import TrainConfig
from qexplore.trainers.losses import EpsilonGreedyTD0, EuclideanDQNLoss


def make_exploration(config: TrainConfig, action_spec: Any, device: torch.device
                     ) -> EGreedyModule:
    """Epsilon-greedy exploration annealed over ``exploration.annealing_iterations`` iterations.

    ``EGreedyModule`` counts frames: an iteration collects ``collector.frames_per_iteration``
    frames in each of ``collector.envs_per_iteration`` envs.
    """
    c, e = config.collector, config.exploration
    frames_per_iteration = c.frames_per_iteration * c.envs_per_iteration
    return EGreedyModule(action_spec.to(device), eps_init=e.eps_init, eps_end=e.eps_end,
                         annealing_num_steps=e.annealing_iterations * frames_per_iteration
                         ).to(device)


def make_optimizer(config: TrainConfig, parameters: Any
                   ) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.StepLR]:
    """The optimizer of ``optim`` and its step schedule (stepped once per iteration)."""
    o = config.optim
    if o.optimizer == "sgd":
        optimizer: torch.optim.Optimizer = torch.optim.SGD(
            parameters, lr=o.lr, momentum=o.momentum, weight_decay=o.weight_decay)
    else:
        # The fused kernel updates each weight in one pass instead of a loop of tensor ops:
        # the tuned gradient step 37.6 -> 15.1 ms with the 19200 x 256 first layer
        # (benchmarks/train_throughput.py --preset tuned). SGD's loop measured within 5 % of
        # its fused kernel and stays, which keeps the paper preset's numbers.
        optimizer = torch.optim.Adam(parameters, lr=o.lr, weight_decay=o.weight_decay,
                                     fused=True)
    return optimizer, torch.optim.lr_scheduler.StepLR(optimizer, o.lr_step, o.lr_gamma)


def make_loss(config: TrainConfig, actor: QValueActor
              ) -> tuple[DQNLoss, HardUpdate | SoftUpdate | None]:
    """``DQNLoss`` with the discount set through ``make_value_estimator``, and its updater."""
    c = config.loss
    euclidean = c.loss_function == "euclidean"
    mixed = c.target_epsilon > 0  # EpsilonGreedyTD0 then picks double DQN's command itself
    loss = (EuclideanDQNLoss if euclidean else DQNLoss)(
        actor, loss_function="l2" if euclidean else c.loss_function,
        delay_value=c.target_update != "none", double_dqn=c.double_dqn and not mixed)
    if mixed:
        keys = loss.tensor_keys
        estimator = EpsilonGreedyTD0(
            epsilon=c.target_epsilon, action_value_key=keys.action_value, gamma=c.gamma,
            value_network=loss.value_network,
            online_params=loss.value_network_params if c.double_dqn else None)
        estimator.set_keys(value=keys.value, reward=keys.reward, done=keys.done,
                           terminated=keys.terminated)
        loss.make_value_estimator(estimator)
    else:
        loss.make_value_estimator(ValueEstimators.TD0, gamma=c.gamma)
    updater: HardUpdate | SoftUpdate | None = None
    if c.target_update == "hard":
        updater = HardUpdate(loss, value_network_update_interval=c.target_update_interval)
    elif c.target_update == "soft":
        updater = SoftUpdate(loss, tau=c.tau)
    return loss, updater
