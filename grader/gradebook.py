"""Grade a folder of submissions: one results.json each, and a CSV gradebook.

    python -m grader.gradebook submissions/ --out graded/ [--only numbers|curves] [--lab LAB ...]
    mpiexec -n N python -m mpi4py.futures -m grader.gradebook submissions/ --out graded/

Each entry of ``submissions/`` (a folder or a .zip, named after the student) is
graded as ``python -m grader --submission`` would; ``graded/<name>/results.json``
and ``graded/gradebook.csv`` (student, one column per lab graded, total) are
written. Under ``mpi4py.futures`` (the MPI that spinup_lite already ships; it
runs unchanged over a hostfile or under Slurm's ``srun``) rank 0 hands out one
submission at a time to the other N − 1 processes; alone, it grades them one
after another, with the same results.

- A submission that cannot be graded (a broken .zip, say) is recorded as
  failed, with the reason; it never stops the others. Student code that
  crashes or hangs is already contained by the grader's own workers.
- Re-running resumes: a submission with a results.json is skipped (its
  results.json is written last, in one rename, so a half-graded one never
  counts as done). ``--regrade`` grades everything again.
- A progress line on stderr gives done, failed and the ETA.
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
import os
import stat
import subprocess
import sys
import tempfile
import time
import traceback
import zipfile
from pathlib import Path

from . import limits
from .__main__ import add_sandbox_flags, configure_sandbox, submission_folder
from .autograder import UNSEALED, seal_secrets
from .grade import DEFAULT_LABS, LABS, grade, move_reports, write_reports
from .sandbox import ROOT, copy_tree, remove_tree

# A gradebook's limit for one submission: ten times what the slowest assignment takes, so
# that only a grading that would never end reaches it.
SUBMISSION_LIMIT_S = 3600


def grade_one(entry: str, out: str, labs: list[str], only: str | None, sandbox: dict) -> dict:
    """Grade one submission into ``out/<name>/``; ``{"name", "summary"}`` or ``{"name", "error"}``.

    Runs in whichever process the pool gives it, so it sets the sandbox itself. As root it
    grades sealed (:func:`grade_sealed`); otherwise here, and the report says it is unsealed.
    """
    name = Path(entry).stem
    try:
        configure_sandbox(argparse.Namespace(**sandbox))
        staging = Path(out) / f".{name}.partial"
        with tempfile.TemporaryDirectory() as tmp:
            folder = submission_folder(Path(entry), tmp)
            if os.geteuid() == 0:
                grade_sealed(folder, labs, only, Path(entry).parent, Path(out), staging)
            else:
                graded = grade(folder, labs, only=only)
                write_reports(graded, str(staging / "results.json"), f"Graded {UNSEALED}.")
        folder = Path(out) / name
        move_reports(staging / "results.json", folder / "results.json")
        staging.rmdir()
        return {"name": name, "summary": json.loads((folder / "results_summary.json").read_text())}
    except Exception as exc:  # noqa: BLE001 - one submission must never stop the others
        tail = traceback.format_exc(limit=2).strip().splitlines()[-1]
        return {"name": name, "error": f"{type(exc).__name__}: {exc} ({tail})"}


def closed_to_others(folder: Path) -> Path | None:
    """The first folder on the way to ``folder`` (itself included) that other users may not
    enter, or None."""
    folder = folder.resolve()
    for path in [*reversed(folder.parents), folder]:
        if not path.stat().st_mode & stat.S_IXOTH:
            return path
    return None


def hidden(submissions: Path, out: Path) -> list[str]:
    """What a student's process must not see while a class is graded on this machine: every
    folder of this repository but the interpreter's (its solutions, answers and history, the
    archives built from them), the other submissions and their reports."""
    interpreter = Path(sys.prefix).resolve()
    keep = {p for p in [interpreter, *interpreter.parents]}
    folders = [p for p in ROOT.iterdir() if p.is_dir() and not p.is_symlink() and p not in keep]
    return [str(p) for p in [*folders, submissions.resolve(), out.resolve()]]


@functools.cache
def sealed_source(labs: tuple[str, ...], only: str | None) -> Path:
    """The autograder, unpacked from the archive ``grader.package`` builds (no solutions, no
    self-test), in a folder of root's outside the repository: what sealed gradings run.
    Each process (an MPI rank) has its own; each grading holds a student user of its own
    (``autograder.student_account``), so that two side by side can neither read nor stop
    each other's processes."""
    from .package import build_autograder

    folder = Path(tempfile.mkdtemp(prefix="gradebook_source_"))  # root's alone, until sealed
    archive = folder / "autograder.zip"
    build_autograder(archive, labs, only, time_limit_s=SUBMISSION_LIMIT_S)
    with zipfile.ZipFile(archive) as z:
        z.extractall(folder / "source")
    archive.unlink()
    seal_secrets(folder / "source")
    folder.chmod(0o755)  # now the student's user may read the rest
    return folder / "source"


