"""Running student code in worker processes, with a deadline for every task.

A worker that crashes, exits, hangs, floods its output or runs out of memory
is killed; the task it was on fails with the reason, and a fresh worker carries
on with the rest. A function that hung is never called again: every later task
that calls it fails at once with the reason, so a hang costs one deadline, not
one per task. Several labs' workers run side by side (:func:`run_many`).

The worker reports on its results file, one JSON line at a time:

    {"ready": true}                       torch is imported: the start-up allowance ends
    {"imported": true}                    the student's file is imported
    {"task": id}                          it starts a task
    {"enter": fn} / {"leave": fn}         a lab function (loss_pi_fn, ...) is called / returns
    {"id": id, "outputs" or "error": ...} a task's raw outputs
    {"import_error": message}             the student's file did not import

Every process started here runs under :mod:`grader.limits`: it dies with the
grader, however the grader ends, and its memory is capped.
"""

from __future__ import annotations

import contextlib
import json
import os
import pwd
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from . import limits
from .forms import clean_text

ROOT = Path(__file__).resolve().parents[1]
STARTUP_S = 120.0  # importing torch at half a CPU; it ends when the worker says it is ready
# One task's limit, in CPU seconds (a loaded machine slows a task without failing it): the
# reference takes well under one on any of them. A task whose CPU time stops growing for
# STALL_S seconds of wall time is waiting (a sleep, input) and is stopped too.
TASK_S = 10.0
STALL_S = 30.0
MAX_OUTPUT_BYTES = 20_000_000
# What a worker may write to its results file: the reference's records of the largest lab
# are under 1 MB.
MAX_RESULTS_BYTES = 8_000_000
OUT_OF_TIME = "not run: the grading time ran out"
MAX_STACK = 32  # lab functions inside one another that the grader follows
MPI_ENV_PREFIXES = ("PMI_", "PMIX_", "OMPI_", "MPI_LOCAL", "HYDRA_", "HYDI_")


@dataclass
class Sandbox:
    """How student code is run: how many training runs at once, the memory cap of one
    worker, and as whom. None sizes the first two from the CPUs and memory this
    process has (:mod:`grader.limits`).

    ``user`` is the name of an unprivileged account (the autograder's, when the
    grader runs as root); None runs workers as the grader's own user.
    """

    workers: int | None = None
    memory_mb: int | None = None
    user: str | None = None
    home: str | None = None  # a folder the user may write to, as its HOME
    # Folders the workers must never see (the repository's solutions and answers, the other
    # submissions, when a gradebook grades as root): each worker gets a mount namespace in
    # which they are empty (``limits.contained``). Only where workers are contained.
    hide: tuple[str, ...] = ()

    def pool(self) -> int:
        return limits.pool_size(self.workers)

    def cap(self, concurrent: int) -> int:
        return self.memory_mb or limits.worker_memory_mb(concurrent)


SANDBOX = Sandbox()  # set once by the command line (python -m grader --worker-memory-mb ...)


