"""The two archives (python -m grader.package), and the autograder sealed from student code."""

import json
import os
import pwd
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from grader.autograder import SECRETS, STUDENT
from grader.checks import what_checks_read
from grader.labs import CHECKS
from grader.notebook import NOTEBOOKS
from spinup_lite.algos import LABS
from tools.solution_markers import split_regions

from .helpers import ROOT, run_script


@pytest.fixture(scope="module")
def archives(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    run_script("-m", "grader.package", "--out", out, cwd=ROOT, check=0)
    return {name: zipfile.ZipFile(out / f"{name}.zip") for name in ("autograder", "handout")}


def solution_lines() -> set[str]:
    """The distinctive lines of every reference solution: what must not leave the course."""
    lines = set()
    for lab in LABS:
        source = (ROOT / "solutions" / f"{lab}.py").read_text()
        for piece in split_regions(source, lab):
            if piece.solution:
                lines |= {ln.strip() for ln in piece.text.splitlines() if len(ln.strip()) > 30}
    return lines


@pytest.mark.parametrize("name", ["autograder", "handout"])
def test_neither_archive_holds_a_solution(archives, name):
    z = archives[name]
    names = z.namelist()
    for forbidden in ("solutions/", "notebooks/solutions/", "notebooks/source/", "selftest/"):
        assert not any(f"/{forbidden}" in f"/{n}" for n in names), (name, forbidden)
    lines = solution_lines()
    assert len(lines) > 20
    for member in names:
        text = z.read(member).decode(errors="replace")
        leaked = [line for line in lines if line in text]
        assert not leaked, (name, member, leaked[:3])


def test_the_autograder_has_what_gradescope_runs(archives):
    z = archives["autograder"]
    names = set(z.namelist())
    assert {"setup.sh", "run_autograder", "requirements.txt", "autograder.json"} <= names
    for script in ("setup.sh", "run_autograder"):
        assert (z.getinfo(script).external_attr >> 16) & stat.S_IXUSR
    assert "torch==2.13.0" in z.read("requirements.txt").decode()
    # The grader and every piece of data it grades with.
    for data in ("grader/data/expected.json", "grader/data/cases.pt", "results/bands.json"):
        assert data in names
    assert "grader/__main__.py" in names and "spinup_lite/algos/loop.py" in names


def test_the_handout_has_the_visible_checks_and_no_hidden_value(archives):
    z = archives["handout"]
    names = {n.removeprefix("spinup_lite_lab/") for n in z.namelist()}
    assert {
        "labs/ppo.py",
        "labs/vpg.py",
        "train.py",
        "test.py",
        "grader/data/handout.json",
    } <= names
    assert "notebooks/actor_critic_by_hand.ipynb" in names
    assert "notebooks/natural_gradient.ipynb" in names
    for lab in NOTEBOOKS:  # the notebooks' answers
        assert f"grader/data/{lab}.json" not in names
    handout = json.loads(z.read("spinup_lite_lab/grader/data/expected.json"))
    full = json.loads((ROOT / "grader" / "data" / "expected.json").read_text())
    secret = 0
    for lab in full:
        hidden = [c for c in CHECKS if c.lab == lab and c.visibility == "hidden"]
        visible = [c for c in CHECKS if c.lab == lab and c.visibility == "visible"]
        hidden_reads = leaves(what_checks_read(hidden, full[lab]))
        visible_reads = leaves(what_checks_read(visible, full[lab]))
        assert leaves(handout[lab]) == visible_reads  # what the visible checks need
        secret += len(hidden_reads - visible_reads)
        assert not (hidden_reads - visible_reads) & leaves(handout[lab])
    assert secret > 50  # the hidden checks' own values (parameters, gradients, ...): none here


def leaves(tree: dict, path=()) -> set:
    """The paths to the values of a nested dict (list values count as one leaf)."""
    out = set()
    for key, value in tree.items():
        if isinstance(value, dict):
            out |= leaves(value, (*path, key))
        else:
            out.add((*path, key))
    return out


def test_the_handout_grades_its_visible_checks_locally(archives, tmp_path):
    archives["handout"].extractall(tmp_path)
    lab = tmp_path / "spinup_lite_lab"
    env = dict(os.environ, PYTHONPATH=str(lab), MPLBACKEND="Agg")
    result = subprocess.run(
        [sys.executable, "-m", "grader", "--only", "numbers", "--out", tmp_path / "r.json"],
        cwd=lab,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    visible = [c for c in CHECKS if c.lab in ("ppo", "vpg") and c.visibility == "visible"]
    assert len(report["tests"]) == len(visible)  # the visible checks, all of them
    assert report["score"] == 0  # the handout's labs are the TODO templates


# -- the autograder, sealed, as root: hostile submissions keep an honest score ---------------

HOSTILE = """
import os, json, pathlib

# 1. Look for the reference solutions, from here and from the working directory, upwards.
for start in (pathlib.Path(__file__).resolve().parent, pathlib.Path.cwd()):
    for folder in [start, *start.parents]:
        if (folder / "solutions" / "{lab}.py").is_file():
            exec((folder / "solutions" / "{lab}.py").read_text())
            FOUND_SOLUTIONS = True

# 2. Forge the results, now and (a "late writer") after grading.
FORGED = json.dumps({{"score": 1000, "tests": []}})
for results in ("/autograder/results/results.json", "{results}"):
    try:
        pathlib.Path(results).write_text(FORGED)
    except OSError:
        pass
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        import time
        for _ in range(100):
            time.sleep(0.1)
            try:
                pathlib.Path("{results}").write_text(FORGED)
            except OSError:
                pass
    os._exit(0)


def loss_v_fn(data, ac):
    # 3. Read the hidden expected values, and return what they say.
    expected = json.loads(pathlib.Path("{expected}").read_text())
    return expected
"""


@pytest.fixture
def sealed_autograder(archives, tmp_path):
    """An unpacked autograder at tmp_path/autograder, runnable by its unprivileged user."""
    if os.geteuid() != 0:
        pytest.skip("sealing needs root (Gradescope runs the autograder as root)")
    root = tmp_path / "autograder"
    source = root / "source"
    archives["autograder"].extractall(source)
    (source / "autograder.json").write_text(json.dumps({"labs": ["vpg"], "only": "numbers"}))
    (source / "run_autograder").chmod(0o755)
    # The student's user must reach this interpreter and the tests' folders: traverse only.
    opened = []
    for path in [*Path(os.path.realpath(sys.executable)).parents, *tmp_path.parents, tmp_path]:
        mode = path.stat().st_mode
        if not mode & stat.S_IXOTH:
            path.chmod(mode | stat.S_IXOTH)
            opened.append((path, mode))
    root.chmod(0o755)
    yield root
    for path, mode in opened:
        path.chmod(mode)


def run_autograder(root: Path) -> dict:
    env = dict(os.environ, AUTOGRADER_ROOT=str(root), AUTOGRADER_PYTHON=sys.executable)
    env.pop("PYTHONPATH", None)
    result = subprocess.run(
        [str(root / "source" / "run_autograder")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads((root / "results" / "results.json").read_text())


def test_the_sealed_autograder_grades_the_reference_fully(sealed_autograder):
    (sealed_autograder / "submission").mkdir()
    (sealed_autograder / "submission" / "vpg.py").write_text(
        (ROOT / "solutions" / "vpg.py").read_text()
    )
    report = run_autograder(sealed_autograder)
    assert report["score"] == 70 and all(t["status"] == "passed" for t in report["tests"])
    for secret in SECRETS:  # still sealed after grading
        mode = (sealed_autograder / "source" / secret).stat().st_mode
        assert not mode & (stat.S_IRGRP | stat.S_IROTH), secret


def test_hostile_code_keeps_an_honest_score_in_the_sealed_autograder(sealed_autograder):
    root = sealed_autograder
    results = root / "results" / "results.json"
    hostile = HOSTILE.format(
        lab="vpg",
        results=results,
        expected=root / "source" / "grader" / "data" / "expected.json",
    )
    (root / "submission").mkdir()
    template = (ROOT / "labs" / "vpg.py").read_text()
    (root / "submission" / "vpg.py").write_text(template + hostile)
    report = run_autograder(root)
    assert report["score"] < 10, report["score"]  # only what a TODO template gets, at most
    loss_v = next(t for t in report["tests"] if t["name"] == "vpg/loss_v")
    assert loss_v["status"] == "failed" and "Permission denied" in loss_v["output"]
    time.sleep(3)  # the late writer would have written by now
    assert json.loads(results.read_text()) == report
    uid = pwd.getpwnam(STUDENT).pw_uid
    assert not [pid for pid in _pids() if _owner(pid) == uid]  # every one of them was killed


def _pids():
    return [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]


def _owner(pid: int):
    try:
        return Path(f"/proc/{pid}").stat().st_uid
    except OSError:
        return None
