"""python -m grader: grade labs/ (or --submission DIR or .zip) and write results.json.

The numbers checks take seconds; the learning-curve checks train on each lab's
envs (a few minutes, two runs at a time) and print a line as each run ends.

Run as root, ``--submission`` grades sealed, as the gradebook grades each submission
(grader/gradebook.py): from the autograder's archive, which holds no solutions, the
student's code as an unprivileged user with this repository out of its sight.
``--unsealed`` (or any other user) grades here, and the report says so.

Exit status: 0 whatever the score; non-zero only when the grader itself could
not run (2: a bad argument, or results/bands.json missing or out of date;
130: interrupted with Ctrl-C, which also stops every training run it started).
"""

from __future__ import annotations

import argparse
import json
import os
import pwd
import sys
import tempfile
import zipfile
from pathlib import Path

from spinup_lite.algos import get_lab

from . import curves
from .autograder import UNSEALED
from .curves import describe
from .grade import (
    DEFAULT_LABS,
    HANDOUT,
    LABS,
    grade,
    move_reports,
    pictures_folder,
    table,
    write_reports,
)
from .limits import MIN_WORKER_MB
from .notebook import NOTEBOOKS
from .sandbox import SANDBOX

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = Path("data") / "grader" / "results.json"  # data/ is git-ignored


def submission_folder(path: Path, tmp: str) -> Path:
    """The folder holding the lab files: ``path`` itself, or inside an unpacked .zip."""
    if path.suffix == ".zip":
        with zipfile.ZipFile(path) as z:
            z.extractall(tmp)
        found = [p for lab in LABS for p in sorted(Path(tmp).rglob(f"{lab}.py"))]
        found = [p for p in found if "__MACOSX" not in p.parts]
        return found[0].parent if found else Path(tmp)
    return path


def add_sandbox_flags(parser: argparse.ArgumentParser) -> None:
    """The flags that say how student code runs (``grader.sandbox.SANDBOX``)."""
    parser.add_argument(
        "--workers",
        type=int,
        help="training runs at a time (default: the CPUs this process may use, within its memory)",
    )
    parser.add_argument(
        "--worker-memory-mb",
        type=int,
        help="memory cap of one worker in MB (default: its share of the memory this "
        "process may use, 400 to 2048)",
    )
    parser.add_argument(
        "--as-user",
        help="run student code as this unprivileged user (the autograder does, as root)",
    )


def configure_sandbox(args) -> None:
    """Set ``SANDBOX`` from the flags; a value it cannot use is a ValueError that says why."""
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, not {args.workers}")
    if args.worker_memory_mb is not None and args.worker_memory_mb < MIN_WORKER_MB:
        raise ValueError(
            f"--worker-memory-mb must be at least {MIN_WORKER_MB} (a worker imports torch), "
            f"not {args.worker_memory_mb}"
        )
    if args.as_user:
        try:
            pwd.getpwnam(args.as_user)
        except KeyError:
            raise ValueError(f"--as-user {args.as_user}: no such user on this machine") from None
        if os.geteuid() != 0:
            raise ValueError("--as-user needs root: only root can start processes as another user")
    SANDBOX.workers = args.workers
    SANDBOX.memory_mb = args.worker_memory_mb
    SANDBOX.user = args.as_user


