"""A numbers grade does not depend on the CPU: every kernel this machine can force gives the
reference full marks, the outputs' spread is far below the tolerance, and every discrete
outcome (a line search's j, an early stop, β's branch, a ratio's side of the clip) is far
from its threshold (grader/portability.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grader import portability
from grader.grade import EXPECTED, judge_numbers
from grader.labs import CHECKS, TASKS

# Where no other kernel can be forced (one setting only), the margins must still clear a
# spread this large: a thousand float64 ulps.
SPREAD_FLOOR = 1e3 * np.finfo(np.float64).eps


# The tests that read the measurement share one pytest worker (run_tests.sh's --dist
# loadgroup), so that it is made once: it grades every lab under every kernel.
measures = pytest.mark.xdist_group("portability_measurement")


@pytest.fixture(scope="module")
def measured():
    return portability.measure()


@measures
@pytest.mark.parametrize("kernel", sorted(portability.kernels()))
def test_the_reference_scores_every_numbers_check_under_every_kernel(kernel, measured):
    """The grader's judges on what the reference's workers returned under each kernel
    setting (the measurement ran them: grade_numbers's run, with the kernel's settings)."""
    expected = json.loads(EXPECTED.read_text())
    failed = []
    for lab, results in measured["results"][kernel].items():
        checks = [c for c in CHECKS if c.lab == lab]
        for g in judge_numbers(lab, checks, results, expected[lab], {}):
            failed += [] if g.result.passed else [(g.check.name, g.result.message)]
    assert failed == []


@measures
def test_the_spread_across_kernels_is_far_below_the_tolerance(measured):
    report = portability.report(measured)
    for kernel, labs in measured["spread"].items():
        for lab, spread in labs.items():
            assert spread * portability.MARGIN <= portability.TOLERANCE, (kernel, lab, report)


@measures
def test_every_discrete_outcome_is_far_from_its_threshold(measured):
    spread = max([SPREAD_FLOOR] + [v for s in measured["spread"].values() for v in s.values()])
    report = portability.report(measured)
    print(report)
    # The labs with thresholds in their graded tasks all have their margins measured.
    assert {"ppo", "ppo_kl", "ppo_mb", "trpo"} <= measured["margins"].keys()
    for lab, tasks in measured["margins"].items():
        for tid, (what, margin) in tasks.items():
            assert margin >= portability.MARGIN * spread, (lab, tid, what, margin, report)


@measures
def test_the_committed_measurement_is_what_the_code_gives(measured):
    """results/portability.json (python -m grader.portability) holds these margins: a margin
    is a property of the cases and the reference, the same on any CPU to within the spread."""
    committed = json.loads(portability.OUT.read_text())
    assert committed["dtype"] == measured["dtype"]
    assert committed["margins"].keys() == measured["margins"].keys()
    for lab, tasks in measured["margins"].items():
        assert committed["margins"][lab].keys() == tasks.keys(), lab
        for tid, (what, margin) in tasks.items():
            assert committed["margins"][lab][tid][0] == what
            assert committed["margins"][lab][tid][1] == pytest.approx(margin, rel=1e-3, abs=1e-9)


def test_running_a_task_in_process_leaves_the_task_as_it_was():
    """The margins run tasks in the test's own process; a task's starting state (ppo_kl's β)
    must come back unchanged, or every later grading from this process starts from the
    state the reference ended in."""
    import copy

    before = copy.deepcopy(TASKS["ppo_kl"])
    portability.margins(["ppo_kl"])
    assert TASKS["ppo_kl"] == before
