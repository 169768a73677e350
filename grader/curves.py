"""The learning-curve checks: train with the student's code on four envs, compare with the band.

Every setting lives in ``ENVS`` below, the one table that both
``python -m grader.make_results`` (the reference band in results/) and the
grader read. A check trains the student's lab on one env with each of the
grading ``SEEDS`` and passes when the *learning score* (the mean AverageEpRet
over all epochs, i.e. the area under the learning curve, averaged over the
seeds) reaches the band's threshold:

    threshold = mean_ref - Z * sd_ref / sqrt(len(SEEDS))

where mean_ref and sd_ref are the mean and standard deviation of the
reference's per-seed learning score over ``BAND_SEEDS``. grader/README.md
gives the measured false-failure rate of this rule (``python -m grader.calibrate``).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from spinup_lite.algos import LABS, get_lab

from .checks import Check
from .sandbox import MAX_OUTPUT_BYTES, SANDBOX, log_tail, private_dir, spawn, stop

ROOT = Path(__file__).resolve().parents[1]
BANDS = ROOT / "results" / "bands.json"
CURVE_POINTS = 30  # per lab; the numbers checks carry the other 70

SEEDS = (1000, 1001, 1002)  # the grading seeds: the same for every student
BAND_SEEDS = tuple(range(20))  # the reference runs in results/
Z = 3.0

# Per env: its points, the wall-clock limit of one run, and the settings every lab
# trains with there. Each lab's own settings per env (where its defaults can't learn
# within the budget) are in its declaration, ``Lab.curves`` (spinup_lite/algos/<lab>.py).
ENVS = {
    "CartPole-v1": dict(points=9, limit_s=60, every_lab=dict(epochs=20)),
    "LunarLander-v3": dict(points=7, limit_s=90, every_lab=dict(epochs=25)),
    # The usual Pendulum settings: its reward depends on the state now, so a short
    # horizon (gamma 0.9) is enough; a wider net learns faster in 25 epochs.
    "Pendulum-v1": dict(
        points=7, limit_s=90, every_lab=dict(epochs=25, gamma=0.9, lam=0.95, hidden_sizes=[64, 64])
    ),
    "BipedalWalker-v3": dict(points=7, limit_s=150, every_lab=dict(epochs=25)),
}
assert sum(e["points"] for e in ENVS.values()) == CURVE_POINTS


def settings(lab: str, env_id: str) -> dict:
    """The keyword arguments of :func:`spinup_lite.algos.train` for ``env_id``'s curve check."""
    return {**ENVS[env_id]["every_lab"], **get_lab(lab).curves[env_id]}


def check_name(lab: str, env_id: str) -> str:
    return f"{lab}/curve/{env_id}"


CURVE_CHECKS = [
    Check(
        check_name(lab, env_id),
        lab,
        e["points"],
        "visible",
        [],
        f"learns {env_id} about as fast as the reference ({settings(lab, env_id)['epochs']} "
        f"epochs, seeds {', '.join(map(str, SEEDS))})",
        judge=None,
    )
    for lab in LABS
    for env_id, e in ENVS.items()
]


def learning_score(returns) -> float:
    """Mean AverageEpRet over the epochs (epochs with no finished episode are skipped)."""
    finite = [r for r in returns if math.isfinite(r)]
    return float(np.mean(finite)) if finite else -math.inf


# -- training runs, in parallel subprocesses -------------------------------------------------


def make_job(lab, path, env_id, seed, output_dir=None) -> dict:
    return dict(
        lab=lab,
        path=str(path),
        env_id=env_id,
        seed=seed,
        settings=settings(lab, env_id),
        output_dir=output_dir,
        limit_s=ENVS[env_id]["limit_s"],
    )


