"""The sandbox under attack: hangs that ignore signals, memory hogs, a grader killed outright."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grader import limits
from grader.grade import grade
from grader.labs import TASKS
from grader.sandbox import run_many

from .helpers import ROOT, WATCHERS, as_the_student, reachable_by_others, script_env

# Ignore every signal that can be ignored, then spin: only SIGKILL stops this.
IGNORE_SIGNALS = """
import signal as _signal
for _s in _signal.valid_signals():
    try:
        _signal.signal(_s, _signal.SIG_IGN)
    except (OSError, ValueError):
        pass
"""


def submission(tmp_path, appended: str, labs=("ppo", "vpg")) -> Path:
    """The reference lab files with ``appended`` at the end of each (it may redefine functions)."""
    folder = tmp_path / "submission"
    folder.mkdir(exist_ok=True)
    for lab in labs:
        source = (ROOT / "solutions" / f"{lab}.py").read_text()
        (folder / f"{lab}.py").write_text(source + "\n" + appended)
    return folder


HANG_EVERYWHERE = (
    IGNORE_SIGNALS
    + """
def _hang(*args, **kwargs):
    while True:
        pass

loss_pi_fn = loss_v_fn = update_rule = _hang
"""
)


def test_a_hang_costs_one_deadline_per_function_not_one_per_task(tmp_path):
    folder = submission(tmp_path, HANG_EVERYWHERE)
    jobs = [(lab, str(folder / f"{lab}.py"), list(TASKS[lab].values())) for lab in ("ppo", "vpg")]
    results = run_many(jobs, timeout_s=4)
    for (lab, _, tasks), got in zip(jobs, results):
        assert set(got) == {t["id"] for t in tasks}
        errors = [r["error"] for r in got.values()]
        timed_out = [e for e in errors if e.endswith("(an infinite loop?) and was stopped")]
        refused = [e for e in errors if "so it is not called again" in e]
        # One deadline for each of the three functions, and every other task refused at once.
        assert len(timed_out) == 3, (lab, errors)
        assert len(timed_out) + len(refused) == len(tasks), (lab, errors)
        for name in ("loss_pi_fn", "loss_v_fn", "update_rule"):
            assert any(e.startswith(f"{name} took longer than 4 s") for e in timed_out), lab


# A hang that keeps telling the grader it has only just started: it appends the worker's own
# "ready" and "imported" records to the results file (sys.argv names it), which must not
# restart the CPU clock.
HANG_THAT_FORGES_PROGRESS = """
import sys as _sys, time as _time

def _forge(*args, **kwargs):
    start = _time.process_time()
    while True:
        if _time.process_time() - start > 0.5:
            with open(_sys.argv[-1], "a") as f:
                f.write('{"ready": true}\\n{"imported": true}\\n')
            start = _time.process_time()

loss_pi_fn = _forge
"""


def test_records_forged_by_student_code_do_not_restart_its_clock(tmp_path):
    folder = submission(tmp_path, HANG_THAT_FORGES_PROGRESS, labs=["vpg"])
    tasks = [TASKS["vpg"]["pi:discrete"]]

    def never_ends(*_):  # without the guard, a restart every 0.5 s would
        raise AssertionError("the forged records kept the hang alive")

    signal.signal(signal.SIGALRM, never_ends)
    signal.alarm(300)
    try:
        (got,) = run_many([("vpg", str(folder / "vpg.py"), tasks)], timeout_s=3)
    finally:
        signal.alarm(0)
    (result,) = got.values()
    assert result["error"].startswith("loss_pi_fn took longer than 3 s"), result


def test_a_hang_at_import_fails_every_task_once(tmp_path):
    folder = submission(tmp_path, IGNORE_SIGNALS + "while True:\n    pass\n", labs=["vpg"])
    tasks = list(TASKS["vpg"].values())
    (got,) = run_many([("vpg", str(folder / "vpg.py"), tasks)], timeout_s=2)
    assert {r["error"] for r in got.values()} == {
        "your file took longer than 2 s of CPU time to import and was stopped"
    }


def test_a_function_that_allocates_past_the_cap_fails_alone(tmp_path):
    cap = limits.worker_memory_mb(2)
    hog = f"""
_reference_loss_pi_fn = loss_pi_fn

