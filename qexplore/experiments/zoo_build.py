"""Regenerate the zoo from its plan (``configs/zoo.yaml``): train, score and pack each policy.

``qexplore zoo build configs/zoo.yaml`` reads every entry first (a bad one fails before any
training), trains the runs that are missing (finished ones are reused, stopped ones resumed,
as ``qexplore compare`` does), scores each chosen checkpoint with ``qexplore compare`` on the
plan's worlds, clean and noisy, and packs it with its card (:func:`~qexplore.zoo.pack.pack`).

A plan (YAML)::

    out: runs/zoo              # runs and score tables go here
    worlds: [heldout:20, straight, circular]   # scored on these (compare's world tokens)
    episodes: 10               # per world and depth
    max_steps: 1000
    policies:
      procedural:              # the zoo name
        plan: configs/plans/compare.yaml       # a plan entry ...
        entry: procedural_eps30_b64_vnoise
        seed: 0
        checkpoint: best       # best or final
        limits: ["..."]        # for the card
      circular:
        preset: tuned          # ... or a preset, world and overrides
        world: circular
        overrides: []
        seed: 0
        checkpoint: best
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from qexplore.config import load_config
from qexplore.envs.world_groups import world_groups
from qexplore.experiments.plans import Job, read_plan, refuse_other_config
from qexplore.zoo.pack import NAME_PATTERN

#: The keys of one zoo entry, and of the plan.
ENTRY_KEYS = (
    "plan",
    "entry",
    "preset",
    "world",
    "overrides",
    "seed",
    "checkpoint",
    "worlds",
    "limits",
    "summary",
)
PLAN_KEYS = ("out", "worlds", "episodes", "max_steps", "noise", "policies")


@dataclass(frozen=True)
class ZooEntry:
    """One policy of a zoo plan: its training job and how it is chosen, scored and described."""

    name: str
    job: Job
    checkpoint: str
    worlds: tuple[str, ...]
    limits: tuple[str, ...] = ()
    summary: str | None = None


def _job(name: str, spec: dict[str, Any], out: Path, where: str) -> Job:
    """The training job of an entry: a plan entry's, or a preset's with world and overrides."""
    seed = spec.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ValueError(f"{where}: seed must be a whole number, got {seed!r}.")
    if "plan" in spec or "entry" in spec:
        if not (isinstance(spec.get("plan"), str) and isinstance(spec.get("entry"), str)) or {
            "preset",
            "world",
            "overrides",
        } & set(spec):
            raise ValueError(
                f"{where}: a plan entry needs 'plan' (a plan file) and 'entry' "
                "(its policy label), and no preset, world or overrides."
            )
        jobs = [j for j in read_plan(spec["plan"], out, [spec["entry"]])[0] if j.seed == seed]
        if not jobs:
            raise ValueError(
                f"{where}: {spec['plan']} does not train {spec['entry']} with "
                f"seed {seed}; use one of the plan's seeds."
            )
        return jobs[0]
    preset, world = spec.get("preset", "paper"), spec.get("world")
    overrides = spec.get("overrides") or []
    if not isinstance(overrides, list):
        raise ValueError(f"{where}: overrides must be a list of key=value strings.")
    run = f"{name}_seed{seed}"
    try:
        config, preset = load_config(
            preset,
            [
                *map(str, overrides),
                *([f"env.world={world}"] if world else []),
                f"seed={seed}",
                f"logger.run_dir={out / 'runs'}",
                f"logger.name={run}",
            ],
        )
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None
    job = Job(config.env.world, seed, config, out / "runs" / run, preset)
    refuse_other_config(job, "delete it or choose another out")
    return job


def read_zoo_plan(path: str | Path) -> tuple[dict[str, Any], list[ZooEntry]]:
    """The settings and the entries of a zoo plan, every entry checked.

    Raises:
        ValueError: For a missing or malformed plan, naming the entry and key.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(
            f"Zoo plan {str(path)!r} does not exist (the repository's is configs/zoo.yaml)."
        )
    try:
        plan = yaml.safe_load(path.read_text("utf-8")) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ValueError(f"Zoo plan {path} is not valid YAML: {err}") from None
    unknown = sorted(set(plan) - set(PLAN_KEYS)) if isinstance(plan, dict) else []
    if not isinstance(plan, dict) or unknown or not isinstance(plan.get("policies"), dict):
        raise ValueError(
            f"Zoo plan {path} needs 'policies' (name: entry) and may set "
            f"{', '.join(PLAN_KEYS[:-1])}; unknown keys: {unknown}."
        )
    settings = {
        "out": Path(plan.get("out", "runs/zoo")),
        "episodes": plan.get("episodes", 10),
        "max_steps": plan.get("max_steps", 1000),
        "noise": plan.get("noise", "both"),
    }
    entries = []
    for name, spec in plan["policies"].items():
        where = f"Zoo plan {path}, policy {name!r}"
        if not NAME_PATTERN.fullmatch(str(name)):
            raise ValueError(f"{where}: a zoo name is lower case letters, digits, '-' and '_'.")
        if not isinstance(spec, dict) or set(spec) - set(ENTRY_KEYS):
            extra = sorted(set(spec) - set(ENTRY_KEYS)) if isinstance(spec, dict) else spec
            raise ValueError(
                f"{where}: an entry is a mapping of {', '.join(ENTRY_KEYS)}; got {extra!r}."
            )
        job = _job(name, spec, settings["out"], where)
        worlds = tuple(spec.get("worlds") or plan.get("worlds") or [job.world])
        world_groups(list(worlds))  # a wrong world fails before training
        checkpoint = spec.get("checkpoint", "best")
        if checkpoint not in ("best", "final"):  # what compare scores, so the card's scores
            raise ValueError(f"{where}: checkpoint must be best or final, got {checkpoint!r}.")
        entries.append(
            ZooEntry(
                str(name),
                job,
                checkpoint,
                worlds,
                tuple(map(str, spec.get("limits") or ())),
                spec.get("summary"),
            )
        )
    return settings, entries


