"""`pytest grader` grades a submission with one test per check (-k, -x and -n work)."""

from pathlib import Path

import pytest


def pytest_addoption(parser):
    parser.addoption(
        "--submission",
        default=str(Path(__file__).resolve().parents[1] / "labs"),
        help="folder holding the lab files, e.g. ppo.py (default: labs/)",
    )


def pytest_report_header(config):
    """Someone else's submission, graded in this process's sight, is unsealed: say so."""
    from grader.autograder import UNSEALED

    folder = Path(config.getoption("--submission")).resolve()
    if folder != Path(__file__).resolve().parents[1] / "labs":
        return f"grading {folder}, {UNSEALED} (python -m grader --submission, as root, seals it)"


def pytest_generate_tests(metafunc):
    if "check" in metafunc.fixturenames:
        from grader.grade import CHECKS, CURVE_CHECKS, gradable
        from grader.notebook import NOTEBOOKS

        folder = Path(metafunc.config.getoption("--submission"))
        # The handout has the visible checks only: the hidden ones are the autograder's.
        checks = [c for c in CHECKS + CURVE_CHECKS if gradable(c)]
        for notebook in NOTEBOOKS.values():
            if (folder / notebook.filename).is_file():
                checks += notebook.checks
        metafunc.parametrize("check", checks, ids=[c.name for c in checks])


@pytest.fixture(scope="session")
def graded(request):
    """``graded(check)``: that check's verdict. Each lab's numbers and curves are graded
    once, when a selected test first needs them (so ``-k "not curve"`` trains nothing)."""
    from grader.grade import grade

    results = {}

    def for_check(check):
        part = "curves" if "/curve/" in check.name else "numbers"
        if (check.lab, part) not in results:
            folder = request.config.getoption("--submission")
            results[check.lab, part] = {
                g.check.name: g for g in grade(folder, labs=[check.lab], only=part)
            }
        return results[check.lab, part][check.name]

    return for_check
