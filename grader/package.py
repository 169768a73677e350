"""Build what an instructor hands out: Gradescope's autograder.zip and the student handout.

    python -m grader.package [--out dist] [--lab ppo --lab vpg] [--only numbers]
                             [--time_limit_s 600]
                             [--handout_folder spinup_lite_lab]

``dist/autograder.zip`` is what Gradescope's "Configure Autograder" page takes:

- ``setup.sh``: run once when Gradescope builds the image (Ubuntu, as root):
  a virtual environment with the pinned dependencies (``requirements.txt``,
  this machine's own versions; torch's CPU wheel) and the unprivileged user;
- ``run_autograder``: run for every submission; it calls ``python -m
  grader.autograder``, which seals the grader from the student's code and
  writes ``/autograder/results/results.json``;
- the grader, its data and the core; ``autograder.json`` names the labs graded.

``dist/handout.zip`` is what students get, in one folder (``--handout_folder``):
the lab templates, the core, train.py and test.py, the reference curves, the
student versions of the notebooks, and the grader with its *visible* checks
only (``python -m grader`` runs them locally; the hidden checks, their
expected values and the notebooks' answers stay with the autograder). Its
README.md is the students' own (``docs/handout_README.md``, with the labs
this autograder grades), and its ``setup.sh`` installs and then lists what is
left to write.

Neither holds solutions/, notebooks/solutions/, the notebook sources, the
grader's self-test (``grader/selftest/``, edits of the solutions) or the tools
that need the solutions. tests/test_package.py opens both and proves it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

from .autograder import DEADLINE_SHARE, GRADESCOPE_TIMEOUT_S, STUDENT
from .checks import V, what_checks_read
from .grade import DEFAULT_LABS, HANDOUT, LABS
from .notebook import NOTEBOOKS

ROOT = Path(__file__).resolve().parents[1]
HANDOUT_MARKER = HANDOUT.relative_to(ROOT).as_posix()  # grade.py: visible checks only

# Never in either archive: the solutions, and what is made from or holds them.
NEVER = (
    "solutions/",
    "notebooks/solutions/",
    "notebooks/source/",
    "grader/selftest/",
    "tools/",
    "tests/",
    ".ci/",
    "benchmarks/",
)
# The instructor's commands, which need the solutions or the self-test.
INSTRUCTOR_ONLY = tuple(
    f"grader/{name}.py"
    for name in (
        "implementations",
        "calibrate",
        "feedback",
        "make_expected",
        "make_results",
        "lab_sheet",
        "portability",
        "reference_cpu",
        "solution_markers",
    )
) + ("grader/package.py",)
AUTOGRADER = ("grader/", "spinup_lite/", "results/bands.json", "pyproject.toml")
HANDOUT_FILES = (
    "pyproject.toml",
    "train.py",
    "test.py",
    "scripts/setup.sh",
    "labs/",
    "spinup_lite/",
    "notebooks/",
    "results/",
    "grader/",
)
# In the handout, the grader's data holds only what the visible checks need, and the
# instructor's documents of the grader (its calibration, its self-test) stay out: the
# students' README.md says what the local grader does.
HANDOUT_SECRETS = (
    "grader/data/expected.json",
    *(f"grader/data/{lab}.json" for lab in NOTEBOOKS),
    "grader/README.md",
    "grader/implementations.md",
)

SETUP_SH = f"""#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image (Ubuntu 22.04 with
# Python 3.10 by default, or 24.04 with 3.12). The grader needs Python 3.11 or newer (MuJoCo 4
# has no wheel for 3.10): Ubuntu 22.04 gets python3.11 from its own archive.
set -euo pipefail
cd /autograder/source
fail() {{ echo "AUTOGRADER SETUP FAILED: $*" >&2; exit 1; }}
recent() {{ "$1" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2> /dev/null; }}
newest_python() {{
    for p in python3.13 python3.12 python3.11 python3; do
        if command -v "$p" > /dev/null && recent "$p"; then echo "$p"; return 0; fi
    done
    return 1
}}
PYTHON="$(newest_python || true)"
if [ -z "$PYTHON" ]; then
    apt-get update && apt-get install -y python3.11 python3.11-venv || fail "no Python 3.11+"
    PYTHON=python3.11
fi
if ! "$PYTHON" -c 'import ensurepip, venv' 2> /dev/null; then
    apt-get update && apt-get install -y "$(basename "$PYTHON")-venv" || fail "no venv for $PYTHON"
