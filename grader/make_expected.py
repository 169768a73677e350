"""Regenerate the frozen batches and the reference's outputs on them.

    python -m grader.make_expected

writes grader/data/cases.pt (the batches and frozen networks),
grader/data/expected.json (what solutions/ returns on every task, and the
logged values of the other readings that the docstrings accept, ``READINGS``),
grader/data/forms.json (the structure of those outputs, without their values: what
every output of a student's must have before a judge reads it, grader/forms.py),
grader/data/mistakes.json (what each mutant returns on the tasks of the
visible checks, so that feedback can name the mistake a student's outputs
match) and grader/data/<notebook>.json (the answers of each graded notebook's
executed solution version, grader/notebook.py's NOTEBOOKS).
All are committed: grading needs neither solutions/ nor this script. Run it after
changing a case, a task or a reference solution; tests/test_grader.py fails
while the committed files are out of date.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import torch

from grader import notebook
from grader.cases import build_cases
from grader.checks import V, checks_table, passes, what_checks_read
from grader.forms import form_of
from grader.implementations import materialise
from grader.labs import CHECKS, TASKS
from grader.sandbox import ROOT, run_many
from grader.selftest import MUTANTS, READINGS

DATA = ROOT / "grader" / "data"
MISTAKES = DATA / "mistakes.json"
FORMS = DATA / "forms.json"


def run_all(jobs: dict[str, tuple[str, str, list[dict]]]) -> dict[str, dict]:
    """``{name: results}`` of ``{name: (lab, path, tasks)}`` (run_many keeps to the pool)."""
    return dict(zip(jobs, run_many(list(jobs.values()))))


def reference_outputs() -> dict:
    """``{lab: {task id: outputs}}`` of solutions/ on the committed cases.

    An update task's outputs also hold ``logged_also``: for each logged key that
    a reading in ``READINGS`` logs differently, the values that reading logs.
    """
    jobs = {
        lab: (lab, str(ROOT / "solutions" / f"{lab}.py"), list(tasks.values()))
        for lab, tasks in TASKS.items()
    }
    expected = {}
    for lab, results in run_all(jobs).items():
        errors = {tid: r["error"] for tid, r in results.items() if "error" in r}
        if errors:
            raise RuntimeError(f"the reference {lab} failed: {errors}")
        expected[lab] = {tid: r["outputs"] for tid, r in results.items()}
    with tempfile.TemporaryDirectory() as tmp:
        for name, results in _run_edits(READINGS, Path(tmp), "readings").items():
            lab, _, _, keys = READINGS[name]
            for tid, r in results.items():
                if "error" in r:
                    raise RuntimeError(f"the reading {name} failed on {tid}: {r['error']}")
                want = expected[lab][tid]
                for key in keys:
                    # "pi_info:ent" is a pi_info value of the loss_pi tasks; any other key
                    # a logged value of the update tasks.
                    where, key = (
                        ("info", key[8:]) if key.startswith("pi_info:") else ("logged", key)
                    )
                    if where not in r["outputs"]:
                        continue
                    got = r["outputs"][where][key]
                    also = want.setdefault(f"{where}_also", {}).setdefault(key, [])
                    if got != want[where][key] and got not in also:
                        also.append(got)
    return expected


def forms_of(expected: dict) -> dict:
    """``{lab: {task id: form}}``: the structure of every reference output (grader/forms.py)."""
    return {
        lab: {tid: form_of(outputs) for tid, outputs in tasks.items()}
        for lab, tasks in expected.items()
    }


def write_forms(expected: dict) -> None:
    FORMS.write_text(json.dumps(forms_of(expected), sort_keys=True) + "\n")


def mutant_runs() -> dict[str, dict]:
    """``{mutant: {task id: result}}``: every mutant on its lab's visible checks' tasks."""
    with tempfile.TemporaryDirectory() as tmp:
        return _run_edits(MUTANTS, Path(tmp), "visible")


def mistake_outputs(ran: dict | None = None) -> dict:
    """``{lab: {mutant: {"mistake": what it is, "checks": [...], "outputs": {...}}}}``: each
    mutant's outputs on its lab's visible checks (``ran``, from :func:`mutant_runs`), as
    much of them as the visible checks it can be judged on (``checks``) read."""
    ran = mutant_runs() if ran is None else ran
    out: dict = {}
    for name, results in ran.items():
        lab, what, _ = MUTANTS[name]
        outputs = {tid: r["outputs"] for tid, r in results.items() if "outputs" in r}
        # Only the checks whose every task the mutant got through can name it.
        readable = [
            c
            for c in CHECKS
            if c.lab == lab and c.visibility == V and all(t in outputs for t in c.tasks)
        ]
        as_student = {tid: {"outputs": o} for tid, o in outputs.items()}
        judged = [c for c in readable if passes(c, as_student, outputs)]
        out.setdefault(lab, {})[name] = {
            "mistake": what.removeprefix("Mutant: "),
            "checks": [c.name for c in judged],
            "outputs": what_checks_read(judged, outputs),
        }
    return out


def fingerprints(ran: dict, mistakes: dict, expected: dict) -> dict[str, int]:
    """How the feedback names the mistake behind each visible check that a mutant fails: as
    its own (``own``), as none (``unnamed``) or as another mutant's (``other``, which must
    be 0)."""
    from grader.grade import name_the_mistake

    counts = {"own": 0, "unnamed": 0, "other": 0}
    for name, results in ran.items():
        lab, what, _ = MUTANTS[name]
        for check in CHECKS:
            if check.lab != lab or check.visibility != V:
                continue
            if passes(check, results, expected[lab]):
                continue
            said = name_the_mistake(check, results, mistakes[lab])
            own = what.removeprefix("Mutant: ")
            counts["own" if said.endswith(own) else "other" if said else "unnamed"] += 1
    return counts


def fingerprint_line(counts: dict[str, int]) -> str:
    total = sum(counts.values())
    return (
        f"Of the {total} visible checks that the self-test's mutants fail, the feedback names "
        f"the mutant's own mistake in {counts['own']}, names none in {counts['unnamed']}, and "
        f"names another mutant's in {counts['other']}."
    )


def visible_tasks(lab: str) -> list[str]:
    """The ids of the tasks ``lab``'s visible checks read (not their sealed twins)."""
    return sorted({t for c in CHECKS if c.lab == lab and c.visibility == V for t in c.tasks})


