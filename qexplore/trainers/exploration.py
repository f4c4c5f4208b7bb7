"""Stage 2's exploration: epsilon-greedy commands, annealed over the run's first iterations.

[`train()`][qexplore.trainers.dqn.train] hands `make_exploration`'s module to the collector's
policy (`qexplore.models.EGreedyPolicy`) and steps it by the frames of each iteration.
"""

from __future__ import annotations

from typing import Any

import torch
from torchrl.modules import EGreedyModule

from qexplore.config import TrainConfig


def make_exploration(config: TrainConfig, action_spec: Any, device: torch.device) -> EGreedyModule:
    """Epsilon-greedy exploration annealed over ``exploration.annealing_iterations`` iterations.

    ``EGreedyModule`` counts frames: an iteration collects ``collector.frames_per_iteration``
    frames in each of ``collector.envs_per_iteration`` envs.
    """
    c, e = config.collector, config.exploration
    frames_per_iteration = c.frames_per_iteration * c.envs_per_iteration
    return EGreedyModule(
        action_spec.to(device),
        eps_init=e.eps_init,
        eps_end=e.eps_end,
        annealing_num_steps=e.annealing_iterations * frames_per_iteration,
    ).to(device)
