"""What the grader may use, and the limits every process it starts runs under.

A container reports the host's cores and memory through ``os.cpu_count()`` and
``/proc/meminfo``, not its own quota: Gradescope's default is half a virtual
CPU and 768 MB on a host with many more. The pool of training runs and the
memory cap of each worker are sized from what this process really has:

- CPUs: the affinity mask (``taskset``), and the cgroup's CPU quota
  (v2 ``cpu.max``, v1 ``cpu.cfs_quota_us / cpu.cfs_period_us``);
- memory: the cgroup's limit (v2 ``memory.max``, v1 ``memory.limit_in_bytes``)
  and the machine's available memory, whichever is smaller.

Every child runs under :func:`child_setup`: it dies with its parent (the
parent-death signal, so that no worker outlives a grader killed with SIGKILL)
and its data segment is capped (``RLIMIT_DATA``, which counts the memory a
process allocates, unlike ``RLIMIT_AS``, which counts the 650 MB of address
space that importing torch reserves), so that a student function that
allocates gigabytes fails its own task instead of getting the whole
autograder killed.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import os
import resource
import shutil
import signal
import subprocess
import time
from pathlib import Path

MB = 1 << 20
# What the grader's own process needs before any worker: it never imports torch (about
# 50 MB, measured with a curve run's evaluation), with room to spare.
GRADER_MB = 120
# The smallest and largest memory cap of one worker: a training run of the
# reference needs about 300 MB; more than 2 GB is never needed.
MIN_WORKER_MB, MAX_WORKER_MB = 400, 2048
MEMORY_ENV = "SPINUP_GRADER_WORKER_MB"  # tells a worker its cap, for its error messages
# The processes and threads the student's user may have at once, sealed: every worker's
# (torch's thread pools, a notebook kernel's) with room to spare, far below a process table.
STUDENT_PROCESSES = 2048
_PR_SET_PDEATHSIG = 1


def _read(path: str) -> str | None:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return None


def _cgroup_dirs(controller: str) -> list[str]:
    """The folders of this process's cgroup for ``controller``, v2 first, then v1."""
    dirs = []
    for line in (_read("/proc/self/cgroup") or "").splitlines():
        hierarchy, controllers, path = line.split(":", 2)
        if hierarchy == "0":
            dirs.append(f"/sys/fs/cgroup{path}")
        elif controller in controllers.split(","):
            dirs.append(f"/sys/fs/cgroup/{controller}{path}")
    return dirs


def cpu_quota() -> float | None:
    """The cgroup's CPU quota in CPUs (0.5 for Gradescope's default), or None if unlimited."""
    for d in _cgroup_dirs("cpu"):
        v2 = _read(f"{d}/cpu.max")
        if v2 and not v2.startswith("max"):
            quota, period = v2.split()
            return int(quota) / int(period)
        quota, period = _read(f"{d}/cpu.cfs_quota_us"), _read(f"{d}/cpu.cfs_period_us")
        if quota and period and int(quota) > 0:
            return int(quota) / int(period)
    return None


def available_cpus() -> float:
    """The CPUs this process may use: its affinity, within its cgroup's quota."""
    cpus = float(len(os.sched_getaffinity(0)))
    quota = cpu_quota()
    return min(cpus, quota) if quota else cpus


def memory_limit_mb() -> float:
    """The memory this process tree may use, in MB: the cgroup's limit or what is free."""
    limits = []
    for d in _cgroup_dirs("memory"):
        for name in ("memory.max", "memory.limit_in_bytes"):
            value = _read(f"{d}/{name}")
            if value and value != "max" and int(value) < 1 << 60:
                limits.append(int(value) / MB)
    meminfo = _read("/proc/meminfo") or ""
    for line in meminfo.splitlines():
        if line.startswith("MemAvailable:"):
            limits.append(int(line.split()[1]) / 1024)
    return min(limits) if limits else float(MAX_WORKER_MB)


def pool_size(override: int | None = None) -> int:
    """How many training runs at a time: one per available CPU (at least one), or ``override``."""
    if override:
        return override
    by_memory = (memory_limit_mb() - GRADER_MB) // MIN_WORKER_MB
    return max(1, min(math.floor(available_cpus()), int(by_memory)))


def worker_memory_mb(concurrent: int) -> int:
    """The memory cap of one worker when ``concurrent`` run at once, in MB."""
    share = (memory_limit_mb() - GRADER_MB) / max(1, concurrent)
    return int(min(MAX_WORKER_MB, max(MIN_WORKER_MB, share)))


