"""Write the command-line reference page, docs/cli.md, from the ``qexplore`` parser.

python docs/make_cli_reference.py       # rewrites docs/cli.md

``tests/test_docs.py`` checks that the page is what this writes, so a new command or flag
cannot be left out of it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from qexplore.cli.parser import build_parser

PAGE = Path(__file__).parent / "cli.md"
WIDTH = 100  # usage lines wrap here, whatever the terminal


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _summaries(parser: argparse.ArgumentParser) -> dict[str, str]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {choice.dest: choice.help or "" for choice in action._choices_actions}


def _cell(text: str) -> str:
    """One table cell: on one line, its ``|`` and ``<seed>``-like words shown as typed."""
    return " ".join(text.split()).replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;")


def _options(command: argparse.ArgumentParser) -> list[str]:
    formatter = command._get_formatter()
    rows = ["| option | default | what it does |", "|---|---|---|"]
    for action in command._actions:
        if action.help == argparse.SUPPRESS or isinstance(action, argparse._HelpAction):
            continue
        names = (
            ", ".join(f"`{n}`" for n in action.option_strings)
            or f"`{action.metavar or action.dest}`"
        )
        if action.option_strings and action.nargs != 0:
            metavar = formatter._format_args(action, action.dest.upper())
            names += f" `{metavar}`"
        default = action.default
        if isinstance(default, (list, tuple)) and action.nargs not in (None, "?"):
            default = " ".join(map(str, default))  # as it would be typed
        unset = (
            default is None
            or default is False
            or default == []
            or default == argparse.SUPPRESS
            or not action.option_strings
        )
        shown = "" if unset else f"`{default}`"
        rows.append(f"| {names} | {shown} | {_cell(action.help or '')} |")
    return rows


def reference() -> str:
    """The Markdown of the command-line reference."""
    os.environ["COLUMNS"] = str(WIDTH)  # argparse wraps usage to the terminal's width
    parser = build_parser()
    summaries = _summaries(parser)
    lines = [
        "# Command line",
        "",
        "Every command of `qexplore`, with each option, its default and what it does. "
        "`qexplore <command> --help` prints the same. Commands that take a config (`train`, "
        "`reproduce`, `compare`) also take dotted overrides such as `optim.lr=1e-4`: every "
        "key is on the [training page](training.md#config-keys).",
        "",
        "```text",
        parser.format_usage().strip(),
        "```",
        "",
    ]
    for name, command in _subcommands(parser).items():
        lines += [
            f"## `qexplore {name}`",
            "",
            _cell(summaries.get(name, "")).capitalize() + ".",
            "",
        ]
        if command.description:
            lines += [_cell(command.description), ""]
        lines += ["```text", command.format_usage().strip(), "```", "", *_options(command), ""]
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    PAGE.write_text(reference())
    print(f"wrote {PAGE}")
