"""Reading ``qexplore``'s command line: ``KEY=VALUE`` overrides among a command's options.

`parse_command_line()` moves the overrides to just after the command's name, so that options
of any arity may stand around them, and makes a token no option takes the error of the
subcommand given, with its own usage.
"""

from __future__ import annotations

import argparse
import re

#: ``section.key=value``: a config override, never a world, a seed or a run.
OVERRIDE = re.compile(r"[A-Za-z_][\w.]*=")


def overrides_first(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``argv`` with the ``KEY=VALUE`` overrides moved to just after the command's name.

    An option of ``nargs="+"`` (``--worlds``, ``--seeds``) takes every token up to the next
    option, so ``--worlds straight collector.iterations=5`` would read the override as a world,
    and argparse stops reading positional overrides at the first option. A token that is an
    option's own value (``--preset a=b.yaml``) stays. Commands with other positional arguments
    (a run folder) are left alone: a token there may be a path.
    """
    commands = next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))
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
    for i, token in enumerate(argv[at + 1 :], at + 1):
        if token == "--":
            rest += argv[i:]
            break
        if values:
            values -= 1
            rest.append(token)
            continue
        nargs = arity.get(token, 0)
        values = 1 if nargs in (None, "?") else nargs if isinstance(nargs, int) else 0
        (front if OVERRIDE.match(token) else rest).append(token)
    return [*argv[: at + 1], *front, *rest]


def parse_command_line(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """Parse ``argv`` (after `overrides_first()`); a token no option takes is the command's error.

    argparse reports arguments that no subcommand option took as an error of the whole
    program, with the usage of every command; here the subcommand that was given names them,
    with its own usage, and says so when it takes no ``KEY=VALUE`` overrides.

    Raises:
        SystemExit: With status 2, after printing the error, as argparse does.
    """
    args, unknown = parser.parse_known_args(overrides_first(parser, argv))
    if not unknown:
        return args
    commands = next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    command: argparse.ArgumentParser = commands[args.command]
    message = f"unrecognized arguments: {' '.join(unknown)}"
    overrides = [token for token in unknown if OVERRIDE.match(token)]
    if overrides and not any(a.dest == "overrides" for a in command._actions):
        takers = [
            name
            for name, sub in commands.items()
            if any(a.dest == "overrides" for a in sub._actions)
        ]
        message += (
            f". qexplore {args.command} takes no KEY=VALUE config overrides (only "
            f"{' and '.join(takers)} do); see qexplore {args.command} --help for its "
            "options"
        )
    command.error(message)