def _run_edits(named: dict, tmp: Path, which: str) -> dict[str, dict]:
    """Run each of ``named`` (mutants or readings) on its lab's visible tasks, or (readings) on
    the tasks whose values it reads: the update tasks, and the loss_pi tasks for pi_info."""
    jobs = {}
    for name, (lab, *rest) in named.items():
        if which == "readings":
            kinds = {"update"} | (
                {"loss_pi"} if any(k.startswith("pi_info:") for k in rest[-1]) else set()
            )
            tids = [tid for tid, t in TASKS[lab].items() if t["kind"] in kinds]
        else:
            tids = visible_tasks(lab)
        path = materialise(name, tmp / name) / f"{lab}.py"
        jobs[name] = (lab, str(path), [TASKS[lab][tid] for tid in tids])
    return run_all(jobs)


BEGIN = "<!-- checks: generated by python -m grader.make_expected -->"
END = "<!-- end of checks -->"
FINGERPRINTS = (
    "<!-- fingerprints: generated by python -m grader.make_expected -->",
    "<!-- end of fingerprints -->",
)


def replace_between(text: str, begin: str, end: str, body: str) -> str:
    head, rest = text.split(begin)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body}\n{end}{tail}"


def write_readme(fingerprint_counts: dict[str, int]) -> None:
    """grader/README.md's table of checks, and its count of the feedback's namings."""
    from grader.grade import ALL_CHECKS

    readme = ROOT / "grader" / "README.md"
    text = replace_between(readme.read_text(), BEGIN, END, checks_table(ALL_CHECKS))
    begin, end = FINGERPRINTS  # inside a list item: indented as its text
    text = replace_between(text, begin, f"  {end}", f"  {fingerprint_line(fingerprint_counts)}")
    readme.write_text(text)


def notebook_answers(graded: notebook.GradedNotebook) -> dict:
    """``{answer name: value}`` of the executed solution version of a graded notebook."""
    ran = notebook.run_notebook(ROOT / "notebooks" / "solutions" / graded.filename, graded.points)
    missing = [name for name in graded.points if ran["answers"].get(name) is None]
    errors = [c["error"] for c in ran["cells"] if c["error"]]
    if errors or ran["stopped"] or missing:
        raise RuntimeError(
            f"the solution notebook {graded.filename} failed: {errors}, {ran['stopped']}, "
            f"missing {missing}"
        )
    return ran["answers"]


def main(argv=None) -> int:
    argparse.ArgumentParser(
        prog="python -m grader.make_expected", description=__doc__.splitlines()[0]
    ).parse_args(argv)  # no options: --help says what it writes
    DATA.mkdir(exist_ok=True)
    torch.save(build_cases(), DATA / "cases.pt")
    expected = reference_outputs()
    (DATA / "expected.json").write_text(json.dumps(expected, indent=1, sort_keys=True) + "\n")
    write_forms(expected)
    ran = mutant_runs()
    mistakes = mistake_outputs(ran)
    MISTAKES.write_text(json.dumps(mistakes, sort_keys=True) + "\n")
    for graded in notebook.NOTEBOOKS.values():
        answers = notebook_answers(graded)
        graded.expected.write_text(json.dumps({"answers": answers}, indent=1) + "\n")
    counts = fingerprints(ran, mistakes, expected)
    if counts["other"]:
        raise RuntimeError(f"the feedback names another mutant's mistake: {counts}")
    write_readme(counts)
    written = [DATA / "cases.pt", DATA / "expected.json", FORMS, MISTAKES]
    written += [graded.expected for graded in notebook.NOTEBOOKS.values()]
    print(f"wrote {', '.join(map(str, written))} and the table in grader/README.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