def train_all(jobs: list[dict], procs: int | None = None, progress=None) -> list[dict]:
    """Run every job, ``procs`` at a time; one result per job, in order, whatever happens.

    Each result is ``{"returns": [...], "seconds": s}`` or ``{"error": message}``.
    A run that passes its ``limit_s`` is killed, and the runs of the same
    ``group`` (by default the lab) that have not started are skipped: a hanging
    update would hang them all. A run that fails skips the other seeds of its
    group on the same env: that check has failed already.
    """
    procs = procs or SANDBOX.pool()
    results: list[dict | None] = [None] * len(jobs)
    pending = list(range(len(jobs)))
    running = {}  # job index -> (process, deadline, files)
    with private_dir("grader_curves_") as tmp:
        try:
            _run_pool(jobs, procs, progress, tmp, results, pending, running)
        finally:  # Ctrl-C, or any error here: no training run outlives the grader
            for proc, _, _ in running.values():
                stop(proc)
    return results


def _run_pool(jobs, procs, progress, tmp, results, pending, running) -> None:
    skip: dict = {}  # group or (group, env) -> why its runs that have not started are skipped
    while pending or running:
        while pending and len(running) < procs:
            i = pending.pop(0)
            why = skip.get(group(jobs[i])) or skip.get((group(jobs[i]), jobs[i]["env_id"]))
            if why:
                results[i] = {"error": why, "skipped": True}
                if progress:
                    progress(jobs[i], results[i])
                continue
            running[i] = _start(jobs[i], Path(tmp) / str(i), procs)
        for i, (proc, deadline, files) in list(running.items()):
            done = proc.poll() is not None
            timed_out = not done and time.monotonic() >= deadline
            if not (done or timed_out or files["log"].stat().st_size >= MAX_OUTPUT_BYTES):
                continue
            stop(proc)
            results[i] = _result(jobs[i], proc, files, done)
            if timed_out:
                skip[group(jobs[i])] = (
                    f"not run: an earlier {jobs[i]['lab']} run took longer than its limit"
                )
            elif "error" in results[i]:
                skip[(group(jobs[i]), jobs[i]["env_id"])] = (
                    f"not run: seed {jobs[i]['seed']} failed already"
                )
            del running[i]
            if progress:
                progress(jobs[i], results[i])
        time.sleep(0.05)


def group(job: dict) -> str:
    return job.get("group", job["lab"])


def _start(job: dict, base: Path, concurrent: int):
    files = {
        "job": base.with_suffix(".job.json"),
        "result": base.with_suffix(".result.json"),
        "log": base.with_suffix(".log"),
    }
    files["job"].write_text(json.dumps(job))
    proc = spawn("grader.train_worker", [files["job"], files["result"]], files["log"], concurrent)
    return proc, time.monotonic() + job["limit_s"], files


def _result(job: dict, proc, files: dict, finished: bool) -> dict:
    where = f"{job['env_id']}, seed {job['seed']}"
    if not finished:
        if files["log"].stat().st_size >= MAX_OUTPUT_BYTES:
            return {
                "error": f"{where}: printed more than {MAX_OUTPUT_BYTES // 1_000_000} MB "
                "and was stopped"
            }
        return {
            "error": f"{where}: took longer than {job['limit_s']} s and was stopped "
            "(an infinite loop, or a very slow update?)"
        }
    try:
        out = json.loads(files["result"].read_text())
    except (OSError, ValueError):
        tail = log_tail(files["log"])
        detail = f"; its last output: {tail}" if tail else ""
        return {
            "error": f"{where}: the training process ended without a result "
            f"(exit code {proc.returncode}){detail}"
        }
    if "error" in out:
        return {"error": f"{where}: {out['error']}"}
    if not (
        isinstance(out.get("returns"), list) and len(out["returns"]) == job["settings"]["epochs"]
    ):
        return {"error": f"{where}: the training process returned no learning curve"}
    return out


# -- the band, and judging -------------------------------------------------------------------


class StaleBandsError(ValueError):
    """results/bands.json is missing or was made with other settings than ENVS."""


def load_bands(labs) -> dict:
    """The band of every (lab, env) of ``labs``, checked against the current settings."""
    if not BANDS.is_file():
        raise StaleBandsError(f"{BANDS} is missing: run python -m grader.make_results")
    bands = json.loads(BANDS.read_text())
    for lab in labs:
        for env_id in ENVS:
            band = bands.get("labs", {}).get(lab, {}).get(env_id)
            if (
                band is None
                or band["settings"] != settings(lab, env_id)
                or bands.get("z") != Z
                or bands.get("grading_seeds") != len(SEEDS)
            ):
                raise StaleBandsError(
                    f"{BANDS} does not match grader/curves.py for {lab} on {env_id}: "
                    "run python -m grader.make_results"
                )
    return bands


