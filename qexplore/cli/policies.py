"""The commands on one trained policy: ``evaluate``, ``play``, ``export`` and ``zoo``.

Each reads its arguments, checks them before torch loads (``import`` inside a command, after
its checks), calls the library and prints.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from qexplore._atomic import atomic_path, check_writable, refuse_existing, refuse_missing_folder
from qexplore.config import check_mirrorable
from qexplore.evaluation import Episode
from qexplore.experiments.video import check_video_path, write_video
from qexplore.runs.layout import find_checkpoint
from qexplore.zoo import catalog


def _episode_options(args: argparse.Namespace) -> dict[str, Any]:
    """``load_run``'s keywords from :func:`_add_episode_options`' (None: as the run)."""
    xy, yaw = args.jitter or (None, None)
    return dict(
        world=args.world,
        start_jitter_xy=xy,
        start_jitter_yaw=yaw,
        start_jitter_along=args.jitter_along,
        noise=args.noise,
        mirror=args.mirror,
    )


def _check_episode_options(args: argparse.Namespace) -> None:
    """Refuse a wrong run path, its broken config or a bad ``--world`` before torch loads.

    :func:`qexplore.experiments.loading.load_run` makes the same checks, after torch.
    """
    config = catalog.resolve(args.run)[1]  # a run folder, a checkpoint or zoo:NAME
    changes = {k: v for k, v in _episode_options(args).items() if v is not None}
    if changes.pop("mirror", False):
        check_mirrorable(config.model)
    dataclasses.replace(config.env, **changes)  # EnvSection checks the world and jitters


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Run greedy episodes of a checkpoint; print a table and a summary, and write ``--out``.

    Ctrl-C stops the episodes: those already driven are printed and written all the same.
    """
    _check_episode_options(args)
    out = _episodes_file(Path(args.out), args.overwrite) if args.out else None
    from qexplore.evaluation import drive_episodes  # torch: after the checks
    from qexplore.experiments.loading import load_run  # torch: after the checks

    checkpoint, env_section, env, actor = load_run(
        args.run, args.seed, args.max_steps, **_episode_options(args)
    )
    name = args.run if catalog.is_zoo_name(args.run) else str(checkpoint)
    episodes, stopped = [], False
    try:
        for episode in drive_episodes(
            actor,
            env,
            args.episodes,
            args.max_steps,
            progress=not args.quiet,
            desc=f"evaluate {name}",
            leave=True,
        ):
            episodes.append(episode)
    except KeyboardInterrupt:
        stopped = True
    finally:
        env.close()
    noise = (
        f"noisy depth in {env_section.noise_probability:.0%} of episodes"
        if env_section.noise
        else "clean depth"
    )
    mirrored = ", mirrored" if args.mirror else ""
    print(
        f"{name}{mirrored} in {env_section.world} (seed {args.seed}, cap "
        f"{args.max_steps} steps, {noise})"
    )
    print("| episode | steps | score | end |\n|---:|---:|---:|---|")
    for i, e in enumerate(episodes):
        print(f"| {i} | {e.steps} | {e.score:.0f} | {e.end} |")
    if episodes:
        scores = np.array([e.score for e in episodes])
        survived = sum(not e.collided for e in episodes)
        print(
            f"\nmean score {scores.mean():.1f} +- {scores.std():.1f}; {survived} of "
            f"{len(episodes)} episodes reached the step cap"
        )
    if out is not None:
        _write_episodes(out, episodes)
        print(f"episodes: {out}")
    if stopped:
        print(
            f"qexplore evaluate: stopped after {len(episodes)} of {args.episodes} episodes.",
            file=sys.stderr,
        )
        return 130  # the shell's status for a command stopped by SIGINT
    return 0


#: The files ``evaluate --out`` writes, by suffix.
EPISODE_FORMATS = (".json", ".csv")


def _episodes_file(out: Path, overwrite: bool) -> Path:
    """``evaluate --out``, checked before any episode is driven.

    Raises:
        ValueError: For another suffix than `EPISODE_FORMATS`, an existing file without
            ``--overwrite``, or a path that cannot be written.
    """
    if out.suffix not in EPISODE_FORMATS:
        raise ValueError(
            f"--out {out} must end in one of {list(EPISODE_FORMATS)}, e.g. episodes.csv."
        )
    refuse_existing(out, overwrite)
    refuse_missing_folder(out)
    return check_writable(out)


