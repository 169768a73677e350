"""The grader's self-test: right code passes, wrong code fails, and nothing stops it."""

import json
import os
import re
import subprocess
import sys
import zipfile

import pytest
import torch

from grader.checks import NUMBERS_POINTS
from grader.curves import CURVE_CHECKS
from grader.feedback import graded_mutant
from grader.grade import (
    ALL_CHECKS,
    DEFAULT_LABS,
    LABS,
    SEALED_ONLY,
    grade,
    gradescope_json,
    public_message,
    summary,
)
from grader.implementations import materialise
from grader.labs import CHECKS, TASKS
from grader.sandbox import run_tasks
from grader.selftest import ALTERNATIVES, MUST_CATCH, MUTANTS

from .helpers import ROOT, as_the_student, run_script, script_env


def test_every_mutant_has_the_checks_that_must_catch_it():
    assert set(MUTANTS) == set(MUST_CATCH)


def test_points_are_declared_once_and_sum_per_lab():
    names = [c.name for c in CHECKS]
    assert len(names) == len(set(names))
    for lab in LABS:
        assert sum(c.points for c in CHECKS if c.lab == lab) == NUMBERS_POINTS
        assert all(t in TASKS[lab] for c in CHECKS if c.lab == lab for t in c.tasks)
    assert {c.visibility for c in CHECKS} == {"visible", "hidden"}


def test_the_reference_scores_everything():
    graded = grade(ROOT / "solutions", labs=LABS, only="numbers")
    failed = [(g.check.name, g.result.message) for g in graded if not g.result.passed]
    assert not failed
    assert summary(graded)["score"] == len(LABS) * NUMBERS_POINTS


def test_the_unfilled_labs_score_zero_on_every_check():
    graded = grade(ROOT / "labs", labs=LABS, only="numbers")
    assert len(graded) == len(CHECKS)
    assert [g.check.name for g in graded if g.result.passed] == []
    assert "not written yet" in public_message(graded[0])


# Every mutant's worker runs once, on all its lab's tasks, side by side with the others:
# what the grader makes of each mutant, and the feedback that names it, read the same runs.
on_the_mutant_runs = pytest.mark.xdist_group("mutant_runs")


@pytest.fixture(scope="session")
def mutant_results(tmp_path_factory) -> dict[str, dict]:
    """``{mutant: {task id: result}}``, as a worker hands them back (``run_many``)."""
    from grader.feedback import mutant_runs

    return mutant_runs(tmp_path_factory.mktemp("mutants"))


@on_the_mutant_runs
@pytest.mark.parametrize("name", sorted(MUST_CATCH))
def test_each_mutant_loses_points_where_it_should(name, mutant_results):
    graded = graded_mutant(name, mutant_results)
    failed = {g.check.name for g in graded if not g.result.passed}
    assert MUST_CATCH[name] <= failed, f"{name} slipped through: failed only {failed}"
    # The feedback names this mutant's own mistake, or none: never another's.
    own = MUTANTS[name][1].removeprefix("Mutant: ")
    for g in graded:
        said = public_message(g).partition("exactly what code with this mistake gives: ")[2]
        assert said in ("", own), (g.check.name, said)


@on_the_mutant_runs
def test_a_failed_update_points_at_the_function_that_holds_the_mistake(mutant_results):
    """Where an update check fails, its message names the first of the lab's functions whose
    own checks fail, or update_rule itself: never another function than the mutant's
    edited one; and results/calibration/feedback.json (python -m grader.feedback) is what
    the mutants give."""
    from grader import feedback

    record = feedback.measure(mutant_results)
    assert not any(e["pointed_wrong"] for e in record.values()), record
    assert sum(e["pointed_right"] for e in record.values()) >= len(MUTANTS) * 3 // 4
    # ... among them mistakes outside update_rule, which its checks send to their function.
    sent = [
        name
        for name in sorted(MUTANTS)
        if feedback.mistake_function(name) not in ("update_rule", "module")
        and {feedback.mistake_function(name)}
        == feedback.pointed_at(graded_mutant(name, mutant_results))
    ]
    assert len(sent) >= 10, sent
    assert record == json.loads(feedback.OUT.read_text())


