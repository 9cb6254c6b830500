"""Docs that cannot rot: every ``arm-clac …`` line of the README and the site parses, every
Python snippet runs, and the generated reference refuses an undocumented key or option.

The command lines are the lines of the code blocks (fenced or indented) that call
``arm-clac`` (backslash continuations joined, ``&&`` chains split, comments dropped) and
the inline code spans that start with ``arm-clac `` — except a bare command name and
synopses, written with ``[…]``, ``|``, ``…`` or an upper-case placeholder (``MODEL``,
``S``; a synopsis in a code block is fenced as ``text``) — each run through
:func:`arm_clac.cli.build_parser` (parse only: nothing runs). The snippets are the
```` ```python ```` blocks, each run in its own process from the repository root with the
documented setting ``ARM_CLAC_DOCS_DURATION`` (docs/reference/docs-tests.md): every arm
comparison config the snippet reads runs that many simulated seconds.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from arm_clac.cli import OneLineParser, build_parser
from arm_clac.docgen import commands_page, settings_page
from arm_clac.docgen.commands import subcommands
from arm_clac.docgen.settings import tables
from arm_clac.errors import ArmClacError

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
DOCS_DURATION = 0.2
"""Simulated seconds of every arm comparison a snippet runs (``ARM_CLAC_DOCS_DURATION``)."""

FENCE = re.compile(r"^(\s*)```(\w*)")
CALL = re.compile(r"(?:^|(?<=\s))(?:\S*/)?arm-clac(?=\s|$)")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(?:\.\w+)?$")


def blocks(text: str) -> list[tuple[int, str, list[str]]]:
    """The code blocks of a Markdown page: (first line number, language, lines)."""
    found: list[tuple[int, str, list[str]]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if fence:
            indent, lang = fence.group(1), fence.group(2)
            body, start = [], i + 2
            i += 1
            while i < len(lines) and not lines[i].strip().startswith("```"):
                body.append(lines[i][len(indent) :])
                i += 1
            found.append((start, lang, body))
        elif lines[i].startswith("    ") and (i == 0 or not lines[i - 1].strip()):
            body, start = [], i + 1
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                body.append(lines[i][4:])
                i += 1
            found.append((start, "", body))
            continue
        i += 1
    return found


def is_synopsis(words: list[str]) -> bool:
    """A usage synopsis (``[--jobs N]``, ``a|b``, ``…``, ``MODEL``), not a command line."""
    return any(c in w for w in words for c in ("[", "|", "…", "...")) or any(
        PLACEHOLDER.match(w.partition("=")[2] or w) for w in words[1:]
    )


def command_lines(path: Path) -> list[tuple[int, str]]:
    """Every ``arm-clac …`` command of a page: (line number, the command from ``arm-clac``)."""
    text = path.read_text(encoding="utf-8")
    out: list[tuple[int, str]] = []
    for start, lang, body in blocks(text):
        if lang in ("python", "toml", "text"):
            continue
        joined = "\n".join(body).replace("\\\n", " ")
        for offset, line in enumerate(joined.splitlines()):
            line = re.sub(r"(^|\s)#.*$", "", line)
            for part in re.split(r"&&|;|\s>\s", line):
                call = CALL.search(part)
                if call and not part[: call.start()].strip().startswith(("pip", "cd")):
                    out.append((start + offset, part[call.start() :].strip()))
    for number, line in enumerate(text.splitlines(), 1):
        for span in re.findall(r"`((?:\.venv/bin/)?arm-clac [^`]+)`", line):
            words = shlex.split(span)
            if len(words) > 2 and not is_synopsis(words):  # not a bare command name
                out.append((number, span))
    return out


def argv_of(command: str) -> list[str]:
    """The arguments of a command line (without the ``arm-clac`` word)."""
    return shlex.split(command)[1:]


def strict_parser() -> argparse.ArgumentParser:
    """The CLI's parser without abbreviations, so ``--variant`` no longer means ``--variants``.

    A page must spell every option in full: an abbreviation would keep parsing after the
    option it abbreviates is renamed to a longer name.
    """
    parser = build_parser()
    stack = [parser]
    while stack:
        current = stack.pop()
        current.allow_abbrev = False
        stack.extend(subcommands(current).values())
    return parser


def parse_error(parser: argparse.ArgumentParser, argv: list[str]) -> str | None:
    """None when ``argv`` parses, else the parser's one-line error."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args(argv)
    except SystemExit as exc:
        if exc.code not in (0, None):
            return err.getvalue().strip() or f"exit {exc.code}"
    return None


