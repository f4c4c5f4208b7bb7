"""The argument parser of the ``qexplore`` command: every command, its options and its help."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from qexplore import __version__
from qexplore.cli.commands import (
    cmd_collect,
    cmd_compare,
    cmd_pretrain,
    cmd_reproduce,
    cmd_rollout,
    cmd_train,
    cmd_validate,
    cmd_worlds,
)
from qexplore.cli.policies import cmd_evaluate, cmd_export, cmd_play, cmd_zoo
from qexplore.config.pretraining import EVAL_FRAMES, EVAL_WORLDS, CollectConfig, PretrainConfig
from qexplore.experiments.sources import BASELINES

#: The CNN's input (height, width), which an exported graph pools the camera's frame to.
CNN_HEIGHT, CNN_WIDTH = CollectConfig.size


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 160x120, got {text!r}") from None
    if width < 1 or height < 1:
        raise argparse.ArgumentTypeError(f"size must be positive, got {text!r}")
    return width, height


def _onnx_frame(text: str) -> tuple[int, int]:
    """``--frame WxH`` of ``export``: the camera's full frame, at least the CNN's 160x120."""
    width, height = _size(text)
    if width < CNN_WIDTH or height < CNN_HEIGHT:
        raise argparse.ArgumentTypeError(
            f"frame {text} is smaller than the CNN's {CNN_WIDTH}x{CNN_HEIGHT} input; give the "
            "camera's full frame, e.g. 640x480"
        )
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
    """Accept ``alias``, another spelling of ``dest``'s option, without listing it.

    Its default is left out so that the listed option's default stands.
    """
    parser.add_argument(
        alias, dest=dest, help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kwargs
    )


def _add_episode_options(
    parser: argparse.ArgumentParser, max_steps: int, jitter: tuple[float, float] | None
) -> None:
    """The options of ``evaluate`` and ``play``: where, from where and how a run drives."""
    parser.add_argument("--world", help="world to drive in (default: the training world)")
    parser.add_argument(
        "--max-steps", type=_positive, default=max_steps, help="step cap per episode"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the start jitter")
    _add_jitter_options(parser, jitter, "the run's training env's")
    parser.add_argument(
        "--noise",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="DepthNoise in every episode (--no-noise: clean depth); default: as the run trained",
    )
    parser.add_argument(
        "--mirror",
        action="store_true",
        help="drive left-right symmetric: Q-values averaged with the mirrored "
        "view's, left and right swapped",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_jitter_options(
    parser: argparse.ArgumentParser, jitter: tuple[float, float] | None, unset: str = ""
) -> None:
    """``--jitter XY YAW`` and ``--jitter-along M``: the start jitter of every driving command."""
    parser.add_argument(
        "--jitter",
        type=float,
        nargs=2,
        default=jitter,
        metavar=("XY", "YAW"),
        help="start jitter: up to XY metres and YAW radians"
        + (f" (default: {unset})" if jitter is None else ""),
    )
    parser.add_argument(
        "--jitter-along",
        type=float,
        metavar="M",
        help="start jitter along the start heading in metres, XY then being "
        "the jitter across it (0: the training tests' protocol, the paper's "
        "start position) (default: XY on both world axes)",
    )


def version_line() -> str:
    """``qexplore X (torch X, torchrl X, ...)``: what a bug report needs to name."""
    from importlib.metadata import PackageNotFoundError, version

    def installed(name: str) -> str:
        try:
            return f"{name} {version(name)}"
        except PackageNotFoundError:
            return f"{name} not installed"

    libraries = ", ".join(
        installed(name) for name in ("torch", "torchrl", "tensordict", "pybullet", "gymnasium")
    )
    return f"qexplore {__version__} ({libraries}; Python {sys.version.split()[0]})"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = argparse.ArgumentParser(
        prog="qexplore",
        description="Depth-based corridor exploration with deep Q-learning.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # --version on one line
    parser.add_argument(
        "--version",
        action="version",
        version=version_line(),
        help="print the versions of qexplore and of the libraries it runs on "
        "(for bug reports) and exit",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    worlds = sub.add_parser("worlds", help="list worlds, or draw them with --draw")
    worlds.add_argument(
        "--draw",
        nargs="*",
        metavar="WORLD",
        help="draw these worlds (default: all built-ins); names, .map paths or procedural:<seed>",
    )
    worlds.add_argument("--out", default="runs/worlds", help="folder for the PNG files")
    worlds.add_argument("--pixels", type=_positive, default=640, help="longer image side in pixels")
    worlds.add_argument("--overwrite", action="store_true", help="replace existing PNG files")
    worlds.set_defaults(func=cmd_worlds)

    rollout = sub.add_parser("rollout", help="random-policy or expert episodes with a summary")
    rollout.add_argument(
        "--worlds",
        nargs="+",
        default=["circular"],
        metavar="WORLD",
        help="worlds: built-in names, .map files or folders of them, "
        "procedural:<seed>, heldout:N (the first N held-out procedural "
        "networks)",
    )
    _hidden_alias(rollout, "--world", "worlds", nargs="+")
    rollout.add_argument(
        "--policy",
        choices=("random", "expert", "straight"),
        default="random",
        help="uniformly random commands, the scripted expert that reads the "
        "exact walls (can the world be driven at all?), or the straight "
        "command at every step",
    )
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
    collect.add_argument(
        "--worlds",
        nargs="+",
        default=list(CollectConfig.worlds),
        help="worlds to drive in, frames split evenly",
    )
    collect.add_argument(
        "--frames", type=int, default=CollectConfig.frames, help="labelled frames in all"
    )
    collect.add_argument(
        "--seed", type=int, default=CollectConfig.seed, help="seed of the starts and random bursts"
    )
    collect.add_argument(
        "--random-burst-prob",
        type=float,
        default=CollectConfig.random_burst_prob,
        help="per-step chance of a burst of random commands",
    )
    collect.add_argument(
        "--out",
        default="runs/pretrain/dataset",
        help="folder for the dataset (pretrain --data reads it)",
    )
    collect.add_argument(
        "--overwrite", action="store_true", help="replace an existing dataset folder"
    )
    collect.add_argument("--quiet", action="store_true", help="no progress bar")
    collect.set_defaults(func=cmd_collect)

    pre = sub.add_parser("pretrain", help="train the depth CNN (Fig. 1) on expert labels")
    pre.add_argument(
        "--data",
        help="dataset folder from `qexplore collect` (default: collect "
        "--frames frames of the pre-training worlds, "
        f"{', '.join(CollectConfig.worlds)}, now)",
    )
    pre.add_argument(
        "--frames",
        type=int,
        default=CollectConfig.frames,
        help="frames to collect when no --data is given",
    )
    pre.add_argument(
        "--epochs",
        type=_positive,
        default=PretrainConfig.epochs,
        help="passes over the training split",
    )
    pre.add_argument(
        "--seed",
        type=int,
        default=PretrainConfig.seed,
        help="seed of the data, the split and the weights",
    )
    pre.add_argument(
        "--eval-worlds",
        nargs="*",
        default=list(EVAL_WORLDS),
        help="worlds the CNN never saw, whose expert frames it is scored on",
    )
    pre.add_argument(
        "--eval-frames", type=_positive, default=EVAL_FRAMES, help="frames per evaluation world"
    )
    pre.add_argument(
        "--out",
        default="runs/pretrain/depth_cnn.pt",
        help="weights file; a .json report goes beside it",
    )
    pre.add_argument(
        "--overwrite", action="store_true", help="replace an existing weights file and report"
    )
    pre.add_argument("--quiet", action="store_true", help="no progress bar")
    pre.set_defaults(func=cmd_pretrain)

    tr = sub.add_parser(
        "train",
        help="train the Q-network (Algorithm 1, Table II presets)",
        epilog="The run goes to runs/<world>_<preset>_seed<seed>/ "
        "(--out DIR, or logger.run_dir=DIR logger.name=NAME). --print-config "
        "shows every key with its value.",
    )
    tr.add_argument(
        "overrides",
        nargs="*",
        metavar="KEY=VALUE",
        help="dotted config overrides, e.g. optim.lr=1e-4 buffer.batch_size=64",
    )
    tr.add_argument("--preset", default="paper", help="preset name in configs/ or a YAML path")
    tr.add_argument("--world", help="shorthand for env.world=WORLD")
    tr.add_argument("--seed", type=int, help="shorthand for seed=SEED")
    tr.add_argument(
        "--out",
        metavar="DIR",
        help="the run folder, shorthand for "
        "logger.run_dir=PARENT logger.name=NAME (default: "
        "runs/<world>_<preset>_seed<seed>)",
    )
    tr.add_argument("--overwrite", action="store_true", help="replace an existing run folder")
    tr.add_argument(
        "--resume",
        metavar="RUN",
        help="continue a stopped run folder exactly "
        "where its last resume point left it (its saved config is used), or train "
        "a finished one longer with collector.iterations=N",
    )
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.add_argument(
        "--print-config",
        action="store_true",
        help="print the resolved config (preset + overrides) as YAML and exit",
    )
    tr.set_defaults(func=cmd_train)

    rp = sub.add_parser(
        "reproduce",
        help="the paper's stage 2 on straight and circular, "
        "figures and a results table beside the paper's numbers",
    )
    rp.add_argument(
        "overrides",
        nargs="*",
        metavar="KEY=VALUE",
        help="dotted config overrides applied to every run",
    )
    rp.add_argument("--preset", default="paper", help="preset name in configs/ or a YAML path")
    rp.add_argument("--seeds", type=int, nargs="+", default=[0], help="training seeds")
    rp.add_argument(
        "--worlds",
        nargs="+",
        default=["straight", "circular"],
        metavar="WORLD",
        help="worlds to train in, one run each (default: the paper's straight "
        "and circular); built-in names, .map files or procedural:<seed>",
    )
    rp.add_argument("--out", default="runs/reproduce", help="output folder")
    rp.add_argument("--workers", type=_positive, help="runs at a time (default: one per CPU core)")
    rp.add_argument(
        "--pretrain",
        action="store_true",
        help="retrain the depth CNN first (stage 1) instead of the shipped weights",
    )
    rp.add_argument(
        "--overwrite",
        action="store_true",
        help="start again instead of reusing finished and resuming stopped runs",
    )
    rp.add_argument("--quiet", action="store_true", help="no progress bars")
    rp.set_defaults(func=cmd_reproduce)

    ev = sub.add_parser("evaluate", help="greedy test episodes of a run or checkpoint")
    ev.add_argument(
        "run",
        metavar="RUN_OR_CHECKPOINT",
        help="a run folder (its latest checkpoint), a checkpoint file or zoo:NAME "
        "(a shipped policy, `qexplore zoo` lists them)",
    )
    ev.add_argument("--episodes", type=_positive, default=5, help="greedy episodes")
    ev.add_argument(
        "--out",
        metavar="FILE",
        help="also write every episode to FILE: .json (a list of records) or .csv "
        "(one row each); on Ctrl-C the episodes driven so far",
    )
    ev.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    _add_episode_options(ev, max_steps=1000, jitter=(0.1, 0.1))
    ev.set_defaults(func=cmd_evaluate)

    cp = sub.add_parser(
        "compare",
        help="evaluate policies on many worlds, clean and noisy "
        "depth, and write a table and a bar chart (training planned ones first)",
    )
    cp.add_argument(
        "--runs",
        nargs="*",
        default=[],
        metavar="RUN",
        help="trained run folders (<label>_seed<N> folders share a label) and "
        "zoo:NAME policies (their packed checkpoint)",
    )
    cp.add_argument(
        "--plan",
        help="YAML plan of policies to train (e.g. "
        "configs/plans/compare.yaml; an entry {zoo: NAME} names a zoo policy); "
        "finished runs are reused",
    )
    cp.add_argument(
        "--policies",
        nargs="*",
        default=[],
        metavar="LABEL",
        help="only these policies of the plan (default: all)",
    )
    cp.add_argument(
        "--worlds",
        nargs="*",
        default=[],
        metavar="WORLD",
        help="built-in names, .map files or folders of them, procedural:<seed>, "
        "heldout:N (the first N held-out procedural networks); default: the plan's",
    )
    cp.add_argument(
        "--noise",
        default="both",
        choices=["clean", "noisy", "both"],
        help="depth to evaluate with: clean, with DepthNoise, or both",
    )
    cp.add_argument("--episodes", type=_positive, default=2, help="episodes per policy and world")
    cp.add_argument("--max-steps", type=_positive, default=1000, help="step cap per episode")
    cp.add_argument("--workers", type=_positive, default=1, help="processes at a time")
    cp.add_argument(
        "--checkpoint",
        default="final",
        metavar="{final,best,best:K,validated,validated:K}",
        help="each run's newest checkpoint, its best evaluation round's, or its K best "
        "rounds' together, acting on their mean Q-values; validated ranks the "
        "rounds of `qexplore validate` (procedural runs test and validate on "
        "validation networks, never on the held-out ones)",
    )
    cp.add_argument(
        "--mirror",
        default="off",
        choices=["off", "on", "both"],
        help="drive each policy as trained, left-right symmetric (its Q-values "
        "averaged with the mirrored view's, left and right swapped; labelled "
        "<label>+mirror), or both",
    )
    cp.add_argument(
        "--baselines",
        nargs="*",
        default=[],
        metavar="NAME",
        choices=list(BASELINES),
        help="untrained policies driven beside them on the same episodes: "
        + "; ".join(f"{name}: {what}" for name, what in BASELINES.items()),
    )
    cp.add_argument("--out", default="runs/compare", help="output folder")
    cp.add_argument("--quiet", action="store_true", help="no progress bars")
    cp.set_defaults(func=cmd_compare)

    va = sub.add_parser(
        "validate",
        help="drive finished runs' test-round checkpoints again on "
        "more validation episodes, to choose their weights (validation.json)",
    )
    va.add_argument("runs", nargs="+", metavar="RUN", help="finished run folders")
    va.add_argument(
        "--episodes",
        type=_positive,
        default=20,
        help="episodes per round and "
        "depth (procedural runs: on validation networks, never held-out ones; a run "
        "trained in one world validates in it)",
    )
    va.add_argument(
        "--rounds",
        type=_positive,
        metavar="K",
        help="only each run's K best evaluation rounds (default: all)",
    )
    va.add_argument(
        "--noisy-too",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="also drive every round with DepthNoise; default: as the run's eval.noisy_too",
    )
    va.add_argument(
        "--max-steps",
        type=_positive,
        help="step cap per episode (default: the run's eval.max_steps)",
    )
    va.add_argument("--workers", type=_positive, default=1, help="processes at a time")
    va.add_argument("--quiet", action="store_true", help="no progress bar")
    va.set_defaults(func=cmd_validate)

    pl = sub.add_parser("play", help="GIF or MP4 of a run or checkpoint driving")
    pl.add_argument(
        "run",
        metavar="RUN_OR_CHECKPOINT",
        help="a run folder (its latest checkpoint), a checkpoint file or zoo:NAME",
    )
    pl.add_argument(
        "--out",
        help="output .gif (Pillow) or .mp4 (imageio-ffmpeg, the video "
        "extra; for zoo:NAME, NAME.gif in this folder) "
        "(default: play.gif in the run folder)",
    )
    pl.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    pl.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="playback speed: 1 is real time (a frame per 0.4 s command), 4 four times faster",
    )
    _add_episode_options(pl, max_steps=300, jitter=None)
    pl.set_defaults(func=cmd_play)

    zo = sub.add_parser(
        "zoo",
        help="the shipped trained policies: list them, print a model "
        "card (show NAME), or train, score and pack them all (build PLAN)",
        epilog="Drive one as zoo:NAME wherever a run folder is taken: "
        "qexplore evaluate zoo:NAME, qexplore play zoo:NAME, qexplore export "
        "zoo:NAME. $QEXPLORE_ZOO points the zoo at another folder.",
    )
    zo.add_argument(
        "action",
        nargs="?",
        default="list",
        choices=("list", "show", "build"),
        help="list the policies, show one's model card, or build the zoo",
    )
    zo.add_argument(
        "target",
        nargs="?",
        metavar="NAME_OR_PLAN",
        help="show: the policy; build: the zoo plan (configs/zoo.yaml)",
    )
    zo.add_argument(
        "--only",
        nargs="*",
        default=[],
        metavar="NAME",
        help="build: only these policies of the plan (default: all)",
    )
    zo.add_argument(
        "--workers",
        type=_positive,
        default=1,
        help="build: runs trained and episodes driven at a time",
    )
    zo.add_argument("--quiet", action="store_true", help="no progress bars")
    zo.set_defaults(func=cmd_zoo)

    ex = sub.add_parser(
        "export",
        help="write a policy as one ONNX graph from raw depth to "
        "the command, for a robot (needs the export extra)",
    )
    ex.add_argument(
        "run",
        metavar="RUN_OR_CHECKPOINT",
        help="a run folder (its latest checkpoint), a checkpoint file or zoo:NAME",
    )
    ex.add_argument("--onnx", required=True, metavar="FILE", help="the .onnx file to write")
    ex.add_argument(
        "--frame",
        type=_onnx_frame,
        default=(640, 480),
        metavar="WxH",
        help="the camera frame the graph reads (its full frame: the graph pools "
        "it to the CNN's 160x120 itself)",
    )
    ex.add_argument("--overwrite", action="store_true", help="replace an existing file")
    ex.set_defaults(func=cmd_export)
    for command in sub.choices.values():
        command.formatter_class = _HelpFormatter
    return parser
