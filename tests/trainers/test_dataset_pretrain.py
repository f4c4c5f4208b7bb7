import json
import shutil

import pytest
import torch

from qexplore.envs import CorridorConfig, CorridorSim
from qexplore.envs.expert import Expert
from qexplore.models import load_cnn
from qexplore.trainers.dataset import CollectConfig, collect, load_dataset
from qexplore.trainers.pretrain import PretrainConfig, pretrain, split_by_episode


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data") / "pretrain"
    config = CollectConfig(frames=300, max_episode_steps=60, seed=3)
    collect(config, out=out, progress=False)
    return out


def test_dataset_round_trip(dataset):
    data, meta = load_dataset(dataset)
    assert len(data) == 300
    assert data["depth"].shape == (300, 1, 120, 160) and data["depth"].dtype == torch.float16
    assert set(data["label"].unique().tolist()) <= {0, 1, 2}
    assert meta["class_counts"] == torch.bincount(data["label"], minlength=3).tolist()
    assert data["episode"].max() >= 4  # max_episode_steps cut the drive into episodes
    assert data["world"].tolist() == [0] * 150 + [1] * 150  # frames split over both worlds
    assert json.loads((dataset / "dataset.json").read_text())["collect"]["seed"] == 3


def test_labels_are_the_expert_command_at_the_stored_pose(dataset):
    data, _ = load_dataset(dataset)
    sim = CorridorSim("pretrain", CorridorConfig(width=16, height=12))
    try:
        expert = Expert(sim)
        pretrain_frames = (data["world"] == 0).nonzero().squeeze(1)  # worlds[0] == "pretrain"
        for i in pretrain_frames[::17].tolist():
            assert expert.act(data["pose"][i].numpy()) == data["label"][i].item()
    finally:
        sim.close()
    # Perturbations executed other commands than the labels on some frames.
    assert (data["executed"] != data["label"]).any()


def test_collect_is_seeded():
    a = collect(CollectConfig(frames=40, seed=5), progress=False)
    b = collect(CollectConfig(frames=40, seed=5), progress=False)
    assert torch.equal(a["depth"], b["depth"]) and torch.equal(a["label"], b["label"])


def test_collect_never_overwrites(dataset):
    with pytest.raises(ValueError, match="exists already"):
        collect(CollectConfig(frames=10), out=dataset, progress=False)


def test_not_a_dataset(tmp_path):
    with pytest.raises(ValueError, match="not a qexplore dataset"):
        load_dataset(tmp_path)


def test_a_damaged_dataset_is_refused_and_left_as_it_is(dataset, tmp_path):
    damaged = tmp_path / "damaged"
    shutil.copytree(dataset, damaged)
    with open(damaged / "depth.memmap", "r+b") as file:
        file.truncate(100)
    with pytest.raises(
        ValueError,
        match=r"depth.memmap holds 100 bytes where meta.json says "
        r"11520000 .* truncated or damaged. Collect it again",
    ):
        load_dataset(damaged)
    assert (damaged / "depth.memmap").stat().st_size == 100  # not grown back with zeros
    (damaged / "label.memmap").unlink()
    (damaged / "depth.memmap").write_bytes((dataset / "depth.memmap").read_bytes())
    with pytest.raises(ValueError, match="label.memmap is missing"):
        load_dataset(damaged)
    (damaged / "dataset.json").write_text('{"classes": [')
    with pytest.raises(ValueError, match=r"dataset.json cannot be read .* damaged"):
        load_dataset(damaged)


def test_split_keeps_episodes_whole(dataset):
    data, _ = load_dataset(dataset)
    train, test = split_by_episode(data, 0.2, seed=0)
    assert len(train) + len(test) == len(data)
    assert not set(data["episode"][train].tolist()) & set(data["episode"][test].tolist())


def test_pretrain_learns_and_reports(dataset):
    data, _ = load_dataset(dataset)
    cnn, report = pretrain(data, PretrainConfig(epochs=1), progress=False)
    assert cnn.feature_shape == (64, 15, 20)
    assert 0.0 <= report["heldout_accuracy"] <= 1.0
    assert sum(map(sum, report["heldout_confusion"])) == report["heldout_frames"]


@pytest.mark.slow
def test_retraining_reproduces_the_shipped_accuracy(tmp_path):
    """`qexplore pretrain` with defaults gives the shipped weights' accuracy within 2 points."""
    from qexplore.cli import main

    out = tmp_path / "cnn.pt"
    assert main(["pretrain", "--out", str(out), "--quiet"]) == 0
    _, shipped = load_cnn()
    _, again = load_cnn(out)
    for key in ("heldout_accuracy",):
        assert abs(again["report"][key] - shipped["report"][key]) <= 0.02
    for world, result in shipped["report"]["unseen_worlds"].items():
        assert abs(again["report"]["unseen_worlds"][world]["accuracy"] - result["accuracy"]) <= 0.02
