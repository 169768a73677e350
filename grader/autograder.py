"""Gradescope's entry point: grade the submission, sealed from it, and write results.json.

    python -m grader.autograder [--root /autograder]

``run_autograder`` (built by ``python -m grader.package``) calls this, as root,
in Gradescope's container: the submission is in ROOT/submission, the results go
to ROOT/results/results.json, and this source tree is ROOT/source. Run as root,
it seals the grader from the student's code before grading:

- student code runs as an unprivileged user (``STUDENT``, created if missing,
  as Gradescope's best-practices page advises), from a copy of the submission
  that the user owns; the grading holds that user for itself
  (``student_account``), so that gradings side by side on one machine never
  share one;
- the hidden expected values (``SECRETS``) become readable by root only, and
  the results folder writable by root only, so student code can neither read
  the answers nor forge or overwrite results.json;
- each worker runs in a pid namespace of its own where the container allows
  one (``grader.limits.pid_namespaces``): when the worker is stopped, the
  kernel ends every process it started, however it left the worker's session,
  and the CPU time of all of them counts towards its limits;
- once grading is done, every process the user still has is killed, all at
  once (``kill_user_processes``), so a "late writer" left behind by student
  code never gets to run, in a container that allows no namespace too.

Not run as root (on a laptop, say), it grades as ``python -m grader`` does.
The labs and parts it grades are in ``autograder.json`` beside this tree.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import itertools
import json
import os
import pwd
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

from . import limits
from .grade import DEFAULT_LABS, NOT_YET, grade, write_reports
from .limits import processes, running
from .notebook import NOTEBOOKS
from .sandbox import SANDBOX, copy_tree, remove_tree

SOURCE = Path(__file__).resolve().parents[1]
STUDENT = "spinup-student"
# Readable by root only while student code runs: what would give the answers away.
SECRETS = (
    "grader/data/expected.json",
    "grader/data/mistakes.json",
    *(f"grader/data/{lab}.json" for lab in NOTEBOOKS),
)
CONFIG = SOURCE / "autograder.json"
GRADESCOPE_TIMEOUT_S = 600  # Gradescope's default "Autograder timeout"
# The share of it the grading may use (540 s of 600): the rest is for the container's start
# and the report.
DEADLINE_SHARE = 0.9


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


# Root's alone, so that no student process can take, hold or forge a grading's claim on a user.
ACCOUNT_LOCKS = Path("/run/spinup_lite_grader")


@contextlib.contextmanager
def student_account(preferred: str = STUDENT):
    """The unprivileged account that this grading's student code runs as, held until the
    ``with`` ends: ``preferred``, or, while another grading on this machine holds it, the
    first free one of ``preferred-2``, ``preferred-3``, ... (each created if missing).

    A grading ends by killing every process of its account (:func:`kill_user_processes`),
    so two gradings side by side (an instructor's two terminals, the gradebook's MPI ranks
    on one node) must never share one: the second would kill the first's workers. The
    claim is an ``flock`` on a file in :data:`ACCOUNT_LOCKS`, which the kernel drops when
    the grader ends, however it ends, and which its workers do not inherit.
    """
    ACCOUNT_LOCKS.mkdir(mode=0o700, exist_ok=True)
    for n in itertools.count(1):
        name = preferred if n == 1 else f"{preferred}-{n}"
        fd = os.open(ACCOUNT_LOCKS / f"{name}.lock", os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # another grading's
            os.close(fd)
            continue
        try:
            yield ensure_user(name)
        finally:
            os.close(fd)
        return


def seal(source: Path, results: Path) -> None:
    """Secrets readable by root only; the results folder root's alone; the rest readable."""
    for folder, dirs, files in os.walk(source):
        dirs[:] = [d for d in dirs if d != ".venv"]  # the interpreter's own: left as it is
        Path(folder).chmod(0o755)
        for name in files:
            path = Path(folder) / name
            if not path.is_symlink():
                path.chmod(path.stat().st_mode | 0o444)
    seal_secrets(source)
    results.mkdir(parents=True, exist_ok=True)
    os.chown(results, 0, 0)
    results.chmod(0o755)  # what Gradescope's harness put there stays: only root writes here


