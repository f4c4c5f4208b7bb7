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
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from qexplore._atomic import atomic_path
from qexplore._pool import task_results
from qexplore._progress import progress_bar
from qexplore.envs.world_groups import world_groups
from qexplore.evaluation import Episode, run_episodes
from qexplore.experiments.baselines import BC_WEIGHTS, baseline_env
from qexplore.experiments.figures import plot_profiles, plot_survival
from qexplore.experiments.intervals import profile_intervals, rate_interval
from qexplore.experiments.jobs import train_jobs
from qexplore.experiments.loading import load_policy
from qexplore.experiments.plans import check_mirrorable_policies, read_plan
from qexplore.experiments.sources import (
    BASELINE_PREFIX,
    baseline_name,
    check_source,
    is_baseline,
    is_depth_blind,
    label_of,
    source_label,
)
from qexplore.models import default_weights_path
from qexplore.runs.layout import find_checkpoint
from qexplore.runs.records import best_checkpoints, validated_rounds
from qexplore.zoo.catalog import find, is_zoo_name

#: Step counts at which the performance profiles (``compare_profiles.png``) are read.
PROFILE_POINTS = 41
NOISE_MODES = ("clean", "noisy", "both")
#: Policies driven as trained, left-right symmetric (``+mirror``), or both.
MIRROR_MODES = ("off", "on", "both")


#: Which checkpoints of a run are evaluated: its newest, that of its best evaluation round, or those
#: of its K best evaluation rounds as one ensemble (mean Q-values); ``validated`` ranks the rounds
#: by ``qexplore validate``'s ``validation.json`` instead of ``tests.json``.
CHECKPOINTS = ("final", "best", "best:K", "validated", "validated:K")


def checkpoint_count(choice: str) -> int:
    """How many checkpoints a :data:`CHECKPOINTS` choice evaluates together.

    Raises:
        ValueError: For anything but ``final``, ``best[:K]`` or ``validated[:K]``, K >= 1.
    """
    if choice in ("final", "best", "validated"):
        return 1
    kind, _, count = choice.partition(":")
    if kind not in ("best", "validated") or not count.isdigit() or int(count) < 1:
        raise ValueError(
            f"checkpoint must be one of {list(CHECKPOINTS)} (K >= 1 evaluation "
            f"rounds), got {choice!r}."
        )
    return int(count)


@dataclass(frozen=True)
class Policy:
    """One trained run of a policy: its label, seed, source and which checkpoints.

    ``source`` is a run folder, a zoo policy (``zoo:NAME``) or a baseline
    (``baseline:NAME``); a zoo policy is one checkpoint, the one it was packed with, and a
    baseline has none, whatever ``checkpoint`` says.

    ``checkpoint="best"`` takes the weights of the run's best evaluation round
    (:func:`~qexplore.runs.records.best_checkpoints`), ``"best:K"`` those of its K best
    rounds, driving on their mean Q-values; ``"validated"`` and ``"validated:K"`` rank the
    rounds by their scores in ``validation.json`` (:mod:`qexplore.experiments.validate`). A run
    trained on procedural corridors tests (and validates) on validation networks, so choosing
    among its checkpoints never looks at the held-out networks it is compared on; a run
    trained in one world tests in that world. ``mirror=True`` drives it left-right symmetric
    (:func:`~qexplore.experiments.loading.mirror_actor`), under the name ``<label>+mirror``.
    """

    label: str
    seed: int
    source: str | Path
    checkpoint: str = "final"
    mirror: bool = False

    def __post_init__(self) -> None:
        checkpoint_count(self.checkpoint)

    @property
    def name(self) -> str:
        """The policy's name in tables and caches: its label, ``+mirror`` when mirrored."""
        return f"{self.label}+mirror" if self.mirror else self.label

    def checkpoint_paths(self) -> tuple[Path, ...]:
        """The checkpoint (or zoo weights) files evaluated, together when more than one."""
        if is_baseline(self.source):  # the CNN a behaviour-cloning baseline reads
            weights = BC_WEIGHTS.get(baseline_name(str(self.source)))
            return (default_weights_path(weights),) if weights else ()
        if is_zoo_name(self.source):
            return (find(str(self.source)).weights,)
        run_dir = Path(self.source)
        if self.checkpoint == "final":
            return (find_checkpoint(run_dir)[0],)
        count = checkpoint_count(self.checkpoint)
        rounds = None
        if self.checkpoint.startswith("validated"):
            rounds = validated_rounds(run_dir)
            if len(rounds) < count:
                raise ValueError(
                    f"{run_dir} has {len(rounds)} validated rounds, fewer than "
                    f"the {count} asked for; validate more (qexplore validate "
                    f"{run_dir} --rounds {count}) or choose fewer."
                )
        return tuple(path for path, _, _ in best_checkpoints(run_dir, count, rounds))


