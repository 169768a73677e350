"""Grading a class: one submission on one core, the worst hang, and many submissions over MPI.

    python benchmarks/deployment.py                      # every part
    python benchmarks/deployment.py --part hang    # one part: one_core, sealed, hang, gradebook

Prints, beside Gradescope's default limits (1/2 vCPU, 768 MB, 10 minutes):

- **one_core**: ``taskset -c 0 python -m grader --submission solutions`` (both
  labs, every check): wall time and the peak memory summed over the grader's
  process tree (RSS, sampled every 50 ms). At half a CPU the time doubles.
- **sealed**: the packaged autograder (``python -m grader.package``) run as
  Gradescope runs it, as root (this part needs root) under ``taskset -c 0``,
  with the reference's files flat in ``submission/``: sealed, the student's
  code as an unprivileged user, each worker in a pid namespace where the
  machine allows one. The default labs together, or each ``--lab`` alone.
- **hang**: ``taskset -c 0 python -m grader --only numbers`` on a submission
  whose every function loops forever with every catchable signal ignored: the
  worst case of the numbers checks, on one core (goal ≤ 2 minutes).
- **gradebook**: 20 submissions (the reference, the templates, mutants) with
  ``--only numbers``, serial against ``mpiexec -n 3 python -m mpi4py.futures``
  (one manager and two workers): wall times and the ratio, and whether the
  scores agree.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks import record  # noqa: E402
from grader.grade import DEFAULT_LABS, LABS  # noqa: E402
from grader.implementations import materialise  # noqa: E402
from grader.selftest import MUTANTS  # noqa: E402
from spinup_lite.mpi import find_mpiexec  # noqa: E402
from tests import gradescope  # noqa: E402
from tests.helpers import reachable_by_others  # noqa: E402
from tests.test_sandbox import HANG_EVERYWHERE  # noqa: E402

GRADESCOPE = "Gradescope's defaults: 1/2 vCPU, 768 MB, 10 minutes per submission"


def tree_rss_mb(pid: int) -> float:
    """The resident memory of ``pid`` and all its descendants, in MB."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            status = (entry / "status").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry.name))
        for line in status.splitlines():
            if line.startswith("VmRSS:"):
                rss[int(entry.name)] = int(line.split()[1])
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo += children.get(p, [])
    return total / 1024


def measure(cmd, cwd=ROOT, env=None) -> tuple[float, float, subprocess.CompletedProcess]:
    """Run ``cmd``; its wall time, the peak RSS of its process tree, and its outcome."""
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT)
        peak = 0.0
        while proc.poll() is None:
            peak = max(peak, tree_rss_mb(proc.pid))
            time.sleep(0.05)
        wall = time.perf_counter() - start
        out.seek(0)
        text = out.read().decode(errors="replace")
    return wall, peak, subprocess.CompletedProcess(cmd, proc.returncode, text)


def env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")


def groups(labs) -> list[list[str]]:
    """The default labs as one submission, or each of ``labs`` on its own."""
    return [[lab] for lab in labs] if labs else [list(DEFAULT_LABS)]


def one_core(tmp: Path, labs=None) -> None:
    """Full grading of the reference on one core (``groups``)."""
    figures, said = {}, []
    for group in groups(labs):
        cmd = ["taskset", "-c", "0", sys.executable, "-m", "grader", "--submission", "solutions"]
        cmd += [word for lab in group for word in ("--lab", lab)]
        wall, peak, done = measure([*cmd, "--out", str(tmp / "r.json")], env=env())
        total = done.stdout.strip().splitlines()[-2] if done.stdout.strip() else "?"
        name = ", ".join(group)
        figures[name] = {"wall_s": wall, "peak_mb": peak, "report": total}
        said.append(f"{name}: {wall:.0f} s ({total.removeprefix('total: ')}), {peak:.0f} MB")
    record.save(
        "deployment_one_core",
        "full grading of the reference on one core (taskset -c 0), peak memory of the "
        f"process tree; {GRADESCOPE}",
        "; ".join(said),
        figures,
    )


def part_times(log: str, labs: list[str]) -> dict[str, float]:
    """The seconds each part of a grading took (the numbers checks, then each lab's curves),
    from the autograder's "results.json written at N s" lines; what precedes the first part
    (unpacking, sealing) goes with it."""
    at = [float(s) for s in re.findall(r"results\.json written at (\d+) s", log)]
    names = ["numbers"] + [f"{lab} curves" for lab in labs]
    if len(at) != len(names):
        return {}
    return {name: t - before for name, t, before in zip(names, at, [0.0, *at])}


