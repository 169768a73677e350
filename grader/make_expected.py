"""Regenerate the frozen batches and the reference's outputs on them.

    python -m grader.make_expected

writes grader/data/cases.pt (the batches and frozen networks) and
grader/data/expected.json (what solutions/ returns on every task). Both are
committed: grading needs neither solutions/ nor this script. Run it after
changing a case, a task or a reference solution; tests/test_grader.py fails
while the committed files are out of date.
"""

from __future__ import annotations

import json
import sys

import torch

from grader.cases import build_cases
from grader.checks import TASKS
from grader.sandbox import ROOT, run_tasks

DATA = ROOT / "grader" / "data"


def reference_outputs() -> dict:
    """``{lab: {task id: outputs}}`` of solutions/ on the committed cases."""
    expected = {}
    for lab, tasks in TASKS.items():
        results = run_tasks(lab, str(ROOT / "solutions" / f"{lab}.py"), list(tasks.values()))
        errors = {tid: r["error"] for tid, r in results.items() if "error" in r}
        if errors:
            raise RuntimeError(f"the reference {lab} failed: {errors}")
        expected[lab] = {tid: r["outputs"] for tid, r in results.items()}
    return expected


def main() -> int:
    DATA.mkdir(exist_ok=True)
    torch.save(build_cases(), DATA / "cases.pt")
    expected = reference_outputs()
    (DATA / "expected.json").write_text(json.dumps(expected, indent=1, sort_keys=True) + "\n")
    print(f"wrote {DATA / 'cases.pt'} and {DATA / 'expected.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