ALL_LINES = [(path, n, cmd) for path in PAGES for n, cmd in command_lines(path)]


def test_the_collector_finds_the_readme_and_site_commands() -> None:
    found = {(p.relative_to(ROOT).as_posix(), cmd) for p, _, cmd in ALL_LINES}
    assert ("README.md", ".venv/bin/arm-clac case-a") in found
    assert (
        "docs/results/studies.md",
        "arm-clac sweep experiments/study_case_a.toml --out runs/study_case_a",
    ) in found
    assert len(ALL_LINES) > 40


def test_every_command_line_of_the_docs_parses() -> None:
    parser = strict_parser()
    failures = []
    for path, number, command in ALL_LINES:
        error = parse_error(parser, argv_of(command))
        if error is not None:
            failures.append(f"{path.relative_to(ROOT)}:{number}: {command}\n    {error}")
    assert not failures, "\n".join(failures)


def test_a_renamed_or_abbreviated_option_fails_the_check() -> None:
    parser = strict_parser()
    assert parse_error(parser, ["case-a", "--variants", "spectral"]) is None
    assert "unrecognized arguments: --variant" in (
        parse_error(parser, ["case-a", "--variant", "spectral"]) or ""
    )


def snippets() -> list[tuple[str, str]]:
    """Every Python block of the README and the site: (page:line, code)."""
    found = []
    for path in PAGES:
        for start, lang, body in blocks(path.read_text(encoding="utf-8")):
            if lang == "python":
                found.append((f"{path.relative_to(ROOT)}:{start}", "\n".join(body)))
    return found


LAUNCHER = """
import os, runpy, sys
import arm_clac.comparison.config as config

_read = config.load_toml

def shortened(path):
    data = _read(path)
    data.setdefault("simulation", {})["duration"] = float(os.environ["ARM_CLAC_DOCS_DURATION"])
    return data

config.load_toml = shortened  # every arm comparison config goes through load_config
runpy.run_path(sys.argv[1], run_name="__main__")
"""


@pytest.mark.parametrize(("where", "code"), snippets(), ids=[w for w, _ in snippets()])
def test_every_python_snippet_runs(where: str, code: str, tmp_path: Path) -> None:
    env = {
        **os.environ,
        "ARM_CLAC_DOCS_DURATION": str(DOCS_DURATION),
        "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)]),  # ROOT: `examples`
        "MPLBACKEND": "Agg",
    }
    snippet = tmp_path / "snippet.py"  # a file: Numba caches the kernels a snippet defines
    snippet.write_text(f"# {where}\n{code}\n", encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-c", LAUNCHER, str(snippet)],
        capture_output=True,
        text=True,
        cwd=tmp_path,  # what a snippet writes (runs/...) goes there, not into the clone
        env=env,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, f"{where}:\n{done.stderr[-3000:]}"


def test_the_generated_reference_covers_every_command_and_key() -> None:
    page = commands_page()
    for name in ("bench", "case-a", "case-b", "case-c", "compare", "excite", "inspect"):
        assert f"## `arm-clac {name}`" in page
    for flag in ("`--variants`", "`--eigen-period`", "`--backend`", "`--partial`"):
        assert flag in page
    config = settings_page()
    for table in (
        "`[estimator.spectral]`",
        "`[reference.file]`",
        "`[[scenario.disturbance.sinusoids]]`",
    ):
        assert table in config
    assert "| `sigma_max` | float | `10.0` |" in config


@dataclasses.dataclass(frozen=True)
class _Documented:
    """A table.

    Attributes:
        gain: A gain [1/s].
    """

    gain: float = 1.0


@dataclasses.dataclass(frozen=True)
class _Undocumented(_Documented):
    """A table with a key its docstring does not mention."""

    forgotten: int = 3


def test_a_key_without_a_docstring_entry_fails_the_reference() -> None:
    (table,) = tables(_Documented, "demo")
    assert [(k.name, k.type, k.default, k.meaning) for k in table.keys] == [
        ("gain", "float", "1.0", "A gain [1/s].")
    ]
    with pytest.raises(ArmClacError, match="key 'forgotten' of \\[demo\\] has no entry"):
        list(tables(_Undocumented, "demo"))


def test_an_option_without_help_fails_the_reference() -> None:
    parser = OneLineParser(prog="arm-clac")
    sub = parser.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="a demo")
    demo.add_argument("--documented", help="it says what it does")
    assert "`--documented`" in commands_page(parser)
    demo.add_argument("--silent")
    with pytest.raises(ArmClacError, match="arm-clac demo: argument `--silent` has no help"):
        commands_page(parser)