@dataclass(frozen=True)
class PolicyEpisode:
    """One evaluation episode of a policy's training seed in a world group (``compare.json``).

    Attributes:
        label: The policy's name (`Policy.name`).
        seed: Its training seed.
        group: The world group the episode's world belongs to.
        episode: The episode, without its path.
        checkpoint: The checkpoint files driven, ``+``-joined, or the policy's source.
    """

    label: str
    seed: int
    group: str
    episode: Episode
    checkpoint: str = ""

    def to_json(self) -> dict[str, Any]:
        """The row as JSON's types: the policy's fields, then the episode's."""
        return {
            "label": self.label,
            "seed": self.seed,
            "group": self.group,
            "checkpoint": self.checkpoint,
            **self.episode.to_json(path=False),
        }

    @classmethod
    def from_json(cls, row: dict[str, Any]) -> PolicyEpisode:
        """The row that `to_json()` wrote.

        Raises:
            ValueError: If a key is missing or unknown.
            KeyError: If a policy field is missing.
        """
        values = dict(row)
        fields = {name: values.pop(name) for name in ("label", "seed", "group", "checkpoint")}
        return cls(**fields, episode=Episode.from_json(values))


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


def policies_from_runs(sources: Sequence[str | Path], checkpoint: str = "final") -> list[Policy]:
    """Policies of run folders (labelled by their names without ``_seedN``) and ``zoo:NAME``.

    Raises:
        ValueError: If a folder has no checkpoint or config, or (``checkpoint="best"``) no
            finished evaluation rounds; for an unknown zoo name.
    """
    policies = []
    for source in sources:
        source = check_source(source)
        label, seed = source_label(source)
        policies.append(Policy(label, seed, source, checkpoint))
        policies[-1].checkpoint_paths()  # too few rounds for "best": fail before any work
    return policies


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


