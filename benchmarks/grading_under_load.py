"""Does a curve grade depend on how loaded the machine is? The reference's curve grading of a
lab, quiet and beside CPU hogs.

    python benchmarks/grading_under_load.py                    # a2c, 10 hogs
    python benchmarks/grading_under_load.py --lab ppo --hogs 6

Each hog is ``while True: pass`` in a session of its own (the kernel's autogroup
scheduling gives every session one share, so hogs started in the grader's own session
would cost it little). The same submission is graded quiet and then under the hogs;
its scores must be equal, since the curve checks' limits are CPU time. Writes
results/bench/grading_under_load.json (benchmarks/record.py): the scores, the wall times
and the machine.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from benchmarks import record  # noqa: E402
from grader.grade import grade  # noqa: E402


@contextlib.contextmanager
def hogs(n: int):
    """``n`` busy processes, each in a session of its own, for the length of the block."""
    procs = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
        for _ in range(n)
    ]
    try:
        yield
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def curve_grading(lab: str, envs=None) -> dict:
    """The reference's curve scores for ``lab``: per check, and in all, with the wall time."""
    start = time.perf_counter()
    graded = grade(os.path.join(ROOT, "solutions"), labs=[lab], only="curves", envs=envs)
    return {
        "seconds": round(time.perf_counter() - start, 1),
        "score": sum(g.score for g in graded),
        "max_score": sum(g.check.points for g in graded),
        "checks": {g.check.name: g.score for g in graded},
        "messages": {g.check.name: g.result.message for g in graded if not g.result.passed},
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lab", default="a2c")
    parser.add_argument("--hogs", type=int, default=10)
    args = parser.parse_args(argv)
    quiet = curve_grading(args.lab)
    with hogs(args.hogs):
        loaded = curve_grading(args.lab)
    same = quiet["checks"] == loaded["checks"]
    record.save(
        "grading_under_load",
        f"the reference's curve grading of {args.lab}, quiet and beside {args.hogs} CPU hogs",
        f"quiet {quiet['score']:g}/{quiet['max_score']:g} in {quiet['seconds']} s; beside "
        f"{args.hogs} hogs {loaded['score']:g}/{loaded['max_score']:g} in {loaded['seconds']} "
        f"s; the same scores: {same}",
        {"quiet": quiet, "loaded": loaded, "same_scores": same},
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
