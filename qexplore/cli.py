"""The ``qexplore`` command line.

Commands:
    worlds    list the worlds, or draw them top-down (``--draw``)
    rollout   drive worlds with random commands or the expert: an episode summary
    collect   record expert-labelled depth frames (stage 1 data)
    pretrain  train the depth CNN of Fig. 1 on them and save its weights
    train     train the Q-network (Algorithm 1) from a preset, writing runs/<name>/
    reproduce the paper end to end: both worlds, Figs. 4-6, results beside the paper's
    evaluate  greedy test episodes of a trained run or checkpoint in any world
    compare   policies x worlds x clean/noisy depth: a table and a bar chart
    play      a GIF or MP4 of a checkpoint driving: depth view beside the top-down view
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import importlib.util
import os
import re
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qexplore import __version__
from qexplore._atomic import atomic_path, check_writable, describe
from qexplore.envs import (
    ACTIONS,
    BUILTIN_WORLDS,
    CorridorConfig,
    CorridorSim,
    TerminationCause,
)
from qexplore.envs.topdown import TopDownRenderer, write_png
from qexplore.envs.worlds import resolve_world
from qexplore.trainers.stage1 import CollectConfig, PretrainConfig

if TYPE_CHECKING:
    from qexplore.trainers.config import TrainConfig


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 160x120, got {text!r}") from None
    if width < 1 or height < 1:
        raise argparse.ArgumentTypeError(f"size must be positive, got {text!r}")
    return width, height


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each option's default, where it has one worth reading."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or action.default == []:
            return action.help
        return super()._get_help_string(action)


def _hidden_alias(parser: argparse.ArgumentParser, alias: str, dest: str, **kwargs: Any) -> None:
    """Accept ``alias``, another command's or an older spelling of ``dest``'s option, unlisted.

    Its default is left out so that the listed option's default stands.
    """
    parser.add_argument(alias, dest=dest, help=argparse.SUPPRESS, default=argparse.SUPPRESS,
                        **kwargs)


def _refuse_existing(path: Path, overwrite: bool) -> None:
    """The overwrite rule of every command that writes a file or a dataset folder.

    Raises:
        ValueError: If ``path`` exists and ``--overwrite`` was not given.
    """
    if (path.exists() or path.is_symlink()) and not overwrite:
        raise ValueError(f"{path} exists already; pass --overwrite to replace it, or choose "
                         "another --out.")


def cmd_worlds(args: argparse.Namespace) -> int:
    """List worlds, or draw the named ones (all built-ins by default) as PNG files."""
    if args.draw is None:
        print(f"{'name':<16} {'walls':>5}  description")
        for name in BUILTIN_WORLDS:
            world = resolve_world(name)
            print(f"{name:<16} {len(world.walls):>5}  {world.description}")
        print("\nAlso: any .map file path (format: docs/map_format.md), 'procedural:<seed>' "
              "(one generated network); for training and `qexplore compare`, 'procedural' (a "
              "new network every episode) and 'heldout:N' (compare: the first N held-out "
              "networks).")
        return 0
    worlds = [resolve_world(name) for name in args.draw or list(BUILTIN_WORLDS)]
    paths = [Path(args.out) / (w.name.replace(":", "_").replace("/", "_") + ".png")
             for w in worlds]
    for path in paths:  # before any is drawn
        _refuse_existing(path, args.overwrite)
    for world, path in zip(worlds, paths, strict=True):
        write_png(path, TopDownRenderer(world, max_pixels=args.pixels).draw())
        xmin, ymin, xmax, ymax = world.bounds()
        print(f"{world.name}: {xmax - xmin:.1f} m x {ymax - ymin:.1f} m, start "
              f"({world.start[0]:.2f}, {world.start[1]:.2f}, {np.degrees(world.start[2]):.0f} deg)"
              f" -> {path}")
    return 0


def _rollout_policy(policy: str, sim: CorridorSim, rng: np.random.Generator
                    ) -> Callable[[np.ndarray], int]:
    """A ``qexplore rollout`` policy: the command for a pose."""
    if policy == "expert":
        from qexplore.envs.expert import Expert  # here: the expert is needed by rollout only

        return Expert(sim).act
    if policy == "straight":
        straight = ACTIONS.index("straight")
        return lambda pose: straight
    return lambda pose: int(rng.integers(3))


def _rollout_episode(sim: CorridorSim, act: Callable[[np.ndarray], int]
                     ) -> tuple[int, float, str]:
    """Steps, return and end of one episode of a ``qexplore rollout`` policy."""
    result = sim.reset()
    steps, total = 0, 0.0
    while True:
        result = sim.step(act(result.pose))
        steps, total = steps + 1, total + result.reward
        if result.terminated or result.truncated:
            break
    return steps, total, (TerminationCause(result.cause).name.lower() if result.terminated
                          else "step cap")


def cmd_rollout(args: argparse.Namespace) -> int:
    """Drive worlds with random or straight commands or the scripted expert; summarise them.

    The expert reads the exact wall geometry (:mod:`qexplore.envs.expert`): its survival on a
    world says whether the world can be driven at all with the three commands, a ceiling for
    learned policies. Random and straight-only commands are floors a learned policy must beat.
    """
    from tqdm import tqdm

    from qexplore.trainers.worldlist import world_groups

    worlds = [w for group in world_groups(args.worlds).values() for w in group]
    width, height = args.size
    jitter_xy, jitter_yaw = args.jitter
    config = CorridorConfig(width=width, height=height, max_episode_steps=args.max_steps,
                            start_jitter_xy=jitter_xy, start_jitter_yaw=jitter_yaw,
                            start_jitter_along=args.jitter_along)
    rng = np.random.default_rng(args.seed)
    rows = []
    start = time.perf_counter()
    with tqdm(total=len(worlds) * args.episodes, desc=f"{args.policy} policy",
              unit="episode", disable=args.quiet) as progress:
        for index, world in enumerate(worlds):  # one simulator at a time: one PyBullet client
            sim = CorridorSim(world, config)
            sim.seed(args.seed + index)
            act = _rollout_policy(args.policy, sim, rng)
            try:
                for episode in range(args.episodes):
                    rows.append((sim.world.name, episode, *_rollout_episode(sim, act)))
                    progress.update()
            finally:
                sim.close()
    elapsed = time.perf_counter() - start
    along = ("on the world axes" if args.jitter_along is None else
             f"{args.jitter_along} m along the start heading")
    print(f"\n{args.policy} policy, seed {args.seed}, depth {width}x{height}, start jitter "
          f"{jitter_xy} m / {jitter_yaw} rad ({along}), step cap {args.max_steps}")
    print("| world | episode | steps | return | end |\n|---|---:|---:|---:|---|")
    for name, episode, steps, total, cause in rows:
        print(f"| {name} | {episode} | {steps} | {total:.0f} | {cause} |")
    lengths = np.array([r[2] for r in rows])
    returns = np.array([r[3] for r in rows])
    survived = sum(r[4] == "step cap" for r in rows)
    print(f"\nmean steps {lengths.mean():.1f} +- {lengths.std():.1f}, mean return "
          f"{returns.mean():.1f} +- {returns.std():.1f}; reached the step cap in {survived} of "
          f"{len(rows)} episodes; {lengths.sum()} steps in {elapsed:.1f} s "
          f"({lengths.sum() / elapsed:.0f} steps/s)")
    counts = collections.Counter(float(r) for r in returns).most_common(5)
    print("most common returns: " + ", ".join(f"{r:.0f} in {n}" for r, n in counts))
    return 0


def cmd_collect(args: argparse.Namespace) -> int:
    """Record an expert-labelled depth dataset to a folder."""
    config = CollectConfig(worlds=tuple(args.worlds), frames=args.frames, seed=args.seed,
                           random_burst_prob=args.random_burst_prob)
    out = Path(args.out)
    _refuse_existing(out, args.overwrite)
    if out.exists() and not (out / "dataset.json").is_file():
        raise ValueError(f"{out} is not a qexplore dataset folder (no dataset.json), so "
                         "--overwrite does not replace it; choose another --out.")
    out.parent.mkdir(parents=True, exist_ok=True)  # a bad --out fails before driving
    from qexplore.trainers.collect import class_balance, collect  # torch: after the checks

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
    import json

    out = Path(args.out)
    report_path = out.with_suffix(".json")
    if report_path == out:
        raise ValueError(f"--out {out} names the report: give the weights file (a .pt name); "
                         "the report is written beside it with the suffix .json.")
    for path in (out, report_path):
        _refuse_existing(path, args.overwrite)
    # Every argument is checked before torch loads and minutes of collecting and training.
    train_config = PretrainConfig(epochs=args.epochs, seed=args.seed)
    eval_configs = {world: CollectConfig(worlds=(world,), frames=args.eval_frames,
                                         random_burst_prob=0.0, seed=args.seed + 100)
                    for world in args.eval_worlds}
    collect_config = None if args.data else CollectConfig(frames=args.frames, seed=args.seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    import torch  # after the checks, which need none of these

    from qexplore.models.cnn import save_cnn
    from qexplore.trainers.collect import class_balance, collect, describe, load_dataset
    from qexplore.trainers.pretrain import accuracy, confusion_matrix, format_confusion, pretrain

    torch.manual_seed(args.seed)
    if collect_config is None:
        data, dataset_meta = load_dataset(args.data)
    else:
        data = collect(collect_config, progress=not args.quiet)
        dataset_meta = describe(collect_config, data)
    print(f"dataset: {len(data)} frames; {class_balance(data['label'])}")
    cnn, report = pretrain(data, train_config, progress=not args.quiet)
    lines = [f"held-out pretrain episodes ({report['heldout_frames']} frames): accuracy "
             f"{100 * report['heldout_accuracy']:.1f}%",
             format_confusion(torch.tensor(report["heldout_confusion"]))]
    report["unseen_worlds"] = {}
    for world, eval_config in eval_configs.items():
        frames = collect(eval_config, progress=False)
        matrix = confusion_matrix(cnn, frames["depth"], frames["label"])
        report["unseen_worlds"][world] = {"accuracy": accuracy(matrix),
                                          "confusion": matrix.tolist()}
        lines += [f"\nexpert-driven frames of {world} (never seen, {len(frames)} frames): "
                  f"accuracy {100 * accuracy(matrix):.1f}%", format_confusion(matrix)]
    collected = dataset_meta["collect"]
    meta = {"dataset": dataset_meta, "dataset_frames": len(data), "seed": args.seed,
            "downsample_mode": collected["downsample_mode"],
            "camera": [collected["camera_width"], collected["camera_height"]],
            "depth_normalisation": f"invalid pixels read as {cnn.max_depth} m, then depth / "
                                   f"{cnn.max_depth}",
            "report": report}
    save_cnn(cnn, out, meta)
    with atomic_path(report_path) as partial:
        partial.write_text(json.dumps(meta, indent=2, default=str))
    print("\n".join(lines))
    print(f"\nweights -> {out} ({out.stat().st_size / 1e6:.2f} MB), report -> {report_path}")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """Train the Q-network from a preset plus overrides; one run folder per run."""
    from qexplore.runs.layout import check_replaceable, run_name
    from qexplore.trainers.config import load_config

    if args.resume:
        return _resume(args)
    overrides = list(args.overrides)
    if args.world:
        overrides.append(f"env.world={args.world}")
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    config, preset = load_config(args.preset, overrides)  # validated before torch loads
    if args.out is not None:
        config = _with_run_folder(config, Path(args.out), overrides)
    if args.print_config:
        return _print_config(config)
    run_dir = Path(config.logger.run_dir) / (
        config.logger.name or f"{run_name(config.env.world)}_{preset}_seed{config.seed}")
    if run_dir.exists() and not args.overwrite:
        raise ValueError(f"Run folder {run_dir} exists already; pass --overwrite to replace "
                         "it or --out DIR for a new one.")
    if args.overwrite and (run_dir.exists() or run_dir.is_symlink()):
        check_replaceable(run_dir)
    from qexplore.trainers.dqn import train  # torch: after every check
    # train() deletes the old folder only once the new run's start-up checks pass.
    summary = train(config, run_dir, preset, progress=not args.quiet, overwrite=args.overwrite)
    return _finish(run_dir, summary, progress=not args.quiet)


def _with_run_folder(config: TrainConfig, out: Path, overrides: Sequence[str]) -> TrainConfig:
    """``config`` writing its run to ``out`` (``train --out``): ``logger.run_dir`` and ``.name``.

    Raises:
        ValueError: If ``out`` does not end in a folder name, or an override sets either key too.
    """
    if out.name in ("", ".", ".."):
        raise ValueError(f"--out {out} must end in the run folder's name, e.g. runs/my_run.")
    given = [o for o in overrides if o.partition("=")[0].strip() in ("logger.run_dir",
                                                                     "logger.name")]
    if given:
        raise ValueError(f"--out {out} names the run folder, and so do {given}: give one or the "
                         "other.")
    logger = dataclasses.replace(config.logger, run_dir=str(out.parent), name=out.name)
    return dataclasses.replace(config, logger=logger)


def _print_config(config: TrainConfig) -> int:
    """``qexplore train --print-config``: every key of the resolved config, as YAML."""
    import yaml

    print(yaml.safe_dump(config.to_dict(), sort_keys=False), end="")
    return 0


def _resume(args: argparse.Namespace) -> int:
    """``qexplore train --resume RUN``: continue a stopped run with its saved config."""
    from qexplore.trainers.config import load_run_config

    longer = [o for o in args.overrides if o.startswith("collector.iterations=")]
    if len(longer) != len(args.overrides) or args.world or args.seed is not None \
            or args.overwrite or args.out is not None:
        raise ValueError("--resume continues a run with the config saved in its folder; of "
                         "the overrides it takes only collector.iterations=N (to train the run "
                         "longer), and no --world, --seed, --out or --overwrite.")
    run_dir = Path(args.resume)
    if not run_dir.is_dir():
        raise ValueError(f"{str(run_dir)!r} does not exist or is not a folder; give the run "
                         "folder to resume (runs/<name>).")
    config = load_run_config(run_dir, longer)
    if args.print_config:
        return _print_config(config)
    from qexplore.trainers.dqn import train

    summary = train(config, run_dir, progress=not args.quiet, resume=True)
    return _finish(run_dir, summary, progress=not args.quiet)


def _finish(run_dir: Path, summary: dict[str, Any], progress: bool = False) -> int:
    """Print a finished run's summary; write its figures, ``results.md`` and video."""
    from qexplore.experiments.report import write_results

    depths = (f" (clean {summary['final_test_score_clean']:.1f}, noisy "
              f"{summary['final_test_score_noisy']:.1f})"
              if "final_test_score_noisy" in summary else "")  # eval.noisy_too
    print(f"{run_dir}: final test score {summary['final_test_score']:.1f}{depths}, best "
          f"{summary['best_test_score']:.1f}, {summary['iterations']} iterations in "
          f"{summary['wall_time_s']:.0f} s")
    plots = importlib.util.find_spec("matplotlib") is not None  # write_results needs it for them
    print("writing results.md" + (", figures and best.gif (the best weights driving up to 300 "
                                  "steps)" if plots else "") + "...", flush=True)
    results, figures = write_results(run_dir, progress=progress)
    print("figures: " + ", ".join(f.name for f in figures) if figures else
          "no figures: pip install 'qexplore[plots]'")
    print(f"results: {results}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Stage 2 of the paper on straight and circular (optionally stage 1 first), one table."""
    from qexplore.trainers.config import load_config

    out = Path(args.out)
    overrides = list(args.overrides)
    if args.pretrain:
        overrides.append(f"env.cnn_weights={out / 'pretrain' / 'depth_cnn.pt'}")
    for world in args.worlds:  # a wrong preset, key or world fails before torch loads
        load_config(args.preset, [*overrides, f"env.world={world}"])
    from qexplore.experiments.reproduce import plan, reproduce

    jobs = plan(out, args.preset, args.worlds, args.seeds, overrides,  # validated first
                overwrite=args.overwrite)
    start = time.perf_counter()
    if args.pretrain:
        weights = out / "pretrain" / "depth_cnn.pt"
        if args.overwrite or not weights.is_file():
            weights.parent.mkdir(parents=True, exist_ok=True)
            pretrain_args = build_parser().parse_args(
                ["pretrain", "--out", str(weights), "--overwrite"] + (["--quiet"] * args.quiet))
            cmd_pretrain(pretrain_args)
    table = reproduce(jobs, workers=args.workers, overwrite=args.overwrite,
                      progress=not args.quiet)
    print(table.read_text().split("\n\nRuns:")[0])
    print(f"\n{table} ({time.perf_counter() - start:.0f} s in all)")
    return 0


def _add_episode_options(parser: argparse.ArgumentParser, max_steps: int,
                         jitter: tuple[float, float] | None) -> None:
    """The options of ``evaluate`` and ``play``: where, from where and how a run drives."""
    parser.add_argument("--world", help="world to drive in (default: the training world)")
    parser.add_argument("--max-steps", type=_positive, default=max_steps,
                        help="step cap per episode")
    parser.add_argument("--seed", type=int, default=0, help="seed of the start jitter")
    _add_jitter_options(parser, jitter, "the run's training env's")
    parser.add_argument("--noise", action=argparse.BooleanOptionalAction, default=None,
                        help="DepthNoise in every episode (--no-noise: clean depth); default: "
                        "as the run trained")
    parser.add_argument("--mirror", action="store_true",
                        help="drive left-right symmetric: Q-values averaged with the mirrored "
                        "view's, left and right swapped")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_jitter_options(parser: argparse.ArgumentParser, jitter: tuple[float, float] | None,
                        unset: str = "") -> None:
    """``--jitter XY YAW`` and ``--jitter-along M``: the start jitter of every driving command."""
    parser.add_argument("--jitter", type=float, nargs=2, default=jitter, metavar=("XY", "YAW"),
                        help="start jitter: up to XY metres and YAW radians"
                             + (f" (default: {unset})" if jitter is None else ""))
    parser.add_argument("--jitter-along", type=float, metavar="M",
                        help="start jitter along the start heading in metres, XY then being "
                        "the jitter across it (0: the training tests' protocol, the paper's "
                        "start position) (default: XY on both world axes)")


def _episode_options(args: argparse.Namespace) -> dict[str, Any]:
    """``load_run``'s keywords from :func:`_add_episode_options`' (None: as the run)."""
    xy, yaw = args.jitter or (None, None)
    return dict(world=args.world, start_jitter_xy=xy, start_jitter_yaw=yaw,
                start_jitter_along=args.jitter_along, noise=args.noise, mirror=args.mirror)


def _check_episode_options(args: argparse.Namespace) -> None:
    """Refuse a wrong run path, its broken config or a bad ``--world`` before torch loads.

    :func:`qexplore.experiments.loading.load_run` makes the same checks, after torch.
    """
    from qexplore.runs.layout import find_checkpoint
    from qexplore.trainers.config import load_run_config

    config = load_run_config(find_checkpoint(args.run)[1])
    changes = {k: v for k, v in _episode_options(args).items() if v is not None}
    changes.pop("mirror", None)
    dataclasses.replace(config.env, **changes)  # EnvSection checks the world and jitters


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Run greedy episodes of a checkpoint and print a table and a summary."""
    _check_episode_options(args)
    from qexplore.experiments.loading import load_run  # torch: after the checks
    from qexplore.trainers.testing import run_episodes

    checkpoint, env_section, env, actor = load_run(args.run, args.seed, args.max_steps,
                                                   **_episode_options(args))
    try:
        episodes = run_episodes(actor, env, args.episodes, args.max_steps,
                                progress=not args.quiet)
    finally:
        env.close()
    ends = {0: "step cap", 1: "depth", 2: "contact", 3: "stuck"}
    noise = (f"noisy depth in {env_section.noise_probability:.0%} of episodes"
             if env_section.noise else "clean depth")
    mirrored = ", mirrored" if args.mirror else ""
    print(f"{checkpoint}{mirrored} in {env_section.world} (seed {args.seed}, cap "
          f"{args.max_steps} steps, {noise})")
    print("| episode | steps | score | end |\n|---:|---:|---:|---|")
    for i, e in enumerate(episodes):
        print(f"| {i} | {e.steps} | {e.score:.0f} | {ends[e.cause]} |")
    scores = np.array([e.score for e in episodes])
    survived = sum(e.cause == 0 for e in episodes)
    print(f"\nmean score {scores.mean():.1f} +- {scores.std():.1f}; {survived} of "
          f"{len(episodes)} episodes reached the step cap")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Train what a plan is missing, evaluate every policy everywhere, print the table."""
    from qexplore.trainers.worldlist import world_groups

    command = "qexplore compare " + " ".join(sys.argv[2:] if args.argv is None else args.argv)
    check_writable(Path(args.out) / "compare.md")  # before training and driving
    if args.worlds:  # a wrong world fails before torch loads
        world_groups(args.worlds)
    from qexplore.experiments.compare import compare
    table = compare(args.out, args.runs, args.plan, args.worlds, args.noise, args.episodes,
                    args.max_steps, args.workers, progress=not args.quiet, command=command,
                    checkpoint=args.checkpoint, only=args.policies, mirror=args.mirror)
    print(table.read_text())
    print(f"{table}, {table.with_suffix('.png')}, {table.with_suffix('.json')}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """Drive finished runs' test-round checkpoints again and print each round's scores."""
    from qexplore.trainers.config import load_run_config

    for run in args.runs:  # a wrong folder or a broken config.yaml fails before torch loads
        load_run_config(run)
    from qexplore.experiments.validate import validate
    from qexplore.runs.records import (
        VALIDATION_FILE,
        best_checkpoints,
        depth_scores,
        mean_score,
        read_tests,
    )

    validated = validate(args.runs, args.episodes, args.rounds, args.noisy_too, args.max_steps,
                         args.workers, progress=not args.quiet)
    for run, rounds in validated.items():
        tested = {t["iteration"]: mean_score(t) for t in read_tests(run)}
        best = best_checkpoints(run, 1, rounds)[0][1]  # what compare --checkpoint validated takes
        print(f"\n{run / VALIDATION_FILE}\n| iteration | test round | validation | clean | noisy "
              "| reached the cap |\n|---:|---:|---:|---:|---:|---:|")
        for r in rounds:
            depths = {k: f"{v:.0f}" for k, v in depth_scores(r).items()}
            capped = sum(e["cause"] == 0 for e in r["episodes"])
            mark = " (best)" if r["iteration"] == best else ""
            print(f"| {r['iteration']}{mark} | {tested.get(r['iteration'], float('nan')):.0f} | "
                  f"{mean_score(r):.0f} | {depths.get('clean', '-')} | "
                  f"{depths.get('noisy', '-')} | {capped} of {len(r['episodes'])} |")
    print("\nqexplore compare --checkpoint validated evaluates each run's best validated round.")
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    """Drive one greedy episode and write depth + top-down frames as a GIF or MP4."""
    from qexplore.experiments.video import check_video_path, write_video
    from qexplore.runs.layout import find_checkpoint

    out = Path(args.out) if args.out else find_checkpoint(args.run)[1] / "play.gif"
    check_writable(check_video_path(out))  # before driving
    _refuse_existing(out, args.overwrite)
    _check_episode_options(args)
    from qexplore.experiments.report import ENDS, drive  # torch: after the checks

    recorded = drive(args.run, args.max_steps, args.seed, progress=not args.quiet,
                     **_episode_options(args))
    out = write_video(recorded.frames, out, fps=recorded.fps)
    print(f"{recorded.steps} steps, score {recorded.score:.0f}, ends: {ENDS[recorded.cause]}"
          f" -> {out}")
    return 0


def version_line() -> str:
    """``qexplore X (torch X, torchrl X, ...)``: what a bug report needs to name."""
    from importlib.metadata import PackageNotFoundError, version

    def installed(name: str) -> str:
        try:
            return f"{name} {version(name)}"
        except PackageNotFoundError:
            return f"{name} not installed"

    libraries = ", ".join(installed(name) for name in
                          ("torch", "torchrl", "tensordict", "pybullet", "gymnasium"))
    return f"qexplore {__version__} ({libraries}; Python {sys.version.split()[0]})"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = argparse.ArgumentParser(
        prog="qexplore", description="Depth-based corridor exploration with deep Q-learning.",
        formatter_class=argparse.RawDescriptionHelpFormatter)  # --version on one line
    parser.add_argument("--version", action="version", version=version_line(),
                        help="print the versions of qexplore and of the libraries it runs on "
                             "(for bug reports) and exit")
    sub = parser.add_subparsers(dest="command", required=True)

    worlds = sub.add_parser("worlds", help="list worlds, or draw them with --draw")
    worlds.add_argument("--draw", nargs="*", metavar="WORLD",
                        help="draw these worlds (default: all built-ins); names, .map paths "
                             "or procedural:<seed>")
    worlds.add_argument("--out", default="runs/worlds", help="folder for the PNG files")
    worlds.add_argument("--pixels", type=_positive, default=640,
                        help="longer image side in pixels")
    worlds.add_argument("--overwrite", action="store_true", help="replace existing PNG files")
    worlds.set_defaults(func=cmd_worlds)

    rollout = sub.add_parser("rollout", help="random-policy or expert episodes with a summary")
    rollout.add_argument("--worlds", nargs="+", default=["circular"], metavar="WORLD",
                         help="worlds: built-in names, .map files, procedural:<seed>, "
                              "heldout:N (the first N held-out procedural networks)")
    _hidden_alias(rollout, "--world", "worlds", nargs="+")
    rollout.add_argument("--policy", choices=("random", "expert", "straight"), default="random",
                         help="uniformly random commands, the scripted expert that reads the "
                              "exact walls (can the world be driven at all?), or the straight "
                              "command at every step")
    _add_jitter_options(rollout, (0.0, 0.0))
    _hidden_alias(rollout, "--start-jitter", "jitter", type=float, nargs=2)
    _hidden_alias(rollout, "--start-jitter-along", "jitter_along", type=float)
    rollout.add_argument("--episodes", type=_positive, default=5, help="episodes per world")
    rollout.add_argument("--seed", type=int, default=0, help="seed of the starts and commands")
    rollout.add_argument("--size", type=_size, default=(160, 120), help="depth WxH")
    rollout.add_argument("--max-steps", type=_positive, default=1000, help="step cap per episode")
    rollout.add_argument("--quiet", action="store_true", help="no progress bar")
    rollout.set_defaults(func=cmd_rollout)

    collect = sub.add_parser("collect", help="record expert-labelled depth frames")
    collect.add_argument("--worlds", nargs="+", default=list(CollectConfig.worlds),
                         help="worlds to drive in, frames split evenly")
    collect.add_argument("--frames", type=int, default=CollectConfig.frames,
                         help="labelled frames in all")
    collect.add_argument("--seed", type=int, default=CollectConfig.seed,
                         help="seed of the starts and random bursts")
    collect.add_argument("--random-burst-prob", type=float,
                         default=CollectConfig.random_burst_prob,
                         help="per-step chance of a burst of random commands")
    collect.add_argument("--out", default="runs/pretrain/dataset",
                         help="folder for the dataset (pretrain --data reads it)")
    collect.add_argument("--overwrite", action="store_true",
                         help="replace an existing dataset folder")
    collect.add_argument("--quiet", action="store_true", help="no progress bar")
    collect.set_defaults(func=cmd_collect)

    pre = sub.add_parser("pretrain", help="train the depth CNN (Fig. 1) on expert labels")
    pre.add_argument("--data", help="dataset folder from `qexplore collect` (default: collect "
                                    "--frames frames of the pre-training worlds, "
                                    f"{', '.join(CollectConfig.worlds)}, now)")
    pre.add_argument("--frames", type=int, default=CollectConfig.frames,
                     help="frames to collect when no --data is given")
    pre.add_argument("--epochs", type=_positive, default=PretrainConfig.epochs,
                     help="passes over the training split")
    pre.add_argument("--seed", type=int, default=PretrainConfig.seed,
                     help="seed of the data, the split and the weights")
    pre.add_argument("--eval-worlds", nargs="*", default=["straight", "circular"],
                     help="worlds the CNN never saw, whose expert frames it is scored on")
    pre.add_argument("--eval-frames", type=_positive, default=1000,
                     help="frames per evaluation world")
    pre.add_argument("--out", default="runs/pretrain/depth_cnn.pt",
                     help="weights file; a .json report goes beside it")
    pre.add_argument("--overwrite", action="store_true",
                     help="replace an existing weights file and report")
    pre.add_argument("--quiet", action="store_true", help="no progress bar")
    pre.set_defaults(func=cmd_pretrain)

    tr = sub.add_parser("train", help="train the Q-network (Algorithm 1, Table II presets)",
                        epilog="The run goes to runs/<world>_<preset>_seed<seed>/ "
                        "(--out DIR, or logger.run_dir=DIR logger.name=NAME). --print-config "
                        "shows every key with its value.")
    tr.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                    help="dotted config overrides, e.g. optim.lr=1e-4 buffer.batch_size=64")
    tr.add_argument("--preset", default="paper", help="preset name in configs/ or a YAML path")
    tr.add_argument("--world", help="shorthand for env.world=WORLD")
    tr.add_argument("--seed", type=int, help="shorthand for seed=SEED")
    tr.add_argument("--out", metavar="DIR", help="the run folder, shorthand for "
                    "logger.run_dir=PARENT logger.name=NAME (default: "
                    "runs/<world>_<preset>_seed<seed>)")
    tr.add_argument("--overwrite", action="store_true", help="replace an existing run folder")
    tr.add_argument("--resume", metavar="RUN", help="continue a stopped run folder exactly "
                    "where its last resume point left it (its saved config is used), or train "
                    "a finished one longer with collector.iterations=N")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.add_argument("--print-config", action="store_true",
                    help="print the resolved config (preset + overrides) as YAML and exit")
    tr.set_defaults(func=cmd_train)

    rp = sub.add_parser("reproduce", help="the paper's stage 2 on straight and circular, "
                        "figures and a results table beside the paper's numbers")
    rp.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                    help="dotted config overrides applied to every run")
    rp.add_argument("--preset", default="paper", help="preset name in configs/ or a YAML path")
    rp.add_argument("--seeds", type=int, nargs="+", default=[0], help="training seeds")
    rp.add_argument("--worlds", nargs="+", default=["straight", "circular"], metavar="WORLD",
                    help="worlds to train in, one run each (default: the paper's straight "
                         "and circular); built-in names, .map files or procedural:<seed>")
    rp.add_argument("--out", default="runs/reproduce", help="output folder")
    rp.add_argument("--workers", type=_positive, help="runs at a time (default: one per CPU core)")
    rp.add_argument("--pretrain", action="store_true",
                    help="retrain the depth CNN first (stage 1) instead of the shipped weights")
    rp.add_argument("--overwrite", action="store_true",
                    help="start again instead of reusing finished and resuming stopped runs")
    rp.add_argument("--quiet", action="store_true", help="no progress bars")
    rp.set_defaults(func=cmd_reproduce)

    ev = sub.add_parser("evaluate", help="greedy test episodes of a run or checkpoint")
    ev.add_argument("run", metavar="RUN_OR_CHECKPOINT",
                    help="a run folder (its latest checkpoint) or a checkpoint file")
    ev.add_argument("--episodes", type=_positive, default=5, help="greedy episodes")
    _add_episode_options(ev, max_steps=1000, jitter=(0.1, 0.1))
    ev.set_defaults(func=cmd_evaluate)

    cp = sub.add_parser("compare", help="evaluate policies on many worlds, clean and noisy "
                        "depth, and write a table and a bar chart (training planned ones first)")
    cp.add_argument("--runs", nargs="*", default=[], metavar="RUN",
                    help="trained run folders; <label>_seed<N> folders share a label")
    cp.add_argument("--plan", help="YAML plan of policies to train (e.g. "
                    "configs/plans/compare.yaml); finished runs are reused")
    cp.add_argument("--policies", nargs="*", default=[], metavar="LABEL",
                    help="only these policies of the plan (default: all)")
    cp.add_argument("--worlds", nargs="*", default=[], metavar="WORLD",
                    help="built-in names, .map files, procedural:<seed>, heldout:N (the first "
                    "N held-out procedural networks); default: the plan's")
    cp.add_argument("--noise", default="both", choices=["clean", "noisy", "both"],
                    help="depth to evaluate with: clean, with DepthNoise, or both")
    cp.add_argument("--episodes", type=_positive, default=2, help="episodes per policy and world")
    cp.add_argument("--max-steps", type=_positive, default=1000, help="step cap per episode")
    cp.add_argument("--workers", type=_positive, default=1, help="processes at a time")
    cp.add_argument("--checkpoint", default="final",
                    metavar="{final,best,best:K,validated,validated:K}",
                    help="each run's newest checkpoint, its best test round's, or its K best "
                    "rounds' together, acting on their mean Q-values; validated ranks the "
                    "rounds of `qexplore validate` (procedural runs test and validate on "
                    "validation networks, never on the held-out ones)")
    cp.add_argument("--mirror", default="off", choices=["off", "on", "both"],
                    help="drive each policy as trained, left-right symmetric (its Q-values "
                    "averaged with the mirrored view's, left and right swapped; labelled "
                    "<label>+mirror), or both")
    cp.add_argument("--out", default="runs/compare", help="output folder")
    cp.add_argument("--quiet", action="store_true", help="no progress bars")
    cp.set_defaults(func=cmd_compare)

    va = sub.add_parser("validate", help="drive finished runs' test-round checkpoints again on "
                        "more validation episodes, to choose their weights (validation.json)")
    va.add_argument("runs", nargs="+", metavar="RUN", help="finished run folders")
    va.add_argument("--episodes", type=_positive, default=20, help="episodes per round and "
                    "depth (procedural runs: on validation networks, never held-out ones; a run "
                    "trained in one world validates in it)")
    va.add_argument("--rounds", type=_positive, metavar="K",
                    help="only each run's K best test rounds (default: all)")
    va.add_argument("--noisy-too", action=argparse.BooleanOptionalAction, default=None,
                    help="also drive every round with DepthNoise; default: as the run's "
                    "eval.noisy_too")
    va.add_argument("--max-steps", type=_positive, help="step cap per episode (default: the "
                    "run's eval.test_max_steps)")
    va.add_argument("--workers", type=_positive, default=1, help="processes at a time")
    va.add_argument("--quiet", action="store_true", help="no progress bar")
    va.set_defaults(func=cmd_validate)

    pl = sub.add_parser("play", help="GIF or MP4 of a run or checkpoint driving")
    pl.add_argument("run", metavar="RUN_OR_CHECKPOINT",
                    help="a run folder (its latest checkpoint) or a checkpoint file")
    pl.add_argument("--out", help="output .gif (Pillow) or .mp4 (imageio-ffmpeg, the video "
                    "extra) (default: play.gif in the run folder)")
    pl.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    _add_episode_options(pl, max_steps=300, jitter=None)
    pl.set_defaults(func=cmd_play)
    for command in sub.choices.values():
        command.formatter_class = _HelpFormatter
    return parser


#: ``section.key=value``: a config override, never a world, a seed or a run.
_OVERRIDE = re.compile(r"[A-Za-z_][\w.]*=")


def _overrides_first(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``argv`` with the ``KEY=VALUE`` overrides moved to just after the command's name.

    An option of ``nargs="+"`` (``--worlds``, ``--seeds``) takes every token up to the next
    option, so ``--worlds straight collector.iterations=5`` would read the override as a world,
    and argparse stops reading positional overrides at the first option. A token that is an
    option's own value (``--preset a=b.yaml``) stays. Commands with other positional arguments
    (a run folder) are left alone: a token there may be a path.
    """
    commands = next(a.choices for a in parser._actions
                    if isinstance(a, argparse._SubParsersAction))
    at = next((i for i, token in enumerate(argv) if token in commands), None)
    if at is None:
        return argv
    actions = commands[argv[at]]._actions
    if any(not a.option_strings and a.dest != "overrides" for a in actions):
        return argv
    arity = {option: a.nargs for a in actions for option in a.option_strings}
    front: list[str] = []
    rest: list[str] = []
    values = 0  # tokens still owed to the option before them
    for i, token in enumerate(argv[at + 1:], at + 1):
        if token == "--":
            rest += argv[i:]
            break
        if values:
            values -= 1
            rest.append(token)
            continue
        nargs = arity.get(token, 0)
        values = 1 if nargs in (None, "?") else nargs if isinstance(nargs, int) else 0
        (front if _OVERRIDE.match(token) else rest).append(token)
    return [*argv[:at + 1], *front, *rest]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qexplore`` command; returns the exit status."""
    # TorchRL logs each replay storage and resume point at INFO, through the progress bars;
    # its own variable, set by the user, still wins (and reaches the worker processes).
    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")
    parser = build_parser()
    args = parser.parse_args(_overrides_first(parser, list(sys.argv[1:] if argv is None
                                                         else argv)))
    args.argv = None if argv is None else list(argv)[1:]
    try:
        return int(args.func(args))
    except ValueError as err:
        print(f"qexplore {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        if err.filename is None:  # not about a path (a socket, a worker): a bug to see whole
            raise
        # An output folder that cannot be made, no permission, a full disk: the user's to fix.
        print(f"qexplore {args.command}: error: {describe(err)}; check the path and its "
              "permissions.", file=sys.stderr)
        return 1
    except RuntimeError as err:
        from qexplore.trainers.dqn import TrainingInterrupted

        if not isinstance(err, TrainingInterrupted):
            raise
        print(f"qexplore {args.command}: {err}", file=sys.stderr)
        if args.command in ("reproduce", "compare"):
            print(f"qexplore {args.command}: every running run saved a resume point; the same "
                  "command again resumes them all.", file=sys.stderr)
        return 130  # the shell's status for a run stopped by SIGINT
    except ImportError as err:
        if "pip install" not in str(err):  # not one of qexplore's own hints: a bug to see whole
            raise
        print(f"qexplore {args.command}: error: {err}", file=sys.stderr)  # an optional package
        return 2
    except KeyboardInterrupt:  # stopped between runs or outside training: nothing to save
        print(f"qexplore {args.command}: stopped.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
