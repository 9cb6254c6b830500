"""A report page as blocks, written as Markdown and as HTML from the same blocks.

Blocks: :class:`Heading`, :class:`Text` (a paragraph of plain text), :class:`Table`
(a header and rows of cells) and :class:`Image` (a PNG beside the page, with its alt
text). Both renderings are plain functions of the blocks, so a page is a deterministic
function of the data it shows.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass

STYLE = (
    "body{font-family:sans-serif;max-width:72em;margin:auto;padding:1em}"
    "table{border-collapse:collapse;margin:.5em 0}"
    "td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}"
    "img{max-width:100%}"
)
"""The HTML page's style sheet."""


@dataclass(frozen=True)
class Heading:
    """A heading of ``level`` 1–4."""

    text: str
    level: int = 2


@dataclass(frozen=True)
class Text:
    """A paragraph."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table: ``head`` and ``rows`` of cell texts."""

    head: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Image:
    """A figure: ``path`` relative to the page, ``alt`` its description."""

    path: str
    alt: str


Block = Heading | Text | Table | Image


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown(blocks: Sequence[Block]) -> str:
    """The page as Markdown (GitHub tables), ending with one newline."""
    parts = []
    for b in blocks:
        if isinstance(b, Heading):
            parts.append(f"{'#' * b.level} {b.text}")
        elif isinstance(b, Text):
            parts.append(b.text)
        elif isinstance(b, Table):
            lines = ["| " + " | ".join(_md_cell(c) for c in b.head) + " |"]
            lines.append("|" + "---|" * len(b.head))
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            parts.append("\n".join(lines))
        else:
            parts.append(f"![{b.alt}]({b.path})")
    return "\n\n".join(parts) + "\n"


def to_html(blocks: Sequence[Block], title: str) -> str:
    """The page as a standalone HTML document."""
    e = html.escape
    body = []
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f"<h{b.level}>{e(b.text)}</h{b.level}>")
        elif isinstance(b, Text):
            body.append(f"<p>{e(b.text)}</p>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{e(c)}</th>" for c in b.head)
            rows = "".join(
                "<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in b.rows
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        else:
            body.append(f'<p><img src="{e(b.path)}" alt="{e(b.alt)}"></p>')
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{e(title)}'
        f"</title><style>{STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )
