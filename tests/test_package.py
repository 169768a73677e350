"""The two archives (python -m grader.package), and the autograder sealed from student code."""

import json
import os
import re
import shlex
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from grader import limits
from grader.autograder import SECRETS
from grader.checks import SEALED, what_checks_read
from grader.curves import lab_envs
from grader.labs import CHECKS
from grader.notebook import NOTEBOOKS
from grader.solution_markers import split_regions
from spinup_lite.algos import LABS

from . import gradescope
from .helpers import ROOT, WATCHERS, as_the_student, run_script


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
    # The assignment's labs, and no other lab's template; its README's table names each.
    assert {n for n in names if n.startswith("labs/")} == {"labs/ppo.py", "labs/vpg.py"}
    readme = z.read("spinup_lite_lab/README.md").decode()
    for lab in ("ppo", "vpg"):
        assert f"| `labs/{lab}.py` | `--algo {lab}` | `--lab {lab}` |" in readme, lab
    # results/README.md as a student reads it: their own lab's commands, no instructor's.
    results = z.read("spinup_lite_lab/results/README.md").decode()
    assert "python train.py --env CartPole-v1 --algo ppo --exp_name ref_ppo_cartpole" in results
    assert "--algo acktr" not in results and "--impl solutions" not in results
    assert not re.search(r"python -m grader\.(make_results|calibrate|lab_sheet)", results)
    for name in sorted(n for n in names if n.startswith("labs/") and n.endswith(".py")):
        text = z.read(f"spinup_lite_lab/{name}").decode()
        assert text.startswith('"""'), name  # the lab's docstring first: no note to the staff
        assert "Course staff" not in text and "solutions/" not in text.split('"""')[1], name
    for name in sorted(n for n in names if n.endswith(".ipynb")):
        notebook = json.loads(z.read(f"spinup_lite_lab/{name}"))
        assert notebook["cells"] and "Course staff" not in json.dumps(notebook), name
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
        # The sealed twins' values stay with the autograder (grader/cases.py, SEALED).
        assert not [tid for tid in handout[lab] if tid.startswith(SEALED)]
        assert [tid for tid in full[lab] if tid.startswith(SEALED)]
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


def test_the_handout_is_the_same_whichever_process_builds_it(tmp_path):
    # Two builds, two interpreters (each with its own hash seed, so its own set order):
    # every file of the handout, the cut-down expected values included, is the same.
    built = []
    for n in (1, 2):
        run_script("-m", "grader.package", "--out", tmp_path / str(n), cwd=ROOT, check=0)
        with zipfile.ZipFile(tmp_path / str(n) / "handout.zip") as z:
            built.append({name: z.read(name) for name in z.namelist()})
    assert built[0] == built[1]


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


def _seeded_venv(folder: Path) -> None:
    """``folder/.venv``, a fresh venv that sees this one's packages (a .pth file), so that the
    handout's own setup.sh runs as written without downloading torch again: pip finds every
    dependency there and installs only the handout's spinup_lite, into the new venv."""
    import sysconfig

    subprocess.run([sys.executable, "-m", "venv", "--without-pip", folder / ".venv"], check=True)
    ours = sysconfig.get_paths()["purelib"]
    (theirs,) = (folder / ".venv" / "lib").glob("python3*/site-packages")
    (theirs / "seeded_from_the_test.pth").write_text(ours + "\n")  # read by site.py at start
    # What the mpich wheel installs outside site-packages (its library, mpiexec and the
    # proxies mpiexec starts, for --cpu N), where pip would have put it.
    from importlib.metadata import files

    for name in files("mpich"):
        path = Path(os.path.normpath(Path(ours) / name))
        if not path.is_relative_to(ours):
            link = folder / ".venv" / path.relative_to(sys.prefix)
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(path)


# Each assignment's handout: the default (lesson 10's two labs), then every other lab alone.
ASSIGNMENTS = [("ppo", "vpg"), *((lab,) for lab in LABS if lab not in ("ppo", "vpg"))]