def child_setup(parent_pid: int, memory_mb: int | None, processes: int | None = None, cgroup=None):
    """A ``preexec_fn``: die with ``parent_pid``, cap the data segment at ``memory_mb`` and,
    if given, the processes (and threads) of the user at ``processes``, so that a fork
    bomb fails its own task instead of using up the machine's process table; join
    ``cgroup`` (a :class:`Cgroup`), if given, which needs root.

    It runs in the child after any change of user (``Popen(user=...)``), which
    would clear the parent-death signal if it were set before. The signal is
    sent when the parent *thread* ends, so children must be started from the
    grader's main thread, as they are.
    """

    def setup() -> None:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
        if memory_mb:
            cap = memory_mb * MB
            resource.setrlimit(resource.RLIMIT_DATA, (cap, cap))
        if processes:
            resource.setrlimit(resource.RLIMIT_NPROC, (processes, processes))
        if cgroup is not None:
            cgroup.join()

    return setup


def die_with_parent(parent_pid: int) -> None:
    """For a process started by code we do not control (a notebook kernel): the same signal."""
    child_setup(parent_pid, None)()


_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def processes():
    """``(pid, owner's uid, stat fields)`` of every process in /proc, skipping those that end
    while it looks. The fields are those after the command name (which is in parentheses
    and may hold spaces): state ppid pgrp session ... utime stime cutime cstime, i.e. the
    fields 3, 4, ... of proc(5), from index 0."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            uid = entry.stat().st_uid
            stat = (entry / "stat").read_text()
        except OSError:  # it ended while we looked
            continue
        yield int(entry.name), uid, stat[stat.rfind(")") + 2 :].split()


def session_cpu_seconds(sid: int, namespace: str | None = None) -> float | None:
    """The CPU seconds (user and system) used so far by every process of session ``sid``,
    and of pid namespace ``namespace`` if given (which holds those that left the session),
    including the children they have reaped; None where /proc cannot say (not Linux).

    A training run's limit is counted in this, not in wall-clock time, so that a machine
    loaded by other work slows the run without failing it.
    """
    if not Path("/proc/self/stat").exists():
        return None

    def counted(pid: int, fields: list[str]) -> bool:
        # session is field 6 of proc(5)
        return int(fields[3]) == sid or (namespace is not None and _namespace(pid) == namespace)

    # utime, stime, cutime, cstime are fields 14-17
    ticks = sum(
        sum(int(f) for f in fields[11:15]) for pid, _, fields in processes() if counted(pid, fields)
    )
    return ticks / _TICKS


# A process that is computing gets CPU time even on a loaded machine (ten CPU hogs on two
# cores leave it a sixth of a core); one whose CPU time stops growing is waiting (a sleep, a
# blocking read, a lock). Wall-clock time only backs the CPU limit up, for such waits.
STALL_CPU_S = 0.5  # CPU seconds that count as progress
WALL_FACTOR = 10  # no process is let go on past this many times its CPU limit in wall time
LOOK_S = 0.25  # how often the clock reads /proc


class CpuClock:
    """The CPU time a process's session (its ``pid``, a session leader) and its pid
    namespace (``namespace``, where it has one) have used since the last :meth:`restart`,
    or, where it has a :class:`Cgroup`, every process that ever ran in that; and whether it
    must be stopped.

    :meth:`check` says "cpu" once more than ``limit`` CPU seconds were used, "stalled"
    once ``stall_s`` seconds of wall time passed with less than STALL_CPU_S of progress,
    and "wall" past WALL_FACTOR times the limit in wall time. Where /proc cannot say, the
    limit is wall-clock time.
    """

    def __init__(self, pid: int, stall_s: float, namespace: str | None = None, cgroup=None):
        self.pid, self.stall_s, self.namespace, self.cgroup = pid, stall_s, namespace, cgroup
        self.total = 0.0  # the session's CPU seconds at the last look
        self.restart()

    def restart(self) -> None:
        self.look()
        now = time.monotonic()
        self.start_cpu, self.start_wall = self.total, now
        self.progress_cpu, self.progress_wall = self.total, now
        self.next_look = now + LOOK_S

    def look(self) -> None:
        cpu = self.cgroup.cpu_seconds() if self.cgroup is not None else None
        if cpu is None:
            cpu = session_cpu_seconds(self.pid, self.namespace)
        self.measured = cpu is not None
        self.total = max(self.total, cpu or 0.0)

    @property
    def used(self) -> float:
        """CPU seconds since the last restart (wall seconds where /proc cannot say)."""
        if not self.measured:
            return time.monotonic() - self.start_wall
        return self.total - self.start_cpu

    def check(self, limit: float) -> str | None:
        now = time.monotonic()
        if now < self.next_look:
            return None
        self.next_look = now + LOOK_S
        self.look()
        if self.used > limit:
            return "cpu"
        if self.total - self.progress_cpu >= STALL_CPU_S:
            self.progress_cpu, self.progress_wall = self.total, now
        if self.measured and now - self.progress_wall > self.stall_s:
            return "stalled"
        if now - self.start_wall > WALL_FACTOR * limit:
            return "wall"
        return None


# -- containment: a pid namespace per worker ---------------------------------------------------
#
# Where the grader is root and the kernel and container allow it, each worker runs in a pid
# namespace of its own. Its first process is a shell (an init that forks the worker and
# waits); when that init ends, the kernel kills every process of the namespace, however it
# was started (setsid, a double fork, a watcher that forks as fast as it is killed). So a
# worker leaves nothing behind, and its CPU time counts every process it started. Where
# namespaces are not allowed (a container without CAP_SYS_ADMIN), the student's processes
# are killed, all at once, when grading ends (grader.autograder.kill_user_processes).


@functools.cache
def pid_namespaces() -> bool:
    """Whether workers can be started each in a pid namespace of its own (as root, with
    util-linux's unshare and setpriv, where the kernel and the container allow it): the
    very command :func:`contained` makes, tried once on ``true``."""
    if os.geteuid() != 0 or not (shutil.which("unshare") and shutil.which("setpriv")):
        return False
    try:
        ran = subprocess.run(contained(["true"], 65534, 65534), capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return ran.returncode == 0


HIDE_ENV = "SPINUP_GRADER_HIDE"  # folders, ":"-separated, that the workers must never see
# The shell that is the namespace's init: given N and N folders, it hides each of them (a
# read-only, empty tmpfs over it, in the worker's own mount namespace), or exits 125 if it
# cannot, then forks the command and exits with its status. The folders come as arguments,
# never from the environment: the mounts are made only where ``contained`` asked for a mount
# namespace of their own.
_INIT = (
    'n=$1; shift; while [ "$n" -gt 0 ]; do mount -t tmpfs -o ro,size=4k,mode=0555 none "$1" '
    '|| exit 125; shift; n=$((n - 1)); done; "$@"; exit $?'
)


def contained(command: list[str], uid: int, gid: int, hide=()) -> list[str]:
    """``command`` run as ``uid``:``gid`` (no other groups, no new privileges: a setuid
    program gains nothing) in a pid namespace of its own, and, where ``hide`` names folders,
    in a mount namespace of its own (private: nothing mounted there reaches the machine's),
    where each of them is empty.

    The namespace's init is a shell, root's, that forks the command and exits with its
    status (128 + N for a signal N). Not the worker itself: an init ignores the signals it
    has no handler for, which would change how student code's own ``kill`` and ``abort``
    behave. Root's: the student can neither signal nor ptrace it.
    """
    hide = list(hide)
    mount = ["--mount", "--propagation=private"] if hide else []
    return [
        "unshare", "--pid", *mount, "--fork", "--kill-child=SIGKILL", "--",
        "/bin/sh", "-c", _INIT, "sh", str(len(hide)), *hide,
        "setpriv", f"--reuid={uid}", f"--regid={gid}", "--clear-groups", "--no-new-privs",
        "--pdeathsig=SIGKILL", "--", *command,
    ]  # fmt: skip


class UntrackedWorkerError(RuntimeError):
    """A worker whose pid namespace could not be found: it is killed, not run untracked."""


def namespace_of(pid: int, timeout_s: float = 10.0) -> str | None:
    """The pid namespace that ``pid`` (an ``unshare`` just started) made for its children:
    its child's, once it has one. None if ``pid`` ended first (there is nothing to track);
    UntrackedWorkerError if it is still running after ``timeout_s``."""
    ours = os.readlink("/proc/self/ns/pid")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not Path(f"/proc/{pid}").exists() or state(pid) in ("Z", "X"):
            return None
        with contextlib.suppress(OSError, ValueError):  # between unshare(2) and its fork
            for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
                ns = os.readlink(f"/proc/{child}/ns/pid")
                if ns != ours:
                    return ns
        time.sleep(0.001)
    raise UntrackedWorkerError(f"the pid namespace of worker {pid} was not found")


def state(pid: int) -> str:
    """Process ``pid``'s state letter in /proc (R, S, Z, ...); "X" once it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return "X"
    return stat[stat.rfind(")") + 2]


def running(pid: int, state: str) -> bool:
    """Whether process ``pid`` in ``state`` (its /proc stat's) still runs anything: not a
    zombie, or a zombie whose main thread ended while others go on."""
    if state != "Z":
        return state != "X"
    try:
        return len(os.listdir(f"/proc/{pid}/task")) > 1
    except OSError:
        return False


def _namespace(pid: int) -> str | None:
    try:
        return os.readlink(f"/proc/{pid}/ns/pid")
    except OSError:  # it ended, or it is not ours to look at
        return None


def namespace_members(ns: str) -> list[int]:
    """The processes of pid namespace ``ns`` still running (:func:`running`)."""
    return [
        pid for pid, _, fields in processes() if running(pid, fields[0]) and _namespace(pid) == ns
    ]


def empty_namespace(ns: str, timeout_s: float = 10.0) -> list[int]:
    """Kill whatever is left in ``ns`` and wait until nothing is; the processes that
    survived ``timeout_s`` (none, unless the kernel cannot kill them: a wait on a dead
    network file system). A SIGKILL to a namespace's init already kills the rest: this
    checks it, and catches a process that the kernel has not reaped yet."""
    deadline = time.monotonic() + timeout_s
    while True:
        alive = namespace_members(ns)
        if not alive or time.monotonic() > deadline:
            return alive
        for pid in alive:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        time.sleep(0.01)


@functools.cache
def memory_cgroups() -> bool:
    """Whether a worker's cgroup can limit its memory here (:meth:`Cgroup.make`)."""
    probe = Cgroup.make(MIN_WORKER_MB)
    if probe is None:
        return False
    probe.remove()
    return probe.memory_limited


class Cgroup:
    """A cgroup of a worker's own, made by root where the machine lets it (v2, or v1's
    cpuacct), under the grader's own: its CPU time counts every process that ever ran in
    it, those that ended included. Counting /proc misses the CPU time of a process whose
    parent ignores SIGCHLD (it is reaped at once, and its time is added to no one's), and
    of one in a namespace nested in the worker's; a cgroup misses neither, and a student
    process cannot leave it (its ``cgroup.procs`` files are root's)."""

    def __init__(self, folder: Path, usage: str):
        self.folder, self.usage = folder, usage

    @classmethod
    def make(cls, memory_mb: int | None = None) -> Cgroup | None:
        """A new, empty one; None where none can be made (not root, a read-only cgroup
        file system, no CPU accounting). Where the memory controller is on for it (v2),
        its processes together may use ``memory_mb``: past that the kernel kills in the
        worker's cgroup, never the grader. ``memory_limited`` says whether it is."""
        if os.geteuid() != 0:
            return None
        name = f"spinup_worker_{os.getpid()}_{time.monotonic_ns()}"
        for d in _cgroup_dirs("cpuacct"):
            base = Path(d)
            if (base / "cgroup.controllers").exists():
                usage = "cpu.stat"  # v2: its usage_usec line
            elif (base / "cpuacct.usage").exists():
                usage = "cpuacct.usage"  # v1: nanoseconds
            else:
                continue
            try:
                (base / name).mkdir()
            except OSError:
                continue
            made = cls(base / name, usage)
            made.memory_limited = bool(memory_mb) and made._limit_memory(memory_mb)
            return made
        return None

    memory_limited = False

    def _limit_memory(self, memory_mb: int) -> bool:
        limit = self.folder / "memory.max"
        if not limit.exists():  # v1, or v2 without the memory controller on for children
            return False
        try:
            limit.write_text(str(memory_mb * MB))
            with contextlib.suppress(OSError):  # an OOM kill takes the whole worker
                (self.folder / "memory.oom.group").write_text("1")
        except OSError:
            return False
        return True

    def join(self) -> None:
        """Move the calling process into it (a ``preexec_fn`` step: its children follow)."""
        (self.folder / "cgroup.procs").write_text(str(os.getpid()))

    def cpu_seconds(self) -> float | None:
        text = _read(str(self.folder / self.usage))
        if text is None:
            return None
        if self.usage == "cpuacct.usage":
            return int(text) / 1e9
        usec = [ln.split()[1] for ln in text.splitlines() if ln.startswith("usage_usec")]
        return int(usec[0]) / 1e6 if usec else None

    def remove(self) -> None:
        """Remove it, once the kernel has let its last process go."""
        for _ in range(200):
            try:
                self.folder.rmdir()
                return
            except FileNotFoundError:
                return
            except OSError:  # still busy for a moment after its last process is killed
                time.sleep(0.01)
