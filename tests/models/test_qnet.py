"""The Q-network of Fig. 2 and Algorithm 1's targets through TorchRL's DQNLoss."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Categorical
from torchrl.objectives import DQNLoss, ValueEstimators

from qexplore.models import (
    CLASSES,
    DepthCNN,
    DepthQNetwork,
    MirrorAveragedQ,
    QEnsemble,
    QNetwork,
    ensemble_qvalue_actor,
    make_qvalue_actor,
    mirrored_qvalue_actor,
)
from qexplore.models.cnn import load_cnn

SPEC = Categorical(3, shape=())


def test_qnetwork_accepts_maps_and_flat_features():
    net = QNetwork()
    assert net(torch.zeros(5, 64, 15, 20)).shape == (5, 3)
    assert net(torch.zeros(5, 19200)).shape == (5, 3)
    assert net(torch.zeros(64, 15, 20)).shape == (3,)
    with pytest.raises(ValueError, match="expects 19200 features"):
        net(torch.zeros(2, 100))
    with pytest.raises(ValueError, match="three positive layer widths"):
        QNetwork(hidden=(64, 64))


def test_cnn_features_of_a_batch_are_those_of_its_images_one_by_one():
    cnn, _ = load_cnn()
    assert cnn.conv[0].weight.is_contiguous(memory_format=torch.channels_last)
    depth = torch.rand(5, 1, 120, 160, generator=torch.Generator().manual_seed(0)) * 4
    with torch.no_grad():
        batch = cnn.features(depth)
        alone = torch.cat([cnn.features(image[None]) for image in depth])
    assert batch.is_contiguous() and batch.shape == (5, 64, 15, 20)
    assert torch.equal(batch, alone)


def test_actor_writes_greedy_action():
    actor = make_qvalue_actor(SPEC)
    td = actor(TensorDict({"features": torch.rand(4, 64, 15, 20)}, [4]))
    assert td["action"].shape == (4,) and td["action_value"].shape == (4, 3)
    assert torch.equal(td["action"], td["action_value"].argmax(-1))


def test_ensemble_acts_on_the_members_mean_q_values():
    class Fixed(torch.nn.Module):
        def __init__(self, values):
            super().__init__()
            self.values = torch.tensor(values)

        def forward(self, features):
            return self.values.expand(*features.shape[:-1], 3)

    # Each member alone prefers another command; their mean prefers "straight".
    members = [make_qvalue_actor(SPEC, in_features=4) for _ in range(2)]
    members[0].module[0].module = Fixed([3.0, 2.0, -9.0])
    members[1].module[0].module = Fixed([-9.0, 2.0, 3.0])
    td = TensorDict({"features": torch.zeros(5, 4)}, [5])
    assert members[0](td.clone())["action"].tolist() == [0] * 5
    assert members[1](td.clone())["action"].tolist() == [2] * 5
    out = ensemble_qvalue_actor(members, SPEC)(td)
    assert out["action"].tolist() == [1] * 5
    assert torch.equal(out["action_value"], torch.tensor([-3.0, 2.0, -3.0]).expand(5, 3))
    nets = [QNetwork(4), QNetwork(4)]
    x = torch.rand(2, 4)
    assert torch.allclose(QEnsemble(nets)(x), (nets[0](x) + nets[1](x)) / 2)
    with pytest.raises(ValueError, match="at least one"):
        QEnsemble([])


def _asymmetric_depth(seed=0):
    """Depth with a near wall on the left: its mirror image has it on the right."""
    depth = torch.rand(3, 1, 120, 160, generator=torch.Generator().manual_seed(seed)) * 3 + 1
    depth[..., :40] = 0.5
    return depth


def test_mirror_averaged_q_is_the_mean_with_the_mirrored_view_commands_swapped():
    torch.manual_seed(0)
    cnn, head = load_cnn()[0], QNetwork()
    depth = _asymmetric_depth()
    swap = [CLASSES.index("right"), CLASSES.index("straight"), CLASSES.index("left")]
    with torch.no_grad():
        q, q_mirrored = head(cnn.features(depth)), head(cnn.features(depth.flip(-1)))
        symmetric = MirrorAveragedQ(head, cnn)
        out = symmetric(cnn.features(depth), depth)
        out_of_mirror = symmetric(cnn.features(depth.flip(-1)), depth.flip(-1))
    assert torch.allclose(out, (q + q_mirrored[..., swap]) / 2)
    # The trained network alone is not symmetric; the mirrored one is, exactly.
    assert not torch.allclose(q_mirrored[..., swap], q, atol=1e-3)
    assert torch.allclose(out_of_mirror[..., swap], out, atol=1e-6)
    with pytest.raises(ValueError, match="needs the depth behind the features"):
        symmetric(cnn.features(depth))
    # End to end: the network reads the depth, which is the observation.
    net = DepthQNetwork().eval()
    with torch.no_grad():
        e2e = MirrorAveragedQ(net)(depth)
        assert torch.allclose(e2e, (net(depth) + net(depth.flip(-1))[..., swap]) / 2)
        assert torch.allclose(MirrorAveragedQ(net)(depth.flip(-1))[..., swap], e2e, atol=1e-6)


def test_a_mirrored_actor_turns_the_other_way_in_the_mirrored_corridor():
    class LeftWall(torch.nn.Module):  # turns away from a near wall, a little biased right
        def forward(self, depth):
            left, right = depth[..., :80].mean((-3, -2, -1)), depth[..., 80:].mean((-3, -2, -1))
            return torch.stack([left - right, torch.zeros_like(left), right - left + 0.1], -1)

    actor = make_qvalue_actor(SPEC, in_key="depth")
    actor.module[0].module = LeftWall()
    depth = _asymmetric_depth()
    symmetric = mirrored_qvalue_actor(actor, SPEC)
    assert symmetric.in_keys == ["depth"]
    td, flipped = TensorDict({"depth": depth}, [3]), TensorDict({"depth": depth.flip(-1)}, [3])
    right, left = CLASSES.index("right"), CLASSES.index("left")
    assert symmetric(td)["action"].tolist() == [right] * 3
    assert symmetric(flipped)["action"].tolist() == [left] * 3
    # The bias is gone: on a symmetric view the two turns are worth the same.
    values = symmetric(TensorDict({"depth": torch.ones(1, 1, 120, 160)}, [1]))["action_value"]
    assert values[0, left] == values[0, right]
    two_stage = mirrored_qvalue_actor(make_qvalue_actor(SPEC), SPEC, DepthCNN())
    assert two_stage.in_keys == ["features", "depth"]
    with pytest.raises(ValueError, match="swaps the commands"):
        mirrored_qvalue_actor(actor, Categorical(4, shape=()))


class _ConstantQ(torch.nn.Module):
    """Q(x, a) = x[0] * (a + 1) on 1-d features: Q' is known in closed form."""

    def __init__(self):
        super().__init__()
        self.scale = torch.nn.Parameter(torch.ones(()))

    def forward(self, features):
        return self.scale * features[..., :1] * torch.tensor([1.0, 2.0, 3.0])


