"""Stage 2's losses: Caffe's Euclidean TD loss, epsilon-greedy TD(0) targets, an expert margin.

The expert's margin is DQfD's supervised loss: Hester et al. (2018, "Deep Q-learning from
Demonstrations", eq. 2) add to the TD loss, on demonstrated states,
``max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E)`` with ``l`` a margin for every command but the
demonstrator's ``a_E`` and 0 for it: zero once the demonstrated command's value lies at least
the margin above every other, and otherwise the amount it falls short. Here the demonstrator is
:class:`~qexplore.envs.expert.Expert`, which labels every state the learner itself visits (the
env's ``expert_action``, as DAgger's expert does), so the labels cover the states the greedy
policy drifts into, which a fixed set of expert drives never shows. The TD loss still sets the
values: the margin decides only which command is ranked first where the values leave it open.
"""

from __future__ import annotations

import contextlib
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs.utils import step_mdp
from torchrl.modules import QValueActor
from torchrl.objectives import DQNLoss
from torchrl.objectives.value import TD0Estimator

from qexplore.config import TrainConfig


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

    def __init__(
        self,
        *,
        epsilon: float,
        action_value_key: str = "action_value",
        online_params: TensorDictBase | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.epsilon = float(epsilon)
        self.action_value_key = action_value_key
        self.online_params = online_params

    def _next_q(self, tensordict: TensorDictBase, params: TensorDictBase | None) -> torch.Tensor:
        """All Q-values of the next states under ``params`` (the module's own if ``None``)."""
        step_td = step_mdp(tensordict, keep_other=False)
        # A target is never differentiated (DQN's semi-gradient), whichever weights give it.
        with (
            torch.no_grad(),
            (
                params.to_module(self.value_network, preserve_module_state=False)
                if params is not None
                else contextlib.nullcontext()
            ),
        ):
            self.value_network(step_td)
        return step_td.get(self.action_value_key)

    def value_estimate(
        self,
        tensordict: TensorDictBase,
        target_params: TensorDictBase | None = None,
        next_value: torch.Tensor | None = None,
        **kwargs: Any,
    ) -> torch.Tensor:
        """The TD(0) target with the epsilon-greedy next value (see the class)."""
        q_next = self._next_q(tensordict, target_params)
        if next_value is None:
            chooser = (
                q_next
                if self.online_params is None
                else self._next_q(tensordict, self.online_params.data)
            )
            next_value = q_next.gather(-1, chooser.argmax(-1, keepdim=True))
        mixed = (1 - self.epsilon) * next_value + self.epsilon * q_next.mean(-1, keepdim=True)
        return super().value_estimate(tensordict, target_params, next_value=mixed, **kwargs)


EXPERT_KEY = "expert_action"


def uses_expert(config: TrainConfig) -> bool:
    """Whether a run trains with the expert's margin (its training env then labels states)."""
    return config.loss.expert_margin_weight > 0


class ExpertMarginLoss(nn.Module):
    """``weight`` x the batch mean of DQfD's large-margin loss on ``expert_action``.

    It runs the Q-network on the batch once more: ``DQNLoss`` keeps the Q-values of its own
    pass inside its ``forward``. A gradient step (batch 64, dueling, double DQN, Adam, one
    thread) took about 120 ms with the term against 87 ms without it.

    Args:
        actor: The Q-network actor being trained (its own weights are used: the online ones).
        weight: Factor of the loss (``loss.expert_margin_weight``).
        margin: Value gap every other command must keep below the expert's (``loss.expert_margin``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Categorical
        >>> from qexplore.models import make_qvalue_actor
        >>> actor = make_qvalue_actor(Categorical(3))
        >>> batch = TensorDict({"features": torch.rand(4, 64, 15, 20),
        ...                     "expert_action": torch.tensor([0, 1, 2, 1])}, [4])
        >>> ExpertMarginLoss(actor, weight=1.0, margin=0.8)(batch).shape
        torch.Size([])
    """

    def __init__(self, actor: QValueActor, weight: float, margin: float) -> None:
        super().__init__()
        value_module = actor.module[0]  # the Q-network's TensorDictModule, before the argmax
        if not isinstance(value_module, TensorDictModuleBase):
            raise TypeError(f"Expected a QValueActor, got {type(actor).__name__}.")
        self.value_module = value_module
        self.weight, self.margin = weight, margin

    def forward(self, tensordict: TensorDictBase) -> torch.Tensor:
        """The weighted loss of a sampled batch that holds ``expert_action``.

        Raises:
            KeyError: If the batch has no ``expert_action`` (the training env was built
                without ``expert_labels=True``).
        """
        if EXPERT_KEY not in tensordict.keys():
            raise KeyError(
                f"The batch holds no {EXPERT_KEY!r}: the expert's margin needs a "
                "training env built with expert_labels=True."
            )
        inputs = tensordict.select(*self.value_module.in_keys)
        q = self.value_module(inputs).get("action_value")
        expert = tensordict.get(EXPERT_KEY).reshape(*q.shape[:-1], 1)
        margins = torch.full_like(q, self.margin).scatter(-1, expert, 0.0)
        shortfall = (q + margins).amax(-1) - q.gather(-1, expert).squeeze(-1)
        return self.weight * shortfall.mean()
