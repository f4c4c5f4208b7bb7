import types

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, TransformedEnv, check_env_specs

from qexplore.envs import CorridorEnv
from qexplore.models import SHIPPED_WEIGHTS, DepthCNN, default_weights_path, load_cnn, save_cnn
from qexplore.transforms import DepthDownsample, DepthNoise, FrozenCNNFeatures


def test_shipped_weights_load_and_are_small():
    path = default_weights_path()
    assert path.is_file() and path.stat().st_size <= 2 * 1024 * 1024
    cnn, meta = load_cnn()
    assert meta["report"]["heldout_accuracy"] >= 0.9
    assert cnn.feature_shape == (64, 15, 20)


@pytest.mark.parametrize("name", sorted(SHIPPED_WEIGHTS))
def test_shipped_weights_load_by_name_and_record_their_training_worlds(name):
    cnn, meta = load_cnn(name)
    path = default_weights_path(name)
    assert path.stat().st_size <= 2 * 1024 * 1024
    # Held-out frames of the procedural mix hold more junctions and corners: 89.3 % measured.
    assert meta["report"]["heldout_accuracy"] >= (0.9 if name == "pretrain" else 0.85)
    worlds = list(meta["dataset"]["collect"]["worlds"])
    assert worlds == (
        ["pretrain", "junctions"] if name == "pretrain" else ["pretrain", "junctions", "procedural"]
    )
    by_path, _ = load_cnn(path)
    assert all(
        torch.equal(a, b)
        for a, b in zip(cnn.state_dict().values(), by_path.state_dict().values(), strict=True)
    )
    assert FrozenCNNFeatures(name).meta == meta


def test_unknown_weights_name_lists_the_shipped_ones():
    with pytest.raises(ValueError, match="shipped name.*procedural"):
        load_cnn("no_such_weights")


def test_full_pipeline_on_the_corridor_env():
    env = TransformedEnv(
        CorridorEnv("circular", width=320, height=240),
        Compose(DepthDownsample((120, 160), mode="min"), DepthNoise(seed=0), FrozenCNNFeatures()),
    )
    try:
        check_env_specs(env)
        td = env.rollout(3)
    finally:
        env.close()
    assert td["features"].shape == (3, 64, 15, 20) and td["depth"].shape == (3, 1, 120, 160)
    assert (td["features"] >= 0).all()  # a ReLU output


def test_frozen_under_train_and_no_grad():
    transform = FrozenCNNFeatures(DepthCNN())
    transform.train()
    assert not transform.cnn.training
    assert not any(p.requires_grad for p in transform.cnn.parameters())
    depth = torch.rand(2, 1, 120, 160, requires_grad=True)
    out = transform(TensorDict({"depth": depth}, [2]))["features"]
    assert not out.requires_grad


def test_batched_forward_equals_per_item_forward():
    transform = FrozenCNNFeatures(DepthCNN())
    depth = torch.rand(2, 3, 1, 120, 160) * 4
    batched = transform(TensorDict({"depth": depth}, [2, 3]))["features"]
    single = transform(TensorDict({"depth": depth[1, 2]}, []))["features"]
    assert torch.allclose(batched[1, 2], single, atol=1e-6)


def test_flatten_option():
    transform = FrozenCNNFeatures(DepthCNN(), flatten=True)
    out = transform(TensorDict({"depth": torch.rand(4, 1, 120, 160)}, [4]))["features"]
    assert out.shape == (4, 19200)


def test_moves_with_to():
    transform = FrozenCNNFeatures(DepthCNN()).to(torch.float64)
    assert transform.cnn.classifier.weight.dtype == torch.float64
    out = transform(TensorDict({"depth": torch.rand(1, 120, 160)}, []))["features"]
    assert out.dtype == torch.float64