def _hand_made_batch():
    x = torch.tensor([[1.0], [1.0], [1.0]])
    x_next = torch.tensor([[2.0], [2.0], [4.0]])  # max_a' Q(x', a') = 3 * x'
    reward = torch.tensor([[1.0], [-50.0], [1.0]])
    terminated = torch.tensor([[False], [True], [False]])
    truncated = torch.tensor([[False], [False], [True]])
    batch = TensorDict(
        {
            "features": x,
            "action": torch.tensor([1, 1, 1]),
            "next": {
                "features": x_next,
                "reward": reward,
                "terminated": terminated,
                "truncated": truncated,
                "done": terminated | truncated,
            },
        },
        [3],
    )
    expected = torch.tensor([1 + 0.85 * 6.0, -50.0, 1 + 0.85 * 12.0])  # truncation bootstraps
    return batch, expected


def _loss(loss_class=DQNLoss):
    from torchrl.modules import QValueActor

    actor = QValueActor(_ConstantQ(), in_keys=["features"], spec=SPEC)
    loss = loss_class(actor, loss_function="l2", delay_value=False)
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.85)
    return loss


def test_targets_are_reward_at_collision_and_bellman_otherwise():
    """Algorithm 1 lines 14-17, with gamma 0.85 set through make_value_estimator."""
    loss = _loss()
    batch, expected = _hand_made_batch()
    target = loss.value_estimator.value_estimate(batch.clone()).squeeze(-1)
    assert torch.allclose(target, expected)
    # And the loss is the mean squared error to those targets, Q(x, a=1) = 2.
    value = loss(batch)["loss"]
    assert torch.allclose(value, ((expected - 2.0) ** 2).mean())


def test_the_paper_loss_is_caffes_euclidean_loss_with_the_papers_gradient():
    """Half the squared TD error: gradient mean((Q - y) dQ), half that of TorchRL's l2."""
    from qexplore.config import load_config
    from qexplore.trainers.learner import make_loss
    from qexplore.trainers.losses import EuclideanDQNLoss

    batch, target = _hand_made_batch()
    grads = {}
    for name, loss_class in (("l2", DQNLoss), ("euclidean", EuclideanDQNLoss)):
        loss = _loss(loss_class)
        value = loss(batch.clone())["loss"]
        value.backward()
        grads[name] = loss.value_network_params["module", "0", "module", "scale"].grad
        if name == "euclidean":  # Q(x, a=1) = 2 * scale * x, so dQ/dscale = 2 here
            assert torch.allclose(value, ((2.0 - target) ** 2).mean() / 2)
            assert torch.allclose(grads[name], ((2.0 - target) * 2.0).mean())
    assert torch.allclose(grads["l2"], 2 * grads["euclidean"])
    config, _ = load_config("paper")
    assert config.loss.loss_function == "euclidean"
    assert type(make_loss(config, _loss().value_network)[0]) is EuclideanDQNLoss
