"""One pytest test per grader check: ``pytest grader --submission DIR``.

The checks of every lab always; a lecture notebook's too when DIR holds it.
"""

from grader.grade import public_message


def test_check(check, graded):  # parametrized by conftest.pytest_generate_tests
    g = graded(check)
    assert g.result.passed, public_message(g)
