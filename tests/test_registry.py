"""Every registered lab has every part, and an unknown lab name is a clear error."""

import json

import pytest

from grader import curves
from grader.checks import NUMBERS_POINTS
from grader.labs import grading
from grader.selftest import selftest
from spinup_lite.algos import LABS, UnknownLabError, get_lab
from spinup_lite.impl import ImplError, load_impl, unfinished

from .helpers import ROOT


@pytest.mark.parametrize("name", sorted(LABS))
def test_a_registered_lab_has_every_part(name):
    lab = get_lab(name)
    # The solution, complete, and its generated template, with every function a TODO.
    solution = load_impl(name, "solutions")
    assert unfinished(name, solution) == []
    assert unfinished(name, load_impl(name, "labs")) == list(lab.functions)
    # Its numbers checks, and the self-test that shows they catch mistakes.
    module = grading(name)
    assert sum(c.points for c in module.CHECKS) == NUMBERS_POINTS
    assert {c.lab for c in module.CHECKS} == {name}
    assert all(t in module.TASKS for c in module.CHECKS for t in c.tasks)
    assert module.LOSS_PI_ARGS and module.INFO_KEYS
    tests = selftest(name)
    assert tests.MUTANTS and tests.ALTERNATIVES and isinstance(tests.READINGS, dict)
    assert set(tests.MUST_CATCH) == set(tests.MUTANTS)
    names = {c.name for c in module.CHECKS}
    assert all(checks <= names for checks in tests.MUST_CATCH.values())
    # The envs that grade it, among the grader's, their points, the reference band and runs
    # made with its curve settings, and the calibration of its curve checks.
    assert curves.lab_envs(name) and set(lab.curves) <= set(curves.ENVS)
    assert sum(curves.points(name, env_id) for env_id in curves.lab_envs(name)) == 30
    curves.load_bands([name])  # raises when the band is missing or stale
    for env_id in curves.lab_envs(name):
        assert (ROOT / "results" / "runs" / env_id / name / "seed0" / "progress.txt").is_file()
    summary = json.loads((ROOT / "results" / "calibration" / "summary.json").read_text())
    for env_id in curves.lab_envs(name):
        assert summary["false_failures"][f"{name} {env_id}"]["trials"] > 0


@pytest.mark.parametrize("name", sorted(LABS))
def test_every_column_a_lab_declares_is_in_its_table(name):
    from spinup_lite.algos import train

    lab = get_lab(name)
    small = {"steps_per_epoch": 200, "epochs": 1, "train_v_iters": 2}
    small.update({"train_pi_iters": 2} if "train_pi_iters" in lab.settings else {})
    small.update({"num_minibatches": 4} if "num_minibatches" in lab.settings else {})
    (row,) = train(lab, load_impl(name, "solutions"), "CartPole-v1", quiet=True, **small)
    assert set(lab.columns) <= set(row)


def test_an_unknown_lab_is_an_error_that_lists_the_known_ones():
    with pytest.raises(UnknownLabError, match="the labs are " + ", ".join(sorted(LABS))):
        get_lab("ppo2")
    with pytest.raises(ImplError, match="unknown lab 'ppo2'"):
        load_impl("ppo2", "labs")
    with pytest.raises(UnknownLabError):
        grading("ppo2")


def test_an_unknown_setting_is_an_error_that_lists_the_lab_settings():
    with pytest.raises(TypeError, match="has no setting clip_ratio; its settings are"):
        get_lab("vpg").resolve({"clip_ratio": 0.2})
