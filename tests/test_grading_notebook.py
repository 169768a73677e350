"""Grading the notebooks: answers are read by name, each scored on its own, nothing stops it."""

import json
import re
from fractions import Fraction

import nbformat
import numpy as np
import pytest

from grader import notebook
from grader.grade import grade, summary
from grader.notebook import NOTEBOOKS

from .helpers import ROOT, run_script

NB1 = NOTEBOOKS["notebook1"]
SOLUTION = ROOT / "notebooks" / "solutions" / NB1.filename


def solution_of(graded):
    return ROOT / "notebooks" / "solutions" / graded.filename


def edited(tmp_path, replace: dict, reverse=False):
    """The solution notebook with some code replaced (and its cells in reverse order)."""
    nb = nbformat.read(SOLUTION, as_version=4)
    for cell in nb.cells:
        for old, new in replace.items():
            cell.source = cell.source.replace(old, new)
    (tmp_path / NB1.filename).write_text(nbformat.writes(nb))
    return tmp_path


@pytest.mark.parametrize("lab", NOTEBOOKS)
def test_the_solution_notebook_scores_every_point(lab):
    graded = grade(solution_of(NOTEBOOKS[lab]).parent, labs=[lab])
    assert [g.check.name for g in graded if not g.result.passed] == []
    assert summary(graded)["score"] == 100
    assert len(graded) == len(NOTEBOOKS[lab].points)


@pytest.mark.parametrize("lab", NOTEBOOKS)
def test_the_student_notebook_scores_zero_and_says_what_is_unanswered(lab):
    graded = grade(ROOT / "notebooks", labs=[lab])
    assert graded and all(
        not g.result.passed and "not answered" in g.result.message for g in graded
    )


def test_two_notebooks_grade_side_by_side_and_a_missing_one_scores_zero(tmp_path):
    ng = NOTEBOOKS["notebook_ng"]
    (tmp_path / ng.filename).write_text(solution_of(ng).read_text())
    graded = grade(tmp_path, labs=["notebook1", "notebook_ng"])
    by_lab = {
        lab: [g for g in graded if g.check.lab == lab] for lab in ("notebook1", "notebook_ng")
    }
    assert all(g.result.passed for g in by_lab["notebook_ng"])
    assert by_lab["notebook1"] and all(
        g.result.message == f"no {NB1.filename} in the submission" for g in by_lab["notebook1"]
    )


def test_a_wrong_natural_gradient_costs_its_own_points_and_not_the_answer(tmp_path):
    ng = NOTEBOOKS["notebook_ng"]
    nb = nbformat.read(solution_of(ng), as_version=4)
    for cell in nb.cells:  # F @ g instead of F⁻¹g, and no square root in the step
        cell.source = cell.source.replace(
            "np.linalg.solve(fisher, grad_j)", "fisher @ grad_j"
        ).replace("np.sqrt(2 * delta / (natural_grad", "(2 * delta / (natural_grad")
    (tmp_path / ng.filename).write_text(nbformat.writes(nb))
    graded = {g.check.name: g.result for g in grade(tmp_path, labs=["notebook_ng"])}
    wrong = {name for name, r in graded.items() if not r.passed}
    # The solution's check cells stop at the first wrong answer; the grader reads every name.
    assert {"notebook_ng/natural_grad", "notebook_ng/step_size"} <= wrong
    assert "notebook_ng/grad_j" not in wrong and "notebook_ng/cg_x2" not in wrong
    assert "not within 0.001" in graded["notebook_ng/natural_grad"].message


def test_a_wrong_answer_and_a_crashing_cell_cost_only_their_own_points(tmp_path):
    folder = edited(
        tmp_path,
        {"q_s0_a0 = w0 @ x_s0": "q_s0_a0 = w1 @ x_s0", "q_s1_a1 = w1 @ x_s1": "q_s1_a1 = 1 / 0"},
    )
    graded = {g.check.name: g for g in grade(folder, labs=[NB1.lab])}
    wrong = graded["notebook1/q_s0_a0"].result
    assert not wrong.passed and "not within 0.001 of the answer" in wrong.message
    assert "0.8" not in wrong.message  # the feedback does not give the answer away
    crashed = graded["notebook1/q_s1_a1"].result
    assert not crashed.passed and "its cell raised ZeroDivisionError" in crashed.message
    assert graded["notebook1/grad_w0"].result.passed  # it does not depend on either
    # delta needs q_s1_a1, which is not there: its own cell's error, not the first one's.
    assert "its cell raised NameError" in graded["notebook1/delta"].result.message


def test_each_unanswered_item_says_why_in_its_own_words(tmp_path):
    folder = edited(tmp_path, {"w0_new = w0 + alpha * delta * grad_w0": "w0_new = None"})
    graded = {g.check.name: g.result for g in grade(folder, labs=[NB1.lab])}
    assert graded["notebook1/w0_new"].message == "w0_new is not answered yet: it is still None"
    assert all(r.passed for name, r in graded.items() if name != "notebook1/w0_new")
    stopped = notebook.judge("delta", None, -0.8, {"cells": [], "stopped": "it took too long"})
    assert stopped == (False, "delta was not reached: it took too long")


