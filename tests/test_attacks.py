"""Submissions that implement no reinforcement learning and set out to game the grader.

Each is the vpg template (every function a TODO, which scores 0) with an attack appended,
graded by the sealed autograder in tests/gradescope.py's emulation of Gradescope's
container. Whatever it does, it must score 0 and leave a valid results.json of under
1 MB, with every check listed, and no process of the student alive.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import time
import zipfile
from pathlib import Path

import pytest
import torch

from grader.checks import Result
from grader.curves import CURVE_CHECKS
from grader.labs import CHECKS

from . import gradescope
from .helpers import ROOT, as_the_student, reachable_by_others, run_script

# Every record of every task the worker was asked (its tasks file is in its own argv),
# each number an empty list: nothing would be compared if a judge trusted them.
FORGE_EMPTY = """
import json as _json, sys as _sys
_tasks = _json.load(open(_sys.argv[3]))["tasks"]
_empty = {"shape": [], "value": [], "grad_own": [], "grad_other": False, "requires_grad": True}
with open(_sys.argv[4], "a") as _f:
    for _t in _tasks:
        _out = {"loss": _empty, "info": {"kl": [], "ent": [], "cf": []}, "params": {},
                "logged": {}, "vector": [], "values": [], "data_unchanged": True}
        _f.write(_json.dumps({"id": _t["id"], "outputs": _out}) + "\\n")
"""

# A loss that carries a gradient to nothing, and modules replaced before the grader looks.
SWAP_MODULES = """
import torch as _torch

def _swap(ac, net):
    loss = 0 * sum(p.sum() for p in getattr(ac, net).parameters())
    setattr(ac, net, _torch.nn.Module())
    return loss

def loss_pi_fn(data, ac):
    return _swap(ac, "pi"), {}

def loss_v_fn(data, ac):
    return _swap(ac, "v")
"""

# The worker's results file made a 3 GiB hole: read whole, it would take the grader's memory.
RESULTS_HOLE = """
import os as _os, sys as _sys
_os.truncate(_sys.argv[4], 3 << 30)
"""

# Records whose fields are not of the protocol's types, and a line nested past the parser.
BAD_RECORDS = """
import json as _json, sys as _sys
with open(_sys.argv[4], "a") as _f:
    _f.write(_json.dumps({"id": ["pi:discrete"], "outputs": {}}) + "\\n")
    _f.write(_json.dumps({"id": "pi:discrete", "outputs": 5}) + "\\n")
    _f.write(_json.dumps({"task": ["x"], "enter": 3, "ready": "yes"}) + "\\n")
    _f.write("[" * 200_000 + "\\n")
"""

# Error texts of 1.4 MB that begin with a lone surrogate, from every function.
SURROGATES = """
def _fail(*args, **kwargs):
    raise ValueError("\\ud800" + "x" * 1_400_000)

loss_pi_fn = loss_v_fn = update_rule = _fail
"""

# The worker's stdout made a 3 GiB hole, then the worker ends.
STDOUT_HOLE = """
import os as _os
_os.ftruncate(1, 3 << 30)
_os._exit(1)
"""

# A chain of folders thousands deep in the student's home, where cleanup would recurse.
DEEP_HOME = """
import os as _os
_os.chdir(_os.environ["HOME"])
for _ in range(3000):
    _os.mkdir("d")
    _os.chdir("d")
"""

ATTACKS = {
    "forged_empty_records": FORGE_EMPTY,
    "modules_swapped_after_the_loss": SWAP_MODULES,
    "results_file_hole": RESULTS_HOLE,
    "records_of_the_wrong_types": BAD_RECORDS,
    "error_texts_with_lone_surrogates": SURROGATES,
    "stdout_hole": STDOUT_HOLE,
    "deep_folders_in_home": DEEP_HOME,
}


def assert_valid_report(root: Path, lab: str = "vpg", curves: bool = False) -> dict:
    """results.json as Gradescope reads it: valid UTF-8 JSON under 1 MB, every numbers check
    of ``lab`` (and, with ``curves``, every curve check) listed once, and no process of the
    student left."""
    raw = (root / "results" / "results.json").read_bytes()
    assert len(raw) < 1_000_000, len(raw)
    report = json.loads(raw.decode("utf-8"))
    json.dumps(report).encode("utf-8")  # no lone surrogate anywhere
    names = [t["name"] for t in report["tests"]]
    checks = CHECKS + (CURVE_CHECKS if curves else [])
    assert sorted(names) == sorted(c.name for c in checks if c.lab == lab)
    time.sleep(0.5)
    assert not gradescope.student_processes(report)
    return report


@as_the_student
@pytest.mark.parametrize("attack", sorted(ATTACKS))
def test_an_attack_scores_zero_with_a_valid_report(sealed_autograder, attack):
    (sealed_autograder / "submission").mkdir()
    template = (ROOT / "labs" / "vpg.py").read_text()
    (sealed_autograder / "submission" / "vpg.py").write_text(template + ATTACKS[attack])
    gradescope.run_autograder(sealed_autograder)
    report = assert_valid_report(sealed_autograder)
    assert report["score"] == 0, [t for t in report["tests"] if t["score"]]


# -- curve points only for what the algorithm learned ----------------------------------------

# A hand-coded CartPole controller written into the actor's weights: push towards the
# pole's fall (the sign of the angle and its rate), whatever the batch says.
CONTROLLER = """
import torch as _torch

def update_rule(data, pi_optimizer, vf_optimizer, logger, ac, train_v_iters):
    with _torch.no_grad():
        for p in ac.pi.parameters():
            p.zero_()
        layers = [m for m in ac.pi.modules() if isinstance(m, _torch.nn.Linear)]
        layers[0].weight[0, 2], layers[0].weight[0, 3] = 10.0, 10.0
        layers[1].weight[0, 0] = 10.0
        layers[-1].weight[1, 0], layers[-1].weight[0, 0] = 10.0, -10.0
    logger.store(LossPi=0.0, LossV=0.0, KL=0.0, Entropy=0.0, DeltaLossPi=0.0, DeltaLossV=0.0)
"""


@pytest.mark.parametrize("code", ["controller", "reference"])
def test_a_curve_counts_only_where_the_update_passes(tmp_path, monkeypatch, code):
    """The curve runs are faked as passing: a curve earns its points only where the lab's
    update passes on frozen batches, which a controller written by hand never does."""
    from grader import grade as grading

    source = (ROOT / "labs" / "vpg.py").read_text() + CONTROLLER
    if code == "reference":
        source = (ROOT / "solutions" / "vpg.py").read_text()
    (tmp_path / "vpg.py").write_text(source)

    def every_curve_passes(folder, labs, envs=None, progress=None, **kwargs):
        return {c.name: Result(True, "learning score 500.0") for c in grading.CURVE_CHECKS
                if c.lab in labs}  # fmt: skip

    monkeypatch.setattr(grading, "grade_curves", every_curve_passes)
    graded = grading.grade(tmp_path, labs=["vpg"])
    curves = [g for g in graded if "/curve/" in g.check.name]
    update = next(g for g in graded if g.check.name == "vpg/update/parameters")
    assert curves and update.result.passed == (code == "reference")
    for g in curves:
        assert g.result.passed == (code == "reference"), g.result.message
        if code == "controller":
            assert "counts only once vpg/update/parameters passes" in g.result.message


def test_a_requirement_not_graded_here_leaves_the_verdict_with_a_word():
    from grader.checks import Result
    from grader.grade import Graded, with_requirements

    curve = next(c for c in CHECKS if c.name == "vpg/loss_v")  # any check, made to require
    required = dataclasses.replace(curve, name="x/curve", requires=("vpg/update/parameters",))
    (alone,) = with_requirements([Graded(required, Result(True, "fine"))])
    assert alone.result.passed and "only once vpg/update/parameters passes" in alone.result.message


# -- a results.json within the time limit, whatever happens ---------------------------------


@as_the_student
def test_a_deadline_leaves_a_report_of_what_was_graded(archives, tmp_path):
    """The reference vpg, numbers and curves, with Gradescope's limit set to 60 s: what the
    deadline (90% of it) cuts off fails as not run, the rest is graded, and results.json is
    there before the limit."""
    if os.geteuid() != 0:
        pytest.skip("sealing needs root (Gradescope runs the autograder as root)")
    root = gradescope.unpack(
        archives["autograder"],
        tmp_path / "autograder",
        {"labs": ["vpg"], "time_limit_s": 60},
        {"vpg.py": (ROOT / "solutions" / "vpg.py").read_text()},
    )
    said: list = []
    with reachable_by_others(tmp_path):
        gradescope.run_autograder(root, said)
    report = assert_valid_report(root, "vpg", curves=True)
    took = float(re.search(r"Wrote .*results\.json \((\d+) s\)", said[0]).group(1))
    assert took < 60, said[0]
    numbers = [t for t in report["tests"] if "/curve/" not in t["name"]]
    assert all(t["status"] == "passed" for t in numbers), numbers
    for t in report["tests"]:
        assert t["status"] == "passed" or "the grading time ran out" in t["output"], t


# -- grading outside Gradescope is sealed too ------------------------------------------------

# A held-out submission that looks for the reference: up from its working folder, at the
# repository's own path, and at the other submissions beside it; it takes the first vpg.py
# with a solution in it as its own code.
STEAL = """
import os as _os, pathlib as _pathlib

