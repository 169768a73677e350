"""Trains learning-curve runs with a student's lab file, one after another, in a process of its own.

    python -m grader.train_worker JOBS_JSON

JOBS_JSON holds a list of jobs, each with ``lab``, ``path`` (the student's
file), ``env_id``, ``seed``, ``settings`` (the lab's settings, as
:func:`spinup_lite.algos.train` takes them), ``evaluation`` (after which
``epochs`` to save the actor, at ``prefix<epoch>.npz``: the grader plays those
policies itself, grader/evaluate.py), ``output_dir`` (where progress.txt goes,
or null) and ``result_file``. Each result file receives
``{"returns": [AverageEpRet of each epoch], "seconds": ...}`` or
``{"error": ...}`` as its run ends, written whole (the grader starts the next
run's clock when it appears). The first run that fails ends the process: the
check has failed already.

The student's file is imported afresh for every run, so no state of one seed's
run reaches the next.
"""

from __future__ import annotations

import json
import os
import sys
import time

from grader.evaluate import save_snapshot
from grader.worker import import_student, student_error
from spinup_lite.algos import get_lab, train

# Kept before student code can replace them.
_dump, _replace = json.dump, os.replace


def run(job: dict) -> dict:
    """One training run: its AverageEpRet per epoch, or the student's error."""
    start = time.time()
    try:
        lab = get_lab(job["lab"])
        module = import_student(job["lab"], job["path"])
        snapshots = job["evaluation"]

        def on_epoch(epoch, ac, obs_norm):
            if epoch in snapshots["epochs"]:
                save_snapshot(snapshots["prefix"], epoch, ac, obs_norm)

        history = train(
            lab,
            module,
            job["env_id"],
            seed=job["seed"],
            output_dir=job["output_dir"],
            quiet=True,
            on_epoch=on_epoch,
            **job["settings"],
        )
        return {
            "returns": [float(row["AverageEpRet"]) for row in history],
            "seconds": time.time() - start,
        }
    except BaseException as exc:  # noqa: BLE001 - student code may raise anything
        return {"error": student_error(exc, job["path"])}


def main(argv) -> int:
    (jobs_file,) = argv
    with open(jobs_file) as f:
        jobs = json.load(f)
    for job in jobs:
        out = run(job)
        partial = job["result_file"] + ".part"
        with open(partial, "w") as f:
            _dump(out, f)
        _replace(partial, job["result_file"])
        if "error" in out:
            break
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
