"""Build the lecture notebooks (notebooks/) from their sources (notebooks/source/).

Each source ``notebooks/source/<name>.py`` gives two notebooks:

- ``notebooks/<name>.ipynb``, the student version: every solution region is
  replaced by ``<answer> = None  # TODO``, and solution-only cells are left out;
- ``notebooks/solutions/<name>.ipynb``, the solution version: the same cells with
  the solution code in place (the marker lines removed) and the solution-only cells.

Both are written without outputs, with cell ids taken from the cell's position in
the source (the same cell has the same id in both versions), so the files are
byte-for-byte reproducible and ``--check`` can compare them as text.

The source format is Python in the "percent" format, so a source is easy to diff
and review and runs as a script (``python notebooks/source/<name>.py`` runs the
solution). A line

    # %%                     starts a code cell
    # %% [markdown]          starts a Markdown cell: every line is ``# text`` or ``#``
    # %% [solution]          starts a code cell only the solution version has
    # %% [markdown solution] starts a Markdown cell only the solution version has

and whatever comes before the first cell (the source's docstring, which lists the
answer variables) goes into neither notebook. In the student version, a check
against a literal answer, ``assert close(name, 0.8), "hint"`` and the
``print("ok: name")`` after it, become ``check_form("name", name, ())``
(spinup_lite/answers.py): it says whether the answer is there, with the answer's
shape, and leaves its value to the autograder, so the student notebook holds no
answer in any form, not even a hash of one (a rounded answer's hash falls to a
brute force). Markdown that gives an answer away belongs in a
``[markdown solution]`` cell; tests/test_notebooks.py scans the student versions.

A solution region is the code between ``### BEGIN SOLUTION`` and
``### END SOLUTION`` (the markers of tools/make_labs.py) inside a code cell;
its last statement must assign one name, the answer variable that the checks
and a grader read.

    python tools/make_notebooks.py          # rewrite the notebooks
    python tools/make_notebooks.py --check  # exit 1 if any is out of date (a test runs this)
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: tools/ is on the path, the root is not
    sys.path.insert(0, str(ROOT))
from grader.solution_markers import split_regions  # noqa: E402  (the labs' solution markers)

CELL = re.compile(r"^# %%(?: \[(?P<kind>[a-z ]+)\])?\s*$")
KINDS = {
    None: ("code", False),
    "markdown": ("markdown", False),
    "solution": ("code", True),
    "markdown solution": ("markdown", True),
}
VERSIONS = ("student", "solution")
KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}


@dataclass
class Cell:
    kind: str  # "code" or "markdown"
    solution_only: bool
    source: str
    line: int  # line number of the cell's "# %%" in the source file


def parse_cells(text: str, where: str = "source") -> list[Cell]:
    """The cells of a percent-format source, in order."""
    cells: list[Cell] = []
    lines: list[list[str]] = []  # each cell's lines
    for number, line in enumerate(text.splitlines(), start=1):
        if line.startswith("# %%"):
            match = CELL.match(line)
            if not match or match.group("kind") not in KINDS:
                raise ValueError(f"{where}:{number}: unknown cell marker {line!r}")
            kind, solution_only = KINDS[match.group("kind")]
            cells.append(Cell(kind, solution_only, "", number))
            lines.append([])
            continue
        if not cells:
            continue  # the preamble
        if cells[-1].kind == "markdown":
            if line == "#":
                line = ""
            elif line.startswith("# "):
                line = line[2:]
            elif line.strip():
                raise ValueError(f"{where}:{number}: a Markdown cell's lines must start with '# '")
        lines[-1].append(line)
    for cell, cell_lines in zip(cells, lines):
        cell.source = "\n".join(cell_lines).strip("\n")
        if not cell.source.strip():
            raise ValueError(f"{where}:{cell.line}: empty cell")
    return cells


def answer_name(region: str, where: str) -> str:
    """The name that a solution region's last statement assigns."""
    try:
        body = ast.parse(textwrap.dedent(region)).body
    except SyntaxError as error:
        raise ValueError(f"{where}: a solution region does not parse: {error}") from None
    last = body[-1] if body else None
    targets = getattr(last, "targets", None) or [getattr(last, "target", None)]
    if not isinstance(last, (ast.Assign, ast.AnnAssign)) or len(targets) != 1:
        raise ValueError(f"{where}: a solution region must end by assigning its answer")
    if not isinstance(targets[0], ast.Name):
        raise ValueError(f"{where}: a solution region must assign a plain name")
    return targets[0].id


def _value_check(node: ast.stmt) -> tuple[str, tuple] | None:
    """``(name, shape)`` if ``node`` is ``assert close(name, literal), ...``: a check of an
    answer against its value (a number, a vector or a matrix)."""
    call = node.test if isinstance(node, ast.Assert) else None
    if not (isinstance(call, ast.Call) and getattr(call.func, "id", None) == "close"):
        return None
    name, literal = call.args
    try:
        value = ast.literal_eval(literal)
    except ValueError:
        return None  # a check against another computed value, not a literal answer
    return name.id, tuple(len(x) for x in _nested(value))