def spawn(module: str, args, log_file, concurrent: int = 1) -> subprocess.Popen:
    """Start ``python -m module *args`` from the repo root, its output going to ``log_file``.

    It gets a session of its own, so that :func:`stop` reaches everything it
    starts (a notebook kernel, say), one thread, as training does, the
    parent-death signal and a memory cap (its share when ``concurrent`` run at
    once), and, where :data:`SANDBOX` names one, the unprivileged user.
    """
    memory_mb = SANDBOX.cap(concurrent)
    env = dict(
        os.environ,
        PYTHONPATH=str(ROOT),
        OMP_NUM_THREADS="1",
        MPLBACKEND="Agg",
        **{limits.MEMORY_ENV: str(memory_mb)},
    )
    env.pop("SPINUP_LITE_IN_MPI", None)
    env.pop(limits.HIDE_ENV, None)  # the gradebook's word to the autograder, not the workers'
    # A grader that is itself an MPI process (the gradebook under mpi4py.futures) must not
    # make its workers think they are ranks of its job.
    for name in [n for n in env if n.startswith(MPI_ENV_PREFIXES)]:
        del env[name]
    command, user, contained = [sys.executable, "-m", module, *map(str, args)], {}, False
    cgroup = None
    if SANDBOX.user:
        account = pwd.getpwnam(SANDBOX.user)
        home = SANDBOX.home or account.pw_dir
        env.update(HOME=home, USER=SANDBOX.user, LOGNAME=SANDBOX.user, MPLCONFIGDIR=home)
        contained = limits.pid_namespaces()
        if contained:  # root starts the namespace, which then runs as the student
            hide = [d for d in SANDBOX.hide if os.path.isdir(d)]
            command = limits.contained(command, account.pw_uid, account.pw_gid, hide)
            cgroup = limits.Cgroup.make(memory_mb)
        else:
            user = dict(user=account.pw_uid, group=account.pw_gid, extra_groups=[])
    with open(log_file, "wb") as log:
        proc = subprocess.Popen(
            command,
            cwd=str(ROOT),
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            start_new_session=True,
            preexec_fn=limits.child_setup(  # noqa: PLW1509 - started from the main thread
                os.getpid(),
                memory_mb,
                limits.STUDENT_PROCESSES if SANDBOX.user else None,
                cgroup,
            ),
            **user,
        )
    # The worker's pid namespace (None: it has none), so that its CPU time and its end count
    # every process in it, and not only those that stayed in its session.
    proc.namespace, proc.cgroup = None, cgroup
    if contained:
        try:
            proc.namespace = limits.namespace_of(proc.pid)
        except limits.UntrackedWorkerError:
            stop(proc)
            raise
    return proc


# Files and student code. Where workers run as another user (the sealed autograder runs the
# grader as root), nothing the grader opens, creates, truncates or chowns may sit where
# student code can put a link: each part of the grading has a fresh folder of the grader's
# (its name unpredictable; the workers may read it, not write to it), where the grader keeps
# what it writes (task lists, logs, the files it hands a worker to append to), and inside it
# ``out``, the workers' own, where they write their results. The grader reads ``out`` only
# through read_worker_file: a regular file, of the workers' user, never through a link.


def _workers_account():
    return pwd.getpwnam(SANDBOX.user) if SANDBOX.user else None


@contextlib.contextmanager
def workspace(prefix: str):
    """``(folder, out)`` for one part of the grading, removed afterwards: ``folder`` the
    grader's, readable by the workers; ``out`` inside it, theirs."""
    folder = Path(tempfile.mkdtemp(prefix=prefix))
    try:
        folder.chmod(0o755)
        out = folder / "out"
        out.mkdir(mode=0o700)
        account = _workers_account()
        if account:  # made by us a moment ago, in a folder only we can write: no link there
            os.chown(out, account.pw_uid, account.pw_gid, follow_symlinks=False)
        yield folder, out
    finally:
        remove_tree(folder)


def remove_tree(folder) -> None:
    """Remove ``folder`` and all in it, whatever student code left there (a chain of folders
    thousands deep, which ``shutil.rmtree`` recurses into until Python's stack gives out,
    files it cannot delete); never raises: a folder left behind costs nothing."""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        subprocess.run(
            ["rm", "-rf", "--one-file-system", "--", str(folder)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=60,
            check=False,
        )


def copy_tree(source, destination) -> None:
    """Copy the folder ``source`` to ``destination`` (new), links as links: following one,
    as root, could copy what it points at (the answers) into a student's folder. ``cp``
    copies a tree of any depth, where ``shutil.copytree`` recurses until Python's stack
    ends."""
    subprocess.run(["cp", "-R", "-P", "--", str(source), str(destination)], check=True)


def file_for_workers(path: Path) -> None:
    """Create ``path`` (in the grader's folder, new) for a worker to append to."""
    fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY | os.O_NOFOLLOW, 0o600)
    try:
        account = _workers_account()
        if account:
            os.fchown(fd, account.pw_uid, account.pw_gid)
    finally:
        os.close(fd)


class NotAWorkerFileError(OSError):
    """A path in ``out`` that is not a regular file the workers wrote (a link, a pipe)."""


