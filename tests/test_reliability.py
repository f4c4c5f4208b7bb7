"""Reliability guarantees that span the package: resources, worker lifetime, determinism.

Each test here is listed in docs/reliability.md with the guarantee it proves.
"""

import os
import subprocess
import sys
import textwrap
import time

import pybullet
import pytest
import torch

from qexplore.config import EnvSection, load_config
from qexplore.envs import CorridorEnv
from qexplore.pipeline import make_env
from qexplore.trainers.dqn import train
from tests.helpers.envs import SMALL

needs_proc = pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs Linux /proc")


def _open_fds():
    return len(os.listdir("/proc/self/fd"))


def _rss_mb():
    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _corridor_env():
    return CorridorEnv("straight", **SMALL)


def _transformed_env():  # the training graph's env: downsample, noise, frozen CNN
    return make_env(EnvSection(noise=True, width=80, height=60), seed=0)


@needs_proc
@pytest.mark.parametrize("make", [_corridor_env, _transformed_env], ids=["corridor", "full"])
def test_500_create_step_close_cycles_leak_nothing(make):
    def cycle():
        env = make()
        sim = env.sim if hasattr(env, "sim") else env.base_env.sim
        client = sim.client._client
        env.rollout(3)
        env.close()
        return client

    for _ in range(50):  # warm up lazy imports, allocator pools and caches
        cycle()
    fds, rss = _open_fds(), _rss_mb()
    clients = {cycle() for _ in range(450)}
    assert not any(pybullet.isConnected(physicsClientId=c) for c in clients)
    assert _open_fds() <= fds
    assert _rss_mb() < rss * 1.05, f"RSS grew from {rss:.0f} MB to {_rss_mb():.0f} MB"


_WORKERS = textwrap.dedent("""
    import os, time
    from torchrl.envs import ParallelEnv
    from qexplore.envs import CorridorEnv

    def make():
        return CorridorEnv("straight", width=80, height=60)

    def workers():  # children started by multiprocessing.spawn (not its resource tracker)
        found = []
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                ppid = int(open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[1])
                cmdline = open(f"/proc/{pid}/cmdline").read()
            except OSError:
                continue
            if ppid == os.getpid() and "multiprocessing.spawn" in cmdline:
                found.append(pid)
        return found

    if __name__ == "__main__":
        env = ParallelEnv(2, make)
        env.reset()
        print("WORKERS", *workers(), flush=True)
        time.sleep(600)
""")


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@needs_proc
def test_parallel_env_workers_never_outlive_a_killed_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(_WORKERS)
    parent = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    line = ""
    while not line.startswith("WORKERS"):  # PyBullet prints its own lines to stdout first
        line = parent.stdout.readline()
        assert line or parent.poll() is None, "the parent exited before starting its workers"
    workers = [int(pid) for pid in line.split()[1:]]
    assert len(workers) == 2 and all(_alive(pid) for pid in workers)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    survivors = [pid for pid in workers if _alive(pid)]
    for pid in survivors:
        os.kill(pid, 9)
    assert not survivors, f"workers {survivors} outlived their killed parent"


_ROLLOUT = textwrap.dedent("""
    import hashlib, sys, torch
    from torchrl.envs import ParallelEnv, SerialEnv
    from qexplore.envs import CorridorEnv

    def make():
        return CorridorEnv("circular", width=80, height=60, start_jitter_xy=0.1,
                           start_jitter_yaw=0.1)

    if __name__ == "__main__":
        kind = sys.argv[1]
        env = {"single": make, "serial": lambda: SerialEnv(2, make),
               "parallel": lambda: ParallelEnv(2, make)}[kind]()
        env.set_seed(7)
        torch.manual_seed(7)  # the random policy below
        td = env.rollout(120, break_when_any_done=False)
        env.close()
        digest = hashlib.sha256()
        for key in ("action", ("next", "depth"), ("next", "reward"), ("next", "pose")):
            digest.update(td[key].contiguous().numpy().tobytes())
        print(digest.hexdigest())
""")


@pytest.mark.parametrize("kind", ["single", "serial", "parallel"])
def test_same_seed_same_depth_rewards_actions_across_two_processes(kind, tmp_path):
    script = tmp_path / "rollout.py"
    script.write_text(_ROLLOUT)
    digests = [
        subprocess.run(
            [sys.executable, str(script), kind],
            capture_output=True,
            text=True,
            timeout=300,
            check=True,
        ).stdout.split()[-1]
        for _ in range(2)
    ]
    assert digests[0] == digests[1]


def test_training_repeated_gives_identical_losses_on_cpu(tmp_path):
    # The whole loop (simulator, CNN, exploration, replay, Adam) with smaller hidden layers:
    # the paper's 19200 x 256 first layer would make the gradient steps most of the test's
    # time without adding a source of randomness.
    config, _ = load_config(
        "paper",
        [
            "collector.iterations=500",
            "buffer.size=200",
            "eval.checkpoint_interval=250",
            "model.hidden=[64,32,16]",
            "eval.interval=500",
            "eval.episodes=1",
            "eval.max_steps=20",
            "eval.qvalue_states=8",
            "optim.optimizer=adam",
            "optim.lr=1e-4",
        ],
    )
    losses = []
    for name in ("first", "second"):
        train(config, tmp_path / name, progress=False)
        losses.append((tmp_path / name / "scalars" / "loss.csv").read_text())
    assert len(losses[0].splitlines()) == 500 - 32 + 1
    assert losses[0] == losses[1]
    weights = [
        torch.load(tmp_path / name / "checkpoints" / "iter_000500.pt", weights_only=True)["actor"]
        for name in ("first", "second")
    ]
    assert all(torch.equal(weights[0][key], weights[1][key]) for key in weights[0])