fi
"$PYTHON" -m venv .venv || fail "$PYTHON -m venv"
.venv/bin/python -m pip install --quiet --upgrade pip || fail "upgrading pip"
.venv/bin/python -m pip install --quiet -r requirements.txt || fail "installing requirements.txt"
# Every module the grader and the training runs import, before the image is kept.
.venv/bin/python -c 'import torch, gymnasium, mujoco, Box2D, nbclient, ipykernel, grader.grade' \\
    || fail "the grader does not import"
id {STUDENT} > /dev/null 2>&1 || \\
    useradd --system --no-create-home --shell /usr/sbin/nologin {STUDENT} || fail "useradd"
echo "autograder setup done: $(.venv/bin/python --version)"
"""

HANDOUT_README = ROOT / "docs" / "handout_README.md"
HANDOUT_SETUP = """#!/usr/bin/env bash
# Set everything up (.venv, scripts/setup.sh), then run the local grader's quick checks on
# labs/: the list of what is left to write.
set -euo pipefail
cd "$(dirname "$0")"
bash scripts/setup.sh
.venv/bin/python -m grader {grade_flags}--only numbers
"""

RUN_AUTOGRADER = """#!/usr/bin/env bash
# Gradescope runs this, as root, for every submission. AUTOGRADER_ROOT and
# AUTOGRADER_PYTHON let tests run it outside Gradescope's container.
set -euo pipefail
ROOT="${AUTOGRADER_ROOT:-/autograder}"
PYTHON="${AUTOGRADER_PYTHON:-$ROOT/source/.venv/bin/python}"
cd "$ROOT/source"
exec "$PYTHON" -m grader.autograder --root "$ROOT"
"""


# Outside a git checkout (a copy, an unpacked archive): what .gitignore leaves out.
IGNORED_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", ".ruff_cache"}
IGNORED_AT_TOP = {
    "data", "dist", "build", "graded", "results.json", "results_summary.json", "results_curves"
}  # fmt: skip


def tracked_files() -> list[str]:
    """The repository's files that git does not ignore (no caches, no venv, no local runs)."""
    if not (ROOT / ".git").exists():
        found = []
        for folder, dirs, files in os.walk(ROOT):
            dirs[:] = [d for d in dirs if d not in IGNORED_DIRS and not d.endswith(".egg-info")]
            found += [(Path(folder) / f).relative_to(ROOT).as_posix() for f in files]
        return sorted(
            f
            for f in found
            if f.split("/")[0] not in IGNORED_AT_TOP and not ("/" not in f and f.endswith(".png"))
        )
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout
    return sorted(p for p in out.decode().split("\0") if p and (ROOT / p).is_file())


def selected(files, include, exclude=()) -> list[str]:
    def within(path, prefixes):
        return any(path == p or (p.endswith("/") and path.startswith(p)) for p in prefixes)

    excluded = NEVER + INSTRUCTOR_ONLY + tuple(exclude)
    return [f for f in files if within(f, include) and not within(f, excluded)]


# What the autograder needs beyond the core's dependencies: running the graded notebooks.
AUTOGRADER_EXTRAS = ("nbformat", "nbclient", "ipykernel")