def read_worker_file(path, limit: int | None = None) -> bytes:
    """The bytes of ``path``, a file a worker wrote in ``out`` (at most ``limit`` + 1 of them):
    never through a link, never a pipe or a device, never a file of another user (a hard
    link to one of ours)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as exc:
        raise NotAWorkerFileError(f"{Path(path).name}: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        account = _workers_account()
        if not stat.S_ISREG(info.st_mode) or (account and info.st_uid != account.pw_uid):
            raise NotAWorkerFileError(f"{Path(path).name} is not a file the worker wrote")
        return f.read() if limit is None else f.read(limit + 1)


def stop(proc: subprocess.Popen) -> None:
    """Kill ``proc`` and everything it started, if it is still running; then reap it. In a
    pid namespace, check that nothing of it is left, wherever it went (a session of its own)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:  # it ended between poll and kill
            pass
    proc.wait()
    if getattr(proc, "namespace", None):
        # What survives is reported, not raised: it is the machine's fault, not this lab's,
        # and the autograder's last sweep (kill_user_processes) tries again.
        left = limits.empty_namespace(proc.namespace)
        if left:
            print(f"warning: processes {left} of a stopped worker are still alive", file=sys.stderr)
    if getattr(proc, "cgroup", None) is not None:
        proc.cgroup.remove()


def log_tail(log_file, n: int = 300) -> str:
    """The last ``n`` bytes a process printed, as text (a log the size of a disk, or a hole
    that claims to be, costs one seek)."""
    try:
        with open(log_file, "rb") as f:
            f.seek(max(0, os.fstat(f.fileno()).st_size - n))
            tail = f.read(n)
    except OSError:
        return ""
    return clean_text(tail.decode(errors="replace").strip())


def run_tasks(lab: str, path: str, tasks: list[dict], timeout_s: float = TASK_S) -> dict:
    """``{task id: {"outputs": ...} or {"error": ...}}`` for every task, whatever happens."""
    return run_many([(lab, path, tasks)], timeout_s)[0]


def run_many(
    jobs: list[tuple[str, str, list[dict]]],
    timeout_s: float = TASK_S,
    hung: dict | None = None,
    deadline: float | None = None,
) -> list[dict]:
    """:func:`run_tasks` for several ``(lab, path, tasks)``, as many side by side as the pool
    allows (one on one CPU, so that memory stays one worker's), one worker each at a time.
    ``hung``, if given, receives ``{lab: {function: why}}`` for the functions that hung. At
    ``deadline`` (``time.monotonic()``), every worker is stopped, and each task not done
    fails as ``OUT_OF_TIME``.

    The workers are polled from this (the main) thread, as the parent-death
    signal needs.
    """
    width = min(len(jobs), SANDBOX.pool()) or 1
    with workspace("grader_") as (folder, _):
        runs: list[_LabRun] = []
        try:
            while len(runs) < len(jobs) or not all(run.done for run in runs):
                if deadline is not None and time.monotonic() > deadline:
                    break
                while len(runs) < len(jobs) and sum(not r.done for r in runs) < width:
                    lab, path, tasks = jobs[len(runs)]
                    runs.append(_LabRun(lab, path, tasks, timeout_s, folder, width))
                for run in runs:
                    run.poll()
                time.sleep(0.02)
        finally:  # Ctrl-C, or any error here: no worker outlives this call
            for run in runs:
                run.stop()
    if hung is not None:
        hung.update({run.lab: run.hung for run in runs if run.hung})
    results = [run.results for run in runs] + [{} for _ in jobs[len(runs) :]]
    for (_, _, tasks), got in zip(jobs, results):
        for task in tasks:
            got.setdefault(task["id"], {"error": OUT_OF_TIME})
    return results


def how_to_call(lab: str) -> dict:
    """What the worker needs to know of ``lab`` beyond its tasks (it imports no grading module)."""
    from spinup_lite.algos import get_lab

    from .labs import grading

    return dict(
        functions=list(get_lab(lab).functions),
        loss_pi_args=list(grading(lab).LOSS_PI_ARGS),
        loss_v_args=list(getattr(grading(lab), "LOSS_V_ARGS", ("data", "ac"))),
        info_keys=list(grading(lab).INFO_KEYS),
    )