def seal_secrets(source: Path) -> None:
    """The ``SECRETS`` under ``source`` root's, and readable by root only."""
    for secret in SECRETS:
        path = source / secret
        if path.exists():
            os.chown(path, 0, 0)
            path.chmod(0o600)


def give_to(folder: Path, account: pwd.struct_passwd) -> None:
    """Make ``folder`` and all in it ``account``'s (links themselves, never what they point
    to; ``chown -R`` walks a tree of any depth)."""
    subprocess.run(
        ["chown", "-R", "-h", f"{account.pw_uid}:{account.pw_gid}", "--", str(folder)],
        check=True,
    )


def user_processes(uid: int) -> set[int]:
    """The pids of every live process that ``uid`` owns (a zombie, dead and waiting for its
    parent to reap it, runs nothing)."""
    return {pid for pid, owner, fields in processes() if owner == uid and running(pid, fields[0])}


def _kill_all_at_once(uid: int) -> None:
    """SIGKILL every process of ``uid`` at once: ``kill(-1, SIGKILL)`` from a child of ours that
    has become ``uid``, which signals every process that uid may signal but the child itself.

    The kernel walks its process list for it under the lock that fork takes to add a child,
    and a fork with a SIGKILL pending fails: a process that forks meanwhile is on the list
    already, or its child is never born. Signals sent pid by pid from a walk of /proc never
    catch the newest child of a watcher that forks again before the walk ends. A child killed
    before it could signal (student code may signal what runs as its user) is retried by the
    caller; one that cannot become ``uid`` raises, and never signals anything."""
    if uid == 0:
        raise ValueError("kill(-1) as root would kill every process of the machine")
    child = os.fork()
    if child == 0:  # only syscalls here, then _exit, whatever happens
        code = 1
        try:
            os.setresuid(uid, uid, uid)
            if os.getresuid() == (uid, uid, uid):
                code = 0
                os.kill(-1, signal.SIGKILL)
        except ProcessLookupError:  # no process it may signal
            pass
        except BaseException:
            code = 1
        os._exit(code)
    # Once it is the uid, student code may stop it (SIGSTOP): never wait on it for long.
    for _ in range(200):
        done, status = os.waitpid(child, os.WNOHANG)
        if done:
            break
        time.sleep(0.005)
    else:
        os.kill(child, signal.SIGKILL)
        _, status = os.waitpid(child, 0)
    if os.WIFEXITED(status) and os.WEXITSTATUS(status) != 0:
        raise RuntimeError(f"could not become uid {uid} to kill its processes")


def kill_user_processes(uid: int, timeout_s: float = 60.0) -> int:
    """Kill every process of ``uid``, and make sure none is left; how many there were.

    Killing them one by one can be outrun: a watcher that forks as soon as a sibling dies
    replaces it, and so is stopping them one by one with SIGSTOP (a process that is forking
    when its SIGSTOP comes has a child that runs on). So they are all killed at once
    (:func:`_kill_all_at_once`), again until a walk of /proc finds none still running, which
    is at once unless the kernel is still tearing one down. Raises RuntimeError if one still
    runs after ``timeout_s`` (one the kernel cannot kill: a wait on a dead network file system).
    """
    seen = user_processes(uid)
    deadline = time.monotonic() + timeout_s
    while True:
        _kill_all_at_once(uid)
        alive = user_processes(uid)
        if not alive:
            return len(seen)
        seen |= alive
        if time.monotonic() > deadline:
            raise RuntimeError(f"processes of uid {uid} survived being killed: {sorted(alive)}")
        time.sleep(0.01)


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


LAB_FOLDER_DEPTH = 8  # how deep in the upload the lab files are looked for


def lab_folder(submission: Path, labs) -> Path:
    """The folder holding the lab files (students upload a folder of them, or one above,
    at most ``LAB_FOLDER_DEPTH`` folders down): the shallowest folder holding the first of
    ``labs`` found. It never follows a link, and a tree thousands deep costs no more than
    its first levels."""
    level = [submission]
    for _ in range(LAB_FOLDER_DEPTH + 1):
        for lab in labs:
            found = sorted(
                d for d in level if os.path.isfile(d / f"{lab}.py") and not os.path.islink(d)
            )
            if found:
                return found[0]
        below = []
        for d in level:
            with contextlib.suppress(OSError):
                below += [
                    Path(e.path)
                    for e in os.scandir(d)
                    if e.is_dir(follow_symlinks=False) and e.name != "__MACOSX"
                ]
        level = below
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


