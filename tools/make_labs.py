"""Generate the student lab files (labs/) from the reference solutions (solutions/).

Each region between ``### BEGIN SOLUTION`` and ``### END SOLUTION`` in a
solution file is replaced by a TODO that raises ``NotImplementedError`` naming
its function, in the style of nbgrader. Everything outside the regions (the
docstrings, the hints, the signatures) is copied unchanged, so the solution
file is the one source of truth.

    python tools/make_labs.py          # rewrite labs/*.py
    python tools/make_labs.py --check  # exit 1 if labs/ is out of date (a test runs this)
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: tools/ is on the path, the root is not
    sys.path.insert(0, str(ROOT))
from grader.solution_markers import split_regions  # noqa: E402
from spinup_lite.algos import LABS  # noqa: E402

DEF = re.compile(r"^\s*def (\w+)\(", re.MULTILINE)

HEADER = (
    "# Course staff: this file is generated from solutions/{name} by tools/make_labs.py.\n"
    "# Edit the solution and regenerate; don't edit the lab by hand.\n"
)


def strip_solutions(text: str, lab_path: str) -> str:
    """``text`` with every solution region replaced by a TODO stub naming its function."""
    out, function = [], None
    for piece in split_regions(text, lab_path):
        if not piece.solution:
            out.append(piece.text)
            function = (DEF.findall(piece.text) or [function])[-1]
            continue
        if function is None:
            raise ValueError(f"{lab_path}:{piece.line - 1}: solution region outside a function")
        out.append(
            f"{piece.indent}# TODO: write {function} here (the docstring says what it does).\n"
        )
        message = f"{function} in {lab_path} is not written yet"
        out.append(f'{piece.indent}raise NotImplementedError("{message}")\n')
    return "".join(out)


def render_lab(name: str) -> str:
    source = (ROOT / "solutions" / name).read_text()
    return HEADER.format(name=name) + strip_solutions(source, f"labs/{name}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="report stale labs, write nothing")
    args = parser.parse_args(argv)
    stale = []
    for name in (f"{lab}.py" for lab in LABS):
        target = ROOT / "labs" / name
        text = render_lab(name)
        if target.exists() and target.read_text() == text:
            continue
        stale.append(target)
        if not args.check:
            target.write_text(text)
            print(f"wrote {target.relative_to(ROOT)}")
    if args.check and stale:
        names = ", ".join(str(p.relative_to(ROOT)) for p in stale)
        print(
            f"{names} out of date with solutions/: run python tools/make_labs.py", file=sys.stderr
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
