"""python -m grader: grade labs/ (or --submission DIR or .zip) and write results.json.

Exit status: 0 whatever the score; non-zero only when the grader itself could not run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import zipfile
from pathlib import Path

from .grade import LABS, grade, table, write_reports

ROOT = Path(__file__).resolve().parents[1]


def submission_folder(path: Path, tmp: str) -> Path:
    """The folder holding ppo.py / vpg.py: ``path`` itself, or inside an unpacked .zip."""
    if path.suffix == ".zip":
        with zipfile.ZipFile(path) as z:
            z.extractall(tmp)
        found = sorted(Path(tmp).rglob("ppo.py")) + sorted(Path(tmp).rglob("vpg.py"))
        found = [p for p in found if "__MACOSX" not in p.parts]
        return found[0].parent if found else Path(tmp)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m grader", description=__doc__.splitlines()[0])
    parser.add_argument("--submission", default=str(ROOT / "labs"),
                        help="folder (or .zip) holding ppo.py and/or vpg.py; default labs/")
    parser.add_argument("--only", choices=["numbers", "curves"], help="run part of the checks")
    parser.add_argument("--lab", choices=LABS, help="grade one lab")
    parser.add_argument("--out", default="results.json", help="where to write results.json")
    args = parser.parse_args(argv)

    path = Path(args.submission)
    if not path.exists():
        print(f"error: submission {path} does not exist", file=sys.stderr)
        return 2
    labs = [args.lab] if args.lab else list(LABS)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            graded = grade(submission_folder(path, tmp), labs, args.only)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    write_reports(graded, args.out)
    print(table(graded))
    print(f"Wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
