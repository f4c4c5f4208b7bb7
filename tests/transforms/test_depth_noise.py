import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv

from qexplore.transforms import DepthNoise, axial_sigma
from tests.helpers.fake_env import FakeDepthEnv


def _noisy(noise, depth):
    return noise(TensorDict({"depth": depth.clone()}, []))["depth"]


def test_same_seed_same_noise_other_seed_other_noise():
    depth = torch.rand(1, 60, 80) * 3 + 0.6
    a, b, c = (_noisy(DepthNoise(seed=s), depth) for s in (1, 1, 2))
    assert torch.equal(a, b) and not torch.equal(a, c)


@pytest.mark.parametrize("z", [1.0, 3.0])
def test_axial_std_matches_the_kinect_model_within_10_percent(z):
    noise = DepthNoise(seed=0, dropout=0.0, edge_dropout=0.0)
    out = _noisy(noise, torch.full((1, 200, 200), z))
    valid = out[out > 0]
    measured = valid.std().item()
    model = axial_sigma(torch.tensor(z)).item()
    assert abs(measured - model) / model < 0.10, (measured, model)


def test_quantisation_gives_disparity_steps():
    noise = DepthNoise(axial_scale=0.0, dropout=0.0, edge_dropout=0.0)
    z = torch.linspace(2.9, 3.1, 1000).reshape(1, 10, 100)
    levels = torch.unique(_noisy(noise, z))
    # 1/8-pixel disparity steps are about z^2 / (8 b f) = 2.6 cm apart at 3 m.
    assert 5 <= len(levels) <= 12
    assert torch.allclose(levels.diff().mean(), torch.tensor(9.0 / (8 * 0.075 * 580)), rtol=0.1)


def test_dropout_rate_and_invalid_pixels_stay_invalid():
    depth = torch.full((1, 200, 200), 2.0)
    depth[0, :10] = 0.0
    out = _noisy(
        DepthNoise(axial_scale=0.0, quantisation=False, dropout=0.2, edge_dropout=0.0), depth
    )
    assert (out[0, :10] == 0).all()
    assert abs((out[0, 10:] == 0).float().mean().item() - 0.2) < 0.02


def test_edge_dropout_only_hits_edges():
    depth = torch.full((1, 50, 50), 1.0)
    depth[..., 25:] = 3.0  # one vertical edge
    out = _noisy(
        DepthNoise(axial_scale=0.0, quantisation=False, dropout=0.0, edge_dropout=1.0), depth
    )
    dropped = (out == 0).nonzero()[:, 2].unique().tolist()
    assert dropped == [24, 25]


def test_bad_strengths():
    with pytest.raises(ValueError, match="probability"):
        DepthNoise(dropout=1.5)
    with pytest.raises(ValueError, match="axial_scale"):
        DepthNoise(axial_scale=-1)


def _episodes_noisy(noise, episodes=300, steps=3):
    """Per episode of a fake env under ``noise``: whether its frames differ from the clean ones."""
    noisy, clean = TransformedEnv(FakeDepthEnv(40, 50), noise), FakeDepthEnv(40, 50)
    flags = []
    for _ in range(episodes):
        changed = [not torch.equal(noisy.reset()["depth"], clean.reset()["depth"])]
        for _ in range(steps):
            action = TensorDict({"action": clean.action_spec.rand()}, [])
            changed.append(
                not torch.equal(
                    noisy.step(action.clone())["next", "depth"],
                    clean.step(action.clone())["next", "depth"],
                )
            )
        assert len(set(changed)) == 1, changed  # every frame of an episode, reset included
        flags.append(changed[0])
    return flags


def test_episode_probability_makes_whole_episodes_noisy_or_clean():
    flags = _episodes_noisy(DepthNoise(seed=0, episode_probability=0.3))
    assert 0.22 < sum(flags) / len(flags) < 0.38
    assert all(_episodes_noisy(DepthNoise(seed=0), episodes=20))


def test_every_episode_noisy_draws_the_noise_of_the_plain_transform():
    # With p = 1 the reset draws nothing before the noise: a run's noise stream is the one
    # it had before episode_probability existed. Below 1 the draw comes first.
    clean = FakeDepthEnv(40, 50).reset()["depth"]
    plain = _noisy(DepthNoise(seed=4), clean)
    for p, same in ((1.0, True), (0.999, False)):
        reset = TransformedEnv(FakeDepthEnv(40, 50), DepthNoise(seed=4, episode_probability=p))
        assert torch.equal(reset.reset()["depth"], plain) is same
    with pytest.raises(ValueError, match="episode_probability"):
        DepthNoise(episode_probability=1.2)