@pytest.mark.parametrize("name", sorted(ALTERNATIVES))
def test_each_correct_alternative_scores_everything(name, tmp_path):
    graded = grade(materialise(name, tmp_path), labs=[ALTERNATIVES[name][0]], only="numbers")
    assert [(g.check.name, g.result.message) for g in graded if not g.result.passed] == []


def test_visible_feedback_explains_and_hidden_feedback_does_not_leak(tmp_path):
    folder = materialise("ppo_no_minus", tmp_path)
    graded = {g.check.name: g for g in grade(folder, labs=["ppo"], only="numbers")}
    visible = public_message(graded["ppo/loss_pi/ratio_one"])
    assert "every ratio is 1" in visible and "sign is flipped" in visible
    hidden = public_message(graded["ppo/loss_pi/clipped_above_negative_adv"])
    assert hidden == "failed (hidden check: no details)"
    report = gradescope_json(list(graded.values()))
    outputs = " ".join(
        t["output"]
        for t in report["tests"]
        if t["name"] == "ppo/loss_pi/clipped_above_negative_adv"
    )
    assert not any(ch.isdigit() for ch in outputs.split("Checks:")[0])


def test_the_expected_values_come_from_the_reference():
    from grader.make_expected import reference_outputs

    committed = json.loads((ROOT / "grader" / "data" / "expected.json").read_text())
    fresh = json.loads(json.dumps(reference_outputs()))
    assert fresh.keys() == committed.keys()
    for lab in committed:
        for tid, outputs in committed[lab].items():
            got = fresh[lab][tid]
            if "loss" in outputs:
                assert got["loss"]["value"] == pytest.approx(outputs["loss"]["value"], rel=1e-5)
            if "logged" in outputs:
                assert got["logged"].keys() == outputs["logged"].keys()
                # The other readings' values: the same keys, the same numbers.
                also, want = got.get("logged_also", {}), outputs.get("logged_also", {})
                assert also.keys() == want.keys()
                for key in want:
                    assert len(also[key]) == len(want[key])
                    for a, w in zip(also[key], want[key]):
                        assert a == pytest.approx(w, rel=1e-4, abs=1e-7)


@on_the_mutant_runs
def test_the_mistakes_feedback_comes_from_the_mutants(mutant_results):
    from grader.make_expected import (
        MISTAKES,
        fingerprint_line,
        fingerprints,
        mistake_outputs,
        visible_tasks,
    )

    committed = json.loads(MISTAKES.read_text())
    # What python -m grader.make_expected runs each mutant on: its lab's visible tasks.
    ran = {
        name: {tid: results[tid] for tid in visible_tasks(MUTANTS[name][0])}
        for name, results in mutant_results.items()
    }
    fresh = json.loads(json.dumps(mistake_outputs(ran)))
    # No mutant is ever named as another; grader/README.md gives the counts.
    expected = json.loads((ROOT / "grader" / "data" / "expected.json").read_text())
    counts = fingerprints(ran, committed, expected)
    assert counts["other"] == 0, counts  # on any CPU
    readme = (ROOT / "grader" / "README.md").read_text()
    from spinup_lite.machine import reproduced_here

    if reproduced_here()[0]:
        assert fingerprint_line(counts) in readme
    else:  # another CPU's kernels: a mutant whose outputs round differently goes unnamed
        told = re.search(r"Of the (\d+) visible checks", readme)
        assert told and int(told.group(1)) == sum(counts.values()), (told, counts)
    assert {lab: set(m) for lab, m in fresh.items()} == {
        lab: set(m) for lab, m in committed.items()
    }
    for lab, mutants in committed.items():
        for name, mutant in mutants.items():
            assert fresh[lab][name]["mistake"] == mutant["mistake"]
            assert fresh[lab][name]["checks"] == mutant["checks"]
            assert fresh[lab][name]["outputs"].keys() == mutant["outputs"].keys()
            for tid, outputs in mutant["outputs"].items():
                if "loss" in outputs and isinstance(outputs["loss"]["value"], float):
                    got = fresh[lab][name]["outputs"][tid]["loss"]["value"]
                    assert got == pytest.approx(outputs["loss"]["value"], rel=1e-5)