def runtime_dependencies() -> list[str]:
    """pyproject.toml's dependencies, and the notebooks extra's that the autograder needs."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = [
        dep
        for dep in project["optional-dependencies"]["notebooks"]
        if re.split(r"[<>=\[ ;]", dep, maxsplit=1)[0] in AUTOGRADER_EXTRAS
    ]
    return [*project["dependencies"], *extras]


def requirements() -> str:
    """The autograder's requirements.txt: the project's runtime dependencies as pyproject.toml
    states them (exact pins where the grading depends on the version: torch, Gymnasium,
    MuJoCo's physics; ranges elsewhere), never a freeze of this machine's environment, whose
    dev tools and versions need not exist for Gradescope's Python."""
    # The +cpu torch wheel lives on PyTorch's own index (PyPI's torch pulls CUDA).
    return (
        "--extra-index-url https://download.pytorch.org/whl/cpu\n"
        + "\n".join(runtime_dependencies())
        + "\n"
    )


def add(z: zipfile.ZipFile, name: str, data: bytes | str, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
    info.external_attr = (0o755 if executable else 0o644) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    z.writestr(info, data)


def visible_expected() -> dict:
    """expected.json cut down to what the visible checks read (no hidden check's value)."""
    from .labs import CHECKS

    expected = json.loads((ROOT / "grader" / "data" / "expected.json").read_text())
    return {
        lab: what_checks_read([c for c in CHECKS if c.lab == lab and c.visibility == V], tasks)
        for lab, tasks in expected.items()
    }


def build_autograder(
    path: Path, labs, only: str | None, time_limit_s: float = GRADESCOPE_TIMEOUT_S
) -> list[str]:
    files = selected(tracked_files(), AUTOGRADER)
    config = {"labs": list(labs), "only": only, "time_limit_s": time_limit_s}
    with zipfile.ZipFile(path, "w") as z:
        add(z, "setup.sh", SETUP_SH, executable=True)
        add(z, "run_autograder", RUN_AUTOGRADER, executable=True)
        add(z, "requirements.txt", requirements())
        add(z, "autograder.json", json.dumps(config, indent=1))
        for f in files:
            add(z, f, (ROOT / f).read_bytes())
    return files


def handout_readme(folder: str, labs) -> str:
    """The students' README.md: docs/handout_README.md, for these labs and this folder."""
    from spinup_lite.algos import get_lab

    from .curves import lab_envs

    named = [f"{get_lab(lab).title} (`labs/{lab}.py`)" for lab in labs]
    return HANDOUT_README.read_text().format(
        labs_table=labs_table(labs),
        title="spinup_lite: " + " and ".join(f"the {lab} lab" for lab in labs),
        lab_list=", ".join(named[:-1]) + " and " + named[-1] if len(named) > 1 else named[0],
        folder=folder,
        first=labs[0],
        env=lab_envs(labs[0])[0],  # the first env it is graded on, whose reference is in results/
        grade=f"python -m grader {grade_flags(labs)}".strip(),
    )


SEALED_BENCH = ROOT / "results" / "bench" / "deployment_sealed.json"


def student_results_readme(labs) -> str:
    """The handout's results/README.md (``make_results.readme``'s student copy)."""
    from .curves import BANDS
    from .make_results import readme

    return readme(json.loads(BANDS.read_text()), student_labs=list(labs))


def labs_table(labs) -> str:
    """The handout README's table of its labs: the file, the flags, what the grader trains,
    and how long one lab's grading took sealed on one core (benchmarks/deployment.py)."""
    from spinup_lite.algos import get_lab

    from .curves import SEEDS, lab_envs, settings

    measured, machine = {}, None
    records = json.loads(SEALED_BENCH.read_text()) if SEALED_BENCH.is_file() else {}
    for command, record in records.items():
        if "--lab" in command:  # one lab at a time
            machine = record["machine"]["cpu"]
            measured |= {lab: f["wall_s"] for lab, f in record["figures"].items()}
    rows = [
        "| lab | your file | train it with | grade it with | the grader trains it on "
        "| its grading, on one core |",
        "|---|---|---|---|---|---|",
    ]
    for lab in labs:
        envs = ", ".join(f"{e} ({settings(lab, e)['epochs']} epochs)" for e in lab_envs(lab))
        took = f"about {measured[lab]:.0f} s" if lab in measured else "not measured"
        rows.append(
            f"| {get_lab(lab).title} | `labs/{lab}.py` | `--algo {lab}` | `--lab {lab}` "
            f"| {envs}, seeds {', '.join(map(str, SEEDS))} | {took} |"
        )
    note = (
        f"\n\nThe grading times are the reference's, one lab at a time, measured on {machine}; "
        "Gradescope's default half a CPU takes about twice as long."
        if machine
        else ""
    )
    return "\n".join(rows) + note


def grade_flags(labs) -> str:
    """What ``python -m grader`` needs to grade ``labs``: nothing for its default ones."""
    return "" if list(labs) == list(DEFAULT_LABS) else "".join(f"--lab {lab} " for lab in labs)


# What tells course staff how a lab or a notebook is made (tools/make_labs.py,
# tools/make_notebooks.py): the lines above a lab's docstring, a notebook's closing italic
# paragraph. The student's copy has neither.
STAFF_HEADER = re.compile(rb"\A(# Course staff:.*\n)(#.*\n)*")
STAFF_NOTE = re.compile(r"\s*\*Course staff:.*?\*\s*$", re.S)


def _lab_sheet_readme(labs) -> str:
    from .lab_sheet import readme

    return readme(student=True)


def _carracing_readme(labs) -> str:
    from benchmarks import carracing

    return carracing.report_text([carracing.summarise(run) for run in carracing.runs()], True)


def _continuous_readme(labs) -> str:
    from benchmarks import continuous

    return continuous.student_copy((ROOT / "results" / "continuous" / "README.md").read_text())


# results/'s READMEs as the student reads them, for the assignment's ``labs``: the student's
# commands, no instructor's tool.
STUDENT_READMES = {
    "results/README.md": student_results_readme,
    "results/lab_sheet/README.md": _lab_sheet_readme,
    "results/carracing/README.md": _carracing_readme,
    "results/continuous/README.md": _continuous_readme,
}


def student_copy(name: str, data: bytes, labs=DEFAULT_LABS) -> bytes:
    """What the handout of ``labs`` ships of the tracked file ``name``, whose bytes are
    ``data``."""
    if name in STUDENT_READMES:
        return STUDENT_READMES[name](labs).encode()
    if name.startswith("labs/") and name.endswith(".py"):
        return STAFF_HEADER.sub(b"", data)
    if name.startswith("notebooks/") and name.endswith(".ipynb"):
        notebook = json.loads(data)
        for cell in notebook["cells"]:
            text = "".join(cell["source"])
            cell["source"] = STAFF_NOTE.sub("", text).splitlines(keepends=True)
        return (json.dumps(notebook, indent=1, ensure_ascii=False) + "\n").encode()
    return data


def build_handout(path: Path, labs=DEFAULT_LABS, folder: str = "spinup_lite_lab") -> list[str]:
    # The assignment's labs only: a template of a lab it does not grade is another course.
    others = tuple(f"labs/{lab}.py" for lab in LABS if lab not in labs)
    from .make_results import RESULTS_OF_LABS

    others += tuple(
        f"results/{name}/" for name, of in RESULTS_OF_LABS.items() if not set(of) & set(labs)
    )
    files = selected(tracked_files(), HANDOUT_FILES, exclude=(*HANDOUT_SECRETS, *others))
    with zipfile.ZipFile(path, "w") as z:
        for f in files:
            data = student_copy(f, (ROOT / f).read_bytes(), labs)
            add(z, f"{folder}/{f}", data, f.endswith(".sh"))
        add(z, f"{folder}/README.md", handout_readme(folder, labs))
        add(z, f"{folder}/setup.sh", HANDOUT_SETUP.format(grade_flags=grade_flags(labs)), True)
        expected = json.dumps(visible_expected(), sort_keys=True)  # as make_expected writes it
        add(z, f"{folder}/grader/data/expected.json", expected)
        add(z, f"{folder}/{HANDOUT_MARKER}", json.dumps({"visible_only": True}))
    return files


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m grader.package", description=__doc__)
    parser.add_argument("--out", default="dist", help="where the two archives go")
    parser.add_argument(
        "--lab",
        choices=list(LABS),
        action="append",
        help=f"a lab the autograder grades (repeat; default: {', '.join(DEFAULT_LABS)})",
    )
    parser.add_argument("--only", choices=["numbers", "curves"], help="grade part of the checks")
    parser.add_argument(
        "--time_limit_s",
        type=float,
        default=GRADESCOPE_TIMEOUT_S,
        help='the assignment\'s "Autograder timeout" on Gradescope, in seconds (default '
        f"{GRADESCOPE_TIMEOUT_S}, Gradescope's): the grading stops at "
        f"{DEADLINE_SHARE * 100:.0f}%% of it, and what it has not graded by then fails as not run",
    )
    parser.add_argument(
        "--handout_folder",
        default="spinup_lite_lab",
        help="the folder handout.zip unpacks into (its README names it)",
    )
    args = parser.parse_args(argv)
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", args.handout_folder):
        parser.error(f"--handout_folder {args.handout_folder!r}: one folder name, of letters, "
                     "digits, '_', '.' and '-'")  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    labs = list(dict.fromkeys(args.lab or DEFAULT_LABS))
    if args.time_limit_s < 60:
        parser.error(f"--time_limit_s {args.time_limit_s:g}: at least 60 seconds")
    build_autograder(out / "autograder.zip", labs, args.only, args.time_limit_s)
    build_handout(out / "handout.zip", labs, args.handout_folder)
    print(
        f"wrote {out / 'autograder.zip'} (for Gradescope) and {out / 'handout.zip'} (students; "
        f"it unpacks into {args.handout_folder}/)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
