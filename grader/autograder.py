"""Gradescope's entry point: grade the submission, sealed from it, and write results.json.

    python -m grader.autograder [--root /autograder]

``run_autograder`` (built by ``python -m grader.package``) calls this, as root,
in Gradescope's container: the submission is in ROOT/submission, the results go
to ROOT/results/results.json, and this source tree is ROOT/source. Run as root,
it seals the grader from the student's code before grading:

- student code runs as an unprivileged user (``STUDENT``, created if missing,
  as Gradescope's best-practices page advises), from a copy of the submission
  that the user owns;
- the hidden expected values (``SECRETS``) become readable by root only, and
  the results folder writable by root only, so student code can neither read
  the answers nor forge or overwrite results.json;
- each worker runs in a pid namespace of its own where the container allows
  one (``grader.limits.pid_namespaces``): when the worker is stopped, the
  kernel ends every process it started, however it left the worker's session,
  and the CPU time of all of them counts towards its limits;
- once grading is done, every process the user still has is frozen, then
  killed (``kill_user_processes``), so a "late writer" left behind by student
  code never gets to run, in a container that allows no namespace too.

Not run as root (on a laptop, say), it grades as ``python -m grader`` does.
The labs and parts it grades are in ``autograder.json`` beside this tree.
"""

from __future__ import annotations

import argparse
import json
import os
import pwd
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

from . import limits
from .grade import DEFAULT_LABS, grade, write_reports
from .limits import processes, running
from .notebook import NOTEBOOKS
from .sandbox import SANDBOX

SOURCE = Path(__file__).resolve().parents[1]
STUDENT = "spinup-student"
# Readable by root only while student code runs: what would give the answers away.
SECRETS = (
    "grader/data/expected.json",
    "grader/data/mistakes.json",
    *(f"grader/data/{lab}.json" for lab in NOTEBOOKS),
)
CONFIG = SOURCE / "autograder.json"


def ensure_user(name: str = STUDENT) -> pwd.struct_passwd:
    """The unprivileged account student code runs as, created if it does not exist yet."""
    try:
        return pwd.getpwnam(name)
    except KeyError:
        subprocess.run(
            ["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", name],
            check=True,
        )
        return pwd.getpwnam(name)


def seal(source: Path, results: Path) -> None:
    """Secrets readable by root only; the results folder root's alone; the rest readable."""
    for folder, dirs, files in os.walk(source):
        dirs[:] = [d for d in dirs if d != ".venv"]  # the interpreter's own: left as it is
        Path(folder).chmod(0o755)
        for name in files:
            path = Path(folder) / name
            if not path.is_symlink():
                path.chmod(path.stat().st_mode | 0o444)
    for secret in SECRETS:
        path = source / secret
        if path.exists():
            os.chown(path, 0, 0)
            path.chmod(0o600)
    results.mkdir(parents=True, exist_ok=True)
    os.chown(results, 0, 0)
    results.chmod(0o755)  # what Gradescope's harness put there stays: only root writes here


def give_to(folder: Path, account: pwd.struct_passwd) -> None:
    for path in [folder, *folder.rglob("*")]:
        os.chown(path, account.pw_uid, account.pw_gid, follow_symlinks=False)


def user_processes(uid: int) -> set[int]:
    """The pids of every live process that ``uid`` owns (a zombie, dead and waiting for its
    parent to reap it, runs nothing)."""
    return {pid for pid, owner, fields in processes() if owner == uid and running(pid, fields[0])}


def _signal_all(pids, sig) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except OSError:
            continue


def kill_user_processes(uid: int, rounds: int = 100) -> int:
    """Kill every process of ``uid``, and make sure none is left; how many there were.

    Killing them one by one can be outrun: a watcher that forks as soon as a sibling dies
    replaces it. So first freeze them: SIGSTOP every process of the user, again and again,
    until a pass finds none that was not stopped already (a stopped process cannot fork);
    then SIGKILL them all at once, and check that the user has no process left. Raises
    RuntimeError if one survives ``rounds`` tries.
    """
    seen: set[int] = set()
    for _ in range(rounds):
        frozen: set[int] = set()
        while True:
            found = user_processes(uid) - frozen
            if not found:
                break
            _signal_all(found, signal.SIGSTOP)
            frozen |= found
        seen |= frozen
        _signal_all(frozen, signal.SIGKILL)
        for _ in range(50):  # SIGKILL is not instant: give the kernel a moment to reap
            if not user_processes(uid):
                return len(seen)
            time.sleep(0.01)
    raise RuntimeError(f"processes of uid {uid} survived being killed: {user_processes(uid)}")