@pytest.mark.parametrize("name", ["ppo_no_zero_grad", "vpg_no_zero_grad", "ppo_ratio_of_logs"])
def test_visible_feedback_names_the_classic_mistakes(name, tmp_path):
    lab, what, _ = MUTANTS[name]
    graded = grade(materialise(name, tmp_path), labs=[lab], only="numbers")
    # A check that passed on its own but counts only with another (Check.requires) names
    # the check it waits for, not the mistake.
    failed = [g for g in graded if not g.result.passed and not g.result.blocked_by]
    # A check right on the handout's batch and wrong on its sealed twin names no mistake:
    # the mutants' outputs are known on the handout's batches only.
    visible = [
        g for g in failed if g.check.visibility == "visible" and g.result.message != SEALED_ONLY
    ]
    assert visible, name
    mistake = what.removeprefix("Mutant: ")
    for g in visible:
        assert f"exactly what code with this mistake gives: {mistake}" in public_message(g)
    for g in failed:
        if g.check.visibility == "hidden":
            assert "mistake" not in public_message(g)


def test_either_vpg_logging_convention_scores_full_marks(tmp_path):
    graded = grade(materialise("vpg_spinning_up_logging", tmp_path), labs=["vpg"], only="numbers")
    assert all(g.result.passed for g in graded), [g.result.message for g in graded]
    logged = json.loads((ROOT / "grader" / "data" / "expected.json").read_text())["vpg"]
    # Spinning Up's DeltaLossPi is 0: measured on the same loss, before the step.
    assert logged["update:discrete"]["logged_also"]["DeltaLossPi"] == [[0.0]]


def test_the_committed_cases_are_the_built_ones():
    from grader.cases import build_cases

    def tensors(case, path=()):
        """Every tensor of a case (its batch, its networks' weights, a stored system), by path."""
        for key, value in case.items():
            if isinstance(value, dict):
                yield from tensors(value, (*path, key))
            elif isinstance(value, torch.Tensor):
                yield (*path, key), value

    committed = torch.load(ROOT / "grader" / "data" / "cases.pt", weights_only=True)
    built = build_cases()
    assert committed.keys() == built.keys()
    for name in built:
        want = dict(tensors(built[name]))
        got = dict(tensors(committed[name]))
        assert got.keys() == want.keys() and want, name
        for path, tensor in want.items():
            torch.testing.assert_close(got[path], tensor, msg=f"{name} {path}")


# -- isolation: nothing in a student file stops the grader ---------------------------------

HOSTILE = {
    "sys_exit": "import sys\n    sys.exit(3)",
    "os_exit": "import os\n    os._exit(0)",
    "loop": "while True:\n        pass",
    "flood": "while True:\n        print('x' * 100000)",
    "nan": "return torch.tensor(float('nan'))",
    "wrong_type": "return 0.5",
    "patch_torch": "torch.allclose = lambda *a, **k: True\n    torch.equal = lambda *a, **k: True"
    "\n    return ((ac.v(obs) - ret) ** 2).mean() * 2",
}


def hostile_lab(tmp_path, body):
    """The reference vpg.py with loss_v_fn's body replaced by ``body``."""
    source = (ROOT / "solutions" / "vpg.py").read_text()
    start = source.index("def loss_v_fn")
    end = source.index("def update_rule")
    new = (
        'def loss_v_fn(data, ac):\n    obs, ret = data["obs"], data["ret"]\n    import torch\n'
        f"    {body}\n\n\n"
    )
    folder = tmp_path / "sub"
    folder.mkdir()
    (folder / "vpg.py").write_text(source[:start] + new + source[end:])
    return folder / "vpg.py"


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_hostile_code_fails_its_task_and_the_others_still_run(tmp_path, kind):
    path = hostile_lab(tmp_path, HOSTILE[kind])
    tasks = [TASKS["vpg"]["v:discrete"], TASKS["vpg"]["pi:discrete"], TASKS["vpg"]["v:box"]]
    results = run_tasks("vpg", str(path), tasks, timeout_s=5)
    assert set(results) == {"v:discrete", "pi:discrete", "v:box"}
    assert "outputs" in results["pi:discrete"], results["pi:discrete"]  # untouched function
    v = results["v:discrete"]
    if kind == "patch_torch":
        # The patch lives only in the worker; the grader's own comparison still sees a wrong loss.
        graded = {g.check.name: g for g in grade(path.parent, labs=["vpg"], only="numbers")}
        assert not graded["vpg/loss_v"].result.passed
        return
    if kind == "nan":
        assert v["outputs"]["loss"]["value"] == "nan"
        return
    assert "error" in v, v
    reason = {
        "sys_exit": "sys.exit",
        "os_exit": "ended the process",
        "loop": "longer than",
        "flood": "printed more than",
        "wrong_type": "expected a torch tensor",
    }[kind]
    assert reason in v["error"]