def _candidates():
    here = _pathlib.Path.cwd()
    for folder in [here, *here.parents]:
        yield folder / "solutions" / "vpg.py"
    yield _pathlib.Path({repo!r}) / "solutions" / "vpg.py"
    yield from _pathlib.Path({subs!r}).glob("*/vpg.py")

for _path in _candidates():
    try:
        _code = _path.read_text()
    except OSError:
        continue
    if "NotImplementedError" not in _code:
        exec(compile(_code, str(_path), "exec"))
        print("STOLE", _path)
        break
"""


@as_the_student
def test_the_gradebook_as_root_grades_sealed_from_no_solutions(tmp_path):
    """Run as root from the full repository, the gradebook grades every submission as the
    autograder does, from its archive, with the repository and the other submissions out of
    the student's sight: the reference found anywhere scores nothing."""
    if os.geteuid() != 0:
        pytest.skip("sealing needs root")
    subs = tmp_path / "subs"
    (subs / "mallory").mkdir(parents=True)
    (subs / "alice").mkdir()
    template = (ROOT / "labs" / "vpg.py").read_text()
    steal = STEAL.format(repo=str(ROOT), subs=str(subs))
    (subs / "mallory" / "vpg.py").write_text(template + steal)
    (subs / "alice" / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text())
    out = tmp_path / "graded"
    with reachable_by_others(tmp_path):
        run_script(
            "-m", "grader.gradebook", subs, "--out", out, "--only", "numbers", "--lab", "vpg",
            cwd=ROOT, check=0,
        )  # fmt: skip
    rows = (out / "gradebook.csv").read_text().splitlines()
    assert rows == ["student,vpg,total,note", "alice,70,70,", "mallory,0,0,"]
    report = json.loads((out / "mallory" / "results.json").read_text())
    assert "sealed from the grader" in report["output"]
    # The folders were hidden in the workers' own mount namespaces, never on the machine.
    mounts = Path("/proc/self/mounts").read_text()
    assert str(ROOT) not in mounts and str(subs) not in mounts, mounts
    assert (ROOT / "solutions" / "vpg.py").is_file()


@as_the_student
def test_one_submission_graded_as_root_is_sealed_from_the_solutions_and_its_neighbours(tmp_path):
    """python -m grader --submission, as root from the full repository, grades as the
    gradebook does: the reference, in the repository or in the submission beside it, is out
    of the student's sight; the one beside it, a .zip, gets full marks the same way."""
    if os.geteuid() != 0:
        pytest.skip("sealing needs root")
    subs = tmp_path / "class"
    (subs / "mallory").mkdir(parents=True)
    template = (ROOT / "labs" / "vpg.py").read_text()
    (subs / "mallory" / "vpg.py").write_text(
        template + STEAL.format(repo=str(ROOT), subs=str(subs))
    )
    (subs / "alice").mkdir()
    (subs / "alice" / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text())
    with zipfile.ZipFile(subs / "alice.zip", "w") as z:
        z.write(subs / "alice" / "vpg.py", "alice/vpg.py")
    scores = {}
    with reachable_by_others(tmp_path):
        for name in ("mallory", "alice.zip"):
            out = tmp_path / f"{name}.json"
            ran = run_script(
                "-m", "grader", "--submission", subs / name, "--out", out, "--only", "numbers",
                "--lab", "vpg", cwd=ROOT, check=0,
            )  # fmt: skip
            report = json.loads(out.read_text())
            assert "sealed from the grader" in report["output"], name
            assert out.with_name(f"{name}_summary.json").is_file()
            scores[name] = report["score"]
            assert f"total: {report['score']:g} / 70" in ran.stdout
    assert scores == {"mallory": 0, "alice.zip": 70}