def check_imports_are_sealed(uid: int) -> None:
    """Raise if the student's user could change any file the grader's own process may still
    import (anything under a folder on ``sys.path``): student code must never run as root.
    ``find`` walks the tens of thousands of files of torch and its friends in well under a
    second, where a Python walk takes several."""
    tops = sorted({str(Path(e or ".").resolve()) for e in sys.path if Path(e or ".").is_dir()})
    found = subprocess.run(
        ["find", *tops, "!", "-type", "l", "(", "-uid", str(uid), "-o", "-perm", "-0002", ")",
         "-print", "-quit"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    if found:
        raise RuntimeError(f"{found} can be changed by the student's user")


def lab_folder(submission: Path, labs) -> Path:
    """The folder holding the lab files (students upload a folder of them, or one above)."""
    for lab in labs:
        found = sorted(p for p in submission.rglob(f"{lab}.py") if "__MACOSX" not in p.parts)
        if found:
            return found[0].parent
    return submission


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m grader.autograder")
    parser.add_argument("--root", default="/autograder", help="Gradescope's folder")
    args = parser.parse_args(argv)
    root = Path(args.root)
    if not (root / "submission").is_dir():
        print(
            f"error: no {root / 'submission'}: this runs in Gradescope's container (or a test's "
            "copy of it); to grade a folder here, run python -m grader --submission FOLDER",
            file=sys.stderr,
        )
        return 2
    results = root / "results"
    try:
        return grade_submission(root, results)
    except BaseException as exc:  # noqa: BLE001 - whatever breaks, the student gets a report
        if isinstance(exc, KeyboardInterrupt):
            raise
        # The instructor reads the traceback in the autograder's output; the student gets a
        # valid results.json that says the grading failed, not an empty page.
        traceback.print_exc()
        results.mkdir(parents=True, exist_ok=True)
        failed = {
            "score": 0.0,
            "output": "The autograder failed on this submission: tell your instructor "
            f"({type(exc).__name__}).",
            "tests": [],
        }
        (results / "results.json").write_text(json.dumps(failed, indent=2) + "\n")
        print(f"Wrote {results / 'results.json'} (grading failed)")
        return 0


def grade_submission(root: Path, results: Path) -> int:
    """Grade ROOT/submission into ``results``/results.json; sealed when run as root."""
    config = json.loads(CONFIG.read_text()) if CONFIG.is_file() else {}
    labs = config.get("labs", list(DEFAULT_LABS))
    sealed = os.geteuid() == 0
    with tempfile.TemporaryDirectory(prefix="autograder_") as tmp:
        submission = Path(tmp) / "submission"
        # Links stay links: following one, as root, could copy the answers into the submission.
        shutil.copytree(root / "submission", submission, symlinks=True)
        if sealed:
            account = ensure_user(config.get("user", STUDENT))
            seal(SOURCE, results)
            home = Path(tmp) / "home"
            home.mkdir()
            give_to(Path(tmp), account)
            check_imports_are_sealed(account.pw_uid)
            SANDBOX.user, SANDBOX.home = account.pw_name, str(home)
            print(
                "Student code runs as "
                + account.pw_name
                + (
                    ", each worker in a pid namespace of its own."
                    if limits.pid_namespaces()
                    else "; this machine allows no pid namespace, so the user's processes are "
                    "frozen and killed when grading ends."
                ),
                flush=True,
            )
        else:
            results.mkdir(parents=True, exist_ok=True)
        try:
            graded = grade(
                lab_folder(submission, labs),
                labs,
                config.get("only"),
                say=lambda line: print(line, flush=True),
            )
        finally:
            if sealed:
                kill_user_processes(account.pw_uid)
    write_reports(graded, str(results / "results.json"))
    print(f"Wrote {results / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