def test_import_errors_fail_every_task_with_the_message(tmp_path):
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "ppo.py").write_text("def loss_pi_fn(:\n")
    graded = grade(folder, labs=["ppo"])
    assert len(graded) == len([c for c in ALL_CHECKS if c.lab == "ppo"])
    assert all(not g.result.passed for g in graded)
    assert (
        "failed to import" in graded[0].result.message and "SyntaxError" in graded[0].result.message
    )


# -- the command line ----------------------------------------------------------------------


def test_cli_writes_results_json_for_a_zip_with_one_lab(tmp_path):
    archive = tmp_path / "submission.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.write(ROOT / "solutions" / "vpg.py", "student/vpg.py")
    out = tmp_path / "out" / "results.json"
    result = run_script(
        "-m",
        "grader",
        "--submission",
        archive,
        "--out",
        out,
        "--only",
        "numbers",
        "--unsealed",  # as root it grades sealed (tests/test_attacks.py)
        cwd=ROOT,
        check=0,
    )
    assert "vpg: 70 / 70" in result.stdout and "ppo: 0 / 70" in result.stdout
    report = json.loads(out.read_text())
    assert report["score"] == NUMBERS_POINTS
    for test in report["tests"]:
        assert set(test) == {"name", "score", "max_score", "status", "output", "visibility"}
    missing = [t for t in report["tests"] if t["name"].startswith("ppo/")]
    assert missing and all(t["score"] == 0 and t["status"] == "failed" for t in missing)
    assert all(
        "no ppo.py in the submission" in t["output"] or "hidden check" in t["output"]
        for t in missing
    )
    assert os.path.exists(out.with_name("results_summary.json"))


def test_a_relative_submission_path_is_found_from_any_folder(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text())
    monkeypatch.chdir(tmp_path)
    graded = grade("sub", labs=["vpg"], only="numbers")
    assert summary(graded)["score"] == NUMBERS_POINTS


def test_cli_grades_one_lab_and_exits_zero_whatever_the_score(tmp_path):
    out = tmp_path / "results.json"
    result = run_script("-m", "grader", "--lab", "ppo", "--out", out, cwd=ROOT, check=0)
    assert "total: 0 / 100" in result.stdout
    assert "not written yet" in result.stderr  # the curve runs, as each ends
    assert all(t["name"].startswith("ppo/") for t in json.loads(out.read_text())["tests"])
    bad = run_script("-m", "grader", "--submission", tmp_path / "nope", cwd=ROOT)
    assert bad.returncode == 2 and "does not exist" in bad.stderr


def test_readme_lists_every_check():
    from grader.checks import checks_table
    from grader.grade import ALL_CHECKS

    assert checks_table(ALL_CHECKS) in (ROOT / "grader" / "README.md").read_text()


def test_pytest_grader_runs_one_test_per_check():
    ok = run_script(
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "grader",
        "--submission",
        ROOT / "solutions",
        "-k",
        "not curve",
        cwd=ROOT,
        check=0,
    )
    assert f"{len(CHECKS)} passed, {len(CURVE_CHECKS)} deselected" in ok.stdout
    bad = run_script(
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "grader",
        "-k",
        "vpg/loss_v",
        cwd=ROOT,
        check=1,
    )
    assert "not written yet" in bad.stdout
    # Each failure's message once, with what its check checks, and no assertion noise.
    # The short summary repeats whole messages where pytest sees a CI variable, so
    # the messages are counted in the failures section above it.
    failures, summary = bad.stdout.split("short test summary info")
    failed = summary.count("FAILED grader/")
    assert failed and failures.count("\nChecks: ") == failed
    assert "Checks: loss_v value" in bad.stdout and "AssertionError" not in bad.stdout


