"""What a policy drives in, and the policy: the corridor env with its perception pipeline.

[`make_env()`][qexplore.pipeline.make_env] is one corridor with depth downsampling, optional
noise and the frozen CNN; [`make_training_env()`][qexplore.pipeline.make_training_env] steps
N corridors in worker processes with the CNN run once per step for all of them;
[`make_driving_env()`][qexplore.pipeline.make_driving_env] is the env a trained policy is
evaluated in. [`make_actor()`][qexplore.pipeline.make_actor] and
[`load_actor()`][qexplore.pipeline.load_actor] give the Q-network actor for such an env.
"""

from qexplore.pipeline.actors import load_actor, make_actor
from qexplore.pipeline.envs import (
    CNN_INPUT,
    CorridorPipeline,
    make_driving_env,
    make_env,
    make_training_env,
    make_worker_env,
)
from qexplore.pipeline.workers import CorridorWorkers

__all__ = [
    "CNN_INPUT",
    "CorridorPipeline",
    "CorridorWorkers",
    "load_actor",
    "make_actor",
    "make_driving_env",
    "make_env",
    "make_training_env",
    "make_worker_env",
]