def test_wrong_input_size_is_a_clear_error():
    env = TransformedEnv(CorridorEnv("straight", width=80, height=60), FrozenCNNFeatures())
    try:
        # TorchRL builds transformed specs lazily: the first spec access or reset fails.
        with pytest.raises(ValueError, match=r"expects depth of shape \(\.\.\., 1, 120, 160\)"):
            _ = env.observation_spec
        with pytest.raises(ValueError, match="Put DepthDownsample"):
            env.reset()
    finally:
        env.close()


def test_metadata_check():
    transform = FrozenCNNFeatures()
    transform.check_metadata(downsample_mode="min")
    with pytest.raises(ValueError, match="downsample_mode='min' but this pipeline uses 'mean'"):
        transform.check_metadata(downsample_mode="mean")


def test_bad_weight_files(tmp_path):
    missing = tmp_path / "none.pt"
    with pytest.raises(ValueError, match="does not exist"):
        FrozenCNNFeatures(missing)
    good = save_cnn(DepthCNN(), tmp_path / "good.pt", {})
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:1000])
    with pytest.raises(ValueError, match="truncated, corrupt"):
        FrozenCNNFeatures(truncated)
    pickled = tmp_path / "pickled.pt"  # torch.load(weights_only=True) refuses its class
    torch.save(types.SimpleNamespace(weights=1), pickled)
    with pytest.raises(ValueError, match="qexplore pretrain") as refused:
        FrozenCNNFeatures(pickled)
    assert "weights_only" not in str(refused.value)  # not torch's advice to load unsafely
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(ValueError, match="not a qexplore depth-CNN file"):
        FrozenCNNFeatures(foreign)
    other = tmp_path / "other.pt"
    payload = torch.load(good, weights_only=True)
    payload["architecture"]["channels"] = [4, 8, 16]
    torch.save(payload, other)
    with pytest.raises(ValueError, match="do not match their architecture"):
        FrozenCNNFeatures(other)
    payload["version"] = 99
    torch.save(payload, other)
    with pytest.raises(ValueError, match="format version 99"):
        FrozenCNNFeatures(other)


@pytest.mark.parametrize("world", ["straight", "circular"])
def test_shipped_cnn_matches_the_expert_in_worlds_it_never_saw(world, capsys):
    """Re-measures (not reads) the shipped CNN's accuracy on expert-driven frames."""
    from qexplore.trainers.dataset import CollectConfig, collect
    from qexplore.trainers.pretrain import accuracy, confusion_matrix

    cnn, meta = load_cnn()
    frames = collect(
        CollectConfig(worlds=(world,), frames=1000, random_burst_prob=0.0, seed=meta["seed"] + 100),
        progress=False,
    )
    measured = accuracy(confusion_matrix(cnn, frames["depth"], frames["label"]))
    with capsys.disabled():
        print(f"\nshipped CNN vs expert in {world}: {100 * measured:.1f}%")
    assert measured >= 0.80
    assert abs(measured - meta["report"]["unseen_worlds"][world]["accuracy"]) < 1e-6


def test_a_partial_reset_computes_features_for_the_reset_envs_only():
    cnn = FrozenCNNFeatures()
    depth = torch.rand(3, 1, 120, 160) * 4
    whole = cnn._call(TensorDict({"depth": depth}, [3]))["features"]
    calls, forward = [], cnn._apply_transform

    def counted(batch):
        calls.append(batch.shape[0])
        return forward(batch)

    cnn._apply_transform = counted
    mask = torch.tensor([[True], [False], [True]])
    out = cnn._reset(TensorDict({"_reset": mask}, [3]), TensorDict({"depth": depth}, [3]))
    assert calls == [2]  # one pass over the two envs being reset
    assert torch.equal(out["features"][[0, 2]], whole[[0, 2]])
    assert not out["features"][1].any()  # TorchRL keeps env 1's step output instead
    calls.clear()
    out = cnn._reset(
        TensorDict({"_reset": torch.ones(3, 1, dtype=torch.bool)}, [3]),
        TensorDict({"depth": depth}, [3]),
    )
    assert calls == [3] and torch.equal(out["features"], whole)
