"""One pytest test per grader check: ``pytest grader --submission DIR``."""

import pytest

from grader.checks import CHECKS
from grader.grade import public_message


@pytest.mark.parametrize("check", CHECKS, ids=[c.name for c in CHECKS])
def test_check(check, graded):
    g = graded(check.lab)[check.name]
    assert g.result.passed, public_message(g)
