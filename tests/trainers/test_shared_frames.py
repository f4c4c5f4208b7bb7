"""SharedFrames: each observation stored once, transitions sampled back exactly."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from qexplore.config import load_config
from qexplore.trainers.replay import ResumableMultiStep, make_replay_buffer
from qexplore.trainers.shared_frames import FlattenSteps, SharedFrames, ring_size


def _stream_batches(streams, steps, batches, episode_ends, max_steps, seed=0):
    """Collector-like batches [streams, steps]: obs(t+1) = next obs(t) unless an episode ended.

    ``action`` numbers the transitions. Frames are multiples of 1/16 in [0, 4), which float16
    keeps exactly.
    """
    generator = torch.Generator().manual_seed(seed)

    def frame():
        return (torch.randint(0, 64, (2, 3), generator=generator) / 16).float()

    current, length, number, out = [frame() for _ in range(streams)], [0] * streams, 0, []
    for _ in range(batches):
        rows = []
        for s in range(streams):
            row = []
            for _ in range(steps):
                length[s] += 1
                truncated = length[s] == max_steps
                terminated = not truncated and bool(
                    torch.rand((), generator=generator) < episode_ends
                )
                nxt = frame()
                row.append(
                    TensorDict(
                        {
                            "features": current[s],
                            "action": torch.tensor(number),
                            "next": {
                                "features": nxt,
                                "terminated": torch.tensor([terminated]),
                                "truncated": torch.tensor([truncated]),
                                "done": torch.tensor([terminated or truncated]),
                                "reward": torch.tensor([1.0]),
                            },
                        },
                        [],
                    )
                )
                number += 1
                current[s] = nxt
                if terminated or truncated:
                    current[s], length[s] = frame(), 0
            rows.append(torch.stack(row))
        out.append(torch.stack(rows))
    return out


@pytest.mark.parametrize("streams, steps", [(1, 1), (2, 1), (3, 2)])
def test_sampled_transitions_equal_the_collected_ones(streams, steps):
    size, max_steps = 50, 6
    frames = SharedFrames(ring_size(size, streams, steps, max_steps), (2, 3), streams=streams)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(size), batch_size=size)
    buffer.append_transform(FlattenSteps())  # inv() runs last to first: frames, then flatten
    buffer.append_transform(frames)
    batches = _stream_batches(streams, steps, batches=80, episode_ends=0.15, max_steps=max_steps)
    for batch in batches:
        buffer.extend(batch)
    expected = torch.cat([b.reshape(-1) for b in batches])
    expected = expected[torch.argsort(expected["action"])][-size:]  # the newest, by number
    stored = buffer[:]  # indexing applies the transform like sample() does
    stored = stored[torch.argsort(stored["action"])]
    assert torch.equal(stored["action"], expected["action"])
    assert expected["next", "truncated"].any() and expected["next", "terminated"].any()
    assert torch.equal(stored["features"], expected["features"])
    terminated = expected["next", "terminated"].reshape(-1)
    assert torch.equal(
        stored["next", "features"][~terminated], expected["next", "features"][~terminated]
    )
    # A terminated transition's next observation is its own (the loss multiplies it by 0).
    assert torch.equal(stored["next", "features"][terminated], expected["features"][terminated])
    assert stored["features"].dtype == torch.float32


def test_each_frame_is_written_once():
    frames = SharedFrames(100, (2, 3))
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(40), batch_size=8)
    buffer.append_transform(FlattenSteps())
    buffer.append_transform(frames)
    batches = _stream_batches(1, 1, batches=30, episode_ends=0.0, max_steps=1000)
    for batch in batches:
        buffer.extend(batch)
    assert int(frames.written) == 31  # the first observation, then one per transition
    assert "features" not in buffer.storage[:].keys()


def test_a_ring_too_small_is_an_error_not_wrong_data():
    frames = SharedFrames(10, (2, 3))
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(40), batch_size=40)
    buffer.append_transform(FlattenSteps())
    buffer.append_transform(frames)
    for batch in _stream_batches(1, 1, batches=30, episode_ends=0.0, max_steps=1000):
        buffer.extend(batch)
    with pytest.raises(RuntimeError, match="overwritten"):
        buffer.sample()


def test_wrong_stream_count_is_a_clear_error():
    frames = SharedFrames(10, (2, 3), streams=2)
    with pytest.raises(ValueError, match="made for 2 stream"):
        frames.inv(_stream_batches(3, 1, 1, 0.0, 1000)[0])


@pytest.mark.parametrize("streams", [1, 2])
def test_n_step_transitions_equal_torchrl_multistep_on_full_observations(streams):
    # The same batches through TorchRL's MultiStepTransform with observations stored whole,
    # and with SharedFrames underneath: the sampled n-step transitions must be the same.
    size, max_steps, n = 60, 7, 3
    batches = _stream_batches(streams, 1, batches=80, episode_ends=0.15, max_steps=max_steps)
    frames = SharedFrames(
        ring_size(size, streams, 1, max_steps, delay=n - 1), (2, 3), streams=streams
    )
    compact = TensorDictReplayBuffer(storage=LazyTensorStorage(size), batch_size=size)
    reference = TensorDictReplayBuffer(storage=LazyTensorStorage(size), batch_size=size)
    for t in (FlattenSteps(), ResumableMultiStep(n, 0.9), frames):
        compact.append_transform(t)
    for t in (FlattenSteps(), ResumableMultiStep(n, 0.9)):
        reference.append_transform(t)
    for batch in batches:
        compact.extend(batch.clone())
        reference.extend(batch.clone())
    got, want = compact[:], reference[:]
    got, want = got[torch.argsort(got["action"])], want[torch.argsort(want["action"])]
    assert torch.equal(got["action"], want["action"]) and len(got) == size
    assert (want["steps_to_next_obs"] > 1).any()
    for key in ("features", ("next", "reward"), "steps_to_next_obs", ("next", "done")):
        assert torch.equal(got[key], want[key]), key
    live = ~want["next", "terminated"].reshape(-1)  # terminated next maps are never read
    assert torch.equal(got["next", "features"][live], want["next", "features"][live])


def test_multistep_state_travels_with_the_buffer_state_dict():
    batches = _stream_batches(1, 1, batches=5, episode_ends=0.0, max_steps=1000)
    first, second = ResumableMultiStep(3, 0.9), ResumableMultiStep(3, 0.9)
    for batch in batches:
        first.inv(batch)
    second.load_state_dict(first.state_dict())
    following = _stream_batches(1, 1, batches=6, episode_ends=0.0, max_steps=1000)[5]
    assert torch.equal(
        first.inv(following.clone())["next", "reward"],
        second.inv(following.clone())["next", "reward"],
    )


def test_an_n_step_window_that_reaches_a_collision_is_terminated():
    # Steps 0..4 of one episode, collision at step 2: transition 0's 3-step window ends in it.
    done = [False, False, True, False, False]
    steps = TensorDict(
        {
            "features": torch.arange(5.0).view(5, 1),
            "action": torch.arange(5),
            "next": {
                "features": torch.arange(1.0, 6.0).view(5, 1),
                "reward": torch.tensor([[1.0], [1.0], [-50.0], [1.0], [1.0]]),
                "terminated": torch.tensor(done).view(5, 1),
                "truncated": torch.zeros(5, 1, dtype=torch.bool),
                "done": torch.tensor(done).view(5, 1),
            },
        },
        [5],
    )
    out = ResumableMultiStep(3, 0.5).inv(steps.unsqueeze(0))[0]
    assert out["next", "terminated"].view(-1).tolist() == [True, True]
    assert out["next", "reward"].view(-1).tolist() == [1 + 0.5 - 50 * 0.25, 1 - 50 * 0.5]
    assert out["steps_to_next_obs"].tolist() == [3, 2]


@pytest.mark.parametrize("n_steps", [1, 3])
def test_the_run_buffer_stores_only_what_the_loss_reads(n_steps):
    config, _ = load_config(
        "paper",
        [
            f"loss.n_steps={n_steps}",
            "buffer.size=20",
            "buffer.batch_size=8",
            "env.max_episode_steps=6",
        ],
    )
    buffer = make_replay_buffer(config, (2, 3))
    for batch in _stream_batches(1, 1, batches=30, episode_ends=0.15, max_steps=6):
        extra = {"pose": torch.zeros(1, 1, 3), "action_value": torch.zeros(1, 1, 3)}
        buffer.extend(batch.update(extra).set(("next", "pose"), torch.zeros(1, 1, 3)))
    stored = set(buffer.storage[:].keys(include_nested=True, leaves_only=True))
    assert not stored & {"pose", "action_value", ("next", "pose")}
    assert stored >= {
        "obs_frame",
        "action",
        ("next", "next_frame"),
        ("next", "reward"),
        ("next", "done"),
        ("next", "terminated"),
        ("next", "truncated"),
    }
    sample = buffer.sample()
    assert sample["features"].shape == sample["next", "features"].shape == (8, 2, 3)