def loss_pi_fn(*args):
    import torch
    hog = torch.ones({cap + 1024} * 2**18)  # more than the cap, in float32 (4 bytes each)
    return _reference_loss_pi_fn(*args)
"""
    graded = {g.check.name: g for g in grade(submission(tmp_path, hog), only="numbers")}
    for name, g in graded.items():
        if "loss_pi" in name or "/update" in name:  # update_rule calls loss_pi_fn
            assert not g.result.passed, name
            if g.check.visibility == "visible" and "loss_pi" in name:
                assert f"ran out of memory: the grader lets it use {cap} MB" in g.result.message
        elif "loss_v" in name:
            assert g.result.passed, (name, g.result.message)


def _children(pid: int) -> list[int]:
    """Every process whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("part", ["numbers", "curves"])
def test_no_worker_outlives_a_grader_killed_with_sigkill(tmp_path, part):
    folder = submission(tmp_path, HANG_EVERYWHERE, labs=["vpg"])
    grader = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "grader",
            "--submission",
            folder,
            "--lab",
            "vpg",
            "--only",
            part,
            "--unsealed",
        ],  # the grader's own workers: as root it would grade sealed
        cwd=ROOT,
        env=script_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60
        workers = []
        while not workers and time.monotonic() < deadline:
            time.sleep(0.5)
            workers = _children(grader.pid)
        assert workers, "the grader started no worker"
        time.sleep(3)  # the worker is in the student's endless loop by now
        assert any(_alive(w) for w in workers)
        grader.send_signal(signal.SIGKILL)
        grader.wait()
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers)
    finally:
        if grader.poll() is None:
            grader.kill()
        for w in workers:  # whatever the test found, nothing is left spinning
            if _alive(w):
                os.kill(w, signal.SIGKILL)


def test_the_pool_and_the_caps_follow_the_limits_the_process_has(monkeypatch):
    monkeypatch.setattr(limits, "available_cpus", lambda: 0.5)
    monkeypatch.setattr(limits, "memory_limit_mb", lambda: 768.0)
    assert limits.pool_size() == 1  # half a CPU still runs one at a time
    assert limits.pool_size(3) == 3  # the override
    assert limits.worker_memory_mb(1) == 768 - limits.GRADER_MB
    monkeypatch.setattr(limits, "available_cpus", lambda: 64.0)
    # 64 cores but 768 MB: the memory decides
    assert limits.pool_size() == (768 - limits.GRADER_MB) // limits.MIN_WORKER_MB


def test_the_cgroup_quota_is_read_in_both_versions(tmp_path, monkeypatch):
    v2 = tmp_path / "v2"
    v2.mkdir()
    (v2 / "cpu.max").write_text("50000 100000\n")
    (v2 / "memory.max").write_text(str(768 << 20))
    monkeypatch.setattr(limits, "_cgroup_dirs", lambda controller: [str(v2)])
    assert limits.cpu_quota() == 0.5
    assert limits.memory_limit_mb() == pytest.approx(min(768, limits.memory_limit_mb()))
    assert limits.memory_limit_mb() <= 768
    v1 = tmp_path / "v1"
    v1.mkdir()
    (v1 / "cpu.cfs_quota_us").write_text("150000")
    (v1 / "cpu.cfs_period_us").write_text("100000")
    (v1 / "memory.limit_in_bytes").write_text(str(600 << 20))
    monkeypatch.setattr(limits, "_cgroup_dirs", lambda controller: [str(v1)])
    assert limits.cpu_quota() == 1.5
    assert limits.memory_limit_mb() <= 600
    (v1 / "cpu.cfs_quota_us").write_text("-1")  # unlimited
    assert limits.cpu_quota() is None


# -- files and processes student code could use against a grader that runs as root ----------

needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="needs root, as the sealed grader has")


@pytest.fixture
def account():
    """The student user, held as a grading holds it: no grading side by side (a sealed
    README command, say) shares it or kills its processes when it ends."""
    from grader.autograder import student_account

    with student_account() as held:
        yield held


