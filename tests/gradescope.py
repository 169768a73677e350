"""Gradescope's container, as far as this machine can make one: the packaged autograder
unpacked into ``ROOT/source``, the submission's files flat in ``ROOT/submission``, and
``run_autograder`` run as root on one core (``taskset -c 0``), in pid and mount
namespaces of its own (so it sees only its own processes, as in a container), under a
768 MB memory cgroup (v2, or v1, where root can make one).

What is not emulated: Gradescope's base image itself (Ubuntu 22.04's Python 3.10 and its
packages: tests/test_package.py resolves the requirements for it), and ``setup.sh``, which
would download and install torch for each test.
"""

from __future__ import annotations

import contextlib
import json
import os
import pwd
import re
import shutil
import subprocess
import sys
import time
import uuid
import zipfile
from pathlib import Path

from grader import limits

MEMORY_MB = 768  # Gradescope's default container
CGROUP = Path("/sys/fs/cgroup")


def unpack(archive: zipfile.ZipFile, root: Path, config: dict, files=None) -> Path:
    """``root`` as Gradescope lays it out: ``archive`` in ``source`` (its autograder.json
    replaced by ``config``), and ``files`` (name -> text), if given, in ``submission``."""
    archive.extractall(root / "source")
    (root / "source" / "autograder.json").write_text(json.dumps(config))
    (root / "source" / "run_autograder").chmod(0o755)
    if files is not None:
        (root / "submission").mkdir()
        for name, text in files.items():
            (root / "submission" / name).write_text(text)
    root.chmod(0o755)  # the student's user traverses it to its copy of the submission
    return root


def _memory_limit_file(folder: Path) -> Path | None:
    """Where a new cgroup's memory limit goes, if root can make one under ``folder``."""
    if (CGROUP / "cgroup.controllers").exists():  # v2 at the top
        enabled = (CGROUP / "cgroup.subtree_control").read_text().split()
        return folder / "memory.max" if "memory" in enabled else None
    if (CGROUP / "memory" / "memory.limit_in_bytes").exists():  # v1
        return folder / "memory.limit_in_bytes"
    return None


@contextlib.contextmanager
def memory_cgroup(mb: int = MEMORY_MB):
    """A fresh cgroup with ``mb`` of memory; yields a ``preexec_fn`` that moves the child
    into it (None where this machine lets no one make one), and removes it afterwards."""
    base = CGROUP if (CGROUP / "cgroup.controllers").exists() else CGROUP / "memory"
    folder = base / f"spinup_lite_gradescope_{uuid.uuid4().hex[:8]}"
    limit = _memory_limit_file(folder)
    try:
        folder.mkdir()
        limit.write_text(str(mb << 20))
    except (OSError, AttributeError):  # not root, read-only, or no memory controller
        with contextlib.suppress(OSError):
            folder.rmdir()
        yield None
        return
    procs = folder / "cgroup.procs"
    try:
        yield lambda: procs.write_text(str(os.getpid()))
    finally:
        for _ in range(100):  # the last processes may take a moment to leave it
            with contextlib.suppress(OSError):
                folder.rmdir()
                break
            time.sleep(0.05)


def contained(cmd: list[str]) -> list[str]:
    """``cmd`` on one core, in pid and mount namespaces of its own (where root can make them)."""
    if os.geteuid() != 0 or not shutil.which("unshare"):
        return ["taskset", "-c", "0", *cmd]
    namespaces = ["unshare", "--pid", "--fork", "--kill-child", "--mount", "--mount-proc"]
    return ["taskset", "-c", "0", *namespaces, *cmd]


def command(root: Path) -> list[str]:
    """``run_autograder``, :func:`contained`."""
    return contained([str(root / "source" / "run_autograder")])


def environment(root: Path) -> dict:
    """What run_autograder is given: the root, and this machine's interpreter (the image's
    venv, on Gradescope)."""
    env = dict(os.environ, AUTOGRADER_ROOT=str(root), AUTOGRADER_PYTHON=sys.executable)
    env.pop("PYTHONPATH", None)
    return env


def run_autograder(root: Path, said: list | None = None) -> dict:
    """run_autograder in an emulation of Gradescope's container (this module); what
    it printed goes to ``said``, if given."""
    with memory_cgroup() as into_cgroup:
        result = subprocess.run(
            command(root),
            env=environment(root),
            capture_output=True,
            text=True,
            timeout=300,
            preexec_fn=into_cgroup,  # noqa: PLW1509 - the test's main thread
        )
    assert result.returncode == 0, result.stdout + result.stderr
    if said is not None:
        said.append(result.stdout)
    return json.loads((root / "results" / "results.json").read_text())


def student_uid(report: dict) -> int:
    """The user that the grading of ``report`` ran student code as, named in its output
    (another grading side by side holds another)."""
    return pwd.getpwnam(re.search(r"Student code ran as (\S+),", report["output"])[1]).pw_uid


def student_processes(report: dict) -> list[int]:
    """The live processes of :func:`student_uid`."""
    uid = student_uid(report)
    return [pid for pid in pids() if owner(pid) == uid and limits.state(pid) not in "ZX"]


def pids():
    return [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]


def owner(pid: int):
    try:
        return Path(f"/proc/{pid}").stat().st_uid
    except OSError:
        return None
