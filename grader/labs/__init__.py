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


def grading(lab: str) -> ModuleType:
    """The grading module of ``lab`` (an unknown lab is an error listing the known ones)."""
    return import_module(f"{__name__}.{get_lab(lab).name}")


TASKS = {lab: grading(lab).TASKS for lab in LABS}
CHECKS = [check for lab in LABS for check in grading(lab).CHECKS]
