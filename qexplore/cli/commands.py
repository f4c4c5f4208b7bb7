"""The commands that make worlds, datasets, runs and comparisons.

``worlds``, ``rollout``, ``collect``, ``pretrain``, ``train``, ``reproduce``, ``compare`` and
``validate``. Each reads its arguments, calls the library and prints (the commands on one
trained policy are in `qexplore.cli.policies`).

Every check of the arguments comes before torch loads (``import`` inside a command, after its
checks), so that a wrong path or value fails at once.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qexplore._atomic import check_writable, refuse_dangling_link, refuse_existing
from qexplore.config import TrainConfig, load_config, load_run_config
from qexplore.config.host import check_host
from qexplore.config.pretraining import CollectConfig, pretrain_plan
from qexplore.envs import BUILTIN_WORLDS, CorridorConfig
from qexplore.envs.topdown import TopDownRenderer, write_png
from qexplore.envs.world_groups import world_groups
from qexplore.envs.worlds import resolve_world
from qexplore.evaluation.rollout import rollout, rollout_statistics
from qexplore.experiments.plans import check_mirrorable_policies, read_plan
from qexplore.experiments.sources import check_source
from qexplore.runs.layout import check_replaceable, run_name
from qexplore.runs.records import (
    VALIDATION_FILE,
    best_checkpoints,
    depth_scores,
    mean_score,
    read_tests,
)

#: The documentation site (mkdocs.yml's site_url): an installed package has no docs/ folder.
DOCS_SITE = "https://qexplore.github.io/qexplore/"


def cmd_worlds(args: argparse.Namespace) -> int:
    """List worlds, or draw the named ones (all built-ins by default) as PNG files."""
    if args.draw is None:
        print(f"{'name':<16} {'walls':>5}  description")
        for name in BUILTIN_WORLDS:
            world = resolve_world(name)
            print(f"{name:<16} {len(world.walls):>5}  {world.description}")
        print(
            f"\nAlso: any .map file path (format: {DOCS_SITE}simulator/#the-map-format), "
            "'procedural:<seed>' (one generated network); for training and `qexplore "
            "compare`, 'procedural' (a new network every episode) and 'heldout:N' (compare: "
            "the first N held-out networks)."
        )
        return 0
    worlds = [resolve_world(name) for name in args.draw or list(BUILTIN_WORLDS)]
    paths = [Path(args.out) / (w.name.replace(":", "_").replace("/", "_") + ".png") for w in worlds]
    for path in paths:  # before any is drawn
        refuse_existing(path, args.overwrite)
    for world, path in zip(worlds, paths, strict=True):
        write_png(path, TopDownRenderer(world, max_pixels=args.pixels).draw())
        xmin, ymin, xmax, ymax = world.bounds()
        print(
            f"{world.name}: {xmax - xmin:.1f} m x {ymax - ymin:.1f} m, start "
            f"({world.start[0]:.2f}, {world.start[1]:.2f}, {np.degrees(world.start[2]):.0f} deg)"
            f" -> {path}"
        )
    print("Grid lines are 1 m apart.")
    return 0


def cmd_rollout(args: argparse.Namespace) -> int:
    """Drive worlds with random or straight commands or the scripted expert; summarise them.

    The expert reads the exact wall geometry (:mod:`qexplore.envs.expert`): its survival on a
    world says whether the world can be driven at all with the three commands, a ceiling for
    learned policies. Random and straight-only commands are floors a learned policy must beat.
    """
    worlds = [w for group in world_groups(args.worlds).values() for w in group]
    width, height = args.size
    jitter_xy, jitter_yaw = args.jitter
    config = CorridorConfig(
        width=width,
        height=height,
        max_episode_steps=args.max_steps,
        start_jitter_xy=jitter_xy,
        start_jitter_yaw=jitter_yaw,
        start_jitter_along=args.jitter_along,
    )
    start = time.perf_counter()
    episodes = rollout(
        worlds, args.policy, config, args.seed, args.episodes, progress=not args.quiet
    )
    stats = rollout_statistics(episodes, time.perf_counter() - start)
    along = (
        "on the world axes"
        if args.jitter_along is None
        else f"{args.jitter_along} m along the start heading"
    )
    print(
        f"\n{args.policy} policy, seed {args.seed}, depth {width}x{height}, start jitter "
        f"{jitter_xy} m / {jitter_yaw} rad ({along}), step cap {args.max_steps}"
    )
    print("| world | episode | steps | return | end |\n|---|---:|---:|---:|---|")
    for index, episode in enumerate(episodes):
        print(
            f"| {episode.world} | {index % args.episodes} | {episode.steps} | "
            f"{episode.reward_sum:.0f} | {episode.end} |"
        )
    print(
        f"\nmean steps {stats.mean_steps:.1f} +- {stats.sd_steps:.1f}, mean return "
        f"{stats.mean_return:.1f} +- {stats.sd_return:.1f}; reached the step cap in "
        f"{stats.survived} of {len(episodes)} episodes; {stats.steps} steps in "
        f"{stats.elapsed_s:.1f} s ({stats.steps / stats.elapsed_s:.0f} steps/s)"
    )
    print("most common returns: " + ", ".join(f"{r:.0f} in {n}" for r, n in stats.common))
    return 0


def cmd_collect(args: argparse.Namespace) -> int:
    """Record an expert-labelled depth dataset to a folder."""
    config = CollectConfig(
        worlds=tuple(args.worlds),
        frames=args.frames,
        seed=args.seed,
        random_burst_prob=args.random_burst_prob,
    )
    out = Path(args.out)
    refuse_existing(out, args.overwrite)
    if out.exists() and not (out / "dataset.json").is_file():
        raise ValueError(
            f"{out} is not a qexplore dataset folder (no dataset.json), so "
            "--overwrite does not replace it; choose another --out."
        )
    out.parent.mkdir(parents=True, exist_ok=True)  # a bad --out fails before driving
    from qexplore.trainers.dataset import class_balance, collect  # torch: after the checks

    # The old dataset stays until the new one is complete.
    new = out.with_name(out.name + ".replacing") if out.exists() else out
    if new != out:
        shutil.rmtree(new, ignore_errors=True)  # a stopped replacement's leftover
    data = collect(config, out=new, progress=not args.quiet)
    if new != out:
        shutil.rmtree(out)
        new.rename(out)
    print(f"{len(data)} frames from {', '.join(config.worlds)} -> {out}")
    print(f"class balance (expert labels): {class_balance(data['label'])}")
    return 0


def cmd_pretrain(args: argparse.Namespace) -> int:
    """Train the CNN on a dataset (collected on the fly by default) and save the weights."""
    out = Path(args.out)
    report_path = out.with_suffix(".json")
    if report_path == out:
        raise ValueError(
            f"--out {out} names the report: give the weights file (a .pt name); "
            "the report is written beside it with the suffix .json."
        )
    for path in (out, report_path):
        refuse_existing(path, args.overwrite)
    # Every argument is checked before torch loads and minutes of collecting and training.
    plan = pretrain_plan(
        args.seed, args.epochs, args.frames, args.data, args.eval_worlds, args.eval_frames
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    from qexplore.trainers.pretrain import run_pretrain  # torch: after the checks

    run_pretrain(plan, out, progress=not args.quiet, say=print)
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """Train the Q-network from a preset plus overrides, or resume a run; one folder per run."""
    config, run_dir, preset = _resumed_run(args) if args.resume else _new_run(args)
    if args.print_config:
        print(yaml.safe_dump(config.to_dict(), sort_keys=False), end="")
        return 0
    check_host(config)  # a GPU or a logger package this machine lacks: before torch loads
    from qexplore.trainers.dqn import train  # torch: after every check

    # train() deletes an old folder (--overwrite) only once the new run's start-up checks pass.
    summary = train(
        config,
        run_dir,
        preset,
        progress=not args.quiet,
        resume=bool(args.resume),
        overwrite=args.overwrite,
    )
    return _finish(run_dir, summary, progress=not args.quiet)


def _new_run(args: argparse.Namespace) -> tuple[TrainConfig, Path, str]:
    """The config, run folder and preset name of ``qexplore train`` without ``--resume``.

    Raises:
        ValueError: If the run folder exists and ``--overwrite`` is not given, or may not be
            replaced; or for a config error (`load_config()`).
    """
    overrides = list(args.overrides)
    if args.world:
        overrides.append(f"env.world={args.world}")
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    config, preset = load_config(args.preset, overrides)  # validated before torch loads
    if args.out is not None:
        config = _with_run_folder(config, Path(args.out), overrides)
    run_dir = Path(config.logger.run_dir) / (
        config.logger.name or f"{run_name(config.env.world)}_{preset}_seed{config.seed}"
    )
    if args.print_config:
        return config, run_dir, preset
    refuse_dangling_link(run_dir)
    if run_dir.exists() and not args.overwrite:
        raise ValueError(
            f"Run folder {run_dir} exists already; pass --overwrite to replace "
            "it or --out DIR for a new one."
        )
    if args.overwrite and (run_dir.exists() or run_dir.is_symlink()):
        check_replaceable(run_dir)
    return config, run_dir, preset


def _with_run_folder(config: TrainConfig, out: Path, overrides: Sequence[str]) -> TrainConfig:
    """``config`` writing its run to ``out`` (``train --out``): ``logger.run_dir`` and ``.name``.

    Raises:
        ValueError: If ``out`` does not end in a folder name, or an override sets either key too.
    """
    if out.name in ("", ".", ".."):
        raise ValueError(f"--out {out} must end in the run folder's name, e.g. runs/my_run.")
    given = [
        o for o in overrides if o.partition("=")[0].strip() in ("logger.run_dir", "logger.name")
    ]
    if given:
        raise ValueError(
            f"--out {out} names the run folder, and so do {given}: give one or the other."
        )
    logger = dataclasses.replace(config.logger, run_dir=str(out.parent), name=out.name)
    return dataclasses.replace(config, logger=logger)


def _resumed_run(args: argparse.Namespace) -> tuple[TrainConfig, Path, str]:
    """``qexplore train --resume RUN``: the saved config of a stopped run, and its folder.

    The preset name is the run's own, which `train()` reads back from its resume point.

    Raises:
        ValueError: If an option other than ``collector.iterations=N`` is given, or ``RUN``
            is not a folder.
    """
    longer = [o for o in args.overrides if o.startswith("collector.iterations=")]
    if (
        len(longer) != len(args.overrides)
        or args.world
        or args.seed is not None
        or args.overwrite
        or args.out is not None
    ):
        raise ValueError(
            "--resume continues a run with the config saved in its folder; of "
            "the overrides it takes only collector.iterations=N (to train the run "
            "longer), and no --world, --seed, --out or --overwrite."
        )
    run_dir = Path(args.resume)
    if not run_dir.is_dir():
        raise ValueError(
            f"{str(run_dir)!r} does not exist or is not a folder; give the run "
            "folder to resume (runs/<name>)."
        )
    return load_run_config(run_dir, longer), run_dir, "custom"


def _finish(run_dir: Path, summary: dict[str, Any], progress: bool = False) -> int:
    """Print a finished run's summary; write its figures, ``results.md`` and video."""
    from qexplore.experiments.report import write_results  # torch: only for a finished run

    depths = (
        f" (clean {summary['final_test_score_clean']:.1f}, noisy "
        f"{summary['final_test_score_noisy']:.1f})"
        if "final_test_score_noisy" in summary
        else ""
    )  # eval.noisy_too
    print(
        f"{run_dir}: final test score {summary['final_test_score']:.1f}{depths}, best "
        f"{summary['best_test_score']:.1f}, {summary['iterations']} iterations in "
        f"{summary['wall_time_s']:.0f} s"
    )
    plots = importlib.util.find_spec("matplotlib") is not None  # write_results needs it for them
    print(
        "writing results.md"
        + (", figures and best.gif (the best weights driving up to 300 steps)" if plots else "")
        + "...",
        flush=True,
    )
    results, figures = write_results(run_dir, progress=progress)
    print(
        "figures: " + ", ".join(f.name for f in figures)
        if figures
        else "no figures: pip install 'qexplore[plots]'"
    )
    print(f"results: {results}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Stage 2 of the paper on straight and circular (optionally stage 1 first), one table."""
    out = Path(args.out)
    refuse_dangling_link(out)
    overrides = list(args.overrides)
    if args.pretrain:
        overrides.append(f"env.cnn_weights={out / 'pretrain' / 'depth_cnn.pt'}")
    for world in args.worlds:  # a wrong preset, key or world fails before torch loads
        load_config(args.preset, [*overrides, f"env.world={world}"])
    from qexplore.experiments.reproduce import plan, reproduce  # torch: after the checks

    jobs = plan(
        out,
        args.preset,
        args.worlds,
        args.seeds,
        overrides,  # validated first
        overwrite=args.overwrite,
    )
    start = time.perf_counter()
    if args.pretrain:
        weights = out / "pretrain" / "depth_cnn.pt"
        if args.overwrite or not weights.is_file():
            weights.parent.mkdir(parents=True, exist_ok=True)
            from qexplore.trainers import pretrain  # torch: after every check, as in cmd_pretrain

            pretrain.run_pretrain(pretrain_plan(), weights, progress=not args.quiet, say=print)
    table = reproduce(jobs, workers=args.workers, overwrite=args.overwrite, progress=not args.quiet)
    print(table.read_text().split("\n\nRuns:")[0])
    print(f"\n{table} ({time.perf_counter() - start:.0f} s in all)")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Train what a plan is missing, evaluate every policy everywhere, print the table."""
    command = "qexplore compare " + " ".join(sys.argv[2:] if args.argv is None else args.argv)
    check_writable(Path(args.out) / "compare.md")  # before training and driving
    if args.worlds:  # a wrong world fails before torch loads
        world_groups(args.worlds)
    # The plan, the run folders and --mirror too; compare() checks them again for its callers.
    jobs, _, fixed = (
        read_plan(args.plan, Path(args.out), args.policies) if args.plan else ([], [], {})
    )
    runs = [check_source(run) for run in args.runs]  # run folders and zoo:NAME
    check_mirrorable_policies(jobs, [*runs, *fixed.values()], args.mirror)
    from qexplore.experiments.compare import compare  # torch: after the checks

    table = compare(
        args.out,
        args.runs,
        args.plan,
        args.worlds,
        args.noise,
        args.episodes,
        args.max_steps,
        args.workers,
        progress=not args.quiet,
        command=command,
        checkpoint=args.checkpoint,
        only=args.policies,
        mirror=args.mirror,
        baselines=args.baselines,
    )
    print(table.read_text())
    print(f"{table}, {table.with_suffix('.png')}, {table.with_suffix('.json')}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """Drive finished runs' test-round checkpoints again and print each round's scores."""
    for run in args.runs:  # a wrong folder or a broken config.yaml fails before torch loads
        load_run_config(run)
    from qexplore.experiments.validate import validate  # torch: after the checks

    validated = validate(
        args.runs,
        args.episodes,
        args.rounds,
        args.noisy_too,
        args.max_steps,
        args.workers,
        progress=not args.quiet,
    )
    for run, rounds in validated.items():
        tested = {t["iteration"]: mean_score(t) for t in read_tests(run)}
        best = best_checkpoints(run, 1, rounds)[0][1]  # what compare --checkpoint validated takes
        print(
            f"\n{run / VALIDATION_FILE}\n| iteration | evaluation round | validation | clean "
            "| noisy | reached the cap |\n|---:|---:|---:|---:|---:|---:|"
        )
        for r in rounds:
            depths = {k: f"{v:.0f}" for k, v in depth_scores(r).items()}
            capped = sum(e["cause"] == 0 for e in r["episodes"])
            mark = " (best)" if r["iteration"] == best else ""
            print(
                f"| {r['iteration']}{mark} | {tested.get(r['iteration'], float('nan')):.0f} | "
                f"{mean_score(r):.0f} | {depths.get('clean', '-')} | "
                f"{depths.get('noisy', '-')} | {capped} of {len(r['episodes'])} |"
            )
    print("\nqexplore compare --checkpoint validated evaluates each run's best validated round.")
    return 0