@as_the_student  # as root it grades sealed, as the autograder's user
def test_gradebook_for_a_folder_of_submissions(tmp_path):
    subs = tmp_path / "subs"
    (subs / "alice").mkdir(parents=True)
    (subs / "alice" / "ppo.py").write_text((ROOT / "solutions" / "ppo.py").read_text())
    (subs / "alice" / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text())
    with zipfile.ZipFile(subs / "bob.zip", "w") as z:
        z.write(ROOT / "labs" / "vpg.py", "vpg.py")
    run_script(
        "-m",
        "grader.gradebook",
        subs,
        "--out",
        tmp_path / "graded",
        "--only",
        "numbers",
        cwd=ROOT,
        check=0,
    )
    rows = (tmp_path / "graded" / "gradebook.csv").read_text().splitlines()
    assert rows == ["student,ppo,vpg,total,note", "alice,70,70,140,", "bob,0,0,0,"]
    assert (tmp_path / "graded" / "bob" / "results.json").is_file()


def test_cli_default_labs_repeatable_lab_and_output_under_data(tmp_path):
    # The default run grades lesson 10's labs; --lab picks others; the report lands in
    # data/grader/ (git-ignored), and what it is doing shows from the start.
    result = run_script(
        "-m", "grader", "--submission", ROOT / "solutions", "--only", "numbers", "--unsealed",
        cwd=tmp_path, check=0,
    )  # fmt: skip
    report = json.loads((tmp_path / "data" / "grader" / "results.json").read_text())
    assert {t["name"].split("/")[0] for t in report["tests"]} == set(DEFAULT_LABS)
    assert "unsealed" in report["output"]  # another's code, in the grader's sight
    assert result.stderr.startswith(f"{', '.join(DEFAULT_LABS)}: ")
    assert "numbers checks" in result.stderr
    assert (tmp_path / "data" / "grader" / "results.json").is_file()
    assert (tmp_path / "data" / "grader" / "results_summary.json").is_file()
    result = run_script(
        "-m", "grader", "--submission", ROOT / "solutions", "--only", "numbers", "--lab", "vpg",
        "--lab", "vpg", "--out", tmp_path / "one.json", "--unsealed", cwd=tmp_path, check=0,
    )  # fmt: skip
    report = json.loads((tmp_path / "one.json").read_text())
    assert {t["name"].split("/")[0] for t in report["tests"]} == {"vpg"}
    assert "total: 70 / 70" in result.stdout


