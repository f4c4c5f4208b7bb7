"""Env steps/s: a raw PyBullet loop vs the core vs CorridorEnv vs the Gymnasium env.

Every variant replays the same 131-step centre-line lap of ``circular`` (deterministic, so
all variants render the same images) and resets after it. The raw loop is hand-written
PyBullet calls (wheel velocities, physics substeps, pose, view matrix, camera render, depth
conversion, contact query) with no qexplore code in the timed part. Rounds are interleaved
and the best round of each variant is kept, so machine noise hits all variants alike.

    python benchmarks/env_throughput.py [--rounds 5] [--sizes 160x120 640x480]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import pybullet
import torch

from qexplore.envs import CorridorConfig, CorridorEnv, CorridorGymEnv, CorridorSim
from qexplore.envs.calibration import centreline_action
from qexplore.envs.camera import buffer_to_metric, projection_matrix


def lap_actions(config: CorridorConfig) -> list[int]:
    sim = CorridorSim("circular", config)
    result, actions = sim.reset(), []
    for _ in range(131):
        actions.append(centreline_action(sim.world, result.pose, config))
        result = sim.step(actions[-1])
        if result.terminated:
            raise RuntimeError("the calibration lap crashed; the benchmark needs a full lap")
    sim.close()
    return actions


def raw_loop(config: CorridorConfig, actions: list[int]) -> float:
    sim = CorridorSim("circular", config)  # only builds the scene; the loop is raw PyBullet
    c, body, floor = sim.client, sim.robot.body, sim.floor
    wheels = [0, 1]
    proj = projection_matrix(config.hfov_deg, config.vfov_deg)
    offset = np.array([config.camera_forward, 0, config.camera_height - config.wheel_radius])
    state = c.saveState()
    half, r = config.wheel_separation / 2, config.wheel_radius
    start = time.perf_counter()
    c.restoreState(state)
    sim.robot.place(*sim.world.start)
    for action in actions:
        w = (1.0, 0.0, -1.0)[action] * config.angular_speed
        v = config.linear_speed
        c.setJointMotorControlArray(
            body,
            wheels,
            pybullet.VELOCITY_CONTROL,
            targetVelocities=[(v - w * half) / r, (v + w * half) / r],
            forces=[5.0, 5.0],
        )
        for _ in range(config.substeps):
            c.stepSimulation()
        pos, quat = c.getBasePositionAndOrientation(body)
        rot = np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3)
        eye = np.asarray(pos) + rot @ offset
        view = c.computeViewMatrix(eye.tolist(), (eye + rot[:, 0]).tolist(), rot[:, 2].tolist())
        img = c.getCameraImage(
            config.width,
            config.height,
            view,
            proj,
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            shadow=0,
        )
        depth = buffer_to_metric(np.reshape(img[3], (config.height, config.width)))
        float(depth.min())
        any(p[2] != floor for p in c.getContactPoints(bodyA=body))
    elapsed = time.perf_counter() - start
    sim.close()
    return len(actions) / elapsed


def core_loop(config: CorridorConfig, actions: list[int]) -> float:
    sim = CorridorSim("circular", config)
    start = time.perf_counter()
    sim.reset()
    for action in actions:
        sim.step(action)
    elapsed = time.perf_counter() - start
    sim.close()
    return len(actions) / elapsed


def torchrl_loop(config: CorridorConfig, actions: list[int]) -> float:
    env = CorridorEnv("circular", config=config)
    tensors = [torch.tensor(a) for a in actions]
    start = time.perf_counter()
    td = env.reset()
    for action in tensors:
        td.set("action", action)
        td = env.step(td)["next"]
    elapsed = time.perf_counter() - start
    env.close()
    return len(actions) / elapsed


def gym_loop(config: CorridorConfig, actions: list[int]) -> float:
    env = CorridorGymEnv("circular", config=config)
    start = time.perf_counter()
    env.reset(seed=0)
    for action in actions:
        env.step(action)
    elapsed = time.perf_counter() - start
    env.close()
    return len(actions) / elapsed


VARIANTS = {
    "raw PyBullet loop": raw_loop,
    "CorridorSim (core)": core_loop,
    "CorridorEnv (TorchRL)": torchrl_loop,
    "CorridorGymEnv": gym_loop,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--sizes", nargs="+", default=["160x120", "640x480"])
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"{torch.get_num_threads()} torch thread, pybullet {pybullet.getAPIVersion()}"
    )
    for size in args.sizes:
        width, height = (int(v) for v in size.split("x"))
        config = CorridorConfig(width=width, height=height, max_episode_steps=None)
        actions = lap_actions(config)
        rounds = args.rounds if width * height <= 160 * 120 * 4 else max(1, args.rounds // 2)
        best = {name: 0.0 for name in VARIANTS}
        for _ in range(rounds):
            for name, loop in VARIANTS.items():
                best[name] = max(best[name], loop(config, actions))
        raw = best["raw PyBullet loop"]
        print(f"\n{width} x {height}, {len(actions)} steps x {rounds} rounds (best round)")
        print(f"| {'variant':<24} | {'steps/s':>8} | {'vs raw':>6} |")
        print(f"|{'-' * 26}|{'-' * 10}|{'-' * 8}|")
        for name, value in best.items():
            print(f"| {name:<24} | {value:8.1f} | {value / raw:6.2f} |")


if __name__ == "__main__":
    main()
