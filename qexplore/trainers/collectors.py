"""The training collector: TorchRL's ``Collector`` on this machine, or its ``RayCollector``.

``collector.backend=local`` steps ``collector.num_envs`` corridors (one in this process, or a
``ParallelEnv`` of workers, :func:`qexplore.pipeline.make_training_env`) with the policy
in this process. ``collector.backend=ray`` runs ``collector.num_workers`` Ray actors, each a
``Collector`` over its own corridor with the frozen CNN, and sends them the Q-network's
weights every ``ray.weight_update_interval`` iterations; ``ray.address`` picks a Ray started
for the run (``local``) or an existing cluster (``auto`` after ``ray start --head``).
"""

from __future__ import annotations

import functools
import importlib.util
import os
from typing import Any

import torch
from torchrl.collectors import Collector

from qexplore.config import TrainConfig
from qexplore.pipeline import CorridorPipeline, make_env
from qexplore.trainers.losses import uses_expert


def check_ray(config: TrainConfig) -> None:
    """Refuse ``collector.backend=ray`` before any work when Ray is not installed.

    Raises:
        ValueError: If the config asks for Ray and it cannot be imported.
    """
    if config.collector.backend == "ray" and importlib.util.find_spec("ray") is None:
        raise ValueError(
            "collector.backend=ray needs Ray, which is not installed: "
            "pip install 'qexplore[ray]' (or use collector.backend=local)."
        )


def ray_init_config(config: TrainConfig) -> dict[str, Any]:
    """``ray.init`` arguments: a Ray for this run (``local``) or an existing cluster."""
    if config.ray.address != "local":
        return {"address": config.ray.address, "ignore_reinit_error": True}
    workers = config.collector.num_workers * config.ray.cpus_per_worker
    return {
        "num_cpus": max(os.cpu_count() or 1, int(workers + 0.999)),
        "include_dashboard": False,
        "ignore_reinit_error": True,
        "log_to_driver": False,
    }


def make_collector(
    config: TrainConfig,
    env: CorridorPipeline | None,
    policy: Any,
    frames: int,
    random_frames: int,
    device: torch.device,
) -> Any:
    """The collector of ``config.collector.backend`` yielding ``frames`` frames in all.

    Args:
        config: The run's config.
        env: The training env (``local`` backend); ``None`` for Ray, whose actors build theirs.
        policy: Q-network actor followed by the exploration module.
        frames: Total frames to collect (iterations left x frames per iteration).
        random_frames: Frames of random commands at the start (0 for none).
        device: Where the policy runs (``local`` backend; Ray actors run on their CPU).
    """
    c = config.collector
    per_batch = c.frames_per_iteration * c.envs_per_iteration
    if c.backend == "local":
        devices = (
            {}
            if device.type == "cpu"
            else {"policy_device": device, "env_device": "cpu", "storing_device": "cpu"}
        )
        return Collector(
            env,
            policy,
            frames_per_batch=per_batch,
            total_frames=frames,
            init_random_frames=random_frames or None,
            auto_register_policy_transforms=False,
            **devices,
        )
    from torchrl.collectors.distributed import RayCollector

    env_makers = [
        functools.partial(
            make_env,
            config.env,
            config.seed + i,
            model=config.model,
            expert_labels=uses_expert(config),
        )
        for i in range(c.num_workers)
    ]
    return RayCollector(
        env_makers,
        policy,
        frames_per_batch=per_batch,
        total_frames=frames,
        init_random_frames=random_frames or -1,
        sync=True,
        num_collectors=c.num_workers,
        collector_class=Collector,
        collector_kwargs={"auto_register_policy_transforms": False},
        ray_init_config=ray_init_config(config),
        remote_configs={
            "num_cpus": config.ray.cpus_per_worker,
            "memory": config.ray.memory_per_worker_mb * 2**20,
        },
    )


def shutdown_collector(collector: Any, config: TrainConfig) -> None:
    """Stop the collector; for Ray also disconnect (a ``local`` Ray stops with it)."""
    if config.collector.backend == "ray":
        collector.shutdown(shutdown_ray=True)
    else:
        collector.shutdown()