def score_command(entry: ZooEntry, settings: dict[str, Any]) -> tuple[str, Path]:
    """The ``qexplore compare`` command that scores an entry's checkpoint, and its folder."""
    out = settings["out"] / "scores" / entry.name
    return (
        f"qexplore compare --runs {entry.job.run_dir} --worlds {' '.join(entry.worlds)} "
        f"--noise {settings['noise']} --episodes {settings['episodes']} --max-steps "
        f"{settings['max_steps']} --checkpoint {entry.checkpoint} --out {out}"
    ), out


def build(
    path: str | Path,
    only: Sequence[str] = (),
    workers: int = 1,
    folder: str | Path | None = None,
    progress: bool = True,
    say: Callable[[str], None] = lambda text: None,
) -> list[Path]:
    """Train, score and pack every policy of a zoo plan (or those named in ``only``).

    Returns:
        The model cards written.

    Raises:
        ValueError: For a bad plan, or a name in ``only`` that it does not hold.
    """
    from qexplore.experiments.compare import compare
    from qexplore.experiments.jobs import train_jobs
    from qexplore.zoo.pack import pack

    settings, entries = read_zoo_plan(path)
    missing = sorted(set(only) - {e.name for e in entries})
    if missing:
        raise ValueError(
            f"Zoo plan {path} has no policies {missing}; it has {[e.name for e in entries]}."
        )
    entries = [e for e in entries if not only or e.name in only]
    start = time.perf_counter()
    train_jobs([e.job for e in entries], workers, progress=progress)
    say(f"trained in {time.perf_counter() - start:.0f} s")
    cards = []
    for entry in entries:
        command, out = score_command(entry, settings)
        compare(
            out,
            [entry.job.run_dir],
            worlds=entry.worlds,
            noise=settings["noise"],
            episodes=settings["episodes"],
            max_steps=settings["max_steps"],
            workers=workers,
            progress=progress,
            command=command,
            checkpoint=entry.checkpoint,
        )
        rows = json.loads((out / "compare.json").read_text())["summary"]
        policy = pack(
            entry.job.run_dir,
            entry.name,
            entry.checkpoint,
            {"command": command, "rows": rows},
            folder,
            limits=entry.limits,
            summary=entry.summary,
        )
        cards.append(policy.card)
        say(f"{policy.card} ({time.perf_counter() - start:.0f} s since the start)")
    return cards
