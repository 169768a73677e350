"""The one parser of solution regions, shared by the lab, notebook and self-test generators.

A solution region is the lines between ``### BEGIN SOLUTION`` and ``### END
SOLUTION`` (in the style of nbgrader); the student version replaces each one.
"""

from __future__ import annotations

from dataclasses import dataclass

BEGIN, END = "### BEGIN SOLUTION", "### END SOLUTION"


@dataclass
class Piece:
    solution: bool  # a solution region, or the code between regions
    indent: str  # the BEGIN marker's indentation (solution pieces)
    text: str  # the lines, without the markers
    line: int  # the line number of the piece's first line in the text (1-based)


def split_regions(text: str, where: str = "source") -> list[Piece]:
    """``text`` cut into alternating code and solution pieces (a code piece may be empty).

    Unbalanced or nested markers are a ``ValueError`` naming ``where`` and the line.
    """
    pieces, lines = [], []
    indent, inside, start = "", False, 1
    for number, line in enumerate(text.splitlines(keepends=True), start=1):
        stripped = line.strip()
        if stripped == BEGIN:
            if inside:
                raise ValueError(f"{where}:{number}: {BEGIN} inside another solution region")
            pieces.append(Piece(False, "", "".join(lines), start))
            lines, inside, start = [], True, number + 1
            indent = line[: len(line) - len(line.lstrip())]
        elif stripped == END:
            if not inside:
                raise ValueError(f"{where}:{number}: {END} without {BEGIN}")
            pieces.append(Piece(True, indent, "".join(lines), start))
            lines, inside, start = [], False, number + 1
        else:
            lines.append(line)
    if inside:
        raise ValueError(f"{where}: {BEGIN} never closed")
    pieces.append(Piece(False, "", "".join(lines), start))
    return pieces


def without_markers(text: str, where: str = "source") -> str:
    """The solution as plain code: every region kept, the marker lines removed."""
    return "".join(piece.text for piece in split_regions(text, where))
