"""Fixtures shared by the test files: a folder to run scripts from, the two archives, and
the autograder unpacked as Gradescope lays it out."""

import os
import zipfile

import pytest

from . import gradescope
from .helpers import ROOT, reachable_by_others, run_script


@pytest.fixture
def workdir(tmp_path):
    """An empty folder to run scripts from; data/ lands inside it."""
    return tmp_path


@pytest.fixture(scope="module")
def archives(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    run_script("-m", "grader.package", "--out", out, cwd=ROOT, check=0)
    return {name: zipfile.ZipFile(out / f"{name}.zip") for name in ("autograder", "handout")}


@pytest.fixture
def sealed_autograder(archives, tmp_path):
    """An unpacked autograder at tmp_path/autograder, runnable by its unprivileged user."""
    if os.geteuid() != 0:
        pytest.skip("sealing needs root (Gradescope runs the autograder as root)")
    root = gradescope.unpack(
        archives["autograder"], tmp_path / "autograder", {"labs": ["vpg"], "only": "numbers"}
    )
    # The student's user must reach this interpreter and the tests' folders: traverse only.
    with reachable_by_others(tmp_path):
        yield root
