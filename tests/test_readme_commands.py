"""Every command in every README runs as written, in a copy of the repository.

Commands run in the order a reader meets them (train.py before test.py), from
the copy's root. A few are shortened, each by one rule below, so that the whole
README runs in a couple of minutes: training takes one small epoch, grading
(one submission or a gradebook) runs its numbers part, the robustness evaluator
plays one episode per condition, the commands that regenerate results/ rebuild from the
runs there, and a benchmark, a command that measures or regenerates for minutes
(its output is checked by the tests of what it writes), or a bare tool name
shows its --help. A command that an earlier README gives too runs there only. Placeholders
(DIR, path/to/folder, submission.zip, submissions/, RUN, REFERENCE, mylab) stand for real
things.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from .helpers import ROOT, as_the_student, script_env

READMES = ["README.md", "grader/README.md", "results/README.md", "results/lab_sheet/README.md"]
CACHES = shutil.ignore_patterns("__pycache__", ".pytest_cache", ".ruff_cache", "*.egg-info")


def not_copied(folder: str, names: list[str]) -> set[str]:
    """The environment, git and the runs at the top; caches anywhere (grader/data is kept)."""
    top = {".venv", ".git", "data"} if Path(folder) == ROOT else set()
    return (top & set(names)) | CACHES(folder, names)


TRAIN_SMALL = "--epochs 1 --steps_per_epoch 640 --train_v_iters 2 --no_plot"  # every lab's


def readme_commands(path: Path) -> list[str]:
    """The shell commands a README gives: in code blocks, indented blocks and inline code."""
    text = path.read_text()
    found = []
    for block in re.findall(r"```(?:bash|sh)?\n(.*?)```", text, re.S):
        found += [line.strip() for line in block.splitlines()]
    found += [m.strip() for m in re.findall(r"(?m)^    ((?:python|pytest) .*)$", text)]
    found += re.findall(r"`((?:python|pytest) [^`]+)`", text)
    found = [re.sub(r"\s+#.*$", "", c) for c in found]  # trailing comments
    return [c for c in dict.fromkeys(found) if re.match(r"(python|pytest) ", c)]


def as_run(command: str, copy: Path) -> str | None:
    """``command`` as the test runs it (one rule each), or None to leave it out."""
    words = shlex.split(command)
    if "mylab" in words:
        return None  # "How to add a lab": a lab that does not exist
    replace = {
        "DIR": "notebooks",
        "path/to/folder": "solutions",
        "path/to/folder_or.zip": "submission.zip",
        "/autograder/submission": "solutions",
        "/autograder/results/results.json": "out/autograder/results.json",
        "their/results.json": "out/their/results.json",
        "RUN": "results/runs/CartPole-v1/ppo/seed0",  # a run compared with itself
        "REFERENCE": "results/runs/CartPole-v1/ppo/seed0",
    }
    words = [replace.get(w, w) for w in words]
    tool = words[1] if words[1] != "-m" else words[2]
    if words[0] == "pytest":
        return shlex.join(
            [sys.executable, "-m", *words, "-k", "not curve", "-q", "-p", "no:cacheprovider"]
        )
    if len(words) == 2 or (words[1] == "-m" and len(words) == 3 and tool == "spinup_lite.plot"):
        words.append("--help")  # a tool named in the text
    elif tool.startswith("benchmarks/") or tool in (
        "grader.reference_cpu",
        "grader.portability",
        "grader.make_expected",  # minutes (every mutant); tests/test_grader.py checks its output
        "grader.feedback",  # every mutant again; tests/test_grader.py checks its record
    ):
        words.append("--help")  # measurements of minutes: README's Numbers section
    elif "--resume" in words:
        words.append("--help")  # the run it would go on with finished its one epoch
    elif "--verify" in words:
        words[words.index("--verify")] = "--help"  # retrains every lab's first epochs
    elif tool == "train.py":
        words += shlex.split(TRAIN_SMALL) + ([] if "--impl" in words else ["--impl", "solutions"])
        words.append("--overwrite")
    elif tool in ("grader.make_results", "grader.calibrate", "grader.lab_sheet"):
        words.append("--no_train")
    elif (
        tool in ("grader", "grader.gradebook")
        and "--only" not in words
        and ("notebook1" not in words)
    ):
        words += ["--only", "numbers"]
    elif tool == "spinup_lite.evaluate" and "--episodes" in words:
        words[words.index("--episodes") + 1] = "1"
    if words[0] == "python":
        words[0] = sys.executable
    return shlex.join(words)


def earlier_commands(readme: str) -> set[str]:
    """The commands of the READMEs before ``readme`` in READMES: each command runs once, in
    the first README that gives it, so the READMEs' tests can run side by side."""
    before = READMES[: READMES.index(readme)]
    return {c for r in before for c in readme_commands(ROOT / r)}


def prepare(copy: Path) -> None:
    shutil.copytree(ROOT, copy, ignore=not_copied)
    with zipfile.ZipFile(copy / "submission.zip", "w") as z:
        z.write(ROOT / "solutions" / "vpg.py", "student/vpg.py")
    for student in ("alice", "bob"):
        (copy / "submissions" / student).mkdir(parents=True)
    shutil.copy(ROOT / "solutions" / "ppo.py", copy / "submissions" / "alice")


def test_every_readme_has_commands():
    for readme in READMES:
        assert readme_commands(ROOT / readme), readme


@pytest.mark.slow
@as_the_student  # the gradebook, run as root, grades sealed, as the autograder's user
@pytest.mark.parametrize("readme", READMES)
def test_every_readme_command_runs_as_written(readme, tmp_path):
    copy = tmp_path / "repo"
    prepare(copy)
    env = dict(script_env(), PYTHONPATH=str(copy), SDL_VIDEODRIVER="dummy")
    for command in readme_commands(copy / readme):
        if command in earlier_commands(readme):
            continue  # run as an earlier README's: once is enough
        run = as_run(command, copy)
        if run is None:
            continue
        result = subprocess.run(
            run, shell=True, cwd=copy, env=env, capture_output=True, text=True, timeout=600
        )
        assert result.returncode == 0, (
            f"{readme}: `{command}` (run as `{run}`) exited {result.returncode}\n"
            f"--- stdout\n{result.stdout[-2000:]}\n--- stderr\n{result.stderr[-2000:]}"
        )
