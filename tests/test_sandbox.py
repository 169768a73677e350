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

from .helpers import ROOT, script_env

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
        [sys.executable, "-m", "grader", "--submission", folder, "--lab", "vpg", "--only", part],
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