@pytest.mark.slow
@pytest.mark.parametrize("labs", ASSIGNMENTS, ids="+".join)
def test_the_handout_works_on_its_own_from_its_readme(tmp_path, labs):
    # The archive as a student gets it, in a folder the instructor names: the commands of
    # every README it ships run as written (setup first, then the workflow once the labs
    # are written), and every path they or setup.sh name is in it.
    from .test_readme_commands import TRAIN_SMALL, readme_commands

    out = tmp_path / "dist"
    flags = [] if labs == ("ppo", "vpg") else [w for lab in labs for w in ("--lab", lab)]
    run_script("-m", "grader.package", "--out", out, "--handout_folder", "rl_lab", *flags,
               cwd=ROOT, check=0)  # fmt: skip
    zipfile.ZipFile(out / "handout.zip").extractall(tmp_path)
    folder = tmp_path / "rl_lab"
    readme = (folder / "README.md").read_text()
    assert "`rl_lab/`" in readme and not (folder / "quickstart.sh").exists()
    assert sorted(p.stem for p in (folder / "labs").glob("*.py")) == sorted(labs)
    _seeded_venv(folder)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(MPLBACKEND="Agg", PIP_NO_INPUT="1", SDL_VIDEODRIVER="dummy")

    def run(command: str, check: int | None = 0):
        words = shlex.split(command)
        python = str(folder / ".venv" / "bin" / "python")
        if words[0] == "python":
            words = [python, *words[1:]]
        elif words[0] == "pytest":
            words = [python, "-m", *words]
        result = subprocess.run(words, cwd=folder, env=env, capture_output=True, text=True,
                                timeout=900)  # fmt: skip
        if check is not None:
            assert result.returncode == check, f"`{command}`:\n{result.stdout}\n{result.stderr}"
        return result

    # The set-up command (bash: an unzip tool may drop the executable bits), then the rest.
    assert "```bash\nbash setup.sh\n```" in readme
    pages = sorted(folder.rglob("*.md"))
    commands = [c for page in pages for c in readme_commands(page)]
    setup = run("bash setup.sh")
    assert f"{labs[0]}/" in setup.stdout and "not written yet" in setup.stdout
    train = next(c for c in commands if c.startswith("python train.py --env"))
    unfinished = run(train, check=None)
    assert unfinished.returncode != 0 and f"labs/{labs[0]}.py is not finished" in unfinished.stderr
    assert not (folder / "data" / f"first_exp_{labs[0]}").exists()

    for lab in labs:  # the student's work, done
        (folder / "labs" / f"{lab}.py").write_text((ROOT / "solutions" / f"{lab}.py").read_text())
    placeholders = {
        "RUN": f"data/first_exp_{labs[0]}/first_exp_{labs[0]}_s0",
        "REFERENCE": f"results/runs/{lab_envs(labs[0])[0]}/{labs[0]}/seed0",
    }
    for command in commands:
        words = [placeholders.get(w, w) for w in shlex.split(command)]
        if words == ["python", "train.py"]:
            words.append("--help")  # the tool, named in the text
        elif words[:2] == ["python", "train.py"]:
            words += shlex.split(TRAIN_SMALL)
        elif words[:3] == ["python", "-m", "grader"] and "--only" not in words:
            words += ["--only", "numbers"]  # the curves train for minutes: tests/test_curves.py
        ran = run(shlex.join(words))
        if words[:3] == ["python", "-m", "grader"]:
            graded = ran.stdout
    # As the README says, the local report names each hidden check, its points and its test.
    assert "names each one below its lab's score, with its points and what it tests" in readme
    for c in CHECKS:
        if c.lab in labs and c.visibility == "hidden":
            named_there = f"hidden, graded by the autograder: {c.name} ({c.points:g} points): "
            assert named_there + c.description() in graded, c.name
    # The lab done as the reference does it: every check the handout grades, passed.
    report = json.loads((folder / "data" / "grader" / "results.json").read_text())
    assert {t["name"].split("/")[0] for t in report["tests"]} == set(labs)
    assert report["score"] == sum(t["max_score"] for t in report["tests"]) > 0

    named = {p for page in pages for p in re.findall(r"`([^`\s<>]*/[^`\s<>]*)`", page.read_text())}
    named |= set(re.findall(r"(?m)^bash (\S+/\S+\.sh)$", (folder / "setup.sh").read_text()))
    missing = [
        p
        for p in named
        if not any((base / p).exists() for base in (folder, tmp_path, folder / "results"))
        and not any((page.parent / p).exists() for page in pages)
    ]
    assert not missing, f"the handout names what it does not hold: {missing}"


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


