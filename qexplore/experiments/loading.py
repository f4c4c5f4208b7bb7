"""A trained run loaded for driving: its env, its actor, mirrored or as a snapshot ensemble."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from torchrl.envs import TransformedEnv
from torchrl.modules import QValueActor

from qexplore.config import EnvSection, ModelSection, check_mirrorable
from qexplore.models import ensemble_qvalue_actor, mirrored_qvalue_actor
from qexplore.pipeline import load_actor, make_driving_env
from qexplore.transforms import FrozenCNNFeatures
from qexplore.zoo.catalog import resolve
from qexplore.zoo.weights import load_source_actor


def mirror_actor(actor: QValueActor, env: TransformedEnv, model: ModelSection) -> QValueActor:
    """``actor``, a policy of ``model``, made left-right symmetric (``MirrorAveragedQ``).

    A two-stage actor's env (one with a frozen CNN) must keep the depth
    (``make_env(..., keep_depth=True)``): its mirrored view goes through that CNN.

    Raises:
        ValueError: For a policy that :func:`~qexplore.config.mirror_refusal` refuses.
    """
    check_mirrorable(model)
    cnn = next((t.cnn for t in env.transform if isinstance(t, FrozenCNNFeatures)), None)
    return mirrored_qvalue_actor(actor, env.action_spec, cnn)


def load_run(
    run_or_checkpoint: str | Path,
    seed: int,
    max_steps: int,
    keep_depth: bool = False,
    mirror: bool = False,
    **env_changes: Any,
) -> tuple[Path, EnvSection, TransformedEnv, QValueActor]:
    """Load a trained run: its checkpoint, an env built from its config, and the actor.

    ``run_or_checkpoint`` is a run folder, one of its checkpoints or a zoo policy
    (``zoo:NAME``, :mod:`qexplore.zoo`). ``env_changes``: see
    [`make_driving_env()`][qexplore.pipeline.make_driving_env].
    ``mirror=True`` makes the actor left-right symmetric (:func:`mirror_actor`); the env then
    keeps the depth.

    Raises:
        ValueError: For a missing run, checkpoint, config or zoo policy, damaged weights, or
            a policy that cannot be mirrored.
    """
    checkpoint, config, policy = resolve(run_or_checkpoint)
    env_section, env = make_driving_env(
        config, seed, max_steps, keep_depth or mirror, **env_changes
    )
    try:
        actor = load_source_actor(checkpoint, config, policy, env)
        if mirror:
            actor = mirror_actor(actor, env, config.model)
    except Exception:
        env.close()
        raise
    return checkpoint, env_section, env, actor


def load_policy(
    checkpoints: tuple[Path, ...],
    seed: int,
    max_steps: int,
    mirror: bool = False,
    **env_changes: Any,
) -> tuple[TransformedEnv, QValueActor]:
    """A policy of one checkpoint (or zoo weights file) or several, and an env for driving it.

    Several checkpoints of one run act together on their mean Q-values (a snapshot
    ensemble); ``mirror=True`` then makes that mean left-right symmetric. The env is built
    from the first checkpoint's config; ``env_changes``: see
    [`make_driving_env()`][qexplore.pipeline.make_driving_env].

    Raises:
        ValueError: As :func:`load_run`.
    """
    _, config, _ = resolve(checkpoints[0])
    _, _, env, actor = load_run(checkpoints[0], seed, max_steps, keep_depth=mirror, **env_changes)
    try:
        if len(checkpoints) > 1:
            members = [actor, *(load_actor(c, config, env) for c in checkpoints[1:])]
            actor = ensemble_qvalue_actor(members, env.action_spec)
        if mirror:  # the ensemble's mean Q-values, mirrored
            actor = mirror_actor(actor, env, config.model)
    except Exception:
        env.close()
        raise
    return env, actor
