"""Grading one submission: run every task in a worker, judge every check, build the report."""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass, replace
from pathlib import Path

from spinup_lite.algos import LABS as REGISTERED
from spinup_lite.algos import get_lab

from . import curve_picture
from .checks import SEALED, Check, Result, passes
from .curves import CURVE_CHECKS, SEEDS, check_name, grade_curves, lab_envs
from .forms import MalformedError, clean_text, conform_results
from .labs import CHECKS, TASKS
from .notebook import NOTEBOOK_CHECKS, NOTEBOOKS, grade_notebook
from .sandbox import OUT_OF_TIME, run_many

DATA = Path(__file__).resolve().parent / "data"  # from python -m grader.make_expected
EXPECTED = DATA / "expected.json"
MISTAKES = DATA / "mistakes.json"  # the self-test's mutants' outputs, for the feedback
FORMS = DATA / "forms.json"  # the structure of the reference's outputs, no values (forms.py)
# Present in the student handout (python -m grader.package): it has the visible checks only.
HANDOUT = DATA / "handout.json"
LABS = tuple(REGISTERED)  # every registered lab, in registration order
# Lesson 10's assignment: what `python -m grader` grades when no --lab is given.
DEFAULT_LABS = ("ppo", "vpg")
ALL_CHECKS = CHECKS + CURVE_CHECKS + NOTEBOOK_CHECKS


@dataclass
class Graded:
    check: Check
    result: Result

    @property
    def score(self) -> float:
        return self.check.points if self.result.passed else 0.0


def gradable(check: Check) -> bool:
    """Every check, except in the student handout, which has the visible ones only."""
    return check.visibility == "visible" or not HANDOUT.is_file()


def grade_numbers(
    folder: Path, labs, hung: dict | None = None, deadline: float | None = None, names=None
) -> list[Graded]:
    """The numbers checks of ``labs`` (only those in ``names``, if given), each lab's tasks
    in a worker of its own, side by side; ``hung``, if given, receives ``{lab: {function:
    why}}`` for the functions that hung. At ``deadline`` the workers are stopped and their
    tasks not yet run fail."""
    graded, jobs = [], []
    for lab in labs:
        checks = [
            c for c in CHECKS if c.lab == lab and gradable(c) and (names is None or c.name in names)
        ]
        path = folder / f"{lab}.py"
        if not path.is_file():
            missing = Result(False, f"no {lab}.py in the submission: the {lab} lab scores 0")
            graded += [Graded(c, missing) for c in checks]
            continue
        needed = {tid for c in checks for tid in [*c.tasks, *sealed_twins(c)]}
        jobs.append((lab, checks, [t for tid, t in TASKS[lab].items() if tid in needed], path))
    outputs = run_many(
        [(lab, str(path), tasks) for lab, _, tasks, path in jobs], hung=hung, deadline=deadline
    )
    data = grading_data()  # once, for every lab
    for (lab, checks, _, _), results in zip(jobs, outputs):
        graded += judge_worker(lab, checks, results, data)
    return graded


def grading_data() -> tuple[dict, dict, dict]:
    """What the judges compare with: the expected outputs, the known mistakes', the forms."""
    return tuple(json.loads(p.read_text()) for p in (EXPECTED, MISTAKES, FORMS))


def judge_worker(lab: str, checks, results: dict, data=None) -> list[Graded]:
    """``checks`` of ``lab`` judged on what one worker handed back (``run_many``'s results):
    each task's outputs rebuilt to the reference's form (``forms.conform_results``) first.
    ``data``: :func:`grading_data`, if the caller has it already."""
    expected, mistakes, forms = data or grading_data()
    results = conform_results(results, forms[lab])
    return judge_numbers(lab, checks, results, expected[lab], mistakes.get(lab, {}))