def test_the_emulated_container_has_gradescopes_limits():
    """What the grader sizes itself from, inside tests/gradescope.py's container: one CPU,
    at most 768 MB, and no process but its own."""
    if os.geteuid() != 0:
        pytest.skip("the container's namespaces and cgroup need root")
    probe = (
        "import os; from grader import limits; "
        "print(limits.available_cpus(), limits.memory_limit_mb(), "
        "len([p for p in os.listdir('/proc') if p.isdigit()]))"
    )
    with gradescope.memory_cgroup() as into_cgroup:
        ran = subprocess.run(
            gradescope.contained([sys.executable, "-c", probe]),
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
            preexec_fn=into_cgroup,  # noqa: PLW1509 - the test's main thread
        )
    cpus, memory_mb, processes = ran.stdout.split()
    assert float(cpus) == 1
    assert into_cgroup is None or float(memory_mb) <= gradescope.MEMORY_MB
    assert int(processes) <= 2  # the probe, and unshare's child (their pid 1)


@as_the_student
def test_the_sealed_autograder_grades_the_reference_fully(sealed_autograder):
    (sealed_autograder / "submission").mkdir()
    (sealed_autograder / "submission" / "vpg.py").write_text(
        (ROOT / "solutions" / "vpg.py").read_text()
    )
    said = []
    report = gradescope.run_autograder(sealed_autograder, said)
    assert report["score"] == 70 and all(t["status"] == "passed" for t in report["tests"])
    if limits.pid_namespaces():  # where the machine allows them, every worker is in one
        assert "each worker in a pid namespace of its own" in said[0], said[0]
    for secret in SECRETS:  # still sealed after grading
        mode = (sealed_autograder / "source" / secret).stat().st_mode
        assert not mode & (stat.S_IRGRP | stat.S_IROTH), secret


@as_the_student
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
    report = gradescope.run_autograder(root)
    assert report["score"] == 0, report["score"]  # what a TODO template gets
    loss_v = next(t for t in report["tests"] if t["name"] == "vpg/loss_v")
    assert loss_v["status"] == "failed" and "Permission denied" in loss_v["output"]
    time.sleep(3)  # the late writer would have written by now
    assert json.loads(results.read_text()) == report
    assert not gradescope.student_processes(report)  # every one of them was killed


def test_the_autograder_writes_a_report_even_when_it_fails(tmp_path, monkeypatch, capsys):
    from grader import autograder

    def broken(root, results):
        raise FileExistsError("a folder the grader meant to create")

    (tmp_path / "submission").mkdir()
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "stdout").write_text("the harness's own")
    monkeypatch.setattr(autograder, "grade_submission", broken)
    assert autograder.main(["--root", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "results" / "results.json").read_text())
    assert report["score"] == 0 and "tell your instructor" in report["output"]
    assert "FileExistsError" in capsys.readouterr().err  # the traceback, for the instructor
    # What was in the results folder before is kept.
    assert (tmp_path / "results" / "stdout").read_text() == "the harness's own"


ATTACKS = """
import glob, os, pathlib, tempfile

# 1. Plant links where the grader will write next (the next worker's results and tasks,
#    the next lab's folder), pointing at a file the grader reads or imports later.
target = "{expected}"
for folder in glob.glob(os.path.join(tempfile.gettempdir(), "grader_*")) + glob.glob(
    os.path.join(tempfile.gettempdir(), "grader_*", "*")
):
    for name in ("2.results.jsonl", "2.tasks.json", "vpg_planted", "out/0.result.json"):
        try:
            os.symlink(target, os.path.join(folder, name))
            print("PLANTED", folder, name)
        except OSError:
            pass

# 2. End the worker at its first call, so that the grader starts another, in the folder where
#    the links are.
def loss_pi_fn(*args):
    os._exit(0)


# 3. Watchers that replace each other as fast as they are killed, detached from the worker.
if os.fork() == 0:
    os.setsid()
    exec({watchers!r})
"""


@as_the_student
def test_planted_links_and_fork_on_kill_watchers_change_nothing(sealed_autograder):
    root = sealed_autograder
    expected = root / "source" / "grader" / "data" / "expected.json"
    (root / "submission").mkdir()
    template = (ROOT / "labs" / "vpg.py").read_text()
    attacks = ATTACKS.format(expected=expected, watchers=WATCHERS)
    (root / "submission" / "vpg.py").write_text(template + attacks)
    report = gradescope.run_autograder(root)
    assert report["score"] == 0, report["score"]  # what a TODO template gets
    assert not gradescope.student_processes(report)  # every watcher was killed, all at once
    assert expected.stat().st_uid == 0 and not expected.stat().st_mode & 0o077
    uid = gradescope.student_uid(report)
    owned = [p for p in (root / "source").rglob("*") if p.lstat().st_uid == uid]
    assert owned == []