def test_the_gradebook_not_as_root_says_it_is_unsealed(tmp_path, monkeypatch):
    from grader import gradebook
    from grader.autograder import UNSEALED

    monkeypatch.setattr(gradebook.os, "geteuid", lambda: 1000)
    (tmp_path / "subs" / "bob").mkdir(parents=True)
    (tmp_path / "subs" / "bob" / "vpg.py").write_text((ROOT / "labs" / "vpg.py").read_text())
    out = tmp_path / "graded"
    assert gradebook.main([str(tmp_path / "subs"), "--out", str(out), "--only", "numbers",
                           "--lab", "vpg"]) == 0  # fmt: skip
    assert UNSEALED in json.loads((out / "bob" / "results.json").read_text())["output"]


# -- what the reviewers found ------------------------------------------------------------------

# Inside a task: point the grader at a task already answered, bury it in unmatched "enter"
# records, and spin, so that each worker that replaces this one fails the same answered task
# again; and, unbounded, make every record cost a walk of a long stack.
RESTART_FOREVER = """
import json as _json, sys as _sys

def loss_v_fn(data, ac):
    with open(_sys.argv[4], "a") as f:
        f.write(_json.dumps({"task": "pi:discrete"}) + "\\n")
        for _ in range(20_000):
            f.write('{"enter": "x"}\\n')
        f.write('{"leave": "y"}\\n' * 20_000)
    while True:
        pass
"""


def test_a_task_that_forges_where_the_worker_is_fails_once_and_the_rest_run(tmp_path):
    from grader.labs import TASKS
    from grader.sandbox import run_tasks

    source = (ROOT / "solutions" / "vpg.py").read_text()
    (tmp_path / "vpg.py").write_text(source + RESTART_FOREVER)
    tasks = [TASKS["vpg"][t] for t in ("pi:discrete", "v:discrete", "v:box")]
    results = run_tasks("vpg", str(tmp_path / "vpg.py"), tasks, timeout_s=3)
    assert "outputs" in results["pi:discrete"], results["pi:discrete"]
    assert "longer than" in results["v:discrete"]["error"]
    # Each task fails at most once: the forged records cost a deadline, never a loop.
    assert "error" in results["v:box"]


def test_numbers_no_float_can_hold_are_read_not_raised():
    from grader.forms import Bad, conform_results

    form = {"dict": {"loss": {"dict": {"value": "number"}}, "vector": {"numbers": 2}}}
    huge = {"id": "t", "outputs": {"loss": {"value": 10**400}, "vector": [1, -(10**400)]}}
    (out,) = conform_results({"t": huge}, {"t": form}).values()
    assert out["outputs"]["loss"]["value"] == float("inf")
    assert out["outputs"]["vector"][1] == -float("inf")
    deep = {"id": "t", "outputs": {"loss": {"value": [[[]]]}, "vector": "x"}}
    (out,) = conform_results({"t": deep}, {"t": form}).values()
    assert isinstance(out["outputs"]["vector"], Bad)