UNSEALED = "unsealed: the student's code can read this machine's files"


def how_sealed(sealed: bool) -> str:
    """One line on how student code ran, for the log and above the checks in results.json."""
    if not sealed:
        return f"Graded {UNSEALED} (the autograder was not run as root)."
    if SANDBOX.hide and not limits.pid_namespaces():
        return f"Graded {UNSEALED}: the folders to hide need namespaces, which it has not."
    processes = (
        "each worker in a pid namespace of its own"
        if limits.pid_namespaces()
        else "in no pid namespace (this machine allows none): the user's processes are "
        "killed when grading ends"
    )
    memory = (
        "each worker's memory limited by a cgroup of its own"
        if limits.memory_cgroups()
        else "each process's memory capped (no memory cgroup could be made here)"
    )
    return f"Student code ran as {SANDBOX.user}, sealed from the grader: {processes}; {memory}."


def deadline_s(config: dict) -> float:
    """How long the grading may take, from the autograder's start: a margin below
    Gradescope's limit (``time_limit_s`` in autograder.json: its "Autograder timeout"),
    left for writing the report and for the container's own start."""
    limit = float(config.get("time_limit_s", GRADESCOPE_TIMEOUT_S))
    return DEADLINE_SHARE * limit


def grade_submission(root: Path, results: Path) -> int:
    """Grade ROOT/submission into ``results``/results.json; sealed when run as root."""
    started = time.monotonic()
    config = json.loads(CONFIG.read_text()) if CONFIG.is_file() else {}
    labs = config.get("labs", list(DEFAULT_LABS))
    deadline = started + deadline_s(config)
    sealed = os.geteuid() == 0
    tmp = tempfile.mkdtemp(prefix="autograder_")
    out = str(results / "results.json")
    # The student's account is this grading's until its processes and files are gone.
    with contextlib.ExitStack() as held:
        try:
            submission = Path(tmp) / "submission"
            copy_tree(root / "submission", submission)
            if sealed:
                account = held.enter_context(student_account(config.get("user", STUDENT)))
                seal(SOURCE, results)
                home = Path(tmp) / "home"
                home.mkdir()
                give_to(Path(tmp), account)
                check_imports_are_sealed(account.pw_uid)
                SANDBOX.user, SANDBOX.home = account.pw_name, str(home)
                # What the gradebook asks to hide when it runs this from a repository.
                SANDBOX.hide = tuple(filter(None, os.environ.get(limits.HIDE_ENV, "").split(":")))
            else:
                results.mkdir(parents=True, exist_ok=True)
            note = how_sealed(sealed)
            print(note, flush=True)
            parts: list = []  # the last report written, after each part

            def on_part(part) -> None:
                parts[:] = [part]
                write_reports(part, out, note)
                # Where the time goes, part by part, in the log an instructor reads.
                done = sum(g.result.message != NOT_YET for g in part)
                print(
                    f"results.json written at {time.monotonic() - started:.0f} s: "
                    f"{done} of {len(part)} checks graded",
                    flush=True,
                )

            try:
                graded = grade(
                    lab_folder(submission, labs),
                    labs,
                    config.get("only"),
                    say=lambda line: print(line, flush=True),
                    deadline=deadline,
                    on_part=on_part,
                )
            except Exception as exc:
                if not parts:
                    raise
                traceback.print_exc()  # for the instructor; the student keeps the parts graded
                graded = parts[0]
                note += (
                    f" The grading stopped early ({type(exc).__name__}): the checks marked not "
                    "graded were not run; tell your instructor."
                )
            finally:
                if sealed:
                    kill_user_processes(account.pw_uid)
            write_reports(graded, out, note)
            print(f"Wrote {out} ({time.monotonic() - started:.0f} s)")
        finally:  # after the report: what student code left in tmp cannot stop it
            remove_tree(tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