def threshold(stats, z: float = Z, n_seeds: int = len(SEEDS)) -> float:
    return float(np.mean(stats) - z * np.std(stats, ddof=1) / math.sqrt(n_seeds))


def judge(lab: str, env_id: str, runs: list[dict], band: dict):
    """``(passed, message)`` for one lab on one env, from its runs over ``SEEDS``."""
    errors = [
        r["error"] for r in sorted(runs, key=lambda r: r.get("skipped", False)) if "error" in r
    ]
    if errors:
        return False, errors[0]  # the run that failed, not one skipped because of it
    per_seed = [learning_score(r["returns"]) for r in runs]
    score = float(np.mean(per_seed))
    ref = (
        f"the reference scores {band['mean']:.1f} ± {band['sd']:.1f} (mean ± sd over "
        f"{len(band['stats'])} seeds); passing needs ≥ {band['threshold']:.1f}"
    )
    got = (
        f"learning score (mean AverageEpRet over {settings(lab, env_id)['epochs']} epochs, "
        f"averaged over seeds {', '.join(map(str, SEEDS))}): {score:.1f} "
        f"(per seed: {', '.join(f'{s:.1f}' for s in per_seed)}); {ref}"
    )
    if score >= band["threshold"]:
        return True, got
    return (
        False,
        got + ". Your agent learns more slowly than the reference: the numbers "
        "checks usually say where.",
    )


def grade_curves(
    folder: Path, labs, envs=tuple(ENVS), progress=None
) -> dict[str, tuple[bool, str]]:
    """``{check name: (passed, message)}`` for the curve checks of ``labs`` on ``envs``.

    ``progress(job, result)``, if given, is called as each training run ends.
    """
    bands = load_bands(labs)
    verdicts, jobs = {}, []
    for lab in labs:
        path = Path(folder) / f"{lab}.py"
        for env_id in envs:
            if not path.is_file():
                verdicts[check_name(lab, env_id)] = (
                    False,
                    f"no {lab}.py in the submission: the {lab} lab scores 0",
                )
            else:
                jobs += [make_job(lab, path, env_id, seed) for seed in SEEDS]
    jobs = order_for_grading(jobs)
    by_check: dict[str, list[dict]] = {}
    for job, result in zip(jobs, train_all(jobs, progress=progress)):
        by_check.setdefault(check_name(job["lab"], job["env_id"]), []).append(result)
    for name, runs in by_check.items():
        lab, _, env_id = name.split("/")
        verdicts[name] = judge(lab, env_id, runs, bands["labs"][lab][env_id])
    return verdicts


def describe(job: dict, result: dict) -> str:
    """One line about a finished run, for the console."""
    what = f"{job['lab']} {job['env_id']} seed {job['seed']}"
    if "error" in result:
        return f"{what}: {result['error']}"
    return (
        f"{what}: learning score {learning_score(result['returns']):.1f} "
        f"({result['seconds']:.0f} s)"
    )


def order_for_grading(jobs: list[dict]) -> list[dict]:
    """Each lab's cheapest run first (a hang or crash shows at once), then longest first."""
    cheapest = min(ENVS, key=lambda env_id: ENVS[env_id]["limit_s"])
    first = {}
    for i, job in enumerate(jobs):
        if job["env_id"] == cheapest:
            first.setdefault(job["lab"], i)
    rest = [j for i, j in enumerate(jobs) if i not in first.values()]
    return [jobs[i] for i in first.values()] + longest_first(rest)


def longest_first(jobs: list[dict]) -> list[dict]:
    """The jobs, the slowest envs first: that packs the runs best onto the cores."""
    return sorted(jobs, key=lambda j: -ENVS[j["env_id"]]["limit_s"])