def grade_sealed(folder: Path, labs, only, submissions: Path, out: Path, staging: Path) -> None:
    """Grade the lab files in ``folder`` as Gradescope would: the autograder from
    :func:`sealed_source`, run as root on a copy, student code as an unprivileged user in
    namespaces where the repository's folders and the other submissions are empty
    (:func:`hidden`); its reports (``grade.report_files``) go to ``staging``."""
    if not limits.pid_namespaces():
        raise RuntimeError(
            "this machine gives the grader no namespaces (unshare), so it cannot hide this "
            "repository's solutions from the student's code: grade unsealed, as a normal "
            "user, or on a machine that has them"
        )
    source = sealed_source(tuple(labs), only)
    root = Path(tempfile.mkdtemp(prefix="gradebook_"))
    try:
        copy_tree(folder, root / "submission")
        env = dict(os.environ, PYTHONPATH=str(source))
        env[limits.HIDE_ENV] = ":".join(hidden(submissions, out))
        subprocess.run(
            [sys.executable, "-m", "grader.autograder", "--root", str(root)],
            cwd=source,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            check=True,
            timeout=SUBMISSION_LIMIT_S + 300,
        )
        move_reports(root / "results" / "results.json", staging / "results.json", keep=True)
    finally:
        remove_tree(root)


def pool():
    """An executor over the MPI processes when run under mpi4py.futures, else None."""
    from spinup_lite.mpi import num_procs

    if num_procs() > 1 or "mpi4py.futures" in sys.modules:
        from mpi4py.futures import MPIPoolExecutor

        return MPIPoolExecutor()
    return None


def progress(done: int, failed: int, total: int, start: float) -> str:
    elapsed = time.monotonic() - start
    eta = elapsed / done * (total - done) if done else float("nan")
    return f"graded {done}/{total} ({failed} failed), {elapsed:.0f} s so far, ETA {eta:.0f} s"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grader.gradebook", description=__doc__.splitlines()[0]
    )
    parser.add_argument("submissions", help="folder with one folder or .zip per student")
    parser.add_argument("--out", default="graded", help="where the reports go")
    parser.add_argument("--only", choices=["numbers", "curves"], help="run part of the checks")
    parser.add_argument(
        "--lab",
        choices=list(LABS),
        action="append",
        help=f"grade this lab (repeat for several; default: {', '.join(DEFAULT_LABS)})",
    )
    parser.add_argument("--regrade", action="store_true", help="grade graded ones again")
    add_sandbox_flags(parser)
    args = parser.parse_args(argv)
    try:
        configure_sandbox(args)  # here too, so that a bad flag stops before any grading
    except ValueError as exc:
        parser.error(str(exc))
    labs = list(dict.fromkeys(args.lab or DEFAULT_LABS))
    closed = os.geteuid() == 0 and closed_to_others(Path(sys.prefix))
    if closed:
        parser.error(
            f"grading sealed, as root, runs student code as an unprivileged user, who cannot "
            f"reach this interpreter ({sys.prefix}): {closed} is closed to other users. Open "
            "it (chmod o+x), or use a virtual environment that others can read"
        )
    sandbox = dict(
        workers=args.workers, worker_memory_mb=args.worker_memory_mb, as_user=args.as_user
    )
    entries = sorted(
        p for p in Path(args.submissions).iterdir() if p.is_dir() or p.suffix == ".zip"
    )
    if not entries:
        print(f"error: no submissions in {args.submissions}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [e for e in entries if args.regrade or not (out / e.stem / "results.json").is_file()]
    print(f"{len(entries) - len(todo)} already graded, {len(todo)} to grade", file=sys.stderr)
    failed: dict[str, str] = {}
    start = time.monotonic()
    jobs = [(str(e), str(out), labs, args.only, sandbox) for e in todo]
    executor = pool()
    results = executor.starmap(grade_one, jobs) if executor else (grade_one(*j) for j in jobs)
    for done, result in enumerate(results, start=1):
        if "error" in result:
            failed[result["name"]] = result["error"]
            print(f"{result['name']}: could not be graded: {result['error']}", file=sys.stderr)
        else:
            s = result["summary"]
            print(f"{result['name']}: {s['score']:g} / {s['max_score']:g}", flush=True)
        print(progress(done, len(failed), len(todo), start), file=sys.stderr, flush=True)
    if executor:
        executor.shutdown()
    write_gradebook(out, entries, labs, failed)
    print(f"Wrote {out / 'gradebook.csv'}")
    return 0


def write_gradebook(out: Path, entries, labs, failed: dict[str, str]) -> None:
    """gradebook.csv from every submission's results_summary.json (this run's and earlier)."""
    with open(out / "gradebook.csv", "w", newline="") as f:
        book = csv.writer(f)
        book.writerow(["student", *labs, "total", "note"])
        for entry in entries:
            report = out / entry.stem / "results_summary.json"
            if entry.stem in failed or not report.is_file():
                note = failed.get(entry.stem, "not graded")
                book.writerow([entry.stem, *[""] * len(labs), "", note])
                continue
            s = json.loads(report.read_text())
            scores = [s["labs"].get(lab, {}).get("score", 0) for lab in labs] + [s["score"]]
            book.writerow([entry.stem, *(f"{x:g}" for x in scores), ""])


if __name__ == "__main__":
    sys.exit(main())