class _LabRun:
    """One lab's tasks, in as many workers as it takes."""

    def __init__(self, lab, path, tasks, timeout_s, parent: Path, concurrent: int):
        self.lab, self.path, self.timeout_s = lab, path, timeout_s
        self.concurrent = concurrent
        # In the grader's folder: no worker can have made it, or put anything in it.
        self.folder = Path(tempfile.mkdtemp(prefix=f"{lab}_", dir=parent))
        self.folder.chmod(0o755)
        self.remaining = list(tasks)
        self.asked = {task["id"] for task in tasks}
        self.call = how_to_call(lab)
        self.results: dict[str, dict] = {}
        self.hung: dict[str, str] = {}  # function -> why it is not called again
        self.attempt = 0
        self.proc = None
        self.done = not tasks
        if tasks:
            self._start()

    def _start(self) -> None:
        self.attempt += 1
        base = self.folder / str(self.attempt)
        self.tasks_file = base.with_suffix(".tasks.json")
        self.results_file = base.with_suffix(".results.jsonl")
        self.log_file = base.with_suffix(".log")
        self.tasks_file.write_text(
            json.dumps({"tasks": self.remaining, "hung": self.hung, "call": self.call})
        )
        file_for_workers(self.results_file)  # the worker appends to it
        self.proc = spawn(
            "grader.worker",
            [self.lab, self.path, self.tasks_file, self.results_file],
            self.log_file,
            self.concurrent,
        )
        self.reader = open(self.results_file, "rb")  # noqa: SIM115 - read as the worker writes
        self.partial, self.read_bytes = b"", 0
        self.ready = self.imported = False
        self.current: str | None = None  # the task the worker is on
        self.stack: list[str] = []  # the lab functions it is inside, innermost last
        self.deadline = time.monotonic() + STARTUP_S  # until it is ready: not the student's
        # the student's time, from then
        self.clock = limits.CpuClock(self.proc.pid, STALL_S, self.proc.namespace, self.proc.cgroup)
        self.stopped: str | None = None  # why the clock stopped it: "cpu", "stalled", "wall"

    def stop(self) -> None:
        if self.proc is not None:
            stop(self.proc)
            self.reader.close()
            self.proc = None

    def poll(self) -> None:
        if self.done or self._drain():
            return
        if self.proc.poll() is not None:
            self._records_then_fail(self._exit_reason)
        elif self._over_time():
            self._records_then_fail(self._hang_reason)
        elif os.path.getsize(self.log_file) > MAX_OUTPUT_BYTES:
            self._records_then_fail(
                lambda: f"printed more than {MAX_OUTPUT_BYTES // 1_000_000} MB and was stopped"
            )
        elif self.read_bytes > MAX_RESULTS_BYTES:
            self._records_then_fail(
                lambda: (
                    f"wrote more than {MAX_RESULTS_BYTES // 1_000_000} MB to the grader's "
                    "results file and was stopped"
                )
            )

    def _drain(self) -> bool:
        """Take every record the worker has written since; True when this run is over."""
        return any(self._take(record) for record in self._new_records())

    def _new_records(self) -> list[dict]:
        # Never more than the limit: the file is the worker's, and its size is whatever
        # student code made it (a 3 GiB hole, say). Past the limit, poll stops the worker.
        budget = MAX_RESULTS_BYTES + 1 - self.read_bytes
        chunk = self.reader.read(budget) if budget > 0 else b""
        self.read_bytes += len(chunk)
        *lines, self.partial = (self.partial + chunk).split(b"\n")  # the last may be half
        records = []
        for line in lines:
            try:
                records.append(json.loads(line))
            except (ValueError, RecursionError):
                continue  # not the worker's: student code wrote to the file
        return records

    def _take(self, record) -> bool:
        """Take one record; True when this run is over.

        Student code can write to this file too, so a record is taken only when its fields
        have the protocol's types: "ready" and "imported" count once each, in their order (so
        that repeating them cannot restart the clock); a task's result counts for a task that
        was asked and not yet answered, and a second one for the same task fails it.
        """
        if not isinstance(record, dict):
            return False
        text = {k: v for k, v in record.items() if isinstance(v, str)}
        if record.get("ready") is True:
            if not self.ready:
                self.ready = True
                self.clock.restart()  # for the student's import
        elif record.get("imported") is True:
            if self.ready and not self.imported:
                self.imported = True
                self.clock.restart()  # for the first task
        elif "import_error" in text:
            for task in self.remaining:
                self.results[task["id"]] = {
                    "error": f"your file failed to import: {clean_text(text['import_error'])}"
                }
            return self._finish()
        elif "task" in text:
            if text["task"] in {t["id"] for t in self.remaining}:
                self.current, self.stack = text["task"], []
        elif "enter" in text:
            if len(self.stack) < MAX_STACK:  # deeper than any lab calls its own functions
                self.stack.append(text["enter"][:100])
        elif "leave" in text:
            if text["leave"] in self.stack:
                self.stack.remove(text["leave"])
        elif "id" in record:
            return self._take_result(record)
        return False

    def _take_result(self, record: dict) -> bool:
        tid = record["id"]
        if not isinstance(tid, str) or tid not in self.asked:
            # No task of this worker: it counts against the task the worker is on.
            tid = self.current
            record = {"error": "the grader's results file holds a result for no task it asked"}
            if tid is None:
                return False
        if tid in self.results:
            self.results[tid] = {
                "error": "this task was answered twice on the grader's results file: your "
                "code wrote to it"
            }
            return False
        if "error" in record:
            self.results[tid] = {"error": clean_text(record["error"])}
        elif isinstance(record.get("outputs"), dict):
            self.results[tid] = {"outputs": record["outputs"]}
        else:
            self.results[tid] = {"error": "the grader's worker returned no outputs for this task"}
        self.remaining = [t for t in self.remaining if t["id"] != tid]
        self.clock.restart()
        self.current = None
        return not self.remaining and self._finish()

    def _over_time(self) -> bool:
        if not self.ready:
            return time.monotonic() > self.deadline
        self.stopped = self.clock.check(self.timeout_s)
        return self.stopped is not None

    def _hang_reason(self) -> str:
        if not self.ready:
            return f"the grader's worker did not start within {STARTUP_S:g} s"
        took = {
            "cpu": f"took longer than {self.timeout_s:g} s of CPU time",
            "stalled": f"did no computing for {STALL_S:g} s (a sleep, or waiting for input?)",
            "wall": f"was not done after {limits.WALL_FACTOR * self.timeout_s:g} s: the machine "
            "was too busy (tell your instructor)",
        }[self.stopped]
        if not self.imported:
            importing = "to import" if self.stopped == "cpu" else "while it was imported,"
            return f"your file {took} {importing} and was stopped"
        where = self.stack[-1] if self.stack else "your code"
        if self.stack and self.stopped != "wall":  # the machine's fault is not a hang
            self.hung[where] = (
                f"not run: {where} {took} on task {self.current} and was stopped, so it is "
                "not called again"
            )
        if self.stopped == "cpu":
            return f"{where} {took} (an infinite loop?) and was stopped"
        return f"{where} {took} and was stopped"

    def _records_then_fail(self, reason) -> None:
        """Stop the worker, take the records it wrote up to then (a task it finished between
        the last look and the stop counts as finished), then fail the task it was on with
        ``reason()``, which reads where it was."""
        stop(self.proc)
        if not self._drain():
            self._fail(reason())

    def _fail(self, reason: str) -> None:
        """The worker stopped on a task: that task fails, and a fresh worker runs the rest."""
        self.stop()
        if not self.imported:
            for task in self.remaining:  # it never got to the tasks: none of them can run
                self.results[task["id"]] = {"error": reason}
            self._finish()
            return
        failed = self.current or self.remaining[0]["id"]
        self.results[failed] = {"error": reason}
        self.remaining = [t for t in self.remaining if t["id"] != failed]
        if self.remaining:
            self._start()
        else:
            self._finish()

    def _finish(self) -> bool:
        self.stop()
        self.done = True
        return True

    def _exit_reason(self) -> str:
        tail = log_tail(self.log_file)
        detail = f"; its last output: {tail}" if tail else ""
        code = self.proc.returncode
        if code is not None and self.proc.namespace and code > 128:  # its init's 128 + N
            code = 128 - code
        if code is not None and code < 0:
            return f"your code crashed the process (signal {-code}){detail}"
        return f"your code ended the process (exit code {code}, e.g. os._exit){detail}"
