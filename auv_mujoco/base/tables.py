"""The one Markdown table writer of the studies, the commands and the docs' generators.

``| a | b |``, then ``|---|---|``, then a line per row: GitHub-flavoured
Markdown without padding.  Written here rather than taken from tabulate or
pytablewriter: both pad every cell to its column's width, which would
rewrite every generated table of the docs (and the README's) on each change
of one number's length, and neither is a dependency today.  Cells are
strings, written as given: a literal ``|`` in a cell must come escaped
(``\\|``), as GitHub renders it (:func:`escape`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def escape(text: str) -> str:
    """A cell's text with each ``|`` escaped, so that it does not split the cell."""
    return text.replace("|", "\\|")


def row(cells: Iterable[object]) -> str:
    """One line of a table: ``| a | b |`` (each cell through ``str``)."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def markdown_table(header: Sequence[object], rows: Iterable[Iterable[object]] = ()) -> list[str]:
    """The table's lines: the header, the ``|---|`` rule with one ``---`` per column, and a line per row."""
    return [row(header), "|" + "---|" * len(header)] + [row(r) for r in rows]


__all__ = ["markdown_table", "row", "escape"]
