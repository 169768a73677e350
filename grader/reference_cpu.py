"""The CPU time the reference's curve-check runs take, against which the limits are set.

    python -m grader.reference_cpu           # every lab; --lab L for some

trains solutions/ on every curve check exactly as the grader does (the same envs, settings
and seeds, a check's seeds one after another in one process) and writes
grader/data/reference_cpu.json: per lab and env, each run's CPU seconds and their median,
and the machine they were measured on. ``grader.curves.ENVS`` gives each env a limit of
at least ``CPU_FACTOR`` times the largest median there (tests/test_curves.py checks it),
and a run stopped at its limit is told the reference's figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

from spinup_lite.algos import LABS
from spinup_lite.machine import machine

from .curves import REFERENCE_CPU, SEEDS, check_name, lab_envs, make_job, train_all
from .sandbox import ROOT


def measure(labs) -> dict:
    jobs = [
        dict(
            make_job(lab, ROOT / "solutions" / f"{lab}.py", env_id, seed),
            batch=check_name(lab, env_id),
        )
        for lab in labs
        for env_id in lab_envs(lab)
        for seed in SEEDS
    ]
    out: dict = {}
    for job, result in zip(jobs, train_all(jobs)):
        if "error" in result:
            raise RuntimeError(f"the reference failed {check_name(job['lab'], job['env_id'])}")
        runs = out.setdefault(job["lab"], {}).setdefault(job["env_id"], {"runs": []})["runs"]
        runs.append(round(result["cpu_seconds"], 2))
    for envs in out.values():
        for entry in envs.values():
            entry["median"] = statistics.median(entry["runs"])
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lab", action="append", choices=list(LABS), help="default: every lab")
    args = parser.parse_args(argv)
    committed = json.loads(REFERENCE_CPU.read_text()) if REFERENCE_CPU.is_file() else {}
    labs = {**committed.get("labs", {}), **measure(args.lab or list(LABS))}
    REFERENCE_CPU.write_text(
        json.dumps({"machine": machine(), "labs": labs}, indent=1, sort_keys=True) + "\n"
    )
    for lab, envs in labs.items():
        for env_id, entry in envs.items():
            print(f"{lab:10s} {env_id:18s} median {entry['median']:6.1f} CPU s  {entry['runs']}")
    print(f"wrote {REFERENCE_CPU.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
