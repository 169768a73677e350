"""How long does grading one submission take on this machine?

    python benchmarks/grading.py                 # solutions/, numbers 3 times, full once
    python benchmarks/grading.py --full_repeats 3

Measures, with medians over the repeats:

- numbers only (``python -m grader --only numbers``), both labs: goal ≤ 60 s;
- full grading (numbers and learning curves on four envs), both labs: goal ≤ 10 min;
- the baseline, from the same full run: the sum of the training runs' own times,
  i.e. running them one after another; the ratio to the curves' wall time is
  what running them in parallel on the cores buys (at most the number of cores).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from benchmarks import record  # noqa: E402
from grader.grade import grade  # noqa: E402


def timed(folder, only=None):
    seconds = []
    start = time.perf_counter()
    graded = grade(
        folder, only=only, progress=lambda job, result: seconds.append(result.get("seconds", 0.0))
    )
    return time.perf_counter() - start, sum(seconds), graded


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submission", default=os.path.join(ROOT, "solutions"))
    parser.add_argument("--numbers_repeats", type=int, default=3)
    parser.add_argument("--full_repeats", type=int, default=1)
    args = parser.parse_args(argv)

    numbers = [timed(args.submission, "numbers")[0] for _ in range(args.numbers_repeats)]
    full, serial, curves_wall = [], [], []
    for _ in range(args.full_repeats):
        wall, trained, graded = timed(args.submission)
        full.append(wall)
        serial.append(trained)
        score = sum(g.check.points for g in graded if g.result.passed)
        print(f"full grading: {wall:.0f} s, score {score:g}", flush=True)
    median = statistics.median
    curves_wall = median(full) - median(numbers)
    speedup = median(serial) / curves_wall
    record.save(
        "grading",
        f"grading the reference's default labs on all {os.cpu_count()} cores: numbers only "
        f"(median of {len(numbers)}), and in full (median of {len(full)})",
        f"numbers {median(numbers):.1f} s (goal ≤ 60 s); full {median(full):.0f} s (goal ≤ "
        f"600 s); the curve trainings one after another {median(serial):.0f} s, in parallel "
        f"{curves_wall:.0f} s ({speedup:.2f}×)",
        {
            "numbers_s": numbers,
            "full_s": full,
            "trainings_serial_s": serial,
            "parallel_speedup": speedup,
        },  # fmt: skip
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
