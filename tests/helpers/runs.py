"""Tiny training configs, crashes injected into training, run folders compared, and hand-made
run folders and plans: what several test modules train with or check runs by."""

import json

import torch
import yaml

#: 60 iterations on the paper preset's straight corridor: weights at 30 and 60 (the
#: evaluation rounds', 2 episodes of at most 20 steps each), Adam at 1e-3. The session's
#: ``short_run`` (tests/conftest.py) is trained with these.
SHORT = [
    "collector.iterations=60",
    "buffer.size=50",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=20",
    "eval.interval=30",
    "eval.episodes=2",
    "eval.max_steps=20",
    "eval.qvalue_states=8",
    "exploration.annealing_iterations=30",
    "optim.optimizer=adam",
    "optim.lr=1e-3",
]

#: 40 iterations with checkpoints, resume points and evaluation rounds (2 episodes of at
#: most 20 steps) every 20: what ``qexplore reproduce`` and ``compare`` plans train in tests.
TINY = [
    "collector.iterations=40",
    "buffer.size=40",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=20",
    "eval.resume_interval=20",
    "eval.interval=20",
    "eval.episodes=2",
    "eval.max_steps=20",
    "eval.qvalue_states=8",
]

#: 60 iterations with every piece that has state: depth noise and jittered starts (simulator
#: and noise generators), random warm-up frames, annealed exploration, Adam moments, a
#: hard-updated double-DQN target. Resume points every 20 iterations, evaluation rounds at 30
#: and 60, every checkpoint kept: a stopped run resumed must end as :func:`same_run` says.
RESUMABLE = [
    "collector.iterations=60",
    "buffer.size=40",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=20",
    "eval.resume_interval=20",
    "eval.interval=30",
    "eval.episodes=2",
    "eval.max_steps=15",
    "eval.qvalue_states=8",
    "env.noise=true",
    "env.start_jitter_xy=0.05",
    "exploration.annealing_iterations=40",
    "optim.optimizer=adam",
    "optim.lr=1e-3",
    "loss.target_update=hard",
    "loss.target_update_interval=7",
    "loss.double_dqn=true",
    "collector.init_random_frames=10",
    "eval.keep_weights=all",
]


def crash_at_update(monkeypatch, call):
    """Make the ``call``-th gradient step raise, as a crash in the middle of an iteration.

    Args:
        monkeypatch: The test's ``monkeypatch``; its ``undo()`` ends the crashes.
        call: Which gradient step raises ``KeyboardInterrupt`` (1 is the first).
    """
    from qexplore.trainers.learner import Learner

    real, calls = Learner.gradient_step, [0]

    def update(*args):
        calls[0] += 1
        if calls[0] == call:
            raise KeyboardInterrupt("injected crash")
        return real(*args)

    monkeypatch.setattr(Learner, "gradient_step", update)


def same_run(a, b):
    """Compare two finished :data:`RESUMABLE` runs.

    Args:
        a: One run folder.
        b: The other.

    Returns:
        ``(same_weights, same_logs, same_tests)``: whether their weights of iteration 60, their
        loss, test score and left Q-value logs, and their ``tests.json`` are equal.
    """
    weights_a = torch.load(a / "checkpoints" / "iter_000060.pt", weights_only=True)["actor"]
    weights_b = torch.load(b / "checkpoints" / "iter_000060.pt", weights_only=True)["actor"]
    same_weights = all(torch.equal(weights_a[k], weights_b[k]) for k in weights_a)
    same_logs = all(
        (a / "scalars" / f).read_text() == (b / "scalars" / f).read_text()
        for f in ("loss.csv", "test_score.csv", "q_left.csv")
    )
    same_tests = json.loads((a / "tests.json").read_text()) == json.loads(
        (b / "tests.json").read_text()
    )
    return same_weights, same_logs, same_tests


def fake_ranked_run(tmp_path):
    """A run folder ``p_seed0`` with empty checkpoints at 20 and 40 whose evaluation rounds
    rank 20 first (scores 100 and 5), never loaded.

    Args:
        tmp_path: The folder it is made in.

    Returns:
        ``(run, names)``: the run folder, and ``names(choice)``, the checkpoint file names
        that compare's ``--checkpoint choice`` drives.
    """
    run = tmp_path / "p_seed0"
    (run / "checkpoints").mkdir(parents=True)
    for iteration in (20, 40):
        (run / "checkpoints" / f"iter_{iteration:06d}.pt").write_bytes(b"")
    rounds = [
        {"iteration": 20, "episodes": [{"score": 100.0}]},
        {"iteration": 40, "episodes": [{"score": 5.0}]},
    ]
    (run / "tests.json").write_text(json.dumps(rounds))
    (run / "config.yaml").write_text("")  # a run folder to compare's eyes

    def names(choice):
        from qexplore.experiments.compare_policies import Policy

        return [path.name for path in Policy("p", 0, run, choice).checkpoint_paths()]

    return run, names


def tiny_plan(path, overrides=(), seeds=(0, 1)):
    """Write a compare plan of one policy, ``tiny``: :data:`TINY` on the circular corridor.

    Args:
        path: The plan file to write.
        overrides: Config overrides after :data:`TINY`.
        seeds: The plan's seeds.

    Returns:
        ``path``. The plan's worlds are straight, two held-out networks and
        ``tests/data/square_loop.map`` (relative: run from the repository root).
    """
    path.write_text(
        yaml.safe_dump(
            {
                "seeds": list(seeds),
                "worlds": ["straight", "heldout:2", "tests/data/square_loop.map"],
                "policies": {
                    "tiny": {
                        "preset": "paper",
                        "world": "circular",
                        "overrides": [*TINY, *overrides],
                    }
                },
            }
        )
    )
    return path