def judge_numbers(lab: str, checks, results: dict, expected: dict, mistakes: dict) -> list[Graded]:
    """``checks`` of ``lab`` judged on a worker's ``results`` (``run_many``'s, per task, each
    rebuilt to the reference's form by ``forms.conform_results``)."""
    graded = []
    for check in checks:
        try:
            result = check.judge(results, expected, check)
        except MalformedError as exc:  # a part of the outputs not of the reference's form
            result = Result(False, str(exc))
        except KeyError as exc:
            result = Result(False, f"your outputs hold no {exc}")
        except Exception as exc:  # noqa: BLE001 - a malformed output must not stop grading
            result = Result(False, f"could not read your outputs ({type(exc).__name__})")
        if result.passed and sealed_twins(check):
            result = judge_on_sealed_twins(check, results, expected) or result
        graded.append(Graded(check, result))
    where = where_it_differs(lab, graded)
    return [explained(g, where, results, mistakes) for g in graded]


def explained(g: Graded, where: str, results: dict, mistakes: dict) -> Graded:
    """``g``, if it is a visible check that failed on the handout's batch, with what can be
    said of its failure: where the difference starts (``where``, for a check of
    update_rule that returned), then, last, the known mistake its outputs are."""
    if g.result.passed or g.check.visibility != "visible" or g.result.message == SEALED_ONLY:
        return g
    returned = all((results.get(t) or {}).get("outputs") is not None for t in g.check.tasks)
    said = g.result.message
    if where and returned and function_of(g.check) == "update_rule":
        said += where
    said += name_the_mistake(g.check, results, mistakes)
    return Graded(g.check, replace(g.result, message=said))


# The student function each kind of task calls (a task of kind "function" or "returns"
# names its own).
KIND_FUNCTION = {
    "loss_pi": "loss_pi_fn",
    "loss_v": "loss_v_fn",
    "update": "update_rule",
    "kl": "kl_fn",
    "fvp": "fisher_vector_product",
    "cg": "conjugate_gradient",
}


def function_of(check: Check) -> str | None:
    """The one student function whose outputs ``check`` judges; None if it judges several."""
    tasks = TASKS[check.lab]
    found = {tasks[t].get("function") or KIND_FUNCTION[tasks[t]["kind"]] for t in check.tasks}
    return found.pop() if len(found) == 1 else None


def where_it_differs(lab: str, graded: list[Graded]) -> str:
    """The sentence that tells a failed update check where the difference starts: the
    first of the lab's functions that update_rule builds on (in the order the lab declares
    them, the order of the algorithm's steps) whose own checks failed, or, when every one
    of them was judged and passed, update_rule itself; "" when neither can be said."""
    building_blocks = [f for f in get_lab(lab).functions if f != "update_rule"]
    judged = {function_of(g.check) for g in graded}
    failed = {function_of(g.check) for g in graded if not g.result.passed}
    first = next((f for f in building_blocks if f in failed), None)
    if first:
        return (
            " The first of your functions that differs from the reference, in the order "
            f"of the algorithm's steps, is {first} (its own checks fail): fix it first."
        )
    if judged >= set(building_blocks):
        return (
            f" Your {', '.join(building_blocks)} pass their own checks: the difference is "
            "in update_rule itself (what it hands them, the order it calls them in, or its "
            "own steps)."
        )
    return ""


def sealed_twins(check: Check) -> list[str]:
    """The ids of the sealed twins of ``check``'s tasks (grader/cases.py, ``SEALED``) that
    it is judged on as well: a visible check's, outside the student handout."""
    return [] if HANDOUT.is_file() else check.sealed_tasks()


def judge_on_sealed_twins(check: Check, results: dict, expected: dict) -> Result | None:
    """None if ``check`` passes on its sealed twins too; otherwise its failure, in words that
    show nothing of the sealed values (students never see those batches' outputs)."""

    def twins(by_id: dict) -> dict:
        return {tid: by_id[SEALED + tid] for tid in check.tasks if SEALED + tid in by_id}

    if passes(check, twins(results), twins(expected)):
        return None
    return Result(False, SEALED_ONLY)


