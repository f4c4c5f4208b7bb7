"""The exploring policy: a Q-network actor followed by TorchRL's ``EGreedyModule``.

``TensorDictSequential(actor, EGreedyModule(...))`` computes the greedy command on every step
and then throws it away on the steps the coin sends exploring: early in training (epsilon near
1) that is nearly every step, and for the paper's head each forward reads the 19 MB first
layer. [`EGreedyPolicy`][qexplore.models.EGreedyPolicy] is the same policy, step for step and draw
for draw, that skips the Q-network on those steps (as Stable-Baselines3's DQN does).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Composite
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import EGreedyModule, QValueActor


class EGreedyPolicy(TensorDictModuleBase):
    """``actor`` then ``exploration``, with the actor skipped when every env explores.

    ``EGreedyModule`` draws its coins from torch's global generator after the actor ran. Here
    the same coins are drawn first and the generator is put back, so the module draws them
    again: the commands and the random stream are exactly those of
    ``TensorDictSequential(actor, exploration)``. When all coins say explore, the actor is not
    run and a placeholder command, which the module replaces, stands for its output. The
    output holds ``"action"`` only (the Q-values exist on greedy steps alone), so every step
    writes the same entries. A CUDA ``exploration`` draws from the CUDA generator; there the
    actor always runs.

    Args:
        actor: The Q-network actor (writes ``"action"``).
        exploration: TorchRL's epsilon-greedy module for the actor's action spec.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Categorical
        >>> from torchrl.modules import EGreedyModule
        >>> from qexplore.models import EGreedyPolicy, make_qvalue_actor
        >>> spec = Categorical(3)
        >>> policy = EGreedyPolicy(make_qvalue_actor(spec, in_features=10),
        ...                        EGreedyModule(spec, eps_init=1.0))
        >>> policy(TensorDict({"features": torch.zeros(10)}, []))["action"].shape
        torch.Size([])
    """

    def __init__(self, actor: QValueActor, exploration: EGreedyModule) -> None:
        super().__init__()
        self.actor, self.exploration = actor, exploration
        self.in_keys = list(actor.in_keys)
        self.out_keys = [exploration.action_key]
        spec = exploration.spec
        # The spec of the placeholder command, resolved once instead of on every step.
        self._command_spec = spec[exploration.action_key] if isinstance(spec, Composite) else spec

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Write the exploring command of each env into ``tensordict``.

        Args:
            tensordict: The observation, with the actor's ``in_keys``.

        Returns:
            ``tensordict`` with ``"action"`` set.
        """
        key = self.exploration.action_key
        if self._all_explore(tensordict):
            # A placeholder command, which the module's draw replaces.
            tensordict.set(key, self._command_spec.zero(tensordict.shape))
            return self.exploration(tensordict)
        out = self.exploration(self.actor(tensordict.empty().update(tensordict)))
        return tensordict.set(key, out.get(key))

    def _all_explore(self, tensordict: TensorDictBase) -> bool:
        eps = self.exploration.eps
        if exploration_type() not in (ExplorationType.RANDOM, None) or eps.device.type != "cpu":
            return False
        state = torch.get_rng_state()
        coins = torch.rand(tensordict.shape, device=eps.device) < eps  # EGreedyModule's draw
        torch.set_rng_state(state)
        return bool(coins.all())
