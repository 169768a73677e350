"""Each lab's grading: ``grader/labs/<lab>.py`` for every lab registered in spinup_lite.algos.

A lab's grading module declares

- ``TASKS``: each run of a student function on a frozen case;
- ``CHECKS``: the numbers checks, with points summing to ``checks.NUMBERS_POINTS``;
- ``LOSS_PI_ARGS`` and ``INFO_KEYS``: how loss_pi_fn is called, and what its pi_info holds;
- ``LOSS_V_ARGS``, where loss_v_fn takes more than ``(data, ac)``: how it is called.

Its self-test (mutants and correct alternatives) is in ``grader/selftest/<lab>.py``.
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType

from spinup_lite.algos import LABS, get_lab

from ..checks import SEALED


def grading(lab: str) -> ModuleType:
    """The grading module of ``lab`` (an unknown lab is an error listing the known ones)."""
    return import_module(f"{__name__}.{get_lab(lab).name}")


def with_sealed_twins(tasks: dict, checks) -> dict:
    """``tasks`` and, for each task whose check of ``checks`` is judged on sealed twins
    (``Check.sealed_tasks``), its twin: the same call on the autograder's own batch
    (grader/cases.py, ``SEALED``), as the task id ``SEALED + id``."""
    twinned = {tid for c in checks for tid in c.sealed_tasks()}
    twins = {
        SEALED + tid: {
            **task,
            "id": SEALED + tid,
            "case": SEALED + task["case"],
            **(
                {"later_cases": [SEALED + c for c in task["later_cases"]]}
                if "later_cases" in task
                else {}
            ),
        }
        for tid, task in tasks.items()
        if SEALED + tid in twinned
    }
    return {**tasks, **twins}


CHECKS = [check for lab in LABS for check in grading(lab).CHECKS]
TASKS = {lab: with_sealed_twins(grading(lab).TASKS, grading(lab).CHECKS) for lab in LABS}