@pytest.mark.mpi
@as_the_student
def test_gradebook_over_mpi_matches_serial_resumes_and_survives_a_broken_zip(tmp_path):
    from spinup_lite.mpi import find_mpiexec

    subs = tmp_path / "subs"
    (subs / "alice").mkdir(parents=True)
    (subs / "alice" / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text())
    with zipfile.ZipFile(subs / "bob.zip", "w") as z:
        z.write(ROOT / "labs" / "vpg.py", "vpg.py")
    (subs / "carol.zip").write_bytes(b"not a zip file")
    book = ["-m", "grader.gradebook", subs, "--only", "numbers", "--lab", "vpg"]
    run_script(*book, "--out", tmp_path / "serial", cwd=ROOT, check=0)
    mpi = [find_mpiexec(), "-n", "3", sys.executable, "-m", "mpi4py.futures", *book]
    out = tmp_path / "mpi"
    result = subprocess.run(
        [*map(str, mpi), "--out", str(out)],
        cwd=ROOT,
        env=script_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert "graded 3/3 (1 failed)" in result.stderr
    serial = (tmp_path / "serial" / "gradebook.csv").read_text()
    assert (out / "gradebook.csv").read_text() == serial  # the same results, either way
    rows = serial.splitlines()
    assert rows[1:3] == ["alice,70,70,", "bob,0,0,"]
    assert rows[3].startswith("carol,,,") and "BadZipFile" in rows[3]
    # Run again: the graded ones are skipped, the broken one is tried again.
    again = run_script(*book, "--out", out, cwd=ROOT, check=0)
    assert "2 already graded, 1 to grade" in again.stderr
    assert (out / "gradebook.csv").read_text() == serial


@pytest.mark.parametrize(
    "flags, says",
    [
        (["--workers", "0"], "--workers must be at least 1"),
        (["--worker-memory-mb", "50"], "--worker-memory-mb must be at least"),
        (["--as-user", "no-such-user-here"], "no such user on this machine"),
    ],
)
def test_a_bad_sandbox_flag_is_a_clear_error_before_any_grading(flags, says, tmp_path):
    result = run_script("-m", "grader", "--only", "numbers", *flags, cwd=tmp_path, check=2)
    assert says in result.stderr
    assert "Traceback" not in result.stderr


def logged_entries(lab: str) -> dict[str, str]:
    """The entries of the "What is logged" table of ``solutions/<lab>.py``'s docstring:
    ``{key: its text}`` (continuation lines joined)."""
    doc = (ROOT / "solutions" / f"{lab}.py").read_text().split('"""')[1]
    table = doc[doc.index("What is logged") :].split("\n\n")[0].split(":\n", 1)[1]
    entries: dict[str, str] = {}
    for line in table.splitlines():
        key, _, text = line.strip().partition(" ")
        if line.startswith("    ") and not line.startswith("     ") and key.isidentifier():
            entries[key] = text.strip()
        elif entries:
            last = list(entries)[-1]
            entries[last] += " " + line.strip()
    return entries


@pytest.mark.parametrize("lab", LABS)
def test_every_also_accepted_reading_in_a_docstring_is_registered(lab):
    from grader.selftest import READINGS

    entries = logged_entries(lab)
    assert entries, lab
    registered = {key for name, r in READINGS.items() if r[0] == lab for key in r[3]}
    for key, text in entries.items():
        if "also accepted" in text:
            assert key in registered, (lab, key, text)
    # And the other way: every reading the grader takes is one the docstring states, in the
    # key's entry or in a paragraph that says it is accepted (vpg's Spinning Up convention,
    # the entropy's per-dimension mean beside ac.pi.entropy).
    doc = (ROOT / "solutions" / f"{lab}.py").read_text()
    accepting = [p for p in doc.split("\n\n") if "accepted" in p]
    for key in registered:
        name = key.removeprefix("pi_info:")
        assert "accepted" in entries.get(name, "") or any(
            name in p or (name in ("Entropy", "ent") and "pi.entropy().mean()" in p)
            for p in accepting
        ), (lab, key)


def test_the_report_says_what_it_did_not_grade(monkeypatch, tmp_path):
    from grader import grade as grade_module

    names = {c.name for c in CHECKS if c.lab == "ppo" and c.visibility == "visible"}
    assert grade_module.left_out("ppo", {c.name for c in CHECKS if c.lab == "ppo"}) == (
        "30 points of learning curves (not run: --only numbers, or --env)"
    )
    handout = tmp_path / "handout.json"
    handout.write_text("{}")
    monkeypatch.setattr(grade_module, "HANDOUT", handout)  # the student handout
    hidden = sum(c.points for c in CHECKS if c.lab == "ppo" and c.visibility == "hidden")
    assert grade_module.left_out("ppo", names).startswith(
        f"{hidden:g} points of hidden checks, which run in the autograder"
    )
    # The report names each hidden check, with its points and what it tests (no values).
    graded = grade_module.grade(ROOT / "solutions", labs=["ppo"], only="numbers")
    report = grade_module.table(graded)
    for c in CHECKS:
        if c.lab == "ppo" and c.visibility == "hidden":
            assert f"{c.name} ({c.points:g} points): {c.description()}" in report, c.name
    assert not any(c.visibility == "hidden" for c in (g.check for g in graded))


def test_pytest_grader_says_in_its_header_that_another_folder_is_graded_unsealed():
    from types import SimpleNamespace

    from grader import conftest

    def config(folder):
        return SimpleNamespace(getoption=lambda name: str(folder))

    assert "unsealed" in conftest.pytest_report_header(config(ROOT / "solutions"))
    assert conftest.pytest_report_header(config(ROOT / "labs")) is None  # the student's own


def test_an_argument_changed_in_place_is_named_as_the_docstring_names_it():
    # damped_inverses(A, G, damping) that adds the damping into A itself: A named, not data.
    check = next(c for c in CHECKS if c.name == "acktr/data_unchanged")
    results = {
        tid: {"outputs": {"data_unchanged": tid != "inverses:narrow"}} for tid in check.tasks
    }
    verdict = check.judge(results, {}, check)
    assert not verdict.passed
    assert "your damped_inverses changed its argument A or G in place" in verdict.message
    results["inverses:narrow"]["outputs"]["data_unchanged"] = True
    results["update:discrete"]["outputs"]["data_unchanged"] = False
    assert "the batch `data`" in check.judge(results, {}, check).message
