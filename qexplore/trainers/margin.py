"""A large-margin loss on the scripted expert's commands (DQfD's supervised loss).

Hester et al. (2018, "Deep Q-learning from Demonstrations", eq. 2) add to the TD loss, on
demonstrated states, ``max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E)`` with ``l`` a margin for every
command but the demonstrator's ``a_E`` and 0 for it: zero once the demonstrated command's value
lies at least the margin above every other, and otherwise the amount it falls short. Here the
demonstrator is :class:`~qexplore.envs.expert.Expert`, which labels every state the learner
itself visits (the env's ``expert_action``, as DAgger's expert does), so the labels cover the
states the greedy policy drifts into, which a fixed set of expert drives never shows. The TD
loss still sets the values: the margin decides only which command is ranked first where the
values leave it open.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.modules import QValueActor

from qexplore.trainers.config import TrainConfig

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
            raise KeyError(f"The batch holds no {EXPERT_KEY!r}: the expert's margin needs a "
                           "training env built with expert_labels=True.")
        inputs = tensordict.select(*self.value_module.in_keys)
        q = self.value_module(inputs).get("action_value")
        expert = tensordict.get(EXPERT_KEY).reshape(*q.shape[:-1], 1)
        margins = torch.full_like(q, self.margin).scatter(-1, expert, 0.0)
        shortfall = (q + margins).amax(-1) - q.gather(-1, expert).squeeze(-1)
        return self.weight * shortfall.mean()
