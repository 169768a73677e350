"""How often the numbers checks' feedback points at the function that holds the mistake.

    python -m grader.feedback          # grade every mutant, write results/calibration/feedback.json

Each mutant of the self-test (``grader/selftest/<lab>.py``) is one edit of
``solutions/<lab>.py``; the function that edit lands in is where its mistake
is. A mutant's feedback *names* that function when one of the visible checks it
fails says the function's name in its message (``public_message``): the
student reading the local report is sent to the right place. The figure is a
property of the checks' messages, measured the way a student meets them, and
``tests/test_grader.py`` holds the committed record to what the mutants give.
"""

from __future__ import annotations

import ast
import json
import re
import sys
from pathlib import Path

from spinup_lite.algos import get_lab

from .grade import CHECKS, judge_worker, public_message, with_requirements
from .selftest import MUTANTS
from .solution_markers import without_markers

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "calibration" / "feedback.json"


def mistake_function(name: str) -> str:
    """The top-level function of ``solutions/<lab>.py`` that mutant ``name``'s first edit
    inside a function lands in (the others tidy up: an import the mistake leaves unused);
    "module" when every edit is outside the functions."""
    lab, _, edits = MUTANTS[name]
    source = without_markers((ROOT / "solutions" / f"{lab}.py").read_text())
    functions = [node for node in ast.parse(source).body if isinstance(node, ast.FunctionDef)]
    for old, _ in edits:
        line = source[: source.index(old)].count("\n") + 1
        for node in functions:
            if node.lineno <= line <= node.end_lineno:
                return node.name
    return "module"


def named(graded, function: str) -> bool:
    """Whether a failed visible check's message says ``function``."""
    word = re.compile(rf"\b{re.escape(function)}\b")
    return any(
        not g.result.passed and g.check.visibility == "visible" and word.search(public_message(g))
        for g in graded
    )


# What grade.where_it_differs adds to a failed update check: the function it points at.
POINTER = re.compile(
    r"in the order of the algorithm's steps, is (\w+)|difference is in (update_rule)"
)


def pointed_at(graded) -> set[str]:
    """The functions that the update checks' "where it differs" sentences point at."""
    found = set()
    for g in graded:
        for match in POINTER.finditer(public_message(g)):
            found.add(match[1] or match[2])
    return found


def graded_mutant(name: str, mutant_results: dict[str, dict]) -> list:
    """Every numbers check of mutant ``name``'s lab judged on its runs (:func:`mutant_runs`),
    as grade() grades the numbers: the checks, then their requires."""
    lab = MUTANTS[name][0]
    checks = [c for c in CHECKS if c.lab == lab]
    return with_requirements(judge_worker(lab, checks, mutant_results[name]))


def measure(mutant_results: dict[str, dict]) -> dict:
    """Per lab, from every mutant's worker results: how many mutants' feedback names the
    function of their mistake (``named``), and which do not (with that function); and of
    those whose failed update checks say where the difference starts, how many point at
    that function (``pointed_right``) and which point elsewhere (``pointed_wrong``)."""
    out: dict = {}
    for name in sorted(MUTANTS):
        lab = MUTANTS[name][0]
        graded = graded_mutant(name, mutant_results)
        function = mistake_function(name)
        entry = out.setdefault(
            lab,
            {"mutants": 0, "named": 0, "not_named": {}, "pointed_right": 0, "pointed_wrong": {}},
        )
        entry["mutants"] += 1
        if function in get_lab(lab).functions and named(graded, function):
            entry["named"] += 1
        else:
            entry["not_named"][name] = function
        pointed = pointed_at(graded)
        if pointed == {function}:
            entry["pointed_right"] += 1
        elif pointed:
            entry["pointed_wrong"][name] = {"mistake_in": function, "pointed_at": sorted(pointed)}
    return out


def mutant_runs(folder: Path) -> dict[str, dict]:
    """``{mutant: {task id: result}}``: every mutant, written out under ``folder``, run on all
    of its lab's tasks, as a worker hands them back (``run_many``), side by side."""
    from .implementations import materialise
    from .labs import TASKS
    from .make_expected import run_all

    jobs = {}
    for name, (lab, *_) in MUTANTS.items():
        path = materialise(name, folder / name) / f"{lab}.py"
        jobs[name] = (lab, str(path), list(TASKS[lab].values()))
    return run_all(jobs)


def main(argv=None) -> int:
    import argparse
    import tempfile

    argparse.ArgumentParser(
        prog="python -m grader.feedback", description=__doc__.splitlines()[0]
    ).parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        record = measure(mutant_runs(Path(tmp)))
    OUT.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    total = sum(e["mutants"] for e in record.values())
    hits = sum(e["named"] for e in record.values())
    right = sum(e["pointed_right"] for e in record.values())
    wrong = sum(len(e["pointed_wrong"]) for e in record.values())
    for lab, e in record.items():
        print(
            f"{lab:<10} {e['named']:>3} of {e['mutants']:>3} mutants' feedback names the "
            f"function; where it differs: {e['pointed_right']} right, "
            f"{len(e['pointed_wrong'])} elsewhere"
        )
    print(f"all        {hits:>3} of {total:>3}; {right} right, {wrong} elsewhere; wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
