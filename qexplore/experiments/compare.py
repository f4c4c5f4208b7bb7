"""``qexplore compare``: the project's benchmark of policies across worlds and depth noise.

A comparison is a set of policies, each a label with one trained run per seed, evaluated on a
set of worlds with clean and with noisy depth (``DepthNoise`` at its default strength). Policies
come from run folders that exist (``--runs``), from the zoo (``zoo:NAME``, driven with the
checkpoint it was packed with), from the baselines (``--baselines``,
:mod:`~qexplore.experiments.baselines`), or from a plan file that says how to train them
(``--plan``, see ``configs/plans/compare.yaml``; its entries may name zoo policies and baselines
too); planned runs that are missing are trained first, several at a time, and finished ones are
reused. Each run is evaluated with its newest checkpoint, with ``checkpoint="best"``
(``--checkpoint best``) with that of its best evaluation round, or with ``checkpoint="best:K"`` with
its K best rounds' weights together, a snapshot ensemble that acts on their mean Q-values.
``mirror="on"`` (``--mirror on``) drives each policy left-right symmetric
(:class:`~qexplore.models.MirrorAveragedQ`), ``"both"`` as it is and symmetric, labelled
``<label>+mirror``.

Every episode is scored with the paper's reward and measured in what a user of an explorer cares
about: steps before a collision (capped), whether it collided, the distance driven and the floor
area covered (distinct 0.5 m cells visited). Per policy, these are averaged over the worlds of
each group (a built-in world, the held-out procedural networks, the map files) and then given as
mean and spread over the training seeds; survival also with its 95 % interval, a stratified
bootstrap over seeds and episodes (:mod:`~qexplore.experiments.intervals`). The output folder
gets ``compare.md`` (the table), ``compare.json`` (every episode), ``compare.png`` (survival
rate per group, clean beside noisy) and ``compare_profiles.png`` (the share of episodes still
driving after each number of steps); ``episodes/`` caches each policy's episodes per world, so
running a comparison again, or with a policy added, drives only what changed.

This module drives the episodes and writes the report; the policies and their episodes are in
:mod:`~qexplore.experiments.compare_policies`, the per-group summary in
:mod:`~qexplore.experiments.compare_summary` and the Markdown of ``compare.md`` in
:mod:`~qexplore.experiments.compare_tables`.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from qexplore._atomic import atomic_path
from qexplore._pool import task_results
from qexplore._progress import progress_bar
from qexplore.envs.world_groups import world_groups
from qexplore.evaluation import run_episodes
from qexplore.experiments.baselines import baseline_env
from qexplore.experiments.compare_policies import (
    Policy,
    PolicyEpisode,
    checkpoint_count,
    policies_from_runs,
)
from qexplore.experiments.compare_summary import summarise
from qexplore.experiments.compare_tables import report_lines
from qexplore.experiments.figures import plot_profiles, plot_survival
from qexplore.experiments.jobs import train_jobs
from qexplore.experiments.loading import load_policy
from qexplore.experiments.plans import check_mirrorable_policies, read_plan
from qexplore.experiments.sources import (
    BASELINE_PREFIX,
    check_source,
    is_baseline,
    is_depth_blind,
    label_of,
    source_label,
)

NOISE_MODES = ("clean", "noisy", "both")
#: Policies driven as trained, left-right symmetric (``+mirror``), or both.
MIRROR_MODES = ("off", "on", "both")


@dataclass(frozen=True)
class DriveTask:
    """The episodes of one policy in one world with one depth: what a worker drives.

    Attributes:
        policy: The policy.
        checkpoints: Its checkpoint (or zoo weights) files, driven together when several.
        world: The world.
        group: The world's group.
        noisy: Noisy depth.
        episodes: How many episodes.
        max_steps: Step cap of each.
        seed: Seed of the env (start jitter, noise).
        jitter: Start jitter (metres across the start heading, radians).
    """

    policy: Policy
    checkpoints: tuple[Path, ...]
    world: str
    group: str
    noisy: bool
    episodes: int
    max_steps: int
    seed: int
    jitter: tuple[float, float]


def _slug(text: str) -> str:
    """``text`` as a file name, each run of characters but letters, digits and ``_.+-`` a ``_``."""
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", text)


def _cache_file(cache_dir: Path, task: DriveTask) -> Path:
    policy = task.policy
    return (
        cache_dir
        / _slug(f"{policy.name}_seed{policy.seed}")
        / f"{_slug(task.world)}_{'noisy' if task.noisy else 'clean'}.json"
    )


def _cache_key(task: DriveTask) -> list[Any]:
    """What cached episodes must match: checkpoint names, sizes, times and the settings."""
    stats = [(c.name, c.stat()) for c in task.checkpoints]
    files = [[name, stat.st_size, stat.st_mtime_ns] for name, stat in stats]
    return [
        files,
        task.world,
        task.noisy,
        task.episodes,
        task.max_steps,
        task.seed,
        list(task.jitter),
    ]


def _cached(task: DriveTask, cache_dir: Path | None = None) -> list[PolicyEpisode] | None:
    """The cached episodes of one task, or ``None`` if they must be driven.

    The cache holds one file per policy, world and depth mode, keyed by :func:`_cache_key`,
    so a comparison run again, or with a policy added, only drives what changed.
    """
    if cache_dir is None:
        return None
    cached = _cache_file(cache_dir, task)
    if not cached.is_file():
        return None
    try:
        saved = json.loads(cached.read_text())
        if saved.get("key") != _cache_key(task):
            return None
        return [
            replace(PolicyEpisode.from_json(row), group=task.group) for row in saved["episodes"]
        ]
    except (ValueError, TypeError, KeyError, AttributeError):
        return None  # damaged or from another version: driven again and rewritten


def _evaluate_one(task: DriveTask, cache_dir: Path | None = None) -> list[PolicyEpisode]:
    """Worker: drive greedy episodes of one policy in one world and cache them."""
    results = _drive(task)
    if cache_dir is not None:
        cached = _cache_file(cache_dir, task)
        cached.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(cached) as partial:
            partial.write_text(
                json.dumps({"key": _cache_key(task), "episodes": [r.to_json() for r in results]})
            )
    return results


def _drive(task: DriveTask) -> list[PolicyEpisode]:
    policy = task.policy
    changes = {
        "world": task.world,
        "noise": task.noisy,
        "start_jitter_xy": task.jitter[0],
        "start_jitter_yaw": task.jitter[1],
    }
    if is_baseline(policy.source):
        env, actor = baseline_env(str(policy.source), task.seed, task.max_steps, **changes)
    else:
        env, actor = load_policy(
            task.checkpoints, task.seed, task.max_steps, policy.mirror, **changes
        )
    try:
        driven = run_episodes(actor, env, task.episodes, task.max_steps, noisy=task.noisy)
    finally:
        env.close()
    checkpoint = "+".join(c.name for c in task.checkpoints) or str(policy.source)
    # Named as the comparison names the world (a map by its path), not as the env does.
    return [
        PolicyEpisode(
            policy.name,
            policy.seed,
            task.group,
            replace(e, world=task.world, path=None),
            checkpoint,
        )
        for e in driven
    ]


def evaluate(
    policies: Sequence[Policy],
    groups: dict[str, list[str]],
    noise: str = "both",
    episodes: int = 2,
    max_steps: int = 1000,
    seed: int = 0,
    jitter: tuple[float, float] = (0.1, 0.1),
    workers: int = 1,
    progress: bool = True,
    cache_dir: Path | None = None,
) -> list[PolicyEpisode]:
    """Every policy in every world, with clean and/or noisy depth.

    ``cache_dir`` keeps each policy's episodes per world and depth mode (see :func:`_cached`).
    With ``workers`` > 1 the episodes are driven in that many fresh processes, else in this
    one; both with one torch thread, so they are the same episodes.

    Raises:
        ValueError: For an unknown noise mode or no policies.
    """
    if noise not in NOISE_MODES:
        raise ValueError(f"noise must be one of {list(NOISE_MODES)}, got {noise!r}.")
    if not policies:
        raise ValueError("A comparison needs at least one policy (--runs or --plan).")
    modes = {"clean": [False], "noisy": [True], "both": [False, True]}[noise]
    # Each run's checkpoints are chosen once ("best" reads its tests.json), not once per world.
    checkpoints = [p.checkpoint_paths() for p in policies]
    tasks = [
        DriveTask(p, checkpoint, world, group, noisy, episodes, max_steps, seed, jitter)
        for p, checkpoint in zip(policies, checkpoints, strict=True)
        for group, worlds in groups.items()
        for world in worlds
        for noisy in modes
    ]
    # A baseline blind to depth drives the same episodes with noisy depth as with clean: its
    # noisy task copies the clean one (the task before it) instead of driving it again.
    copies = {
        i: i - 1
        for i, task in enumerate(tasks)
        if task.noisy and len(modes) == 2 and is_depth_blind(task.policy.source)
    }
    # Cached episodes are read here; only the others are driven (see task_results).
    per_task = [None if i in copies else _cached(task, cache_dir) for i, task in enumerate(tasks)]
    to_drive = [i for i, done in enumerate(per_task) if done is None and i not in copies]
    bar = progress_bar(
        total=len(tasks),
        initial=len(tasks) - len(to_drive),
        unit="world",
        desc="compare",
        disable=not progress,
    )
    with (
        bar,
        task_results(_evaluate_one, [(tasks[i], cache_dir) for i in to_drive], workers) as driven,
    ):
        for j, done in driven:
            per_task[to_drive[j]] = done
            bar.update()
    for i, clean in copies.items():
        per_task[i] = [
            replace(row, episode=replace(row.episode, noisy=True)) for row in per_task[clean] or []
        ]
    return [episode for done in per_task for episode in done or []]  # in task order


def write_report(
    results: Sequence[PolicyEpisode], out: Path, command: str, wall_time_s: float
) -> Path:
    """``compare.md``, ``compare.json`` and the charts in ``out``; returns the table."""
    out.mkdir(parents=True, exist_ok=True)
    rows = summarise(results)
    with atomic_path(out / "compare.json") as partial:
        partial.write_text(
            json.dumps(
                {
                    "command": command,
                    "wall_time_s": round(wall_time_s, 1),
                    "episodes": [r.to_json() for r in results],
                    "summary": rows,
                },
                indent=1,
                default=str,
            )
        )
    lines = report_lines(rows, command, wall_time_s)
    table = out / "compare.md"
    with atomic_path(table) as partial:  # first: the tables are what hours of driving made
        partial.write_text("\n".join(lines) + "\n")
    try:
        plot_survival(rows, out / "compare.png")
        plot_profiles(rows, out / "compare_profiles.png")
    except ImportError as err:
        for chart in ("compare.png", "compare_profiles.png"):  # an earlier comparison's
            (out / chart).unlink(missing_ok=True)
        with atomic_path(table) as partial:
            partial.write_text("\n".join([*lines, "", f"No chart: {err}"]) + "\n")
    return table


def compare(
    out: str | Path,
    runs: Sequence[str | Path] = (),
    plan: str | Path | None = None,
    worlds: Sequence[str] = (),
    noise: str = "both",
    episodes: int = 2,
    max_steps: int = 1000,
    workers: int = 1,
    progress: bool = True,
    command: str = "qexplore compare",
    checkpoint: str = "final",
    only: Sequence[str] = (),
    mirror: str = "off",
    baselines: Sequence[str] = (),
) -> Path:
    """Train what a plan is missing, evaluate every policy and write the report.

    Everything (plan, configs, worlds, run folders) is checked before any training.
    ``checkpoint`` picks each run's evaluated weights
    (:data:`~qexplore.experiments.compare_policies.CHECKPOINTS`, see :class:`Policy`).
    ``only`` keeps the named policies of the plan (all if empty).
    ``mirror`` (:data:`MIRROR_MODES`) drives the policies as trained, left-right symmetric,
    or both. ``baselines`` (:data:`~qexplore.experiments.sources.BASELINES` names) drive
    beside them, first, and never mirrored.

    Returns:
        The path of ``compare.md``.

    Raises:
        ValueError: For ``only`` without a plan, or any bad input named above.
    """
    out = Path(out)
    if only and plan is None:
        raise ValueError("--policies picks policies of a plan; give the plan with --plan.")
    jobs, plan_worlds, fixed = read_plan(plan, out, only) if plan is not None else ([], [], {})
    groups = world_groups(list(worlds) or plan_worlds)
    if noise not in NOISE_MODES:
        raise ValueError(f"noise must be one of {list(NOISE_MODES)}, got {noise!r}.")
    if mirror not in MIRROR_MODES:
        raise ValueError(f"mirror must be one of {list(MIRROR_MODES)}, got {mirror!r}.")
    checkpoint_count(checkpoint)  # checked before any training, not when the first run is done
    planned = [Policy(label_of(j.run_dir)[0], j.seed, j.run_dir, checkpoint) for j in jobs]
    if checkpoint.startswith("validated"):
        for policy in planned:  # a run still to train has no validation.json: say so first
            if not (Path(policy.source) / "summary.json").is_file():
                raise ValueError(
                    f"--checkpoint {checkpoint} evaluates validated rounds, and "
                    f"{policy.source} is not trained yet: train the plan first "
                    "(e.g. with --checkpoint best), run `qexplore validate` on its "
                    "runs, then compare again."
                )
            policy.checkpoint_paths()  # as policies_from_runs checks run folders
    sources = {
        **{
            source_label(s)[0]: s
            for s in map(check_source, (BASELINE_PREFIX + b for b in baselines))
        },
        **fixed,
    }
    existing = [
        *(
            Policy(label, source_label(source)[1], source, checkpoint)
            for label, source in sources.items()
        ),
        *policies_from_runs(runs, checkpoint),
    ]
    # Before training the plan, not once its first run is driven.
    check_mirrorable_policies(jobs, [p.source for p in existing], mirror)
    start = time.perf_counter()
    if jobs:
        train_jobs(jobs, workers, progress=progress)
    policies = [*planned, *existing]
    fixed_ones = [p for p in policies if is_baseline(p.source)]
    learned = [p for p in policies if not is_baseline(p.source)]
    mirrored = [replace(p, mirror=True) for p in learned]
    policies = [
        *fixed_ones,
        *{"off": learned, "on": mirrored, "both": [*learned, *mirrored]}[mirror],
    ]
    results = evaluate(
        policies,
        groups,
        noise,
        episodes,
        max_steps,
        workers=workers,
        progress=progress,
        cache_dir=out / "episodes",
    )
    return write_report(results, out, command, time.perf_counter() - start)