def sealed(tmp: Path, labs=None) -> None:
    """The packaged autograder as Gradescope runs it, as root on one core (``groups``)."""
    if os.geteuid() != 0:
        sys.exit("--part sealed runs the autograder as root, as Gradescope does")
    dist = tmp / "dist"
    package = [sys.executable, "-m", "grader.package", "--out", str(dist)]
    subprocess.run(package, cwd=ROOT, env=env(), check=True, stdout=subprocess.DEVNULL)
    figures, said = {}, []
    for group in groups(labs):
        root = tmp / "autograder"
        shutil.rmtree(root, ignore_errors=True)
        files = {f"{lab}.py": (ROOT / "solutions" / f"{lab}.py").read_text() for lab in group}
        with zipfile.ZipFile(dist / "autograder.zip") as z:
            gradescope.unpack(z, root, {"labs": group}, files)
        with reachable_by_others(tmp):
            cmd = ["taskset", "-c", "0", str(root / "source" / "run_autograder")]
            wall, peak, done = measure(cmd, env=gradescope.environment(root))
        report = json.loads((root / "results" / "results.json").read_text())
        score, most = report["score"], sum(t["max_score"] for t in report["tests"])
        contained = "pid namespace" in done.stdout and "allows no pid namespace" not in done.stdout
        name = ", ".join(group)
        parts = part_times(done.stdout, group)
        figures[name] = {"wall_s": wall, "peak_mb": peak, "score": score, "max_score": most,
                         "pid_namespaces": contained, "parts_s": parts}  # fmt: skip
        each = ", ".join(f"{part} {s:.0f} s" for part, s in parts.items())
        said.append(f"{name}: {wall:.0f} s ({score:g}/{most:g}; {each}), {peak:.0f} MB")
    record.save(
        "deployment_sealed",
        "the packaged autograder, sealed, as root on one core (taskset -c 0), the reference "
        f"as submission; peak memory of the process tree; {GRADESCOPE}",
        "; ".join(said) + f"; workers in pid namespaces: {contained}",
        figures,
    )


def hang(tmp: Path) -> None:
    folder = tmp / "hang"
    folder.mkdir()
    for lab in ("ppo", "vpg"):
        source = (ROOT / "solutions" / f"{lab}.py").read_text()
        (folder / f"{lab}.py").write_text(source + "\n" + HANG_EVERYWHERE)
    cmd = ["taskset", "-c", "0", sys.executable, "-m", "grader", "--submission", str(folder)]
    cmd += ["--only", "numbers"]
    wall, peak, done = measure([*cmd, "--out", str(tmp / "h.json")], env=env())
    record.save(
        "deployment_hang",
        "the worst case of --only numbers on one core: every function loops forever, "
        "every catchable signal ignored",
        f"{wall:.0f} s (goal ≤ 120 s), peak memory {peak:.0f} MB, exit {done.returncode}",
        {"wall_s": wall, "peak_mb": peak, "exit": done.returncode},
    )


def submissions(tmp: Path, n: int = 20) -> Path:
    folder = tmp / "class"
    folder.mkdir()
    for i, name in enumerate(sorted(MUTANTS)[: n - 2]):
        lab = MUTANTS[name][0]
        sub = materialise(name, folder / f"student{i:02d}")
        for other in ("ppo", "vpg"):  # the other lab: the reference
            if other != lab:
                shutil.copy(ROOT / "solutions" / f"{other}.py", sub / f"{other}.py")
    shutil.copytree(ROOT / "solutions", folder / "student98", ignore=shutil.ignore_patterns("_*"))
    shutil.copytree(ROOT / "labs", folder / "student99", ignore=shutil.ignore_patterns("_*"))
    return folder


def gradebook(tmp: Path) -> None:
    folder = submissions(tmp)
    n = len(list(folder.iterdir()))
    book = [sys.executable, "-m", "grader.gradebook", str(folder), "--only", "numbers"]
    serial, _, done = measure([*book, "--out", str(tmp / "serial")], env=env())
    assert done.returncode == 0, done.stdout
    mpi = [find_mpiexec(), "-n", "3", sys.executable, "-m", "mpi4py.futures", *book[1:]]
    parallel, _, done = measure([*mpi, "--out", str(tmp / "mpi")], env=env())
    assert done.returncode == 0, done.stdout

    def scores(out):
        with open(tmp / out / "gradebook.csv") as f:
            return sorted(map(tuple, csv.reader(f)))

    same = scores("serial") == scores("mpi")
    ratio = serial / parallel
    record.save(
        "deployment_gradebook",
        f"gradebook, {n} submissions, --only numbers: serial against mpiexec -n 3 (two workers)",
        f"serial {serial:.0f} s, over MPI {parallel:.0f} s ({ratio:.2f}× faster); the same "
        f"scores: {same}",
        {"serial_s": serial, "mpi_s": parallel, "same_scores": same},
    )


PARTS = {"one_core": one_core, "sealed": sealed, "hang": hang, "gradebook": gradebook}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=list(PARTS), action="append")
    parser.add_argument(
        "--lab",
        choices=list(LABS),
        action="append",
        help="one_core, sealed: grade each of these on its own (default: the default labs "
        "together)",
    )
    args = parser.parse_args(argv)
    print(f"cores: {len(os.sched_getaffinity(0))}")
    for part in args.part or list(PARTS):
        with tempfile.TemporaryDirectory() as tmp:
            if part in ("one_core", "sealed"):
                PARTS[part](Path(tmp), args.lab)
            else:
                PARTS[part](Path(tmp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