def curve_settings(labs: list[str]) -> str:
    """What each curve check of ``labs`` trains with: the lab's defaults, overridden by the
    env's settings for every lab (curves.ENVS) and then by the lab's own (Lab.curves)."""
    lines = []
    for lab in labs:
        declared = get_lab(lab)
        lines.append(f"{lab}:")
        for env_id in curves.lab_envs(lab):
            given = curves.settings(lab, env_id)
            every = declared.resolve(given)
            lines += [
                f"  {env_id}: {curves.points(lab, env_id):g} points, "
                f"{curves.ENVS[env_id]['cpu_s']} CPU s a run, seeds "
                f"{', '.join(map(str, curves.SEEDS))}",
                "    beyond the lab's defaults: " + ", ".join(f"{k}={v}" for k, v in given.items()),
                "    in all: " + ", ".join(f"{k}={v}" for k, v in every.items()),
            ]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m grader", description=__doc__.splitlines()[0])
    # In the student handout the notebooks' own cells check each answer's form, and the
    # autograder its value: its grader offers only the labs.
    notebooks = [] if HANDOUT.is_file() else list(NOTEBOOKS)
    parser.add_argument(
        "--submission",
        help="folder (or .zip) holding the lab files, e.g. ppo.py (default labs/)"
        + "".join(
            f"; with --lab {lab}, its notebook {NOTEBOOKS[lab].filename} (default notebooks/)"
            for lab in notebooks
        ),
    )
    parser.add_argument("--only", choices=["numbers", "curves"], help="run part of the checks")
    parser.add_argument(
        "--lab",
        choices=[*LABS, *notebooks],
        action="append",
        help=f"grade this lab (repeat for several; default: {', '.join(DEFAULT_LABS)})"
        + (f", or a lecture notebook ({', '.join(notebooks)})" if notebooks else ""),
    )
    parser.add_argument(
        "--out", default=str(DEFAULT_OUT), help="where to write results.json (and its summary)"
    )
    parser.add_argument(
        "--unsealed",
        action="store_true",
        help="as root, grade --submission in this process's sight, as other users do: its "
        "code can read this machine's files (solutions/ among them)",
    )
    parser.add_argument(
        "--settings",
        action="store_true",
        help="print the settings each curve check of the labs trains with, and grade nothing",
    )
    add_sandbox_flags(parser)
    args = parser.parse_args(argv)
    try:
        configure_sandbox(args)
    except ValueError as exc:
        parser.error(str(exc))  # exit 2, with the usage

    labs = list(dict.fromkeys(args.lab or DEFAULT_LABS))
    if args.settings:
        print(curve_settings([lab for lab in labs if lab in LABS]))
        return 0
    default = ROOT / ("notebooks" if set(labs) <= set(NOTEBOOKS) else "labs")
    path = Path(args.submission) if args.submission else default
    if not path.exists():
        print(f"error: submission {path} does not exist", file=sys.stderr)
        return 2
    if args.submission and os.geteuid() == 0 and not args.unsealed:
        return grade_sealed_here(path, labs, args.only, Path(args.out))
    with tempfile.TemporaryDirectory() as tmp:
        try:
            graded = grade(
                submission_folder(path, tmp),
                labs,
                args.only,
                progress=lambda job, result: print(
                    "  " + describe(job, result), file=sys.stderr, flush=True
                ),
                say=lambda line: print(line, file=sys.stderr, flush=True),
            )
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("grading interrupted: no report written", file=sys.stderr)
            return 130
    # Someone else's code, graded in this process's sight: it could read whatever this user
    # can. As root, without --unsealed, it is graded sealed (grade_sealed_here).
    note = (
        f"Graded {UNSEALED}; to grade sealed, run this as root, without --unsealed"
        if args.submission
        else None
    )
    write_reports(graded, args.out, note)
    print(table(graded))
    if note:
        print(note, file=sys.stderr)
    print(f"Wrote {args.out}")
    said_where_pictures_are(Path(args.out))
    return 0


def said_where_pictures_are(out: Path) -> None:
    folder = pictures_folder(str(out))
    if folder.is_dir():
        names = sorted(p.name for p in folder.glob("*.png"))
        print(f"Your learning curves against the reference's: {folder}/ ({', '.join(names)})")


def grade_sealed_here(path: Path, labs: list[str], only: str | None, out: Path) -> int:
    """As root: ``path`` graded as the gradebook grades one submission (sealed); the report
    goes to ``out``, and its table to stdout."""
    from .gradebook import closed_to_others, grade_sealed

    closed = closed_to_others(Path(sys.prefix))
    if closed:
        print(
            f"error: grading sealed runs the student's code as an unprivileged user, who "
            f"cannot reach this interpreter ({sys.prefix}): {closed} is closed to others. "
            "Open it (chmod o+x), or pass --unsealed",
            file=sys.stderr,
        )
        return 2
    # The folder the submission is in likely holds the class's other submissions: hidden from
    # its code, with tmp (the autograder works on a copy of its own), unless the grading
    # itself happens in there (a submission straight in /tmp).
    beside = path.resolve().parent
    temp = Path(tempfile.gettempdir()).resolve()
    if temp.is_relative_to(beside):
        beside = path.resolve()
        print(
            f"note: the folders beside {path} stay in the student's code's sight: give each "
            "submission a folder of its own, in a folder of the class's",
            file=sys.stderr,
        )
    print(
        f"{', '.join(labs)}: graded sealed, as the autograder grades (a minute or more)",
        file=sys.stderr,
        flush=True,
    )
    with tempfile.TemporaryDirectory() as tmp:
        staging = Path(tmp) / "report"
        folder = submission_folder(path, str(Path(tmp) / "unpacked"))
        try:
            grade_sealed(folder, labs, only, beside, Path(tmp), staging)
        except RuntimeError as exc:  # this machine gives no namespaces
            print(f"error: {exc} (--unsealed)", file=sys.stderr)
            return 2
        report = json.loads((staging / "results.json").read_text())
        move_reports(staging / "results.json", out, keep=True)
    width = max(len(t["name"]) for t in report["tests"])
    for t in report["tests"]:
        said = t["output"].splitlines()[0] if t["output"] else ""
        print(f"{t['name']:<{width}}  {t['score']:>4g}/{t['max_score']:<4g}  {said}")
    most = sum(t["max_score"] for t in report["tests"])
    print(f"total: {report['score']:g} / {most:g}")
    print(report.get("output", ""), file=sys.stderr)
    print(f"Wrote {out}")
    said_where_pictures_are(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
