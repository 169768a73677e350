"""Grading notebook 1 (the one-step actor-critic by hand): its named answers, one check each.

The student's ``actor_critic_by_hand.ipynb`` is executed in a worker process
(``notebook_worker.py``) with a wall-clock limit; the grader then reads the
answer variables by name (students copy and delete cells, so positions mean
nothing) and compares each with the reference's, within ``TOL``. The
reference's values are in ``data/notebook1.json`` (``python -m grader.make_expected``
writes them by executing notebooks/solutions/).
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from .checks import Check
from .sandbox import log_tail, private_dir, spawn, stop

LAB = "notebook1"
FILENAME = "actor_critic_by_hand.ipynb"
EXPECTED = Path(__file__).resolve().parent / "data" / "notebook1.json"
TOL = 1e-3
LIMIT_S = 180

# Points per answer, in the notebook's order: part 1 (action-value critic) carries most.
POINTS = {
    "q_s0_a0": 8,
    "q_s1_a1": 8,
    "delta": 8,
    "grad_w0": 8,
    "grad_w1": 8,
    "w0_new": 8,
    "w1_new": 8,
    "grad_log_pi": 8,
    "theta_new": 8,  # part 1
    "v_delta": 6,
    "w_new": 6,
    "v_theta_new": 6,  # part 2: the state-value critic
    "whatif_delta": 5,
    "whatif_theta_new": 5,  # what if a0 = 1
}
assert sum(POINTS.values()) == 100

NOTEBOOK_CHECKS = [
    Check(
        f"{LAB}/{name}",
        LAB,
        points,
        "visible",
        [],
        f"the notebook's answer {name}, within {TOL:g} of the reference",
        judge=None,
    )
    for name, points in POINTS.items()
]


def run_notebook(path: Path, limit_s: float = LIMIT_S) -> dict:
    """``{"answers": {...}, "cells": [...], "stopped": ...}`` from executing ``path``
    (notebook_worker.py says what each holds), whatever happens."""
    with private_dir("grader_nb_") as tmp:
        names, result = Path(tmp) / "names.json", Path(tmp) / "result.json"
        names.write_text(json.dumps(list(POINTS)))
        proc = spawn("grader.notebook_worker", [path, names, result], Path(tmp) / "log.txt")
        deadline = time.monotonic() + limit_s
        while proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        if proc.poll() is None:
            stop(proc)  # the worker and its kernel
            why = f"the notebook took longer than {limit_s:g} s to run and was stopped"
            return {"answers": {}, "cells": [], "stopped": why}
        if not result.is_file():
            tail = log_tail(Path(tmp) / "log.txt")
            return {"answers": {}, "cells": [], "stopped": f"the notebook could not be run: {tail}"}
        return json.loads(result.read_text())


def unanswered(name: str, ran: dict) -> str:
    """Why ``name`` has no answer: its own cell's error, not reached, or still None."""
    own = [c for c in ran["cells"] if re.search(rf"^\s*{name}\s*=", c["source"], re.MULTILINE)]
    if own and own[0]["error"]:
        return f"{name} is not answered: its cell raised {own[0]['error']}"
    if (own and not own[0]["ran"]) or (not own and ran["stopped"]):
        return f"{name} was not reached: {ran['stopped'] or 'its cell did not run'}"
    if not own:
        return f"{name} is not answered: no cell assigns it (keep the answer's name)"
    return f"{name} is not answered yet: it is still None"


def judge(name: str, got, want, ran: dict) -> tuple[bool, str]:
    """Right or wrong, and why; a wrong answer's message does not give the right one."""
    if got is None:
        return False, unanswered(name, ran)
    if isinstance(got, dict):
        return False, f"{name} is a {got['unreadable']}, not a number or a vector of numbers"
    got_a, want_a = np.asarray(got, float), np.asarray(want, float)
    if got_a.shape != want_a.shape:
        return False, (
            f"{name} = {got}: expected {'a number' if want_a.ndim == 0 else 'a vector'}"
            f" of shape {list(want_a.shape)}, got shape {list(got_a.shape)}"
        )
    if np.allclose(got_a, want_a, atol=TOL, rtol=0):
        return True, f"{name} = {np.round(got_a, 6).tolist()}"
    return False, (
        f"{name} = {np.round(got_a, 6).tolist()}: not within {TOL:g} of the answer "
        "(the notebook's check cell says what the quantity is made of)"
    )


def grade_notebook(folder: Path) -> dict[str, tuple[bool, str]]:
    """``{check name: (passed, message)}`` for every answer of notebook 1 in ``folder``."""
    path = Path(folder) / FILENAME
    if not path.is_file():
        return {c.name: (False, f"no {FILENAME} in the submission") for c in NOTEBOOK_CHECKS}
    expected = json.loads(EXPECTED.read_text())["answers"]
    ran = run_notebook(path)
    return {
        f"{LAB}/{name}": judge(name, ran["answers"].get(name), expected[name], ran)
        for name in POINTS
    }
