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

import os
import sys
from collections.abc import Sequence

from qexplore._atomic import describe
from qexplore.cli.overrides import parse_command_line
from qexplore.cli.parser import build_parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qexplore`` command; returns the exit status."""
    # TorchRL logs each replay storage and resume point at INFO, through the progress bars;
    # its own variable, set by the user, still wins (and reaches the worker processes).
    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")
    parser = build_parser()
    args = parse_command_line(parser, list(sys.argv[1:] if argv is None else argv))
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
        print(
            f"qexplore {args.command}: error: {describe(err)}; check the path and its permissions.",
            file=sys.stderr,
        )
        return 1
    except RuntimeError as err:
        from qexplore.trainers.dqn import TrainingInterrupted  # torch: only once it was loaded

        if not isinstance(err, TrainingInterrupted):
            raise
        print(f"qexplore {args.command}: {err}", file=sys.stderr)
        if args.command in ("reproduce", "compare"):
            print(
                f"qexplore {args.command}: every running run saved a resume point; the same "
                "command again resumes them all.",
                file=sys.stderr,
            )
        return 130  # the shell's status for a run stopped by SIGINT
    except ImportError as err:
        if "pip install" not in str(err):  # not one of qexplore's own hints: a bug to see whole
            raise
        print(f"qexplore {args.command}: error: {err}", file=sys.stderr)  # an optional package
        return 2
    except KeyboardInterrupt:  # stopped between runs or outside training: nothing to save
        print(f"qexplore {args.command}: stopped.", file=sys.stderr)
        return 130