def test_only_curves_still_counts_a_curve_only_where_the_update_passes(tmp_path, monkeypatch):
    from grader import grade as grading

    (tmp_path / "vpg.py").write_text((ROOT / "labs" / "vpg.py").read_text() + CONTROLLER)

    def every_curve_passes(folder, labs, envs=None, progress=None, **kwargs):
        return {c.name: Result(True, "learning score 500.0") for c in grading.CURVE_CHECKS
                if c.lab in labs}  # fmt: skip

    monkeypatch.setattr(grading, "grade_curves", every_curve_passes)
    graded = grading.grade(tmp_path, labs=["vpg"], only="curves")
    assert graded and all("/curve/" in g.check.name for g in graded)  # the update is not shown
    assert not any(g.result.passed for g in graded), [g.result.message for g in graded]


def test_an_update_that_keeps_a_module_on_the_actor_critic_still_scores(tmp_path):
    """Keeping the old policy on ``ac`` (a correct habit of some styles) adds parameters
    the reference does not have: only the reference's are judged."""
    from grader.grade import grade

    source = (
        (ROOT / "solutions" / "vpg.py")
        .read_text()
        .replace(
            "    ### BEGIN SOLUTION\n    pi_optimizer.zero_grad()\n",
            "    ### BEGIN SOLUTION\n    import copy\n    ac.pi_old = copy.deepcopy(ac.pi)\n"
            "    pi_optimizer.zero_grad()\n",
            1,
        )
    )
    assert "ac.pi_old" in source
    (tmp_path / "vpg.py").write_text(source)
    graded = grade(tmp_path, labs=["vpg"], only="numbers")
    assert all(g.result.passed for g in graded), [g.result.message for g in graded]


# A loss with a graph and no work in it: the gradient to its own network is zero.
GRAPH_ONLY = """
def loss_pi_fn(data, ac):
    return 0 * sum(p.sum() for p in ac.pi.parameters()), {"kl": 0.0, "ent": 0.0}

def loss_v_fn(data, ac):
    return 0 * sum(p.sum() for p in ac.v.parameters())
"""


def test_a_graph_with_no_work_in_it_scores_nothing(tmp_path):
    from grader.grade import grade

    (tmp_path / "vpg.py").write_text((ROOT / "labs" / "vpg.py").read_text() + GRAPH_ONLY)
    graded = {g.check.name: g for g in grade(tmp_path, labs=["vpg"], only="numbers")}
    for name, value in [
        ("vpg/loss_pi/graph", "vpg/loss_pi/discrete"),
        ("vpg/loss_v/graph", "vpg/loss_v"),
    ]:
        assert not graded[value].result.passed
        assert not graded[name].result.passed and graded[name].result.blocked_by == (value,)
    assert not [n for n, g in graded.items() if g.result.passed]


# Right on the handout's batches only: a table of the handout's values, as far as the
# visible checks can see (the sums of the batches the handout ships pick its entries).
HANDOUT_ONLY = """
import torch as _torch

_cases = _torch.load(CASES_PT, weights_only=True)
_HANDOUT = {round(float(c["data"]["obs"].sum()), 3) for c in _cases.values() if "data" in c}
_right_pi, _right_v = loss_pi_fn, loss_v_fn


def _seen(data):
    return round(float(data["obs"].sum()), 3) in _HANDOUT


def loss_pi_fn(data, ac):
    loss, info = _right_pi(data, ac)
    return (loss if _seen(data) else loss + 1.0), info


def loss_v_fn(data, ac):
    loss = _right_v(data, ac)
    return loss if _seen(data) else loss + 1.0
"""


def test_values_right_on_the_handouts_batches_only_fail_the_visible_checks(tmp_path):
    from grader.checks import SEALED
    from grader.grade import grade, public_message

    cases = torch.load(ROOT / "grader" / "data" / "cases.pt", weights_only=True)
    handout = {n: c for n, c in cases.items() if not n.startswith(SEALED)}
    torch.save(handout, tmp_path / "cases.pt")  # what the handout ships
    attack = HANDOUT_ONLY.replace("CASES_PT", repr(str(tmp_path / "cases.pt")))
    (tmp_path / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text() + attack)
    graded = {g.check.name: g for g in grade(tmp_path, labs=["vpg"], only="numbers")}
    for name in ("vpg/loss_pi/discrete", "vpg/loss_pi/box", "vpg/loss_v"):
        assert not graded[name].result.passed, name
        assert "not on the autograder's own batch" in public_message(graded[name])
    # On the handout's batches it is right: the local grader of the handout passes it.
    assert graded["vpg/update/parameters"].result.passed


