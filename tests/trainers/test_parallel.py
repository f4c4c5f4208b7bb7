"""Parallel collection: N corridor workers, one batched CNN call, reproducible and resumable."""

import os
import shutil

import pytest
import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.envs import ParallelEnv
from torchrl.modules import EGreedyModule

from qexplore.config import EnvSection, load_config
from qexplore.models import make_qvalue_actor
from qexplore.pipeline import envs as pipeline_envs
from qexplore.pipeline import make_training_env, workers
from qexplore.trainers import dqn
from tests.helpers.runs import RESUMABLE, crash_at_update, same_run

SECTION = EnvSection(
    world="circular", noise=True, start_jitter_xy=0.05, start_jitter_yaw=0.05, max_episode_steps=12
)  # short episodes: the 40 frames cross resets


def _collect(num_envs, frames=40):
    torch.manual_seed(0)
    env = make_training_env(SECTION, seed=3, num_envs=num_envs)
    actor = make_qvalue_actor(env.action_spec_unbatched, (16, 8, 4))
    policy = TensorDictSequential(
        actor, EGreedyModule(env.action_spec_unbatched, eps_init=0.5, eps_end=0.5)
    )
    collector = Collector(
        env,
        policy,
        frames_per_batch=2 * num_envs,
        total_frames=frames,
        auto_register_policy_transforms=False,
    )
    try:
        return torch.cat([data.reshape(-1) for data in collector])
    finally:
        collector.shutdown()
        env.close(raise_if_closed=False)


def test_two_workers_with_a_seed_give_the_same_transitions_twice():
    first, second = _collect(2), _collect(2)
    for key in (
        "features",
        "action",
        ("next", "features"),
        ("next", "reward"),
        ("next", "terminated"),
        ("next", "truncated"),
        "pose",
    ):
        assert torch.equal(first[key], second[key]), key
    assert first[("next", "done")].any(), "the episodes should cross a reset"
    # The workers are seeded differently, so they do not drive the same episode.
    assert not torch.equal(first["pose"][0::2], first["pose"][1::2])


def test_a_step_and_its_reset_are_one_round_trip_with_torchrls_data(monkeypatch):
    resets = []
    torchrl_reset = ParallelEnv._reset

    def counted_reset(self, *args, **kwargs):
        resets.append(1)
        return torchrl_reset(self, *args, **kwargs)

    monkeypatch.setattr(ParallelEnv, "_reset", counted_reset)
    merged = _collect(2)
    assert merged[("next", "done")].any(), "the episodes should cross a reset"
    assert len(resets) == 1  # the first reset only: later ones came back with their step
    resets.clear()
    monkeypatch.setattr(pipeline_envs, "CorridorWorkers", ParallelEnv)  # TorchRL's two round trips
    torchrl_own = _collect(2)
    assert len(resets) > 1
    for key in (
        "features",
        "action",
        ("next", "features"),
        ("next", "reward"),
        ("next", "done"),
        "pose",
    ):
        assert torch.equal(merged[key], torchrl_own[key]), key


def test_the_cnn_runs_in_the_main_process_on_all_workers():
    env = make_training_env(SECTION, seed=0, num_envs=2)
    try:
        assert isinstance(env.base_env, ParallelEnv)
        td = env.reset()
        assert td["features"].shape == (2, 64, 15, 20) and "depth" not in td.keys()
        assert "features" not in env.base_env.observation_spec.keys()  # workers send depth
        if hasattr(os, "SCHED_BATCH"):  # woken workers wait for the main process to sleep
            for worker in env.base_env._workers:
                assert os.sched_getscheduler(worker.pid) == os.SCHED_BATCH
            assert os.sched_getscheduler(0) != os.SCHED_BATCH
    finally:
        env.close(raise_if_closed=False)


def test_an_env_built_in_the_main_process_leaves_its_scheduling_policy_alone():
    policy = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else None
    assert workers._as_batch_process(dict, seed=1) == {"seed": 1}  # arguments are passed on
    if policy is not None:
        assert os.sched_getscheduler(0) == policy


def test_num_envs_must_be_positive():
    with pytest.raises(ValueError, match="num_envs must be >= 1"):
        make_training_env(SECTION, seed=0, num_envs=0)


@pytest.fixture(scope="module")
def parallel_runs(tmp_path_factory):
    """A 2-worker run that never stopped and one that crashed at iteration 52 (resume point 40)."""
    config = load_config("paper", RESUMABLE + ["collector.num_envs=2"])[0]
    root = tmp_path_factory.mktemp("parallel")
    dqn.train(config, root / "uninterrupted", progress=False)
    with pytest.MonkeyPatch.context() as patch:
        crash_at_update(patch, call=45)
        with pytest.raises(KeyboardInterrupt):
            dqn.train(config, root / "crashed", progress=False)
    return config, root


def test_parallel_run_resumes_to_identical_parameters(parallel_runs, tmp_path):
    config, root = parallel_runs
    run = shutil.copytree(root / "crashed", tmp_path / "run")
    dqn.train(config, run, progress=False, resume=True)
    assert same_run(root / "uninterrupted", run) == (True, True, True)


def test_resume_with_another_num_envs_is_a_clear_error(parallel_runs, tmp_path):
    run = shutil.copytree(parallel_runs[1] / "crashed", tmp_path / "run")
    one_worker = load_config("paper", RESUMABLE)[0]  # num_envs=1
    with pytest.raises(
        ValueError,
        match=r"\(collector.num_envs: 2 -> 1\): was its "
        r"config.yaml edited\?",
    ):
        dqn.train(one_worker, run, progress=False, resume=True)