def summarise(results: Sequence[PolicyEpisode]) -> list[dict[str, Any]]:
    """Per policy, group and noise: each metric's mean and spread over the seeds.

    Over the seeds x episodes matrix of a row (each seed's episodes in task order, see
    :mod:`~qexplore.experiments.intervals`): ``survival_ci`` is survival's 95 % interval and
    ``steps_profile`` the share of episodes that drove at least each of
    :data:`PROFILE_POINTS` numbers of steps (0 to the longest episode of ``results``), with
    its interval.

    Raises:
        ValueError: If the seeds of one policy drove different numbers of episodes there.
    """
    rows = []
    longest = max((r.episode.steps for r in results), default=0)
    thresholds = np.linspace(0, longest, PROFILE_POINTS) - 0.5  # "more than t - 0.5": ">= t"
    # In order of first appearance: policies as given, world groups as given, clean first.
    labels = list(dict.fromkeys(r.label for r in results))
    groups = list(dict.fromkeys(r.group for r in results))
    keys = sorted(
        {(r.label, r.group, r.episode.noisy) for r in results},
        key=lambda k: (labels.index(k[0]), groups.index(k[1]), k[2]),
    )
    for label, group, noisy in keys:
        chosen = [
            r for r in results if (r.label, r.group, r.episode.noisy) == (label, group, noisy)
        ]
        seeds = sorted({r.seed for r in chosen})
        per_seed = {
            name: [
                float(np.mean([getattr(r.episode, name) for r in chosen if r.seed == s]))
                for s in seeds
            ]
            for name in ("steps", "collided", "score", "distance_m", "coverage_m2")
        }
        row: dict[str, Any] = {
            "policy": label,
            "group": group,
            "noisy": noisy,
            "seeds": len(seeds),
            "episodes": len(chosen),
        }
        for name, values in per_seed.items():
            row[name] = (float(np.mean(values)), float(np.std(values)))
        row["survival"] = (1 - row["collided"][0], row["collided"][1])
        survived = [
            [0.0 if r.episode.collided else 1.0 for r in chosen if r.seed == s] for s in seeds
        ]
        if len({len(episodes) for episodes in survived}) != 1:
            raise ValueError(
                f"{label} drove {[len(e) for e in survived]} episodes in {group} "
                f"with seeds {seeds}: compare them on the same episodes."
            )
        steps = np.array([[r.episode.steps for r in chosen if r.seed == s] for s in seeds], float)
        row["survival_ci"] = rate_interval(np.array(survived))
        share, low, high = profile_intervals(steps, thresholds)
        row["steps_profile"] = {
            "steps": (thresholds + 0.5).tolist(),
            "share": share.tolist(),
            "low": low.tolist(),
            "high": high.tolist(),
        }
        rows.append(row)
    return rows


def _cell(value: tuple[float, float], scale: float = 1.0, digits: int = 0) -> str:
    return f"{value[0] * scale:.{digits}f} ± {value[1] * scale:.{digits}f}"


def survival_cell(row: dict[str, Any]) -> str:
    """A row's survival in %, with its 95 % interval: ``78 (66-88)``."""
    low, high = row["survival_ci"]
    return f"{100 * row['survival'][0]:.0f} ({100 * low:.0f}-{100 * high:.0f})"


def _survival_table(rows: list[dict[str, Any]]) -> list[str]:
    """Survival % per policy (rows) and world group (columns), clean / noisy in each cell."""
    groups = list(dict.fromkeys(row["group"] for row in rows))
    found = {(row["policy"], row["group"], row["noisy"]): row for row in rows}
    lines = [
        "Survival to the step cap, % with its 95 % interval (clean / noisy depth):",
        "",
        "| policy | " + " | ".join(groups) + " |",
        "|---|" + "---:|" * len(groups),
    ]
    for label in dict.fromkeys(row["policy"] for row in rows):
        cells = [
            " / ".join(
                survival_cell(found[(label, g, n)]) for n in (False, True) if (label, g, n) in found
            )
            for g in groups
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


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
    lines = [
        f"Command: `{command}` ({wall_time_s / 60:.1f} min). Mean ± spread over training "
        "seeds; each seed's value is the mean over the group's worlds and episodes. "
        "Survival: episodes that reached the step cap without a collision, with its 95 % "
        "interval (stratified bootstrap over seeds and episodes; Wilson's score interval "
        "where every episode agreed). Score: the paper's "
        "reward.",
        "",
        *_survival_table(rows),
        "",
        "| policy | worlds | depth | survival % (95 % interval) | steps before collision | "
        "score | distance m | coverage m² | seeds x episodes |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        lines.append(
            f"| {row['policy']} | {row['group']} | {'noisy' if row['noisy'] else 'clean'} | "
            f"{survival_cell(row)} | {_cell(row['steps'])} | {_cell(row['score'])} | "
            f"{_cell(row['distance_m'], digits=1)} | {_cell(row['coverage_m2'], digits=1)} | "
            f"{row['seeds']} x {row['episodes'] // max(1, row['seeds'])} |"
        )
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
    ``checkpoint`` picks each run's evaluated weights (:data:`CHECKPOINTS`, see
    :class:`Policy`). ``only`` keeps the named policies of the plan (all if empty).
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