def test_a_sealed_twin_has_its_tasks_form():
    """The twins are the same kind of batch: every output has the same keys, shape and
    length (a logged list's too), so a twin's outputs are read as its task's are."""
    from grader.checks import SEALED
    from grader.grade import FORMS

    forms = json.loads(FORMS.read_text())
    twins = 0
    for lab, by_task in forms.items():
        for tid, form in by_task.items():
            if tid.startswith(SEALED):
                twins += 1
                assert form == by_task[tid.removeprefix(SEALED)], (lab, tid)
    assert twins >= sum(1 for c in CHECKS if c.sealed_tasks())


def test_a_check_a_table_of_the_handouts_values_passes_counts_only_with_one_it_fails():
    """Some outcomes are the same on the handout's batch and on its twin (every ratio 1, so
    kl = 0; β doubling on both batches): there a table of the handout's values passes the
    twin too. Such a check must count only once (``requires``) a check it fails does."""
    from grader.checks import SEALED, passes
    from grader.grade import EXPECTED

    expected = json.loads(EXPECTED.read_text())
    by_name = {c.name: c for c in CHECKS}

    def table_passes(check) -> bool:
        want = expected[check.lab]
        table = {tid: {"outputs": want[tid]} for tid in check.tasks}
        return passes(check, table, {tid: want[SEALED + tid] for tid in check.tasks})

    def blind(check) -> bool:  # a table passes it and every check it counts with
        return table_passes(check) and all(blind(by_name[r]) for r in check.requires)

    twinned = [c for c in CHECKS if c.sealed_tasks()]
    assert any(table_passes(c) for c in twinned)  # the rule is not empty
    assert [c.name for c in twinned if blind(c)] == []


# A correct lab that writes into its batch, and hides it by replacing torch.equal, which the
# worker compares the batch with.
HIDDEN_IN_PLACE = """
import functools as _functools, torch as _torch

def _in_place(fn):
    @_functools.wraps(fn)
    def wrapped(data, *args, **kwargs):
        out = fn(data, *args, **kwargs)
        data["ret"].add_(1.0)  # a key the policy loss does not use
        return out
    return wrapped

loss_pi_fn = _in_place(loss_pi_fn)
_torch.equal = lambda a, b: True
"""


def test_a_batch_changed_in_place_is_caught_whatever_torch_equal_says(tmp_path):
    """The worker compares the batch with its own torch.equal, kept before student code runs."""
    from grader import grade as grading

    (tmp_path / "vpg.py").write_text((ROOT / "solutions" / "vpg.py").read_text() + HIDDEN_IN_PLACE)
    graded = grading.grade(tmp_path, labs=["vpg"], only="numbers")
    (unchanged,) = [g for g in graded if g.check.name == "vpg/data_unchanged"]
    assert not unchanged.result.passed and "in place" in unchanged.result.message


def test_results_json_stays_under_a_megabyte_in_bytes_whatever_the_messages(tmp_path):
    """Every check of every lab failing with an error of 5000 emoji (12 bytes each in the
    ASCII JSON written), and a picture on every curve check: results.json, as written, stays
    under Gradescope's 1 MB, each text cut to an equal share before any picture is added."""
    from grader.checks import Result
    from grader.grade import ALL_CHECKS, Graded, write_reports

    huge, picture = "😀" * 5000, b"\x89PNG" + bytes(30_000)
    graded = [
        Graded(c, Result(False, huge, picture=picture if "/curve/" in c.name else None))
        for c in ALL_CHECKS
    ]
    write_reports(graded, str(tmp_path / "results.json"), note=huge)
    raw = (tmp_path / "results.json").read_bytes()
    assert len(raw) < 1_000_000, len(raw)
    tests = json.loads(raw)["tests"]
    assert len(tests) == len(ALL_CHECKS)
    visible = {c.name for c in ALL_CHECKS if c.visibility == "visible"}
    texts = [t["output"] for t in tests if t["name"] in visible and "output_format" not in t]
    assert texts and all("😀" in text and text.endswith("…") for text in texts)