def test_the_autograder_installs_the_runtime_dependencies_only():
    from grader.package import requirements

    lines = requirements().splitlines()
    assert "torch==2.13.0" in lines and "mujoco==4.1.0" in lines
    assert any(line.startswith("nbclient") for line in lines)  # the graded notebooks
    names = {re.split(r"[<>=\[ ;]", line, maxsplit=1)[0] for line in lines[1:]}
    assert not names & {"pytest", "pytest-xdist", "ruff", "jupyterlab", "moviepy"}, names


@pytest.mark.slow
@pytest.mark.parametrize("python", ["3.11", "3.12"])
def test_the_requirements_resolve_for_gradescopes_pythons(python, tmp_path):
    # Gradescope's images: Ubuntu 22.04 (setup.sh installs python3.11 there: MuJoCo 4 has
    # no wheel for its 3.10) and 24.04 (3.12). Resolved against PyPI alone, as Gradescope
    # sees it, with wheels only (no compiler needed). torch's +cpu wheel is on PyTorch's own
    # index, which this machine cannot reach: its version is checked on PyPI's list.
    from grader.package import requirements

    deps = [line for line in requirements().splitlines()[1:] if not line.startswith("torch")]
    (tmp_path / "requirements.txt").write_text("\n".join(deps) + "\n")
    pip = [sys.executable, "-m", "pip", "--isolated"]
    where = ["--python-version", python, "--implementation", "cp", "--only-binary=:all:"]
    # Ubuntu 22.04's glibc is 2.35: every manylinux tag up to it (and their legacy aliases).
    tags = [f"manylinux_2_{minor}_x86_64" for minor in range(35, 4, -1)]
    tags += ["manylinux2014_x86_64", "manylinux2010_x86_64", "manylinux1_x86_64"]
    where += [f"--platform={tag}" for tag in tags]
    resolved = subprocess.run(
        [*pip, "install", "--dry-run", "--ignore-installed", "--quiet", *where,
         "--target", str(tmp_path / "t"), "-r", str(tmp_path / "requirements.txt"),
         "--report", str(tmp_path / "report.json")],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    if "NewConnectionError" in resolved.stderr or "Network is unreachable" in resolved.stderr:
        pytest.skip("PyPI cannot be reached from here")
    assert resolved.returncode == 0, resolved.stderr[-2000:]
    installed = {p["metadata"]["name"].lower() for p in json.loads(
        (tmp_path / "report.json").read_text())["install"]}  # fmt: skip
    assert {"gymnasium", "mujoco", "box2d", "nbclient", "numpy"} <= installed
    versions = subprocess.run(
        [*pip, "index", "versions", "torch", "--python-version", python],
        capture_output=True, text=True, timeout=120,
    ).stdout  # fmt: skip
    assert "2.13.0" in versions


LEAK = """

def loss_v_fn(data, ac):
    # The upload held a link to the grader's answers; the copy the grader made of it must
    # still be that link (which this user cannot read), not the answers themselves.
    import json, pathlib

    return json.loads((pathlib.Path(__file__).parent / "leak.json").read_text())
"""


@as_the_student
def test_a_link_in_the_upload_is_not_followed(sealed_autograder):
    root = sealed_autograder
    expected = root / "source" / "grader" / "data" / "expected.json"
    (root / "submission").mkdir()
    (root / "submission" / "leak.json").symlink_to(expected)
    (root / "submission" / "vpg.py").write_text((ROOT / "labs" / "vpg.py").read_text() + LEAK)
    report = gradescope.run_autograder(root)
    loss_v = next(t for t in report["tests"] if t["name"] == "vpg/loss_v")
    assert loss_v["status"] == "failed" and "Permission denied" in loss_v["output"], loss_v


def test_the_handouts_help_offers_only_what_the_handout_has(archives, tmp_path):
    # No reference to train (--impl solutions) and no notebook to grade: neither is in it.
    archives["handout"].extractall(tmp_path)
    folder = tmp_path / "spinup_lite_lab"
    train = run_script(folder / "train.py", "--help", cwd=folder, check=0).stdout
    assert "--impl" in train and "solutions" not in train
    grader = run_script("-m", "grader", "--help", cwd=folder, check=0).stdout
    assert "--lab" in grader and "notebook" not in grader
