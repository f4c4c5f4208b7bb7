"""The TD losses of stage 2: Caffe's Euclidean loss and epsilon-greedy TD(0) targets."""

from __future__ import annotations

import contextlib
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import step_mdp
from torchrl.objectives import DQNLoss
from torchrl.objectives.value import TD0Estimator


class EuclideanDQNLoss(DQNLoss):
    """``DQNLoss`` with Caffe's Euclidean loss: half the squared TD error, batch-averaged.

    Caffe's ``EuclideanLoss``, which the paper trained with, is 1/(2N) sum (Q - y)^2, whose
    gradient is the paper's (Q - y) grad Q; TorchRL's ``"l2"`` is the squared error itself,
    twice that gradient, so under SGD twice Table II's learning rate. The logged loss is
    Caffe's value too (Fig. 4). Priorities and everything else are ``DQNLoss``'s.
    """

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """``DQNLoss``'s output with ``loss`` halved."""
        out = super().forward(tensordict)
        out.set("loss", out.get("loss") / 2)
        return out


class EpsilonGreedyTD0(TD0Estimator):
    """TD(0) targets that bootstrap with an epsilon-greedy policy (expected SARSA).

    The next state's value is ``(1 - epsilon) Q'(s', a*) + epsilon mean_a Q'(s', a)``: ``Q'``
    is the target network and ``a*`` the greedy command, the target network's own or, with
    ``online_params`` (double DQN), the online network's. Q-learning's max assumes every
    later command is the best one, so next to a wall a command that keeps no margin is worth
    as much as one that does; with a share of random commands bootstrapped in, a state near
    a wall is worth less, as in Sutton and Barto's cliff walk, where SARSA keeps off the edge
    that Q-learning walks along.

    The estimator picks double DQN's command itself, so give it to a ``DQNLoss`` built with
    ``double_dqn=False``: that loss's own double-DQN branch would run the target network on
    the next states once more, for a ``next_value`` (used as ``Q'(s', a*)`` if given) that
    holds only the chosen command's value.

    Args:
        epsilon: Share of uniformly random commands, in (0, 1].
        action_value_key: Where the value network writes all Q-values.
        online_params: The online network's parameters (``DQNLoss.value_network_params``)
            for double DQN's command; ``None``: the target network's argmax.
        **kwargs: ``TD0Estimator``'s (``gamma``, ``value_network``, ...).
    """

    def __init__(self, *, epsilon: float, action_value_key: str = "action_value",
                 online_params: TensorDictBase | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.epsilon = float(epsilon)
        self.action_value_key = action_value_key
        self.online_params = online_params

    def _next_q(self, tensordict: TensorDictBase, params: TensorDictBase | None
                ) -> torch.Tensor:
        """All Q-values of the next states under ``params`` (the module's own if ``None``)."""
        step_td = step_mdp(tensordict, keep_other=False)
        # A target is never differentiated (DQN's semi-gradient), whichever weights give it.
        with torch.no_grad(), (
                params.to_module(self.value_network, preserve_module_state=False)
                if params is not None else contextlib.nullcontext()):
            self.value_network(step_td)
        return step_td.get(self.action_value_key)

    def value_estimate(self, tensordict: TensorDictBase,
                       target_params: TensorDictBase | None = None,
                       next_value: torch.Tensor | None = None, **kwargs: Any) -> torch.Tensor:
        """The TD(0) target with the epsilon-greedy next value (see the class)."""
        q_next = self._next_q(tensordict, target_params)
        if next_value is None:
            chooser = (q_next if self.online_params is None
                       else self._next_q(tensordict, self.online_params.data))
            next_value = q_next.gather(-1, chooser.argmax(-1, keepdim=True))
        mixed = (1 - self.epsilon) * next_value + self.epsilon * q_next.mean(-1, keepdim=True)
        return super().value_estimate(tensordict, target_params, next_value=mixed, **kwargs)
