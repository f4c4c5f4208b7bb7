"""``qexplore reproduce``: the paper's stage 2 on both of its worlds, with a results table.

Each (world, seed) pair is one ordinary run folder ``<out>/<world>_seed<seed>`` trained by
:func:`qexplore.trainers.dqn.train`, several at a time in worker processes (one per CPU core
by default). Running the command again reuses finished runs and resumes stopped ones, so an
interrupted reproduction loses at most the iterations since its last resume point.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from qexplore._atomic import atomic_path
from qexplore.config import load_config
from qexplore.envs.worlds import resolve_world
from qexplore.experiments.figures import plot_comparison
from qexplore.experiments.jobs import train_jobs
from qexplore.experiments.paper import PAPER, PAPER_WORLDS
from qexplore.experiments.plans import Job, refuse_other_config
from qexplore.runs.layout import run_name
from qexplore.runs.records import read_summary, read_tests


def plan(
    out: str | Path,
    preset: str = "paper",
    worlds: Sequence[str] = PAPER_WORLDS,
    seeds: Sequence[int] = (0,),
    overrides: Sequence[str] = (),
    overwrite: bool = False,
) -> list[Job]:
    """The runs of a reproduction, every config validated before any work starts.

    Args:
        out: The output folder; run ``<world>_seed<seed>`` goes to ``out/<world>_seed<seed>``.
        preset: Preset name or YAML path.
        worlds: World names or map files.
        seeds: Training seeds.
        overrides: Dotted overrides applied to every run.
        overwrite: The runs will replace existing folders; without it, an existing run
            folder (reused or resumed) must have been trained with the same config.

    Raises:
        ValueError: For an invalid config, a world and seed named twice, or an existing run
            folder trained with another config.
    """
    if not seeds or not worlds:
        raise ValueError("A reproduction needs at least one world and one seed.")
    jobs: list[Job] = []
    for seed in seeds:
        for world in worlds:
            name = f"{run_name(world)}_seed{seed}"
            if any(job.run_dir.name == name for job in jobs):
                raise ValueError(
                    f"The worlds {list(worlds)} and seeds {list(seeds)} name the "
                    f"run {name} twice; give each world and seed once."
                )
            # Evaluation rounds in a worker: circular's 1000-step rounds do not stall its training
            # while straight, which tests in seconds, leaves CPU time free. The same results;
            # eval.background=false undoes it.
            config, _ = load_config(
                preset,
                [
                    "eval.background=true",
                    *overrides,
                    f"env.world={world}",
                    f"seed={seed}",
                    f"logger.run_dir={out}",
                    f"logger.name={name}",
                ],
            )
            job = Job(world, seed, config, Path(out) / name, str(preset))
            if not overwrite:
                refuse_other_config(
                    job, "pass --overwrite to train it again, or choose another --out"
                )
            jobs.append(job)
    return jobs


def reproduce(
    jobs: list[Job], workers: int | None = None, overwrite: bool = False, progress: bool = True
) -> Path:
    """Train every job (finished runs are reused, stopped ones resumed) and write the table.

    Args:
        jobs: From :func:`plan`; they share one output folder.
        workers: Runs trained at the same time (default: one per CPU core, at most the jobs).
        overwrite: Delete existing runs of these jobs first.
        progress: One progress bar per run, with iteration and last test score.

    Returns:
        The path of ``<out>/results.md``.
    """
    out = jobs[0].run_dir.parent
    wall_time, workers = train_jobs(jobs, workers, overwrite, progress)
    return write_table(jobs, out, wall_time, workers)


def _final_round_outcomes(world: str, test: dict[str, Any]) -> tuple[int, int]:
    """(episodes that reached the straight corridor's end, episodes that hit the step cap)."""
    xmax = resolve_world(world).bounds()[2]
    ends = caps = 0
    for episode in test["episodes"]:
        caps += episode["cause"] == 0
        # The depth threshold stops the robot about 0.7 m before the end wall's face.
        ends += (
            world == "straight" and episode["cause"] != 0 and episode["path"][-1][0] >= xmax - 1.2
        )
    return ends, caps


def _mean_sd(values: list[float]) -> str:
    return (
        f"{np.mean(values):.1f} ± {np.std(values):.1f}" if len(values) > 1 else f"{values[0]:.1f}"
    )


def write_table(jobs: list[Job], out: Path, wall_time: float, workers: int) -> Path:
    """``<out>/results.md``: ours (mean ± sd over seeds) beside the paper's Fig. 6 numbers."""
    lines = [
        "# Reproduction of Tai & Liu (2016), stage 2",
        "",
        f"{len(jobs)} runs, {workers} at a time; this invocation took {wall_time:.0f} s "
        "(finished runs it reused took no time).",
        "",
        "| world | paper (Fig. 6) | seeds | final test score | best test score | "
        "final test: reached the end | final test: reached the step cap | "
        "wall time per run (s) |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for world in dict.fromkeys(job.world for job in jobs):
        runs = [job for job in jobs if job.world == world]
        summaries = [read_summary(j.run_dir) for j in runs]
        outcomes = [_final_round_outcomes(world, read_tests(j.run_dir)[-1]) for j in runs]
        episodes = sum(len(read_tests(j.run_dir)[-1]["episodes"]) for j in runs)
        stat, value, meaning = PAPER.get(world, ("", float("nan"), "not in the paper"))
        paper = f"{stat} {value:g}: {meaning}" if stat else meaning
        lines.append(
            f"| {world} | {paper} | {', '.join(str(j.seed) for j in runs)} | "
            f"{_mean_sd([s['final_test_score'] for s in summaries])} | "
            f"{_mean_sd([s['best_test_score'] for s in summaries])} | "
            f"{f'{sum(o[0] for o in outcomes)} of {episodes}' if world == 'straight' else '-'} | "
            f"{sum(o[1] for o in outcomes)} of {episodes} | "
            f"{_mean_sd([s['wall_time_s'] for s in summaries])} |"
        )
    lines += [
        "",
        "Runs: " + ", ".join(f"[{j.run_dir.name}]({j.run_dir.name}/results.md)" for j in jobs),
        "",
    ]
    try:
        figures = plot_comparison({job.run_dir: job.world for job in jobs}, out)
        lines += [f"![{f.stem}]({f.name})" for f in figures] + [""]
    except ImportError as err:
        lines += [f"No figures: {err}", ""]
    with atomic_path(out / "results.md") as partial:
        partial.write_text("\n".join(lines))
    return out / "results.md"
