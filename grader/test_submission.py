"""One pytest test per grader check: ``pytest grader --submission DIR``.

The checks of every lab always; a lecture notebook's too when DIR holds it. A failed
check prints its message once, and what it checks, without pytest's traceback.
"""

import pytest

from grader.grade import public_message


def test_check(check, graded):  # parametrized by conftest.pytest_generate_tests
    g = graded(check)
    if not g.result.passed:
        pytest.fail(f"{public_message(g)}\nChecks: {check.description()}.", pytrace=False)