def _write_episodes(out: Path, episodes: Sequence[Episode]) -> None:
    """Every episode's record (its path left out): a JSON list, or one CSV row each."""
    rows = [episode.to_json(path=False) for episode in episodes]
    with atomic_path(out) as partial:
        if out.suffix == ".json":
            partial.write_text(json.dumps(rows, indent=1) + "\n")
            return
        with partial.open("w", newline="") as file:
            fields = [*Episode(0.0, 0, 0).to_json(path=False), "end"]  # the record's own keys
            writer = csv.DictWriter(file, fieldnames=fields)
            writer.writeheader()
            for row, episode in zip(rows, episodes, strict=True):
                writer.writerow({**row, "end": episode.end})


def cmd_play(args: argparse.Namespace) -> int:
    """Drive one greedy episode and write depth + top-down frames as a GIF or MP4."""
    if args.out:
        out = Path(args.out)
    elif catalog.is_zoo_name(args.run):  # the zoo is the package's: write where the user is
        out = Path(f"{catalog.find(args.run).name}.gif")
    else:
        out = find_checkpoint(args.run)[1] / "play.gif"
    check_writable(check_video_path(out))  # before driving
    refuse_existing(out, args.overwrite)
    _check_episode_options(args)
    if not args.speed > 0:
        raise ValueError(f"--speed must be > 0 (1 plays in real time), got {args.speed}.")
    from qexplore.experiments.report import drive  # torch: after the checks

    recorded = drive(
        args.run,
        args.max_steps,
        args.seed,
        progress=not args.quiet,
        speed=args.speed,
        **_episode_options(args),
    )
    out = write_video(recorded.frames, out, fps=recorded.fps)
    episode = recorded.episode
    print(f"{episode.steps} steps, score {episode.score:.0f}, ends: {episode.end} -> {out}")
    return 0


def cmd_zoo(args: argparse.Namespace) -> int:
    """List the zoo's policies, print one's model card, or build the zoo from its plan."""
    if args.action == "list":
        if args.target is not None:
            raise ValueError(
                f"`qexplore zoo` lists every policy and takes no name (got "
                f"{args.target!r}); `qexplore zoo show {args.target}` prints one."
            )
        names = catalog.names()
        for name in names:
            print(catalog.find(name).summary())
        if not names:
            print(f"No policies in {catalog.zoo_dir()}.")
        print(
            "\nqexplore zoo show NAME prints a model card; zoo:NAME drives one, e.g. "
            "qexplore evaluate zoo:NAME."
        )
        return 0
    if args.target is None:
        raise ValueError(
            f"`qexplore zoo {args.action}` needs a "
            + (
                "policy name: qexplore zoo show NAME (`qexplore zoo` lists them)."
                if args.action == "show"
                else "zoo plan: qexplore zoo build configs/zoo.yaml."
            )
        )
    if args.action == "show":
        print(catalog.find(args.target).card.read_text("utf-8"), end="")
        return 0
    from qexplore.experiments.zoo_build import build, read_zoo_plan

    read_zoo_plan(args.target)  # every entry checked before torch loads
    cards = build(args.target, args.only, args.workers, progress=not args.quiet, say=print)
    print("\n".join(map(str, cards)))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """Write a policy as one ONNX graph from raw depth to the command."""
    out = Path(args.onnx)
    if out.suffix != ".onnx":
        raise ValueError(f"--onnx {out} must name an .onnx file, e.g. policy.onnx.")
    refuse_missing_folder(out)
    refuse_existing(out, args.overwrite, "--onnx file")
    check_writable(out)
    catalog.resolve(args.run)  # a wrong run or zoo name fails before torch loads
    from qexplore.zoo.export import export_onnx  # torch: after the checks

    width, height = args.frame
    export_onnx(args.run, out, (height, width))
    print(
        f"{args.run} -> {out} (input depth 1x1x{height}x{width} float32 metres; outputs "
        "command (0 left, 1 straight, 2 right) and q_values)"
    )
    return 0