# The failure of a visible check on its sealed twins only: no value, and no mistake named
# (the mutants' outputs are known on the handout's batches only).
SEALED_ONLY = (
    "right on the handout's batch, but not on the autograder's own batch of the same kind, "
    "whose values are not shown: a mistake that the handout's batch happens not to reveal "
    "(the other checks' messages may say more), or code that depends on which batch it is "
    "given"
)


def name_the_mistake(check: Check, results: dict, mistakes: dict) -> str:
    """The known mistake the student's outputs on ``check`` are, if exactly one fits, as a
    sentence; "" when none or several do.

    Each mutant of the self-test was run on the visible checks' tasks
    (``data/mistakes.json``), and its ``checks`` are the visible checks its
    outputs can be judged on. A mutant fits when the student's outputs pass
    every one of those checks with the mutant's outputs in place of the
    reference's, ``check`` among them: the code behaves as that mistake does
    wherever the handout can see, not just on one coarse value (an iteration
    count, β's branch) that other mistakes share.
    """
    by_name = {c.name: c for c in CHECKS}

    def fits(mutant) -> bool:
        return check.name in mutant["checks"] and all(
            passes(by_name[name], results, mutant["outputs"]) for name in mutant["checks"]
        )

    fitting = [mutant for mutant in mistakes.values() if fits(mutant)]
    if len(fitting) != 1:
        return ""
    return (
        " Your outputs here are exactly what code with this mistake gives: " + fitting[0]["mistake"]
    )


NOT_YET = "not graded: the grading stopped before this check"


def grade(
    folder,
    labs=DEFAULT_LABS,
    only: str | None = None,
    envs=None,
    progress=None,
    say=None,
    deadline: float | None = None,
    on_part=None,
) -> list[Graded]:
    """Grade the submission folder ``folder`` (holding <lab>.py files, or notebooks).

    ``only`` is None (everything), ``"numbers"`` or ``"curves"``; ``envs``
    limits the curve checks to some envs (None: each lab's own), ``progress(job, result)`` hears of
    each training run as it ends, and ``say(line)`` of each part as it starts.
    Each lab's numbers checks come first, then its curve checks, lab by lab.

    ``deadline`` (a ``time.monotonic()`` value) bounds the whole grading: what is still
    running then is stopped, and every check not graded by then fails as
    ``OUT_OF_TIME``. ``on_part(graded)``, if given, hears the whole report after each
    part (the numbers, then each lab's curves), the checks still to come failed as
    ``NOT_YET``, so that a grading killed at any moment has left a report behind.
    """
    say = say or (lambda line: None)
    # Workers run from the repo root: a path relative to here would not be found there.
    folder = Path(folder).resolve()
    labs = list(dict.fromkeys(labs))  # a lab named twice is graded once
    code_labs = [lab for lab in labs if lab in LABS]
    plan = planned(labs, code_labs, only, envs)
    done: dict[str, Graded] = {}
    hung: dict = {}  # lab -> its functions that hung in the numbers checks
    prerequisites: list[Graded] = []  # checks graded only for the others' ``requires``

    def report(pending: str) -> list[Graded]:
        out = [done.get(c.name) or Graded(c, Result(False, pending)) for c in plan]
        out = with_requirements(out, prerequisites)
        return sorted(out, key=lambda g: labs.index(g.check.lab))

    def part_done(graded) -> None:
        done.update({g.check.name: g for g in graded})
        if on_part:
            on_part(report(NOT_YET))

    if only in (None, "numbers") and code_labs:
        n = sum(c.lab in code_labs for c in CHECKS if gradable(c))
        say(f"{', '.join(code_labs)}: {n} numbers checks on frozen batches (seconds)")
        part_done(grade_numbers(folder, code_labs, hung, deadline))
    needed = {n for c in plan for n in c.requires} - {c.name for c in plan}
    if only == "curves" and code_labs and needed and not HANDOUT.is_file():
        # A curve counts only where the update passes: graded, though not reported.
        say(f"{', '.join(code_labs)}: the update checks that the curves count on")
        prerequisites += grade_numbers(folder, code_labs, hung, deadline, names=needed)
    if only in (None, "curves") and code_labs:
        checks = [(lab, e) for lab in code_labs for e in lab_envs(lab, envs)]
        say(
            f"learning curves: {len(checks) * len(SEEDS)} training runs of "
            f"{', '.join(code_labs)} on {len({e for _, e in checks})} env(s), each line below "
            "as one ends (a few minutes)"
        )
        for lab in code_labs:  # lab by lab, so that each lab's curves are reported once done
            if deadline is not None and time.monotonic() > deadline:
                break
            verdicts = grade_curves(
                folder, [lab], envs, progress, proven_hangs=set(hung), deadline=deadline
            )
            part_done(Graded(c, verdicts[c.name]) for c in CURVE_CHECKS if c.name in verdicts)
    if only in (None, "numbers"):
        for notebook in [NOTEBOOKS[lab] for lab in labs if lab in NOTEBOOKS]:
            if HANDOUT.is_file():
                raise ValueError(
                    f"{notebook.title} is graded by the autograder, which alone holds its "
                    "answers; the notebook's own check cells check each answer's form"
                )
            if deadline is not None and time.monotonic() > deadline:
                break
            verdicts = grade_notebook(notebook, folder)
            part_done(Graded(c, Result(*verdicts[c.name])) for c in notebook.checks)
    return report(OUT_OF_TIME)


