"""Every ``arm-clac`` command and option as Markdown, read from the argparse parsers.

One section per subcommand (in the order of :data:`arm_clac.cli.COMMANDS`): its summary, the
usage line argparse prints, its description and one table row per argument (the flags,
the value it takes, its default and its help). An argument without help text raises
:class:`~arm_clac.errors.ArmClacError`, so the reference cannot silently miss one.
"""

from __future__ import annotations

import argparse

from arm_clac.docgen.settings import markdown
from arm_clac.errors import ArmClacError


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Name → parser of every subcommand of the top-level ``parser``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _summaries(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Name → the one-line help ``arm-clac --help`` shows for each subcommand."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return {a.dest: a.help or "" for a in action._choices_actions}
    return {}


def _cell(text: str) -> str:
    """Text safe inside one Markdown table cell."""
    return " ".join(text.split()).replace("|", "\\|")


def _value(action: argparse.Action) -> str:
    """What an argument takes: its choices or its metavar (empty for a flag)."""
    if action.nargs == 0:
        return ""
    if action.choices is not None:
        return " \\| ".join(f"`{c}`" for c in action.choices)
    metavar = action.metavar if action.metavar is not None else action.dest.upper()
    return f"`{metavar}`" if isinstance(metavar, str) else f"`{' '.join(metavar)}`"


def _default(action: argparse.Action) -> str:
    """The argument's default, as argparse holds it (empty when it has none)."""
    default = action.default
    if action.nargs == 0 or default is None or default is argparse.SUPPRESS or action.required:
        return ""
    if isinstance(default, list | tuple) and not default:
        return ""
    return f"`{default}`"


def command_section(name: str, parser: argparse.ArgumentParser, summary: str) -> list[str]:
    """The Markdown section of one subcommand.

    Raises:
        ArmClacError: an argument without help text (naming the command and the flag).
    """
    usage = " ".join(parser.format_usage().split())
    usage = usage.removeprefix("usage: ")
    lines = [f"## `arm-clac {name}`", "", _cell(summary), "", "```text", usage, "```", ""]
    if parser.description:
        lines += [markdown(parser.description.strip()), ""]
    lines += ["| argument | value | default | meaning |", "|---|---|---|---|"]
    for action in parser._actions:
        flags = ", ".join(f"`{s}`" for s in action.option_strings) or f"`{action.dest}`"
        if not action.help or action.help == argparse.SUPPRESS:
            raise ArmClacError(f"arm-clac {name}: argument {flags} has no help text")
        meaning = action.help % dict(vars(action), prog=parser.prog)  # as argparse expands it
        row = [flags, _value(action), _default(action), _cell(markdown(meaning))]
        lines.append("| " + " | ".join(row) + " |")
    return [*lines, ""]


def commands_page(parser: argparse.ArgumentParser | None = None) -> str:
    """The page ``reference/commands.md``: every subcommand of ``parser`` (default: the CLI's).

    Raises:
        ArmClacError: an argument without help text.
    """
    if parser is None:
        from arm_clac.cli import build_parser

        parser = build_parser()
    summaries = _summaries(parser)
    lines = [
        "# Commands",
        "",
        "Generated from the argparse parsers of `arm_clac.cli` when the site is built: every",
        "command and every option, with what it takes and its default. `arm-clac COMMAND --help`",
        "prints the same.",
        "",
    ]
    for name, sub in subcommands(parser).items():
        lines += command_section(name, sub, summaries.get(name, ""))
    return "\n".join(lines)
