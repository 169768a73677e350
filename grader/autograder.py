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
- once grading is done, every process the user still has is killed, so a
  "late writer" left behind by student code never gets to run.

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
from pathlib import Path

from .grade import DEFAULT_LABS, grade, write_reports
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
    results.chmod(0o755)
    for old in results.iterdir():  # nothing written there before grading counts
        if old.is_file():
            old.unlink()


def give_to(folder: Path, account: pwd.struct_passwd) -> None:
    for path in [folder, *folder.rglob("*")]:
        os.chown(path, account.pw_uid, account.pw_gid, follow_symlinks=False)


def kill_user_processes(uid: int) -> int:
    """SIGKILL every process owned by ``uid``; how many there were."""
    killed = 0
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if entry.stat().st_uid == uid:
                os.kill(int(entry.name), signal.SIGKILL)
                killed += 1
        except (OSError, ProcessLookupError):
            continue
    return killed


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
    config = json.loads(CONFIG.read_text()) if CONFIG.is_file() else {}
    labs = config.get("labs", list(DEFAULT_LABS))
    sealed = os.geteuid() == 0
    with tempfile.TemporaryDirectory(prefix="autograder_") as tmp:
        submission = Path(tmp) / "submission"
        shutil.copytree(root / "submission", submission)
        if sealed:
            account = ensure_user(config.get("user", STUDENT))
            seal(SOURCE, results)
            home = Path(tmp) / "home"
            home.mkdir()
            give_to(Path(tmp), account)
            SANDBOX.user, SANDBOX.home = account.pw_name, str(home)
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
