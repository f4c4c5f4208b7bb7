"""Plans of training runs, read and checked without torch.

A :class:`Job` is one planned run; ``qexplore reproduce`` plans its jobs from a preset, and a
comparison plan (YAML, see ``configs/plans/compare.yaml``) says which policies to train, on
which seeds and worlds, and which zoo policies to compare beside them (:func:`read_plan`).
Nothing here imports torch, so the command line refuses a bad plan at once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from qexplore.config import (
    ModelSection,
    TrainConfig,
    config_changes,
    config_values,
    load_config,
    load_run_config,
    mirror_refusal,
    with_run_map,
)
from qexplore.experiments.sources import (
    BASELINE_PREFIX,
    baseline_name,
    is_baseline,
    label_of,
    source_label,
)
from qexplore.runs.layout import RUN_CONFIG
from qexplore.zoo.catalog import PREFIX, find, is_zoo_name


@dataclass(frozen=True)
class Job:
    """One training run of a reproduction (or of a comparison)."""

    world: str
    seed: int
    config: TrainConfig
    run_dir: Path
    preset: str = "paper"


def refuse_other_config(job: Job, fix: str) -> None:
    """Refuse to reuse or resume a run folder trained with another config than the job's.

    Args:
        job: The planned run.
        fix: What the user can do instead, ending the error message.

    Raises:
        ValueError: If ``job.run_dir/config.yaml`` holds another config (the logger section,
            where the run was written, aside; a map the same as the run folder's copy of it).
    """
    if not (job.run_dir / RUN_CONFIG).is_file():
        return
    config = load_run_config(job.run_dir)
    planned = with_run_map(dataclasses.replace(job.config, logger=config.logger), job.run_dir)
    changes = config_changes(config_values(config), config_values(planned))
    if changes:
        raise ValueError(
            f"{job.run_dir} exists but was trained with another config than this "
            f"one ({'; '.join(changes)}); {fix}."
        )


#: The keys of one policy in a plan file: one to train, or one of :data:`FIXED_KEYS` alone.
POLICY_KEYS = ("preset", "world", "overrides", "extends", "zoo", "baseline")
#: The keys of a policy that is not trained: a zoo policy or a baseline, and their prefixes.
FIXED_KEYS = {"zoo": PREFIX, "baseline": BASELINE_PREFIX}


class Plan(NamedTuple):
    """A comparison plan: runs to train, worlds, and policies to drive as they are."""

    jobs: list[Job]
    worlds: list[str]
    fixed: dict[str, str]
    """Label -> ``zoo:NAME`` or ``baseline:NAME``, for the entries that are not trained."""


def _fixed_entry(label: str, spec: dict[str, Any], path: Path) -> str:
    """The source of a plan entry ``{zoo: NAME}`` or ``{baseline: NAME}``, the name checked.

    Raises:
        ValueError: For other keys beside it, or a name the zoo or the baselines lack.
    """
    key = next(k for k in FIXED_KEYS if k in spec)
    name = spec[key]
    if len(spec) != 1 or not isinstance(name, str):
        raise ValueError(
            f"Plan file {path}: policy {label!r} names a {key} policy, which is "
            f"driven as it is: give only {key}: NAME, got {spec!r}."
        )
    try:
        if key == "zoo":
            return PREFIX + find(name).name
        return BASELINE_PREFIX + baseline_name(name)
    except ValueError as err:
        raise ValueError(f"Plan file {path}, policy {label!r}: {err}") from None


def _resolve_policy(
    label: str, policies: dict[str, Any], path: Path, seen: tuple[str, ...] = ()
) -> dict[str, Any]:
    """A plan policy's preset, world and overrides, with those of the policy it extends.

    ``extends: other`` starts from ``other``'s resolved entry; the policy's own preset and
    world replace the inherited ones and its overrides come after the inherited ones (the
    later of two overrides of one key wins).

    Raises:
        ValueError: For unknown keys, an unknown parent or a cycle of ``extends``.
    """
    spec = policies[label] or {}
    if not isinstance(spec, dict):
        raise ValueError(
            f"Plan file {path}: policy {label!r} must be a mapping of "
            f"{', '.join(POLICY_KEYS)}, got {spec!r}."
        )
    extra = sorted(set(spec) - set(POLICY_KEYS))
    if extra:
        raise ValueError(
            f"Plan file {path}: policy {label!r} has unknown keys {extra}; "
            f"use {', '.join(POLICY_KEYS)}."
        )
    overrides = spec.get("overrides") or []
    if not isinstance(overrides, list):
        raise ValueError(
            f"Plan file {path}: policy {label!r}: overrides must be a list of "
            f"key=value strings, got {overrides!r}."
        )
    fixed = set(FIXED_KEYS) & set(spec)
    if fixed:
        key = fixed.pop()
        raise ValueError(
            f"Plan file {path}: policy {label!r} names a {key} policy ({key}: "
            f"{spec[key]}), which is not trained: give only {key}: NAME."
        )
    for key in ("preset", "world", "extends"):
        if key in spec and not isinstance(spec[key], str):
            raise ValueError(
                f"Plan file {path}: policy {label!r}: {key} must be one name "
                f"(a string), got {spec[key]!r}."
            )
    resolved = {"preset": "tuned", "world": "circular", "overrides": []}
    parent = spec.get("extends")
    if parent is not None:
        if parent not in policies:
            raise ValueError(
                f"Plan file {path}: policy {label!r} extends {parent!r}, which "
                f"is not a policy of the plan ({sorted(policies)})."
            )
        if set(FIXED_KEYS) & set(policies[parent] or {}):
            raise ValueError(
                f"Plan file {path}: policy {label!r} extends {parent!r}, a zoo "
                "policy or baseline, which has no training entry to extend."
            )
        if parent in (*seen, label):
            chain = " -> ".join((*seen, label, parent))
            raise ValueError(f"Plan file {path}: policies extend each other in a cycle: {chain}.")
        resolved = _resolve_policy(parent, policies, path, (*seen, label))
    return {
        "preset": spec.get("preset", resolved["preset"]),
        "world": spec.get("world", resolved["world"]),
        "overrides": [*resolved["overrides"], *map(str, overrides)],
    }


def _is_list_of(value: Any, kind: type) -> bool:
    return isinstance(value, list) and all(
        isinstance(v, kind) and not isinstance(v, bool) for v in value
    )


def read_plan(path: str | Path, out: Path, only: Sequence[str] = ()) -> Plan:
    """The training jobs, evaluation worlds and zoo policies of a plan file, all checked.

    A plan is YAML with ``seeds`` (list), ``worlds`` (evaluation tokens, see
    :func:`world_groups`) and ``policies``: label -> ``{preset, world, overrides, extends}``
    (``extends: label`` inherits that policy's entry, see :func:`_resolve_policy`), or label
    -> ``{zoo: NAME}`` or ``{baseline: NAME}`` for a policy compared as it is (not trained,
    one seed). Runs go
    to ``<out>/runs/<label>_seed<seed>``. ``only`` keeps the named policies (all if empty).

    Raises:
        ValueError: For a missing or malformed plan, naming the key, or an ``only`` label
            the plan does not have.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"Plan file {str(path)!r} does not exist.")
    try:
        plan = yaml.safe_load(path.read_text("utf-8")) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ValueError(f"Plan file {path} is not valid YAML: {err}") from None
    unknown = sorted(set(plan) - {"seeds", "worlds", "policies"}) if isinstance(plan, dict) else []
    if (
        not isinstance(plan, dict)
        or unknown
        or not isinstance(plan.get("policies"), dict)
        or not _is_list_of(plan.get("seeds"), int)
        or not plan["seeds"]
        or not _is_list_of(plan.get("worlds") or [], str)
    ):
        raise ValueError(
            f"Plan file {path}: needs 'seeds' (a list of whole numbers), 'worlds' "
            f"(a list of worlds) and 'policies' (label: "
            f"{{{', '.join(POLICY_KEYS)}}}); unknown keys: {unknown}."
        )
    missing = sorted(set(only) - set(plan["policies"]))
    if missing:
        raise ValueError(
            f"Plan file {path} has no policies {missing}; it has {sorted(plan['policies'])}."
        )
    jobs, fixed = [], {}
    for label, entry in plan["policies"].items():
        if isinstance(entry, dict) and set(FIXED_KEYS) & set(entry):
            if not only or label in only:
                fixed[label] = _fixed_entry(label, entry, path)
            continue
        spec = _resolve_policy(label, plan["policies"], path)  # every entry checked
        if only and label not in only:
            continue
        for seed in plan["seeds"]:
            name = f"{label}_seed{seed}"
            overrides = [
                *spec["overrides"],
                f"env.world={spec['world']}",
                f"seed={seed}",
                f"logger.run_dir={out / 'runs'}",
                f"logger.name={name}",
            ]
            try:
                config, preset = load_config(spec["preset"], overrides)
            except ValueError as err:
                raise ValueError(f"Plan file {path}, policy {label!r}: {err}") from None
            job = Job(config.env.world, int(seed), config, out / "runs" / name, preset)
            refuse_other_config(job, "delete it or choose another --out")
            jobs.append(job)
    return Plan(jobs, list(plan.get("worlds") or []), fixed)


def refuse_unmirrorable(label: str, model: ModelSection, mirror: str) -> None:
    """Refuse ``--mirror`` for a policy whose Q-network cannot be driven mirrored.

    Raises:
        ValueError: For a policy that :func:`~qexplore.config.mirror_refusal`
            refuses (checked on its config, before any run is trained or loaded).
    """
    why = mirror_refusal(model)
    if why:
        raise ValueError(
            f"--mirror {mirror}: {label} cannot be driven mirrored ({why}); "
            "compare it without --mirror, or leave it out with --policies."
        )


def check_mirrorable_policies(
    jobs: Sequence[Job], sources: Sequence[str | Path], mirror: str
) -> None:
    """Refuse ``--mirror`` for any planned or existing policy that cannot be driven mirrored.

    ``sources`` are run folders and ``zoo:NAME`` policies; baselines are driven as they are.

    Raises:
        ValueError: From :func:`refuse_unmirrorable`, for the first such policy.
    """
    if mirror == "off":
        return
    for job in jobs:
        refuse_unmirrorable(label_of(job.run_dir)[0], job.config.model, mirror)
    for source in (s for s in sources if not is_baseline(s)):
        config = find(str(source)).config() if is_zoo_name(source) else load_run_config(source)
        refuse_unmirrorable(source_label(source)[0], config.model, mirror)