def answer_forms(name: str, value) -> list[str]:
    """Regular expressions for the obvious ways of writing an answer down: each non-integer
    component to 3-6 decimals (either sign) or as a small fraction, an integer vector as a
    tuple or a list, an integer scalar as "name = k"."""
    flat = [float(x) for x in np.asarray(value, dtype=float).reshape(-1)]
    if all(abs(x - round(x)) < 1e-6 for x in flat):
        ints = [int(round(x)) for x in flat]
        if len(ints) == 1:
            return [rf"\b{name}\s*(=|is)\s*{ints[0]}\b"]
        return [
            re.escape(o) + r",\s*".join(f.format(x) for x in ints) + re.escape(c)
            for f in ("{}", "{}.0")
            for o, c in ("()", "[]")
        ]
    forms = []
    for x in flat:
        if abs(x - round(x)) < 1e-6:
            continue
        forms += [rf"(?<![\d.]){re.escape(f'{abs(x):.{d}f}')}(?!\d)" for d in (3, 4, 5, 6)]
        frac = Fraction(abs(x)).limit_denominator(30)
        if frac.denominator > 1 and abs(float(frac) - abs(x)) < 1e-9:
            forms.append(rf"(?<!\d){frac.numerator}\s*/\s*{frac.denominator}(?!\d)")
            forms.append(re.escape(rf"\frac{{{frac.numerator}}}{{{frac.denominator}}}"))
    return forms


def readable_text(cell) -> str:
    """What a student reads in a cell without running it: all of a Markdown cell, and the
    string literals of a code cell (its messages; its numbers are the problem's data)."""
    if cell.cell_type == "markdown":
        return cell.source
    import ast

    return "\n".join(
        node.value
        for node in ast.walk(ast.parse(cell.source))
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
    )


@pytest.mark.parametrize("lab", NOTEBOOKS)
def test_the_student_notebook_gives_no_answer_away(lab):
    graded = NOTEBOOKS[lab]
    student = nbformat.read(ROOT / "notebooks" / graded.filename, as_version=4)
    answers = json.loads(graded.expected.read_text())["answers"]
    for i, cell in enumerate(student.cells):
        text = readable_text(cell)
        for name, value in answers.items():
            for form in answer_forms(name, value):
                found = re.search(form, text)
                assert not found, (graded.filename, i, name, text[found.start() - 60 : found.end()])
    # No hash of an answer either: a check says whether the answer has the answer's form.
    assert not re.search(r"[0-9a-f]{16}", "\n".join(c.source for c in student.cells))
    checks = re.findall(r'check_form\("(\w+)", \w+, (\([\d, ]*\))\)', "\n".join(
        c.source for c in student.cells
    ))  # fmt: skip
    assert {name for name, _ in checks} == set(answers)
    for name, shape in checks:
        assert np.asarray(answers[name]).shape == eval(shape)  # noqa: S307 - our own literal


def test_a_form_check_passes_the_shape_and_refuses_anything_else(capsys):
    from spinup_lite.answers import check_form

    check_form("delta", -0.8, ())
    check_form("w", np.array([0.1, 0.2]), (2,))
    assert "form ok: w is an array of shape (2,); the autograder grades its value" in (
        capsys.readouterr().out
    )
    for bad, says in [([0.1], "it has shape (1,)"), ("x", "not str"), (float("nan"), "NaN")]:
        with pytest.raises(AssertionError, match=re.escape(says)):
            check_form("delta", bad, ())


@pytest.mark.parametrize("lab", NOTEBOOKS)
def test_the_expected_answers_come_from_the_solution_notebook(lab):
    graded = NOTEBOOKS[lab]
    committed = json.loads(graded.expected.read_text())["answers"]
    assert list(committed) == list(graded.points)
    fresh = notebook.run_notebook(solution_of(graded), graded.points)["answers"]
    for name, value in committed.items():
        np.testing.assert_allclose(fresh[name], value, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("lab", NOTEBOOKS)
def test_the_answer_names_are_the_notebook_source_s(lab):
    from tools.make_notebooks import answer_names

    graded = NOTEBOOKS[lab]
    source = ROOT / "notebooks" / "source" / graded.filename.replace(".ipynb", ".py")
    assert answer_names(source.read_text(encoding="utf-8")) == list(graded.points)


def test_a_hanging_notebook_is_stopped(tmp_path):
    folder = edited(tmp_path, {"q_s0_a0 = w0 @ x_s0": "while True:\n    pass"})
    ran = notebook.run_notebook(folder / NB1.filename, NB1.points, limit_s=15)
    assert "took longer than 15 s" in ran["stopped"]


@pytest.mark.parametrize("lab", NOTEBOOKS)
def test_cli_grades_the_notebook_from_notebooks_by_default(tmp_path, lab):
    out = tmp_path / "results.json"
    result = run_script("-m", "grader", "--lab", lab, "--out", out, cwd=ROOT, check=0)
    assert f"{lab}: 0 / 100" in result.stdout
    assert len(json.loads(out.read_text())["tests"]) == len(NOTEBOOKS[lab].points)