def _nested(value):
    """The lengths along each axis of a nested list, as arrays' shapes go."""
    while isinstance(value, list):
        yield value
        value = value[0]


def lock(code: str, where: str = "source") -> str:
    """``code`` with every check of an answer against its value, and the ``print("ok:
    name")`` that follows it, replaced by a check of its form."""
    try:
        tree = ast.parse(code)
    except SyntaxError:
        return code  # a piece of a cell around a solution region: it holds no check
    lines = code.split("\n")
    edits = []  # (first line, last line, replacement), 0-based
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        for i, stmt in enumerate(body if isinstance(body, list) else []):
            found = _value_check(stmt)
            if found is None:
                continue
            name, shape = found
            last = stmt.end_lineno
            after = body[i + 1] if i + 1 < len(body) else None
            if after is not None and ast.unparse(after) == f"print('ok: {name}')":
                last = after.end_lineno
            indent = lines[stmt.lineno - 1][: stmt.col_offset]
            form = f'{indent}check_form("{name}", {name}, {shape})'
            edits.append((stmt.lineno - 1, last - 1, form))
    for first, last, text in sorted(edits, reverse=True):
        lines[first : last + 1] = [text]
    locked = "\n".join(lines)
    if "close(" in locked and "assert close(" in code and edits == []:
        raise ValueError(f"{where}: a value check that make_notebooks cannot lock")
    return locked


def render_code(code: str, version: str, where: str) -> tuple[str, list[str]]:
    """A code cell's source for ``version``, and the answer names its regions assign.

    In the student version, checks against literal answers check the form (:func:`lock`).
    """
    out, names = [], []
    for piece in split_regions(code, where):
        if not piece.solution:
            out.append(piece.text if version == "solution" else lock(piece.text, where))
            continue
        name = answer_name(piece.text, where)
        names.append(name)
        out.append(
            piece.text if version == "solution" else f"{piece.indent}{name} = None  # TODO\n"
        )
    return "".join(out).strip("\n"), names


def answer_names(text: str, where: str = "source") -> list[str]:
    """The answer variables of a source (the student version's TODOs), in order."""
    names = []
    for cell in parse_cells(text, where):
        if cell.kind == "code" and not cell.solution_only:
            names += render_code(cell.source, "solution", where)[1]
    return names


def build(text: str, version: str, source_path: str) -> nbformat.NotebookNode:
    """The notebook ``version`` ("student" or "solution") of a source text."""
    if version not in VERSIONS:
        raise ValueError(f"version must be one of {VERSIONS}, not {version!r}")
    cells = []
    for index, cell in enumerate(parse_cells(text, source_path)):
        if cell.solution_only and version == "student":
            continue
        where = f"{source_path}:{cell.line}"
        cell_id = f"cell-{index:02d}"
        if cell.kind == "markdown":
            cells.append(nbformat.v4.new_markdown_cell(cell.source, id=cell_id))
        else:
            code, _ = render_code(cell.source, version, where)
            cells.append(nbformat.v4.new_code_cell(code, id=cell_id))
    nb = nbformat.v4.new_notebook(
        cells=cells,
        metadata={
            "kernelspec": dict(KERNELSPEC),
            "language_info": {"name": "python"},
            "spinup_lite": {"source": source_path, "version": version},
        },
    )
    nb.nbformat, nb.nbformat_minor = 4, 5
    nbformat.validate(nb)
    return nb


def to_text(nb: nbformat.NotebookNode) -> str:
    text = nbformat.writes(nb)
    return text if text.endswith("\n") else text + "\n"


def targets(root: Path = ROOT) -> dict[Path, str]:
    """Every notebook to write, with its text."""
    out = {}
    for source in sorted((root / "notebooks" / "source").glob("*.py")):
        text = source.read_text(encoding="utf-8")
        relative = source.relative_to(root).as_posix()
        out[root / "notebooks" / f"{source.stem}.ipynb"] = to_text(build(text, "student", relative))
        out[root / "notebooks" / "solutions" / f"{source.stem}.ipynb"] = to_text(
            build(text, "solution", relative)
        )
    return out


def main(argv=None, root: Path = ROOT) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check", action="store_true", help="report stale notebooks, write nothing"
    )
    args = parser.parse_args(argv)
    stale = []
    for target, text in targets(root).items():
        if target.exists() and target.read_text(encoding="utf-8") == text:
            continue
        stale.append(target)
        if not args.check:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8")
            print(f"wrote {target.relative_to(root)}")
    if args.check and stale:
        names = ", ".join(str(p.relative_to(root)) for p in stale)
        print(
            f"{names} out of date with notebooks/source/: run python tools/make_notebooks.py",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