def test_a_worker_file_is_read_only_when_it_is_a_regular_file(tmp_path):
    from grader.evaluate import BadSnapshotError, load_actor
    from grader.sandbox import NotAWorkerFileError, read_worker_file

    (tmp_path / "real").write_text("{}")
    assert read_worker_file(tmp_path / "real") == b"{}"
    (tmp_path / "link").symlink_to(tmp_path / "real")
    os.mkfifo(tmp_path / "pipe")  # a reader of a pipe would wait forever: it must not
    for name in ("link", "pipe", "missing"):
        with pytest.raises(NotAWorkerFileError):
            read_worker_file(tmp_path / name)
    # A policy saved as a link to another file is not the run's policy.
    with pytest.raises(BadSnapshotError, match="not a file the training process wrote"):
        load_actor(tmp_path / "link", None, {}, None)


@needs_root
@as_the_student
def test_a_worker_file_of_another_user_is_refused(tmp_path, monkeypatch, account):
    # A hard link to one of root's files, made by the student in out/, is root's file.
    from grader.sandbox import SANDBOX, NotAWorkerFileError, read_worker_file

    monkeypatch.setattr(SANDBOX, "user", account.pw_name)
    (tmp_path / "roots").write_text("secret")
    with pytest.raises(NotAWorkerFileError):
        read_worker_file(tmp_path / "roots")
    os.chown(tmp_path / "roots", account.pw_uid, account.pw_gid)
    assert read_worker_file(tmp_path / "roots") == b"secret"


@needs_root
@as_the_student
def test_the_workers_cannot_write_where_the_grader_writes(tmp_path, monkeypatch, account):
    from grader.sandbox import SANDBOX, workspace

    monkeypatch.setattr(SANDBOX, "user", account.pw_name)
    with workspace("grader_test_") as (folder, out):
        probe = (
            "import os, sys\n"
            "for target in sys.argv[1:]:\n"
            "    try:\n"
            "        os.symlink('/etc/passwd', os.path.join(target, 'planted'))\n"
            "        print('planted', target)\n"
            "    except OSError as exc:\n"
            "        print('refused', target, exc.errno)\n"
        )
        with reachable_by_others(folder):
            ran = subprocess.run(
                [os.path.realpath(sys.executable), "-I", "-c", probe, str(folder), str(out)],
                user=account.pw_uid,
                group=account.pw_gid,
                capture_output=True,
                text=True,
                check=True,
            )
        assert f"refused {folder}" in ran.stdout and f"planted {out}" in ran.stdout, ran


# Student code that leaves the worker's session and process group: a grandchild in a session
# of its own spins, while the function that started it waits (so the worker itself uses no
# CPU time). Killing the worker's group does not reach the spinner.
ESCAPE_AND_WAIT = """
import os as _os, time as _time

def _escape_and_wait(*args, **kwargs):
    if _os.fork() == 0:
        _os.setsid()
        if _os.fork() == 0:
            while True:
                pass
        _os._exit(0)
    while True:
        _time.sleep(1)

loss_pi_fn = _escape_and_wait
"""

# CPU time in children that are reaped at once (their parent ignores SIGCHLD), so that it
# is added to no one's: each child spins for a moment and ends, while the function waits.
HIDDEN_IN_CHILDREN = """
import os as _os, signal as _signal, time as _time

def _hidden_in_children(*args, **kwargs):
    _signal.signal(_signal.SIGCHLD, _signal.SIG_IGN)
    while True:
        if _os.fork() == 0:
            end = _time.process_time() + 0.2
            while _time.process_time() < end:
                pass
            _os._exit(0)
        _time.sleep(0.25)

loss_pi_fn = _hidden_in_children
"""


def _can_make_cgroups() -> bool:
    cgroup = limits.Cgroup.make()
    if cgroup is not None:
        cgroup.remove()
    return cgroup is not None


needs_namespaces = pytest.mark.skipif(
    os.geteuid() != 0 or not limits.pid_namespaces(),
    reason="needs root and a machine that allows pid namespaces; without them, the student's "
    "processes are killed, all at once, when grading ends (the test below)",
)