def with_requirements(graded: list[Graded], prerequisites=()) -> list[Graded]:
    """``graded``, each check that passed but whose ``requires`` did not (among ``graded``
    and ``prerequisites``) failed, saying so. A requirement not graded in this run (a hidden
    check, in the student handout) leaves the check's verdict as it is, with a word on it."""
    by_name = {g.check.name: g for g in [*graded, *prerequisites]}
    out = []
    for g in graded:
        failed = [n for n in g.check.requires if n in by_name and not by_name[n].result.passed]
        unseen = [n for n in g.check.requires if n not in by_name]
        if g.result.passed and failed:
            g = Graded(
                g.check,
                replace(
                    g.result,
                    passed=False,
                    message=f"{g.result.message}. It counts only once {' and '.join(failed)} "
                    "passes, and that check failed: fix it first",
                    blocked_by=tuple(failed),
                ),
            )
        elif g.result.passed and unseen:
            g = Graded(
                g.check,
                replace(
                    g.result,
                    message=f"{g.result.message} (the autograder counts it only once "
                    f"{' and '.join(unseen)} passes too)",
                ),
            )
        out.append(g)
    return out


def planned(labs, code_labs, only: str | None, envs) -> list[Check]:
    """The checks :func:`grade` grades, in its order."""
    plan: list[Check] = []
    if only in (None, "numbers"):
        plan += [c for c in CHECKS if c.lab in code_labs and gradable(c)]
    if only in (None, "curves"):
        curves = {check_name(lab, e) for lab in code_labs for e in lab_envs(lab, envs)}
        plan += [c for c in CURVE_CHECKS if c.name in curves]
    if only in (None, "numbers"):
        plan += [c for lab in labs if lab in NOTEBOOKS for c in NOTEBOOKS[lab].checks]
    return plan


def public_message(g: Graded) -> str:
    if g.result.passed:
        return "passed" if g.check.visibility == "hidden" else f"passed: {g.result.message}"
    if g.check.visibility == "hidden":
        return "failed (hidden check: no details)"
    return f"failed: {g.result.message}"


MAX_CHECK_OUTPUT = 4000  # characters of one check's output
# Bytes of results.json as write_reports writes it (Gradescope's limit is 1 MB). The JSON is
# ASCII, so a character that it escapes (an emoji: 12 bytes) counts for all its bytes.
MAX_REPORT_BYTES = 950_000


