"""EGreedyPolicy: TorchRL's actor + EGreedyModule, with the actor skipped when exploring."""

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential
from torchrl.data import Categorical
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import EGreedyModule

from qexplore.models import EGreedyPolicy, make_qvalue_actor

SPEC = Categorical(3, shape=(), dtype=torch.int64)


def _commands(policy, features, steps, seed=0):
    """The commands of ``steps`` calls, annealing epsilon, and the generator state after."""
    torch.manual_seed(seed)
    commands = []
    for _ in range(steps):
        commands.append(
            policy(TensorDict(features=features, batch_size=features.shape[:1]))["action"]
        )
        policy.exploration.step() if isinstance(policy, EGreedyPolicy) else policy[1].step()
    return torch.stack(commands), torch.get_rng_state()


@pytest.mark.parametrize("envs", [1, 3])
def test_same_commands_and_random_stream_as_the_plain_sequence(envs):
    torch.manual_seed(1)
    actor = make_qvalue_actor(SPEC, (8, 8, 8), in_features=4)
    features = torch.randn(envs, 4)
    calls = []
    actor.register_forward_hook(lambda *args: calls.append(1))

    def exploration():  # epsilon from 1 to 0 over the steps: both branches are taken
        return EGreedyModule(SPEC, eps_init=1.0, eps_end=0.0, annealing_num_steps=40)

    plain, plain_rng = _commands(TensorDictSequential(actor, exploration()), features, 60)
    plain_calls, calls[:] = len(calls), []
    lazy, lazy_rng = _commands(EGreedyPolicy(actor, exploration()), features, 60)
    assert torch.equal(plain, lazy) and torch.equal(plain_rng, lazy_rng)
    assert plain_calls == 60
    assert 0 < len(calls) < 60  # the actor was skipped on the steps where every env explored
    greedy = actor(TensorDict(features=features, batch_size=[envs]))["action"]
    assert torch.equal(lazy[-1], greedy)  # epsilon 0 at the end: the greedy command


def test_writes_only_the_command_and_runs_the_actor_when_not_exploring():
    torch.manual_seed(0)
    actor = make_qvalue_actor(SPEC, (8, 8, 8), in_features=4)
    policy = EGreedyPolicy(actor, EGreedyModule(SPEC, eps_init=1.0, eps_end=1.0))
    td = TensorDict(features=torch.randn(2, 4), batch_size=[2])
    assert set(policy(td.clone()).keys()) == {"features", "action"}
    with set_exploration_type(ExplorationType.DETERMINISTIC):  # tests: greedy despite eps 1
        out = policy(td.clone())
    assert torch.equal(out["action"], actor(td.clone())["action"])
    assert set(out.keys()) == {"features", "action"}