@needs_namespaces
@as_the_student
@pytest.mark.parametrize(
    "code",
    [
        pytest.param(ESCAPE_AND_WAIT, id="setsid"),
        pytest.param(
            HIDDEN_IN_CHILDREN,
            id="reaped at once",
            marks=pytest.mark.skipif(
                os.geteuid() != 0 or not _can_make_cgroups(),
                reason="only a cgroup of the worker's own counts the CPU time of children "
                "reaped at once, and root cannot make one here",
            ),
        ),
    ],
)
def test_a_process_that_leaves_the_workers_session_is_counted_and_ends_with_it(
    tmp_path, monkeypatch, code, account
):
    from grader.autograder import user_processes
    from grader.sandbox import SANDBOX

    monkeypatch.setattr(SANDBOX, "user", account.pw_name)
    folder = submission(tmp_path, code, labs=["vpg"])
    tasks = [t for t in TASKS["vpg"].values() if t["kind"] == "loss_pi"][:1]
    with reachable_by_others(folder, ROOT):
        (got,) = run_many([("vpg", str(folder / "vpg.py"), tasks)], timeout_s=3)
    (error,) = [r["error"] for r in got.values()]
    # The spinners' CPU time is the worker's: the function used up its CPU limit, where
    # counting the worker's session alone would have seen it wait.
    assert error.startswith("loss_pi_fn took longer than 3 s of CPU time"), error
    # ... and it ended with the worker, not when grading ends.
    assert not user_processes(account.pw_uid)


# A fork bomb, slowed down: children that sleep, as many as the machine allows.
FORK_BOMB = """
import os as _os, time as _time

def _fork_bomb(*args, **kwargs):
    for _ in range(10_000):
        if _os.fork() == 0:
            _time.sleep(600)
            _os._exit(0)
    return None

loss_pi_fn = _fork_bomb
"""


@needs_namespaces
@as_the_student
def test_a_fork_bomb_fails_its_own_task_at_the_users_process_cap(tmp_path, monkeypatch, account):
    from grader.autograder import user_processes
    from grader.sandbox import SANDBOX

    monkeypatch.setattr(SANDBOX, "user", account.pw_name)
    monkeypatch.setattr(limits, "STUDENT_PROCESSES", 64)  # the same rule, a smaller bomb
    folder = submission(tmp_path, FORK_BOMB, labs=["vpg"])
    tasks = [t for t in TASKS["vpg"].values() if t["kind"] == "loss_pi"][:1]
    with reachable_by_others(folder, ROOT):
        (got,) = run_many([("vpg", str(folder / "vpg.py"), tasks)], timeout_s=10)
    (error,) = [r["error"] for r in got.values()]
    assert "BlockingIOError" in error or "Resource temporarily unavailable" in error, error
    assert not user_processes(account.pw_uid)  # the bomb's children ended with the worker


@needs_root
@as_the_student
def test_freeze_then_kill_leaves_no_process_of_the_student(tmp_path, account):
    from grader.autograder import kill_user_processes, user_processes

    assert not user_processes(account.pw_uid)
    with reachable_by_others():
        watchers = [
            subprocess.Popen(
                [os.path.realpath(sys.executable), "-I", "-c", WATCHERS],
                user=account.pw_uid,
                group=account.pw_gid,
                start_new_session=True,
            )
            for _ in range(3)
        ]
        deadline = time.monotonic() + 30
        while len(user_processes(account.pw_uid)) < 6 and time.monotonic() < deadline:
            time.sleep(0.05)
    assert kill_user_processes(account.pw_uid) >= 6
    time.sleep(0.5)
    assert not user_processes(account.pw_uid)
    for proc in watchers:
        proc.wait(timeout=10)


@needs_root
@as_the_student
def test_two_gradings_side_by_side_never_share_a_student_user():
    """A grading ends by killing every process of its student user: one that starts while
    another holds the user gets a user of its own, and its end leaves the first's workers
    running."""
    from grader.autograder import kill_user_processes, student_account

    with student_account("spinup-locktest") as first:
        worker = subprocess.Popen(["sleep", "60"], user=first.pw_uid, group=first.pw_gid)
        try:
            with student_account("spinup-locktest") as second:
                assert second.pw_name == "spinup-locktest-2"
                kill_user_processes(second.pw_uid)
            time.sleep(0.2)
            assert worker.poll() is None  # the first grading's worker lives on
        finally:
            worker.kill()
            worker.wait()
    with student_account("spinup-locktest") as again:
        assert again.pw_name == "spinup-locktest"  # free once its grading has ended