def report_bytes(report) -> int:
    """The bytes ``report`` takes as write_reports writes it."""
    return len(json.dumps(report, indent=2)) + 1


def cut_to(text: str, most: int) -> str:
    """``text``, cut (with "…") so that it takes at most ``most`` bytes as JSON."""
    if len(json.dumps(text)) <= most:
        return text
    low, high = 0, len(text)  # the longest prefix that fits, by bisection
    while low < high:
        mid = (low + high + 1) // 2
        low, high = (mid, high) if len(json.dumps(text[:mid] + "…")) <= most else (low, mid - 1)
    return text[:low] + "…"


def gradescope_json(graded: list[Graded], note: str | None = None) -> dict:
    """Gradescope's results.json: a total and one entry per check (and ``note``, if given,
    as the output above them). Every text is valid UTF-8 and bounded, and the whole within
    MAX_REPORT_BYTES: where the texts would pass it, each is cut to an equal share. Then
    each curve check's picture is embedded in its output (as html), in order, while the
    pictures fit ``curve_picture.PICTURES_BUDGET`` and the report its limit."""
    tests = [
        {
            "name": g.check.name,
            "score": g.score,
            "max_score": g.check.points,
            "status": "passed" if g.result.passed else "failed",
            "output": clean_text(
                public_message(g) + f"\nChecks: {g.check.description()}.", MAX_CHECK_OUTPUT
            ),
            "visibility": "visible",  # hidden checks show their name and score, never the details
        }
        for g in graded
    ]
    out = {"score": sum(g.score for g in graded), "tests": tests}
    if note:
        out["output"] = clean_text(note, MAX_CHECK_OUTPUT)
    holders = [*tests, out] if note else tests  # each dict with an "output"
    if report_bytes(out) > MAX_REPORT_BYTES:
        empty = report_bytes({**out, "output": "", "tests": [{**t, "output": ""} for t in tests]})
        share = (MAX_REPORT_BYTES - empty) // len(holders) + 2  # the quotes are in ``empty``
        for holder in holders:
            holder["output"] = cut_to(holder["output"], share)
    budget = curve_picture.PICTURES_BUDGET
    for g, test in zip(graded, tests):
        picture = g.result.picture
        if not picture or curve_picture.embedded_size(picture) > budget:
            continue
        text = test["output"]
        test.update(output=curve_picture.html(text, picture), output_format="html")
        if report_bytes(out) <= MAX_REPORT_BYTES:
            budget -= curve_picture.embedded_size(picture)
        else:  # no room left for it: the text alone
            test["output"] = text
            del test["output_format"]
    return out


def summary(graded: list[Graded]) -> dict:
    """A short machine-readable summary: scores per lab and the failed checks."""
    out = {
        "score": sum(g.score for g in graded),
        "max_score": sum(g.check.points for g in graded),
        "labs": {},
    }
    for lab in sorted({g.check.lab for g in graded}):
        mine = [g for g in graded if g.check.lab == lab]
        out["labs"][lab] = {
            "score": sum(g.score for g in mine),
            "max_score": sum(g.check.points for g in mine),
            "failed": [g.check.name for g in mine if not g.result.passed],
        }
    return out


def table(graded: list[Graded]) -> str:
    width = max(len(g.check.name) for g in graded)
    lines = [f"{'check':<{width}}  {'points':>9}  result"]
    for g in graded:
        lines.append(
            f"{g.check.name:<{width}}  {g.score:>4g}/{g.check.points:<4g}  {public_message(g)}"
        )
    s = summary(graded)
    names = {g.check.name for g in graded}
    for lab, info in s["labs"].items():
        missing = left_out(lab, names)
        lines.append(
            f"{lab}: {info['score']:g} / {info['max_score']:g}"
            + (f" of the checks graded here; not graded here: {missing}" if missing else "")
        )
        lines += [f"  {line}" for line in hidden_elsewhere(lab, names)]
    failed_hidden = sum(1 for g in graded if not g.result.passed and g.check.visibility == "hidden")
    verdict = (
        "every check passed"
        if all(g.result.passed for g in graded)
        else f"{sum(not g.result.passed for g in graded)} check(s) failed"
        + (f", {failed_hidden} of them hidden" if failed_hidden else "")
    )
    lines.append(f"total: {s['score']:g} / {s['max_score']:g} ({verdict})")
    return "\n".join(lines)


