"""Each DQN variant switch changes the computation it names, not only that it runs."""

import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Categorical
from torchrl.modules import QValueActor

from qexplore.config import load_config
from qexplore.experiments.loading import mirror_actor
from qexplore.models import (
    DepthQNetwork,
    QNetwork,
    load_cnn,
    make_qvalue_actor,
    mirrored_qvalue_actor,
)
from qexplore.pipeline import make_actor, make_env
from qexplore.trainers import replay
from qexplore.trainers.dqn import train
from qexplore.trainers.learner import make_loss, make_optimizer
from qexplore.trainers.losses import ExpertMarginLoss
from qexplore.trainers.replay import check_prioritized, make_replay_buffer
from tests.helpers.runs import RESUMABLE, crash_at_update

SPEC = Categorical(3, shape=(), dtype=torch.int64)


def _batch(size=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    terminated = torch.rand(size, 1, generator=g) < 0.3
    return TensorDict(
        {
            "features": torch.randn(size, 4, generator=g),
            "action": torch.randint(3, (size,), generator=g),
            "next": {
                "features": torch.randn(size, 4, generator=g),
                "reward": torch.randn(size, 1, generator=g),
                "terminated": terminated,
                "done": terminated.clone(),
            },
        },
        [size],
    )


def _q(actor, params, features):
    """Q-values of ``features`` with the loss's online or target parameters."""
    with params.to_module(actor), torch.no_grad():
        return actor(TensorDict(features=features, batch_size=features.shape[:1]))["action_value"]


def _targets_of(overrides):
    """A loss on a hand-made batch, its target network moved off the online one.

    Returns the loss's td errors, the online and target Q-values of the next features, and
    the td errors that a given next value would give.
    """
    config, _ = load_config("paper", ["loss.target_update=hard", *overrides])
    torch.manual_seed(0)
    actor = make_qvalue_actor(SPEC, (8, 8, 8), in_features=4)
    loss, _ = make_loss(config, actor)
    loss.target_value_network_params.apply(lambda t: t.data.add_(torch.randn_like(t)))
    batch = _batch()
    loss(batch)
    nxt = batch["next", "features"]
    online = _q(actor, loss.value_network_params.data, nxt)
    target = _q(actor, loss.target_value_network_params, nxt)
    q = _q(actor, loss.value_network_params.data, batch["features"]).gather(
        -1, batch["action"].unsqueeze(-1)
    )
    alive = (~batch["next", "terminated"]).float()

    def td_error(next_value):
        return (q - batch["next", "reward"] - 0.85 * alive * next_value).pow(2)

    return batch["td_error"], online, target, td_error


@pytest.mark.parametrize("double", [False, True])
def test_double_dqn_target_uses_the_online_argmax_and_the_target_values(double):
    td_error, online, target, expected = _targets_of([f"loss.double_dqn={double}"])
    if double:
        next_value = target.gather(-1, online.argmax(-1, keepdim=True))
    else:
        next_value = target.max(-1, keepdim=True).values
    assert torch.allclose(td_error, expected(next_value), atol=1e-5)
    # The two rules pick different next actions here, so they give different targets.
    assert not torch.equal(online.argmax(-1), target.argmax(-1))


@pytest.mark.parametrize("double", [False, True])
def test_target_epsilon_bootstraps_with_the_epsilon_greedy_mean_of_the_target_values(double):
    td_error, online, target, expected = _targets_of(
        [f"loss.double_dqn={double}", "loss.target_epsilon=0.3"]
    )
    greedy = target.gather(-1, (online if double else target).argmax(-1, keepdim=True))
    assert torch.allclose(
        td_error, expected(0.7 * greedy + 0.3 * target.mean(-1, keepdim=True)), atol=1e-5
    )
    # Q-learning's max (the default, 0) gives the greedy targets on the same batch and weights.
    assert not torch.allclose(td_error, expected(greedy), atol=1e-3)
    assert torch.allclose(
        _targets_of([f"loss.double_dqn={double}"])[0], expected(greedy), atol=1e-5
    )


def test_dueling_head_is_value_plus_centred_advantage():
    torch.manual_seed(0)
    net = QNetwork(in_features=4, hidden=(8, 6, 5), dueling=True)
    x = torch.randn(7, 4)
    shared = net.mlp.features(x)
    value, advantage = net.mlp.value(shared), net.mlp.advantage(shared)
    assert torch.allclose(net(x), value + advantage - advantage.mean(-1, keepdim=True))
    assert net.mlp.value[-1].out_features == 1 and net.mlp.advantage[0].out_features == 5
    # Shifting every advantage by a constant leaves Q unchanged (the identifiability rule).
    before = net(x)
    net.mlp.advantage[-1].bias.data += 3.0
    assert torch.allclose(net(x), before, atol=1e-5)


def test_n_step_target_discounts_the_bootstrap_by_gamma_to_the_n():
    config, _ = load_config("paper", ["loss.n_steps=3"])
    torch.manual_seed(0)
    actor = make_qvalue_actor(SPEC, (8, 8, 8), in_features=4)
    loss, _ = make_loss(config, actor)
    batch = _batch()
    batch["steps_to_next_obs"] = torch.full((16,), 3)
    loss(batch)
    net = actor.module[0].module
    with torch.no_grad():
        next_value = net(batch["next", "features"]).max(-1, keepdim=True).values
        q = net(batch["features"]).gather(-1, batch["action"].unsqueeze(-1))
    alive = (~batch["next", "terminated"]).float()
    expected = batch["next", "reward"] + 0.85**3 * alive * next_value
    assert torch.allclose(batch["td_error"], (q - expected).pow(2), atol=1e-5)


def test_n_step_buffer_samples_n_step_returns():
    config, _ = load_config(
        "paper", ["loss.n_steps=3", "buffer.size=20", "buffer.batch_size=20", "loss.gamma=0.5"]
    )
    buffer = make_replay_buffer(config, (1,))
    for t in range(30):  # one endless episode, reward t at step t
        buffer.extend(
            TensorDict(
                {
                    "features": torch.tensor([[float(t)]]),
                    "action": torch.tensor([1]),
                    "next": {
                        "features": torch.tensor([[t + 1.0]]),
                        "reward": torch.tensor([[float(t)]]),
                        "terminated": torch.tensor([[False]]),
                        "done": torch.tensor([[False]]),
                        "truncated": torch.tensor([[False]]),
                    },
                },
                [1],
            )
        )
    batch = buffer.sample()
    t = batch["features"].view(-1)
    assert torch.equal(batch["next", "features"].view(-1), t + 3)
    assert torch.allclose(batch["next", "reward"].view(-1), t + 0.5 * (t + 1) + 0.25 * (t + 2))


def test_frame_stacking_stacks_the_previous_feature_maps():
    config, _ = load_config("paper", ["model.frame_stack=3"])
    env = make_env(config.env, seed=0, model=config.model)
    try:
        assert env.observation_spec["features"].shape == (3 * 64, 15, 20)
        first = env.reset()
        out = env.step(first.set("action", torch.tensor(1)))["next"]
        after = env.step(out.clone().set("action", torch.tensor(1)))["next"]
        newest = first["features"][-64:]
        # At reset every slot holds the first map; each step shifts one slot.
        assert torch.equal(first["features"][:64], newest)
        assert torch.equal(after["features"][64:128], out["features"][-64:])
        assert torch.equal(after["features"][:64], out["features"][64:128])
        assert make_actor(config, env).module[0].module.in_features == 3 * 64 * 15 * 20
    finally:
        env.close()


def test_a_mirrored_policy_averages_with_the_mirrored_depth_through_the_envs_cnn():
    config, _ = load_config("paper", ["env.noise=true"])
    env = make_env(config.env, seed=0, keep_depth=True, model=config.model)
    try:
        actor = make_actor(config, env)
        mirrored = mirror_actor(actor, env, config.model)
        td = env.reset()
        q = actor(td.clone())["action_value"]
        out = mirrored(td.clone())
        cnn = next(t.cnn for t in env.transform if hasattr(t, "cnn"))
        with torch.no_grad():
            q_of_mirror = actor.module[0].module(cnn.features(td["depth"].flip(-1)[None]))[0]
        # Left and right swapped (commands: left, straight, right).
        assert torch.allclose(out["action_value"], (q + q_of_mirror.flip(-1)) / 2, atol=1e-6)
        assert not torch.allclose(out["action_value"], q, atol=1e-4)  # it changes the values
    finally:
        env.close()
    stacked, _ = load_config("paper", ["model.frame_stack=2"])
    env = make_env(stacked.env, seed=0, keep_depth=True, model=stacked.model)
    try:
        with pytest.raises(ValueError, match="stacks 2 frames of CNN features"):
            mirror_actor(make_actor(stacked, env), env, stacked.model)
    finally:
        env.close()


def test_prioritized_replay_uses_the_td_errors_and_weights_the_loss():
    config, _ = load_config(
        "paper",
        [
            "buffer.prioritized=true",
            "buffer.size=16",
            "buffer.batch_size=16",
            "buffer.alpha=1.0",
            "buffer.beta=1.0",
        ],
    )
    buffer = make_replay_buffer(config, (4,))
    batch = _batch()
    for i in range(16):
        row = batch[i : i + 1].clone()
        row["next", "truncated"] = torch.zeros(1, 1, dtype=torch.bool)
        buffer.extend(row)
    priorities = torch.arange(1.0, 17.0)
    buffer.update_priority(torch.arange(16), priorities)
    counts = torch.zeros(16)
    for _ in range(200):
        sample = buffer.sample()
        counts += torch.bincount(sample["index"], minlength=16)
    assert counts[-4:].sum() > 3 * counts[:4].sum()  # sampled in proportion to priority
    weights = sample["priority_weight"]
    # Importance weights (N * P(i)) ** -beta, normalised by the largest, are in the sample.
    assert torch.allclose(
        weights * priorities[sample["index"]],
        torch.full_like(weights, priorities.min().item()),
        rtol=1e-4,
    )


@pytest.mark.parametrize("optimizer", ["sgd", "adam"])
def test_weight_decay_adds_decay_times_the_weights_to_the_gradient(optimizer):
    overrides = [f"optim.optimizer={optimizer}", "optim.lr=0.01"]
    # Small beside the decay's 0.5 w, so that it changes Adam's signs, not only its scale.
    gradient = 0.01 * torch.randn(5, 3, generator=torch.Generator().manual_seed(0))

    def stepped(weight_decay, extra_gradient=0.0):
        config, _ = load_config("paper", [*overrides, f"optim.weight_decay={weight_decay}"])
        weight = torch.nn.Parameter(torch.linspace(-1.0, 1.0, 15).reshape(5, 3))
        optim, _ = make_optimizer(config, [weight])
        for _ in range(3):  # Adam's moments see the decayed gradient over several steps
            weight.grad = gradient + extra_gradient * weight.detach()
            optim.step()
        return weight.detach()

    decayed = stepped(0.5)
    assert torch.allclose(decayed, stepped(0.0, extra_gradient=0.5), atol=1e-6)  # L2, coupled
    assert not torch.allclose(decayed, stepped(0.0), atol=1e-3)


def test_prioritized_replay_without_the_extension_is_refused_before_work(monkeypatch):
    config, _ = load_config("paper", ["buffer.prioritized=true"])

    def missing(*args, **kwargs):
        raise ImportError("SumSegmentTreeFp32 is not available")

    monkeypatch.setattr(replay, "PrioritizedSampler", missing)
    with pytest.raises(ValueError, match=r"compiled extension.*torch>=2\.14"):
        check_prioritized(config)


def test_end_to_end_trains_the_convolutions_and_fine_tune_starts_from_the_cnn():
    shipped, _ = load_cnn()
    scratch, tuned = DepthQNetwork(), DepthQNetwork(pretrained=True)
    first = shipped.conv[0].weight
    assert torch.equal(tuned.cnn.conv[0].weight, first)
    assert not torch.equal(scratch.cnn.conv[0].weight, first)
    for model in ("end_to_end", "fine_tune"):
        config, _ = load_config("tuned", [f"model={model}"])
        env = make_env(config.env, seed=0, model=config.model)
        try:
            assert "features" not in env.reset().keys()  # no frozen CNN in the pipeline
            actor = make_actor(config, env)
            loss, _ = make_loss(config, actor)
            optimizer, _ = make_optimizer(config, loss.parameters())
            data = env.rollout(4, actor)
        finally:
            env.close()
        conv = actor.module[0].module.cnn.conv[0].weight
        before = conv.detach().clone()
        optimizer.zero_grad()
        loss(data)["loss"].backward()
        optimizer.step()
        assert conv.grad is not None and not torch.equal(conv, before), model


def test_two_stage_model_has_no_convolutions_to_train():
    config, _ = load_config("paper")
    env = make_env(config.env, seed=0)
    try:
        actor = make_actor(config, env)
    finally:
        env.close()
    shapes = [tuple(p.shape) for p in actor.parameters()]
    assert shapes[0] == (256, 64 * 15 * 20) and all(len(s) <= 2 for s in shapes)


# A 40-iteration run with a resume point, checkpoints and evaluation rounds every 20 iterations.
SHORT_RUN = [
    "collector.iterations=40",
    "buffer.size=30",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=20",
    "eval.resume_interval=20",
    "eval.interval=20",
    "eval.episodes=2",
    "eval.max_steps=15",
    "eval.qvalue_states=8",
    "optim.optimizer=adam",
]
VARIANTS = [
    *SHORT_RUN,
    "optim.lr=1e-3",
    "exploration.annealing_iterations=30",
    "model.dueling=true",
    "model.frame_stack=2",
    "model.previous_action=true",
    "loss.n_steps=3",
    "loss.target_update=soft",
    "loss.double_dqn=true",
    "loss.target_epsilon=0.3",
    "loss.expert_margin_weight=1.0",
    "buffer.prioritized=true",
    "env.world=procedural",
    "env.reward=progress",
    "env.turn_penalty=0.05",
    "env.flip_penalty=0.2",
    "env.max_episode_steps=12",
    "env.noise=true",
    "env.noise_probability=0.5",
]


def test_all_variants_together_resume_exactly(tmp_path, monkeypatch):
    config, _ = load_config("tuned", VARIANTS)
    train(config, tmp_path / "whole", progress=False)
    crash_at_update(monkeypatch, call=28)  # after the resume point at iteration 20
    with pytest.raises(KeyboardInterrupt):
        train(config, tmp_path / "resumed", progress=False)
    monkeypatch.undo()
    train(config, tmp_path / "resumed", progress=False, resume=True)
    a = torch.load(tmp_path / "whole/checkpoints/iter_000040.pt", weights_only=True)["actor"]
    b = torch.load(tmp_path / "resumed/checkpoints/iter_000040.pt", weights_only=True)["actor"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    for name in ("loss.csv", "test_score.csv"):
        assert (tmp_path / "whole/scalars" / name).read_text() == (
            tmp_path / "resumed/scalars" / name
        ).read_text()
    assert not math.isnan(
        float((tmp_path / "whole/scalars/loss.csv").read_text().split()[-1].split(",")[1])
    )


def test_noise_in_a_share_of_episodes_resumes_and_compares_as_every_episode(tmp_path):
    from qexplore.experiments.loading import load_run
    from qexplore.transforms import DepthNoise

    overrides = [
        "env.noise=true",
        "env.noise_probability=0.5",
        "collector.iterations=2",
        "buffer.batch_size=1",
        "eval.episodes=1",
        "eval.max_steps=2",
        "eval.qvalue_states=2",
    ]
    config, _ = load_config("paper", overrides)
    env = make_env(config.env, seed=0)
    noise = next(t for t in env.transform if isinstance(t, DepthNoise))
    draws = []
    for _ in range(12):
        env.reset()
        draws.append(noise.active)
    assert 3 <= sum(draws) <= 9  # one draw per episode
    while noise.active:
        env.reset()
    state = env.sim_state()  # a resume point taken in a clean episode ...
    noise.active = True
    env.load_sim_state(state)
    assert noise.active is False  # ... resumes clean
    env.close()
    train(config, tmp_path / "run", progress=False)
    sections = []
    for changes in ({}, {"noise": True}, {"noise": False}):
        _, section, run_env, _ = load_run(tmp_path / "run", 0, 5, **changes)
        run_env.close()
        sections.append(section)
    assert [(s.noise, s.noise_probability) for s in sections] == [
        (True, 0.5),
        (True, 1.0),
        (False, 0.5),
    ]


def test_noisy_too_adds_noisy_test_episodes_and_leaves_training_alone(tmp_path, monkeypatch):
    import json

    from qexplore.evaluation import make_eval_envs
    from qexplore.experiments.report import write_results
    from qexplore.runs.records import mean_score

    clean_training = [o for o in RESUMABLE if o != "env.noise=true"]
    runs = {}
    for noisy_too in (False, True):
        config, _ = load_config("paper", [*clean_training, f"eval.noisy_too={noisy_too}"])
        runs[noisy_too] = tmp_path / f"noisy_too_{noisy_too}"
        train(config, runs[noisy_too], progress=False)
    # Fresh, the noisy env starts where the clean one does, and sees other depth there.
    envs = make_eval_envs(config)
    clean, noisy = (envs[name].reset() for name in ("test", "test_noisy"))
    assert torch.equal(clean["pose"], noisy["pose"])
    assert not torch.equal(clean["features"], noisy["features"])
    for env in envs.values():
        env.close()
    # Only the evaluation rounds changed: the same training, and the same clean episodes.
    a, b = (
        torch.load(runs[k] / "checkpoints/iter_000060.pt", weights_only=True)["actor"]
        for k in (False, True)
    )
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert (runs[False] / "scalars/loss.csv").read_text() == (
        runs[True] / "scalars/loss.csv"
    ).read_text()
    plain, both = (json.loads((runs[k] / "tests.json").read_text()) for k in (False, True))
    for round_plain, round_both in zip(plain, both, strict=True):
        assert [e["noisy"] for e in round_both["episodes"]] == [False, False, True, True]
        assert round_both["episodes"][:2] == round_plain["episodes"]
        assert mean_score(round_both) == pytest.approx(
            (mean_score(round_both, noisy=False) + mean_score(round_both, noisy=True)) / 2
        )
    summaries = [json.loads((runs[k] / "summary.json").read_text()) for k in (False, True)]
    assert "final_test_score_noisy" not in summaries[0]
    assert [summaries[1][f"final_test_score_{d}"] for d in ("clean", "noisy")] == [
        mean_score(both[-1], noisy=False),
        mean_score(both[-1], noisy=True),
    ]
    rows = (runs[True] / "scalars/test_score_noisy.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in rows] == ["30", "60"]
    assert not (runs[False] / "scalars/test_score_noisy.csv").exists()
    # Fig. 6 draws the clean and the noisy episodes' scores beside their mean.
    from qexplore.experiments import figures as plots

    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, plt: figures.append(fig) or path)
    for noisy_too in (False, True):
        plots.plot_run(runs[noisy_too], "straight")
    fig6 = [f for f in figures if f.axes[0].get_title().startswith("Fig. 6")]
    assert [[line.get_label() for line in f.axes[0].get_lines()] for f in fig6] == [
        ["all test episodes"],
        ["all test episodes", "clean depth", "noisy depth"],
    ]
    from qexplore.experiments import report

    monkeypatch.setattr(report, "write_video", lambda *args, **kwargs: None)
    results = write_results(runs[True], video_steps=5)[0].read_text()
    last = both[-1]
    assert (
        f"| 60 | {mean_score(last):.1f} (clean {mean_score(last, False):.1f}, noisy "
        f"{mean_score(last, True):.1f}) |"
    ) in results
    assert (
        f"the clean episodes alone score {mean_score(last, False):.1f} in the final round "
        f"and {max(mean_score(t, False) for t in both):.1f} at best"
    ) in results


def _identity_actor():
    """A Q-value actor whose Q-values are its input ``features``: hand-made Q-values."""
    net = torch.nn.Linear(3, 3, bias=False)
    net.weight.data.copy_(torch.eye(3))
    return QValueActor(net, in_keys=["features"], spec=SPEC)


def test_expert_margin_is_dqfds_large_margin_loss_on_the_experts_command():
    q = torch.tensor(
        [
            [1.0, 0.2, 0.1],  # expert 0 leads by 0.8 >= the margin: 0
            [1.0, 0.9, 0.0],  # expert 0: max(1.0, 0.9 + 0.5, 0.5) - 1.0 = 0.4
            [0.0, 2.0, 1.0],
        ],  # expert 2: max(0.5, 2.0 + 0.5, 1.0) - 1.0 = 1.5
        requires_grad=True,
    )
    batch = TensorDict(features=q, expert_action=torch.tensor([0, 0, 2]), batch_size=[3])
    value = ExpertMarginLoss(_identity_actor(), weight=2.0, margin=0.5)(batch)
    assert math.isclose(float(value.detach()), 2.0 * (0.0 + 0.4 + 1.5) / 3, rel_tol=1e-6)
    value.backward()
    # The expert's command is pushed up and the best other command down, where the margin
    # is not kept; a row that keeps it gives no gradient.
    third = 2.0 / 3
    assert torch.allclose(
        q.grad, torch.tensor([[0.0, 0.0, 0.0], [-third, third, 0.0], [0.0, third, -third]])
    )


def test_previous_action_is_read_by_the_q_network_its_target_and_the_replay_memory():
    config, _ = load_config("paper", ["model.previous_action=true"])
    env = make_env(config.env, seed=0, model=config.model)
    try:
        actor = make_actor(config, env)
        td = env.reset()
        assert td["previous_action"] == 1
        net = actor.module[0].module
        assert net.mlp[0].in_features == 64 * 15 * 20 + 3  # one-hot beside the features
        q = [
            actor(td.clone().set("previous_action", torch.tensor(a)))["action_value"]
            for a in range(3)
        ]
        assert not torch.allclose(q[0], q[1]) and not torch.allclose(q[1], q[2])
        with pytest.raises(ValueError, match="pass previous_action"):
            net(td["features"])
        with pytest.raises(ValueError, match="does not swap the previous command"):
            mirrored_qvalue_actor(actor, env.action_spec)
        with pytest.raises(ValueError, match="cannot be driven mirrored.*previous_action"):
            mirror_actor(actor, env, config.model)  # refused on the config, as compare does
    finally:
        env.close()
    end_to_end = DepthQNetwork(previous_action=True)
    depth = torch.rand(2, 1, 120, 160) * 3
    assert not torch.allclose(
        end_to_end(depth, torch.tensor([0, 0])), end_to_end(depth, torch.tensor([2, 2]))
    )
    assert end_to_end(depth[0], torch.tensor(1)).shape == (3,)  # unbatched too
    # The TD target reads the next state's previous command (the command taken).
    torch.manual_seed(0)
    small = make_qvalue_actor(SPEC, (8, 8, 8), in_features=4, previous_action=True)
    loss, _ = make_loss(config, small)
    batch = _batch()
    batch["previous_action"] = torch.randint(3, (16,))
    errors = []
    for a in range(3):
        batch["next", "previous_action"] = torch.full((16,), a)
        loss(batch)
        errors.append(batch["td_error"].clone())
    alive = ~batch["next", "terminated"].view(-1)
    assert not torch.allclose(errors[0][alive], errors[2][alive])
    assert torch.equal(errors[0][~alive], errors[2][~alive])  # no bootstrap, no dependence
    buffer = make_replay_buffer(config, (4,))
    batch["next", "truncated"] = torch.zeros(16, 1, dtype=torch.bool)
    buffer.extend(batch)
    sample = buffer.sample()
    assert torch.equal(sample["next", "previous_action"], torch.full((32,), 2))
    assert set(sample["previous_action"].tolist()) <= {0, 1, 2}


def test_expert_margin_needs_expert_labels_and_changes_the_gradient_step(tmp_path):
    with pytest.raises(KeyError, match="expert_labels=True"):
        ExpertMarginLoss(_identity_actor(), 1.0, 0.5)(
            TensorDict(features=torch.zeros(2, 3), batch_size=[2])
        )
    runs = {}
    for weight in (0.0, 1.0):
        config, _ = load_config(
            "tuned", [*SHORT_RUN, "env.world=procedural", f"loss.expert_margin_weight={weight}"]
        )
        train(config, tmp_path / str(weight), progress=False)
        runs[weight] = torch.load(
            tmp_path / str(weight) / "checkpoints/iter_000040.pt", weights_only=True
        )["actor"]
    # The same data up to the first gradient step, then other weights; the margin is logged.
    assert any(not torch.equal(runs[0.0][k], runs[1.0][k]) for k in runs[0.0])
    margins = (tmp_path / "1.0/scalars/expert_margin.csv").read_text().split()
    assert len(margins) > 20 and all(float(row.split(",")[1]) >= 0 for row in margins)
    assert not (tmp_path / "0.0/scalars/expert_margin.csv").exists()
