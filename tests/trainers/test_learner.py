"""The learner's step: gradient steps once the memory holds a batch, the schedule per iteration."""

import torch
from tensordict import TensorDict
from torchrl.data import Categorical, LazyTensorStorage, TensorDictReplayBuffer

from qexplore.config import load_config
from qexplore.models import make_qvalue_actor
from qexplore.trainers.learner import Learner

OVERRIDES = [
    "buffer.batch_size=8",
    "collector.updates_per_iteration=3",
    "optim.optimizer=adam",
    "optim.lr=0.01",
    "optim.lr_step=1",
    "optim.lr_gamma=0.5",
]


def _transitions(size, generator):
    """``size`` random transitions of 4 features, with the expert's command."""
    flags = torch.rand(size, 1, generator=generator) < 0.2
    return TensorDict(
        {
            "features": torch.randn(size, 4, generator=generator),
            "action": torch.randint(3, (size,), generator=generator),
            "expert_action": torch.randint(3, (size,), generator=generator),
            "next": {
                "features": torch.randn(size, 4, generator=generator),
                "reward": torch.randn(size, 1, generator=generator),
                "done": flags,
                "terminated": flags.clone(),
            },
        },
        [size],
    )


def _learner(overrides=()):
    config, _ = load_config("paper", [*OVERRIDES, *overrides])
    torch.manual_seed(0)
    actor = make_qvalue_actor(Categorical(3), (8, 8, 8), in_features=4)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(64), batch_size=8)
    return Learner(config, actor), actor, buffer


def test_a_step_learns_only_once_the_buffer_holds_a_batch_and_schedules_per_iteration():
    learner, actor, buffer = _learner()
    calls = []
    real = learner.gradient_step
    learner.gradient_step = lambda batch: calls.append(len(batch)) or real(batch)
    g = torch.Generator().manual_seed(0)
    before = {k: v.clone() for k, v in actor.state_dict().items()}
    buffer.extend(_transitions(7, g))  # one transition short of a batch
    assert learner.step(buffer) == {}  # nothing learnt, nothing to log
    assert calls == [] and learner.scheduler.last_epoch == 0
    assert all(torch.equal(before[k], v) for k, v in actor.state_dict().items())
    buffer.extend(_transitions(1, g))
    for iteration in (1, 2):
        scalars = learner.step(buffer)
        assert list(scalars) == ["loss"] and scalars["loss"] > 0  # no expert margin here
        # collector.updates_per_iteration gradient steps, then the schedule steps once.
        assert calls == [8] * 3 * iteration and learner.scheduler.last_epoch == iteration
    assert learner.optimizer.param_groups[0]["lr"] == 0.01 * 0.5**2
    assert any(not torch.equal(before[k], v) for k, v in actor.state_dict().items())


def test_the_expert_margin_and_the_target_updater_are_parts_of_the_step_and_of_resume_points():
    learner, _, buffer = _learner(
        ["loss.expert_margin_weight=1", "loss.target_update=hard", "loss.target_update_interval=2"]
    )
    assert sorted(learner.checkpointed()) == ["loss", "optimizer", "scheduler", "target_updater"]
    target = learner.loss.target_value_network_params.clone()
    buffer.extend(_transitions(16, torch.Generator().manual_seed(1)))
    scalars = learner.step(buffer)  # 3 gradient steps: the target copied after 2
    assert scalars["loss"] > 0 and scalars["expert_margin"] >= 0
    online = learner.loss.value_network_params.data
    assert (target != learner.loss.target_value_network_params).any()
    assert (online != learner.loss.target_value_network_params).any()  # the 3rd step moved it
    plain, _, _ = _learner()
    assert plain.margin is None and plain.target_updater is None
    assert sorted(plain.checkpointed()) == ["loss", "optimizer", "scheduler"]