def hidden_elsewhere(lab: str, graded_names: set) -> list[str]:
    """A line for each hidden check of ``lab`` that only the autograder grades (the student
    handout holds no expected value of theirs): its name, points and what it tests."""
    return [
        f"hidden, graded by the autograder: {c.name} ({c.points:g} points): {c.description()}"
        for c in CHECKS
        if c.lab == lab and c.name not in graded_names and not gradable(c)
    ]


def left_out(lab: str, graded_names: set) -> str:
    """What of ``lab``'s points this run did not grade, and why, as a phrase ("" if none):
    the hidden checks in the student handout, and the parts that --only or --env left out."""
    parts = []
    numbers = [c for c in CHECKS if c.lab == lab and c.name not in graded_names]
    hidden = sum(c.points for c in numbers if not gradable(c))
    if hidden:
        parts.append(f"{hidden:g} points of hidden checks, which run in the autograder")
    skipped = sum(c.points for c in numbers if gradable(c))
    if skipped:
        parts.append(f"{skipped:g} points of numbers checks (not run: --only curves)")
    curves = sum(c.points for c in CURVE_CHECKS if c.lab == lab and c.name not in graded_names)
    if curves:
        parts.append(f"{curves:g} points of learning curves (not run: --only numbers, or --env)")
    return "; ".join(parts)


def report_files(out) -> tuple[Path, Path, Path]:
    """What :func:`write_reports` writes for ``out``: results.json itself, its summary
    (``<stem>_summary.json``) and the folder of the curve checks' PNGs (``<stem>_curves/``)."""
    out = Path(out)
    return out, out.with_name(out.stem + "_summary.json"), out.with_name(out.stem + "_curves")


def pictures_folder(out) -> Path:
    return report_files(out)[2]


def move_reports(src, dst, keep: bool = False) -> None:
    """The reports written for ``src`` put where they would be for ``dst``, moved (copied
    with ``keep``); results.json last, since it being there means the grading is done. A
    picture folder already at ``dst`` is replaced, so no picture of an older grading stays."""
    (src_json, *src_rest), (dst_json, *dst_rest) = report_files(src), report_files(dst)
    Path(dst_json).parent.mkdir(parents=True, exist_ok=True)
    for a, b in [*zip(src_rest, dst_rest), (src_json, dst_json)]:
        if b.is_dir():
            shutil.rmtree(b)
        if a.is_dir() and keep:
            shutil.copytree(a, b)
        elif a.exists():
            (shutil.copyfile if keep else os.replace)(a, b)


def write_reports(graded: list[Graded], out: str, note: str | None = None) -> None:
    """results.json (Gradescope's) and its summary at ``out``, each replaced whole: a reader,
    or a grading killed while writing, sees the old report or the new one; each curve
    check's picture in :func:`pictures_folder`, as ``<lab>_<env>.png`` (the folder holds
    this report's pictures only)."""
    results, summary_path, pictures = report_files(out)
    results.parent.mkdir(parents=True, exist_ok=True)
    if pictures.is_dir():
        shutil.rmtree(pictures)
    for g in graded:
        if g.result.picture:
            pictures.mkdir(exist_ok=True)
            lab, _, env_id = g.check.name.split("/")
            (pictures / f"{lab}_{env_id}.png").write_bytes(g.result.picture)
    for path, report in (
        (results, gradescope_json(graded, note)),
        (summary_path, summary(graded)),
    ):
        partial = path.with_name(path.name + ".part")
        partial.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        os.replace(partial, path)
