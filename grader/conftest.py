"""`pytest grader` grades a submission with one test per check (-k, -x and -n work)."""

from pathlib import Path

import pytest


def pytest_addoption(parser):
    parser.addoption("--submission", default=str(Path(__file__).resolve().parents[1] / "labs"),
                     help="folder holding ppo.py and/or vpg.py (default: labs/)")


@pytest.fixture(scope="session")
def graded(request):
    from grader.grade import grade

    results = {}

    def for_lab(lab):
        if lab not in results:
            folder = request.config.getoption("--submission")
            results[lab] = {g.check.name: g for g in grade(folder, labs=[lab])}
        return results[lab]

    return for_lab
