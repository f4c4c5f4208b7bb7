"""``collector.overlap``: the gradient steps run while the corridor workers step."""

import pytest
import torch

from qexplore.trainers import dqn
from qexplore.trainers.config import load_config
from qexplore.trainers.envs import CorridorWorkers, make_training_env
from tests.trainers.test_parallel import SECTION
from tests.trainers.test_resume import RESUMABLE, _crash_at_update, _same_run


def test_run_while_stepping_runs_the_task_once_during_the_next_step_only():
    env = make_training_env(SECTION, seed=0, num_envs=1, in_workers=True)
    ran = []
    try:
        assert isinstance(env.base_env, CorridorWorkers)
        td = env.reset()
        env.base_env.run_while_stepping(lambda: ran.append(env.base_env._step_task is None))
        env.reset()  # a reset is a round trip to the workers too, but not a step
        assert ran == []
        td = env.step(td.set("action", torch.tensor([1])))
        env.step(td["next"].set("action", torch.tensor([1])))
        assert ran == [True]  # once, during the first step
    finally:
        env.close(raise_if_closed=False)


def _record_updates(monkeypatch):
    """Per gradient step: the replay memory's size, and whether the workers were stepping."""
    records, stepping = [], [False]
    real_updates, real_wait = dqn._updates, CorridorWorkers._wait_for_workers

    def updates(config, buffer, *args):
        records.append((len(buffer), stepping[0]))
        return real_updates(config, buffer, *args)

    def wait(self, workers_range):
        stepping[0] = True
        try:
            return real_wait(self, workers_range)
        finally:
            stepping[0] = False

    monkeypatch.setattr(dqn, "_updates", updates)
    monkeypatch.setattr(CorridorWorkers, "_wait_for_workers", wait)
    return records


@pytest.mark.parametrize("overlap", [False, True])
def test_overlap_moves_the_update_into_the_step_and_before_its_transition(overlap, tmp_path,
                                                                          monkeypatch):
    records = _record_updates(monkeypatch)
    config = load_config("paper", ["collector.iterations=12", "buffer.batch_size=4",
                                   "eval.test_interval=12", "eval.test_episodes=1",
                                   "eval.test_max_steps=5", "eval.qvalue_states=4",
                                   f"collector.overlap={str(overlap).lower()}"])[0]
    dqn.train(config, tmp_path / "run", progress=False)
    # Algorithm 1 stores iteration k's transition, then updates on k transitions, after
    # the step; overlapped, iteration k updates during its step, on the k - 1 before it.
    assert records == ([(k, False) for k in range(1, 13)] if not overlap
                       else [(k - 1, True) for k in range(1, 13)])
    first_loss = (tmp_path / "run" / "scalars" / "loss.csv").read_text().splitlines()[0]
    assert first_loss.split(",")[0] == ("5" if overlap else "4")  # the first full minibatch


def test_overlapped_run_resumes_to_identical_parameters(tmp_path, monkeypatch):
    config = load_config("paper", RESUMABLE + ["collector.overlap=true"])[0]
    dqn.train(config, tmp_path / "uninterrupted", progress=False)
    run = tmp_path / "run"
    _crash_at_update(monkeypatch, call=45)  # during iteration 53's step, after the point at 40
    with pytest.raises(KeyboardInterrupt):
        dqn.train(config, run, progress=False)
    monkeypatch.undo()
    dqn.train(config, run, progress=False, resume=True)
    assert _same_run(tmp_path / "uninterrupted", run) == (True, True, True)
