"""Helpers for the tests: run the repo's scripts in a subprocess, as a student would."""

from __future__ import annotations

import contextlib
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# The tests that run processes as the autograder's unprivileged user run on one pytest worker,
# one after another (run_tests.sh: --dist loadgroup): the sealed autograder kills every process
# of that user when it is done, which would kill another test's processes in the middle.
as_the_student = pytest.mark.xdist_group("the_student_user")

# Small settings so that a whole training run takes a second or two: settings of every lab
# (a flag that the chosen lab does not have is an error).
TINY = ["--steps_per_epoch", "400", "--epochs", "2", "--train_v_iters", "5"]


def script_env() -> dict:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    env.pop("DISPLAY", None)
    env.pop("SPINUP_LITE_IN_MPI", None)
    return env


def run_script(*args, cwd, timeout=300, check=None) -> subprocess.CompletedProcess:
    """Run ``python <args>`` from ``cwd``; ``check`` asserts the exit code."""
    cmd = [sys.executable, *[str(a) for a in args]]
    result = subprocess.run(
        cmd, cwd=cwd, env=script_env(), capture_output=True, text=True, timeout=timeout
    )
    if check is not None:
        assert result.returncode == check, (
            f"{cmd} exited {result.returncode}, expected {check}\n"
            f"--- stdout\n{result.stdout[-3000:]}\n--- stderr\n{result.stderr[-3000:]}"
        )
    return result


def register_offset_cartpole():
    """Register ``OffsetCartPole-v0``: CartPole whose observations sit far from 0, so that a
    policy trained on normalised observations and fed raw ones sees every input saturated.
    Returns the offset."""
    import gymnasium as gym
    import numpy as np

    offset = np.array([50.0, -30.0, 20.0, 40.0], dtype=np.float32)

    def make(**kwargs):
        env = gym.make("CartPole-v1", **kwargs)
        space = gym.spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        shift = lambda o: (o + offset).astype(np.float32)  # noqa: E731
        return gym.wrappers.TransformObservation(env, shift, space)

    if "OffsetCartPole-v0" not in gym.registry:
        gym.register(
            "OffsetCartPole-v0", entry_point=make, max_episode_steps=500, reward_threshold=475.0
        )
    return offset


@contextlib.contextmanager
def reachable_by_others(*paths):
    """Let another user (the autograder's unprivileged one) traverse to this interpreter and
    to ``paths``: o+x on every folder above them, put back afterwards."""
    opened = []
    folders = [*Path(os.path.realpath(sys.executable)).parents]
    for path in paths:
        folders += [*Path(path).parents, Path(path)]
    try:
        for folder in folders:
            mode = folder.stat().st_mode
            if not mode & stat.S_IXOTH:
                folder.chmod(mode | stat.S_IXOTH)
                opened.append((folder, mode))
        yield
    finally:
        for folder, mode in reversed(opened):
            folder.chmod(mode)


# Processes that outrun a one-by-one kill (tests/test_sandbox.py, tests/test_package.py).
WATCHERS = """
import os, time
# Each watcher keeps a child; when the child dies it forks another at once, and so does the
# child: killing them one at a time never catches up.
while True:
    pid = os.fork()
    if pid == 0:
        continue
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        time.sleep(0.001)
"""
