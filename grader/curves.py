"""The learning-curve checks: train with the student's code on a few envs, compare with the band.

Every setting lives in ``ENVS`` below, the one table that both
``python -m grader.make_results`` (the reference band in results/) and the
grader read. A check trains the student's lab on one env with each of the
grading ``SEEDS``. Each run saves its actor after a few epochs, and the grader
plays those policies itself (grader/evaluate.py: student code never sees these
episodes, so patching the env or the logger gains nothing). The check passes
when the *learning score* (the mean evaluated return over the snapshots, i.e.
the area under the evaluated learning curve, averaged over the seeds) reaches
the band's threshold:

    threshold = mean_ref - Z * sd_below_ref / sqrt(len(SEEDS))

where mean_ref is the mean of the reference's per-seed learning score over
``BAND_SEEDS`` and sd_below_ref its lower semi-deviation (``sd_below``: the
spread of the seeds below the mean, scaled to estimate the sd). grader/README.md
gives the measured false-failure rate of this rule (``python -m grader.calibrate``).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from spinup_lite.algos import LABS, get_lab

from . import curve_picture, evaluate, limits
from .checks import Check, Result
from .forms import clean_text
from .sandbox import (
    MAX_OUTPUT_BYTES,
    OUT_OF_TIME,
    SANDBOX,
    log_tail,
    read_worker_file,
    spawn,
    stop,
    workspace,
)

ROOT = Path(__file__).resolve().parents[1]
BANDS = ROOT / "results" / "bands.json"
CURVE_POINTS = 30  # per lab; the numbers checks carry the other 70

SEEDS = (1000, 1001, 1002)  # the grading seeds: the same for every student
# The reference runs in results/ (20 seeds underestimated LunarLander's spread).
BAND_SEEDS = tuple(range(30))
# 3.5 rather than 3: an env whose runs now and then take off late (InvertedPendulum-v5)
# has a heavier lower tail than 30 band seeds show, and at 3 its fresh seeds failed more
# often than the 1% goal (grader/README.md, "Calibration").
Z = 3.5

# Per env: its weight (a lab's CURVE_POINTS are shared out over the envs it is graded on
# in proportion), the CPU-time limit of one run (``cpu_s``: at least CPU_FACTOR times what
# the reference's runs use there, grader/data/reference_cpu.json), the settings every lab
# trains with there, and how its runs are played (``snapshots`` policies per run, ``episodes``
# episodes each). Which envs grade a lab, and its own settings on each (where its
# defaults can't learn within the budget), are in its declaration, ``Lab.curves``
# (spinup_lite/algos/<lab>.py): the lesson labs are graded on the first three, ppo_mb on
# the last two.
#
# The budget is what one core grades in 4 minutes (both labs, every check; Gradescope
# gives half a CPU and 10 minutes). Every env must tell learning from no learning: the
# calibration (grader/README.md, "Calibration") requires a policy that never moves to fail
# every check. InvertedPendulum-v5 is the lesson labs' continuous-action env because its
# reference learns within 20 epochs (Pendulum-v1 and BipedalWalker-v3 need budgets that
# grading cannot afford; at an affordable one, an untrained policy passed them).
ENVS = {
    "CartPole-v1": dict(
        weight=12, cpu_s=60, every_lab=dict(epochs=20), evaluation=dict(snapshots=4, episodes=10)
    ),
    "LunarLander-v3": dict(
        weight=8, cpu_s=90, every_lab=dict(epochs=20), evaluation=dict(snapshots=4, episodes=5)
    ),
    # MuJoCo's cart-pole, with a Box action: a pole that falls ends the episode (about 8
    # steps for an untrained policy), one balanced for 1000 steps scores 1000.
    "InvertedPendulum-v5": dict(
        weight=10, cpu_s=90, every_lab=dict(epochs=20), evaluation=dict(snapshots=3, episodes=5)
    ),
    # ppo_mb's: the usual Pendulum settings (its reward depends on the state now, so a short
    # horizon, gamma 0.9, is enough; a wider net learns faster).
    "Pendulum-v1": dict(
        weight=7,
        cpu_s=120,
        every_lab=dict(gamma=0.9, lam=0.95, hidden_sizes=[64, 64]),
        evaluation=dict(snapshots=3, episodes=5),
    ),
    # MuJoCo: a 1000-step episode, so few episodes; learning shows from the first 50k steps.
    "HalfCheetah-v5": dict(
        weight=7, cpu_s=120, every_lab=dict(epochs=30), evaluation=dict(snapshots=3, episodes=3)
    ),
}


# The curve checks whose threshold a policy that learns nothing reaches, or comes within
# floors.MARGIN of (python -m grader.floors; grader/README.md, "Floors"): at these budgets
# the reference learns too little there to be told from doing nothing (LunarLander-v3's
# engine-off landing, InvertedPendulum-v5's still cart, HalfCheetah-v5's zero action, which
# pays no control cost). Each still counts only once the lab's update passes.
NO_LEARNING_PASSES = frozenset(
    {
        "ppo/curve/LunarLander-v3",
        "vpg/curve/LunarLander-v3",
        "vpg/curve/InvertedPendulum-v5",
        "a2c/curve/LunarLander-v3",
        "reinforce/curve/LunarLander-v3",
        "reinforce/curve/InvertedPendulum-v5",
        "ppo_mb/curve/HalfCheetah-v5",
    }
)


def lab_envs(lab: str, among=None) -> list[str]:
    """The envs whose curve checks grade ``lab`` (those of its ``curves``), in ENVS's order;
    only those of ``among``, when given."""
    return [
        env_id
        for env_id in ENVS
        if env_id in get_lab(lab).curves and (among is None or env_id in among)
    ]


# A run's limit is CPU time, so that a loaded machine (Gradescope's shared hosts, ten other
# jobs on the same cores) slows it without failing it. The limits are at least CPU_FACTOR
# times the reference's CPU time on every env (tests/test_curves.py checks it against
# grader/data/reference_cpu.json, from python -m grader.reference_cpu), which leaves room
# for a slower CPU and for correct code written less efficiently than the reference.
CPU_FACTOR = 4
# Wall-clock time is only a backstop for hangs (grader.limits.CpuClock): a run whose CPU
# time has not grown for STALL_S seconds is waiting, not computing.
STALL_S = 60.0
REFERENCE_CPU = Path(__file__).resolve().parent / "data" / "reference_cpu.json"


def points(lab: str, env_id: str) -> float:
    """The points of ``lab``'s curve check on ``env_id``: CURVE_POINTS shared by weight."""
    weights = {e: ENVS[e]["weight"] for e in lab_envs(lab)}
    return CURVE_POINTS * weights[env_id] / sum(weights.values())


def settings(lab: str, env_id: str) -> dict:
    """The keyword arguments of :func:`spinup_lite.algos.train` for ``env_id``'s curve check."""
    return {**ENVS[env_id]["every_lab"], **get_lab(lab).curves[env_id]}


def evaluation(lab: str, env_id: str) -> dict:
    """How the runs of ``lab``'s check on ``env_id`` are played: after which epochs the
    actor is saved, and how many episodes each snapshot plays."""
    spec = ENVS[env_id]["evaluation"]
    return dict(
        epochs=evaluate.snapshot_epochs(settings(lab, env_id)["epochs"], spec["snapshots"]),
        episodes=spec["episodes"],
    )


def check_name(lab: str, env_id: str) -> str:
    return f"{lab}/curve/{env_id}"


def update_check(lab: str) -> str:
    """The numbers check a lab's curves count on: its update on frozen batches. A curve
    earns points only for a policy that the student's update, doing the algorithm's
    step, trained: weights written by hand, or a policy that ignores its input, learn on
    no frozen batch."""
    return f"{lab}/update/parameters"


CURVE_CHECKS = [
    Check(
        check_name(lab, env_id),
        lab,
        points(lab, env_id),
        "visible",
        [],
        f"learns {env_id} about as fast as the reference ({settings(lab, env_id)['epochs']} "
        f"epochs, seeds {', '.join(map(str, SEEDS))}; the grader plays the saved policies)",
        judge=None,
        requires=(update_check(lab),),
    )
    for lab in LABS
    for env_id in lab_envs(lab)
]


def learning_score(returns) -> float:
    """Mean AverageEpRet over the epochs (epochs with no finished episode are skipped): what
    the training process reported, shown beside the evaluated score but never graded."""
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
        evaluation=evaluation(lab, env_id),
        output_dir=output_dir,
        cpu_s=ENVS[env_id]["cpu_s"],
    )


def train_all(
    jobs: list[dict], procs: int | None = None, progress=None, proven_hangs=(), deadline=None
) -> list[dict]:
    """Run every job, ``procs`` processes at a time; one result per job, in order, whatever
    happens.

    Each result is ``{"returns": [...], "seconds": s, "evaluated": [[...], ...], "score": x}``
    (the training process's AverageEpRet per epoch, then what the grader measured
    by playing the run's snapshots, and the learning score from those) or
    ``{"error": message}``.

    Consecutive jobs with the same ``batch`` key train one after another in one
    process: the grader batches the three seeds of a check, since a process
    costs about 2 s to start (torch and its optimisers' imports), a third of a
    CartPole run. Each job keeps its own ``cpu_s``, the CPU time it may use,
    counted from the end of the one before. A run that uses more is killed, and
    so are the other seeds of its ``group`` (by default the lab) on the same env:
    that check has failed already, as it has when a run fails in any other way.
    The group's runs on other envs still run, unless the slowness is proven to be
    the student's code: the group is in ``proven_hangs`` (its numbers checks
    found a function that hung), or the run stalled (its CPU time stopped
    growing: a sleep, or a blocking read). At ``deadline`` (``time.monotonic()``)
    every run still going is stopped, and it and those not started fail as
    ``OUT_OF_TIME``.
    """
    procs = procs or SANDBOX.pool()
    results: list[dict | None] = [None] * len(jobs)
    running: list[_Worker] = []
    with workspace("grader_curves_") as folder:
        try:
            _run_pool(
                jobs,
                procs,
                progress,
                folder,
                results,
                batches(jobs),
                running,
                proven_hangs,
                deadline,
            )
        finally:  # Ctrl-C, or any error here: no training run outlives the grader
            for worker in running:
                stop(worker.proc)
    return [r or {"error": OUT_OF_TIME, "skipped": True} for r in results]


def batches(jobs: list[dict]) -> list[list[int]]:
    """The indices of ``jobs``, consecutive jobs with the same ``batch`` key together."""
    out: list[list[int]] = []
    for i, job in enumerate(jobs):
        key = job.get("batch")
        if out and key is not None and jobs[out[-1][-1]].get("batch") == key:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def _run_pool(jobs, procs, progress, tmp, results, pending, running, proven_hangs, deadline):
    skip: dict = {}  # group or (group, env) -> why its runs that have not started are skipped

    def why_skipped(i):
        return skip.get(group(jobs[i])) or skip.get((group(jobs[i]), jobs[i]["env_id"]))

    def record(i, result, stopped):
        if result is None:  # its process ended before it started
            result = {"error": why_skipped(i) or "not run", "skipped": True}
        results[i] = result
        if stopped == "stalled" or (stopped == "cpu" and group(jobs[i]) in proven_hangs):
            skip[group(jobs[i])] = (
                f"not run: an earlier {jobs[i]['lab']} run hung ({jobs[i]['env_id']}, seed "
                f"{jobs[i]['seed']})"
            )
        elif "error" in result and not result.get("skipped"):
            skip[(group(jobs[i]), jobs[i]["env_id"])] = (
                f"not run: seed {jobs[i]['seed']} failed already"
            )
        if progress:
            progress(jobs[i], result)

    while pending or running:
        if deadline is not None and time.monotonic() > deadline:
            return  # train_all stops what runs, and fails what has no result
        while pending and len(running) < procs:
            todo = []
            for i in pending.pop(0):
                if why_skipped(i):
                    record(i, None, False)
                else:
                    todo.append(i)
            if todo:
                running.append(_Worker(jobs, todo, tmp, procs))
        for worker in list(running):
            for i, result, stopped in worker.poll():
                record(i, result, stopped)
            if worker.done:
                running.remove(worker)
        time.sleep(0.05)


def group(job: dict) -> str:
    return job.get("group", job["lab"])


class _Worker:
    """One training process (``train_worker.py``), running the jobs ``idx`` in turn."""

    def __init__(self, jobs: list[dict], idx: list[int], folder: tuple, concurrent: int):
        self.jobs, self.idx = jobs, idx
        tmp, out = folder  # the grader's, and the training process's (grader.sandbox.workspace)
        # Each job as the process gets it: where its result and its snapshots go.
        self.batch = [
            {
                **jobs[i],
                "result_file": str(out / f"{i}.result.json"),
                "evaluation": {**jobs[i]["evaluation"], "prefix": str(out / f"{i}.snapshot")},
            }
            for i in idx
        ]
        job_file = tmp / f"{idx[0]}.jobs.json"
        job_file.write_text(json.dumps(self.batch))
        self.log = tmp / f"{idx[0]}.log"
        self.proc = spawn("grader.train_worker", [job_file], self.log, concurrent)
        self.k = 0  # the job it is running now
        self.clock = limits.CpuClock(  # restarted for each job
            self.proc.pid, STALL_S, self.proc.namespace, self.proc.cgroup
        )
        self.done = False

    def poll(self) -> list[tuple[int, dict | None, str | None]]:
        """The jobs that ended since the last call, as ``(index, result, stopped)``: why it
        was stopped ("cpu", "stalled", "wall" or None); the result is None for a job its
        process never started (an earlier one failed)."""
        ended = self._collect()
        if self.k == len(self.idx):
            self._close()
            return ended
        exited = self.proc.poll() is not None
        stopped = None if exited else self.clock.check(self.jobs[self.idx[self.k]]["cpu_s"])
        flooded = self.log.stat().st_size >= MAX_OUTPUT_BYTES
        if exited or stopped or flooded:
            stop(self.proc)
            ended += self._collect()  # a result written just before it ended
            if self.k < len(self.idx):
                i = self.idx[self.k]
                why = None if flooded else stopped
                ended.append((i, self._failure(self.jobs[i], why), why))
                ended += [(j, None, None) for j in self.idx[self.k + 1 :]]
            self._close()
        return ended

    def _collect(self) -> list:
        """The jobs whose result file is there (each written whole, with os.replace). After
        one that failed, the process runs no more: the rest are reported as not started."""
        ended = []
        while self.k < len(self.idx) and Path(self.batch[self.k]["result_file"]).exists():
            i, job = self.idx[self.k], self.batch[self.k]
            self.clock.look()
            result = _evaluated(job, _result(job, Path(job["result_file"])))
            if "error" not in result:
                result["cpu_seconds"] = self.clock.used if self.clock.measured else None
            ended.append((i, result, None))
            self.k += 1
            if "error" in result:
                ended += [(j, None, None) for j in self.idx[self.k :]]
                self.k = len(self.idx)
            elif self.k < len(self.idx):
                self.clock.restart()
        return ended

    def _failure(self, job: dict, stopped: str | None) -> dict:
        where = f"{job['env_id']}, seed {job['seed']}"
        if self.log.stat().st_size >= MAX_OUTPUT_BYTES:
            return {
                "error": f"{where}: printed more than {MAX_OUTPUT_BYTES // 1_000_000} MB "
                "and was stopped"
            }
        used = self.clock.used
        if stopped == "cpu":
            return {
                "error": f"{where}: used {used:.0f} CPU seconds, more than its limit of "
                f"{job['cpu_s']}, and was stopped{reference_cpu(job)} (an infinite loop, or a "
                "very slow update?)"
            }
        if stopped == "stalled":
            return {
                "error": f"{where}: did no computing for {STALL_S:.0f} s (it had used {used:.1f} "
                "CPU seconds) and was stopped: is it waiting on something (a sleep, input, a "
                "lock)?"
            }
        if stopped == "wall":
            return {
                "error": f"{where}: stopped after {limits.WALL_FACTOR * job['cpu_s']} s of "
                f"wall-clock time, having used only {used:.0f} of its {job['cpu_s']} CPU "
                "seconds: the machine was too busy to grade it; tell your instructor"
            }
        tail = log_tail(self.log)
        detail = f"; its last output: {tail}" if tail else ""
        return {
            "error": f"{where}: the training process ended without a result "
            f"(exit code {self.proc.returncode}){detail}"
        }

    def _close(self) -> None:
        stop(self.proc)
        self.done = True


def reference_cpu(job: dict) -> str:
    """ "; the reference uses about N here" (CPU seconds), from grader/data/reference_cpu.json."""
    try:
        median = json.loads(REFERENCE_CPU.read_text())["labs"][job["lab"]][job["env_id"]]
    except (OSError, ValueError, KeyError):
        return ""
    return f"; the reference uses about {median['median']:.0f} here"


MAX_RESULT_BYTES = 100_000  # a run's result: one number per epoch, or an error's text


def _result(job: dict, result_file: Path) -> dict:
    """What the training process wrote for ``job``, rebuilt from its expected form: the
    student's code ran in that process, so the file may hold anything (a gigabyte, a
    structure nested to exhaust the parser, text that is not UTF-8)."""
    where = f"{job['env_id']}, seed {job['seed']}"
    try:
        data = read_worker_file(result_file, limit=MAX_RESULT_BYTES)
        if len(data) > MAX_RESULT_BYTES:
            return {"error": f"{where}: the training process wrote an oversized result"}
        out = json.loads(data)
    except (OSError, ValueError, RecursionError, MemoryError):
        return {"error": f"{where}: the training process wrote an unreadable result"}
    if not isinstance(out, dict):
        return {"error": f"{where}: the training process returned no learning curve"}
    if "error" in out:
        return {"error": f"{where}: {clean_text(out['error'])}"}
    returns, seconds = out.get("returns"), out.get("seconds")
    number = (int, float)
    if not (
        isinstance(returns, list)
        and len(returns) == job["settings"]["epochs"]
        and all(isinstance(r, number) and not isinstance(r, bool) for r in returns)
        and isinstance(seconds, number)
        and not isinstance(seconds, bool)
    ):
        return {"error": f"{where}: the training process returned no learning curve"}
    try:
        return {"returns": [float(r) for r in returns], "seconds": float(seconds)}
    except OverflowError:  # an integer too large for a float: no return is that
        return {"error": f"{where}: the training process returned no learning curve"}


def _evaluated(job: dict, result: dict) -> dict:
    """``result`` with what the grader measures by playing the run's saved policies."""
    if "error" in result:
        return result
    try:
        evaluated = evaluate.evaluate_run(job)
    except evaluate.BadSnapshotError as exc:
        return {"error": f"{job['env_id']}, seed {job['seed']}: the policy saved {exc}"}
    return {**result, "evaluated": evaluated, "score": evaluate.run_score(evaluated)}


# -- the band, and judging -------------------------------------------------------------------


class StaleBandsError(ValueError):
    """results/bands.json is missing or was made with other settings than ENVS."""


def load_bands(labs) -> dict:
    """The band of every (lab, env) of ``labs``, checked against the current settings."""
    if not BANDS.is_file():
        raise StaleBandsError(f"{BANDS} is missing: run python -m grader.make_results")
    bands = json.loads(BANDS.read_text())
    for lab in labs:
        for env_id in lab_envs(lab):
            band = bands.get("labs", {}).get(lab, {}).get(env_id)
            if (
                band is None
                or band["settings"] != settings(lab, env_id)
                or band.get("evaluation") != evaluation(lab, env_id)
                or bands.get("z") != Z
                or bands.get("grading_seeds") != len(SEEDS)
            ):
                raise StaleBandsError(
                    f"{BANDS} does not match grader/curves.py for {lab} on {env_id}: "
                    "run python -m grader.make_results"
                )
    return bands


def sd_below(stats) -> float:
    """The spread of the seeds below the mean (the lower semi-deviation), scaled so that it
    estimates the standard deviation when the scores are symmetric about their mean:
    sqrt(2 · Σ_{x < mean} (x − mean)² / (n − 1)).

    Only the lower tail makes correct code fail, and on an env where some seeds take off
    early (InvertedPendulum-v5's scores run from tens to near 1000) the plain sd is set by
    the seeds far above the mean, which would put the threshold below what a policy that
    never learns scores."""
    x = np.asarray(stats, dtype=float)
    below = x[x < x.mean()] - x.mean()
    return float(math.sqrt(2 * np.sum(below**2) / (len(x) - 1)))


def threshold(stats, z: float = Z, n_seeds: int = len(SEEDS)) -> float:
    """mean − z · sd₋ / √n_seeds: what a submission's score, averaged over the grading
    seeds, must reach (``sd_below``)."""
    return float(np.mean(stats) - z * sd_below(stats) / math.sqrt(n_seeds))


def judge(lab: str, env_id: str, runs: list[dict], band: dict):
    """``(passed, message)`` for one lab on one env, from its runs over ``SEEDS``."""
    errors = [
        r["error"] for r in sorted(runs, key=lambda r: r.get("skipped", False)) if "error" in r
    ]
    if errors:
        return False, errors[0]  # the run that failed, not one skipped because of it
    per_seed = [r["score"] for r in runs]
    score = float(np.mean(per_seed))
    reported = float(np.mean([learning_score(r["returns"]) for r in runs]))
    ref = (
        f"the reference scores {band['mean']:.1f} ± {band['sd']:.1f} (mean ± sd over "
        f"{len(band['stats'])} seeds); passing needs ≥ {band['threshold']:.1f}"
    )
    spec = evaluation(lab, env_id)
    got = (
        f"learning score (the grader played your policy after epochs "
        f"{', '.join(str(e + 1) for e in spec['epochs'])}, {spec['episodes']} episodes each: "
        f"mean return, averaged over seeds {', '.join(map(str, SEEDS))}): {score:.1f} "
        f"(per seed: {', '.join(f'{s:.1f}' for s in per_seed)}; your progress tables' mean "
        f"AverageEpRet was {reported:.1f}); {ref}"
    )
    if score >= band["threshold"]:
        return True, got
    return (
        False,
        got + ". Your agent learns more slowly than the reference: the numbers "
        "checks usually say where.",
    )


def grade_curves(
    folder: Path, labs, envs=None, progress=None, proven_hangs=(), deadline=None
) -> dict[str, Result]:
    """``{check name: Result}`` (with its picture, :func:`picture`) for the curve checks of
    ``labs`` on ``envs`` (None: each lab's own, ``lab_envs``; else those of them that grade
    the lab).

    ``progress(job, result)``, if given, is called as each training run ends;
    ``proven_hangs`` are the labs whose numbers checks found a function that hung (a
    run of theirs that passes its CPU limit then skips the lab's other envs);
    ``deadline`` is :func:`train_all`'s.
    """
    bands = load_bands(labs)
    verdicts, jobs = {}, []
    for lab in labs:
        path = Path(folder) / f"{lab}.py"
        for env_id in lab_envs(lab, envs):
            if not path.is_file():
                verdicts[check_name(lab, env_id)] = Result(
                    False, f"no {lab}.py in the submission: the {lab} lab scores 0"
                )
            else:
                # One process trains a check's seeds one after another.
                batch = check_name(lab, env_id)
                jobs += [dict(make_job(lab, path, env_id, seed), batch=batch) for seed in SEEDS]
    jobs = order_for_grading(jobs)
    by_check: dict[str, list[tuple[dict, dict]]] = {}
    ran = train_all(jobs, progress=progress, proven_hangs=proven_hangs, deadline=deadline)
    for job, result in zip(jobs, ran):
        by_check.setdefault(check_name(job["lab"], job["env_id"]), []).append((job, result))
    for name, pairs in by_check.items():
        lab, _, env_id = name.split("/")
        band = bands["labs"][lab][env_id]
        runs = [result for _, result in pairs]
        drawn = picture(lab, env_id, pairs, band)
        verdicts[name] = Result(*judge(lab, env_id, runs, band), picture=drawn)
    return verdicts


def picture(lab: str, env_id: str, pairs: list[tuple[dict, dict]], band: dict) -> bytes | None:
    """The check's PNG (grader/curve_picture.py), from the runs that the grader played;
    None where none was (every run failed before its snapshots were played)."""
    played = {
        job["seed"]: [float(np.mean(s)) for s in result["evaluated"]]
        for job, result in pairs
        if "evaluated" in result and all(map(math.isfinite, np.ravel(result["evaluated"])))
    }
    if not played:
        return None
    return curve_picture.draw(
        check_name(lab, env_id), evaluation(lab, env_id)["epochs"], played, band
    )


def describe(job: dict, result: dict) -> str:
    """One line about a finished run, for the console."""
    what = f"{job['lab']} {job['env_id']} seed {job['seed']}"
    if "error" in result:
        return f"{what}: {result['error']}"
    return (
        f"{what}: learning score {result['score']:.1f} (the run itself reported "
        f"{learning_score(result['returns']):.1f}; {result['seconds']:.0f} s)"
    )


def order_for_grading(jobs: list[dict]) -> list[dict]:
    """Each lab's cheapest check first (a hang or crash shows at once), then the longest
    first; the seeds of a check stay together (the sorts are stable)."""
    cheapest = {
        lab: min(lab_envs(lab), key=lambda env_id: ENVS[env_id]["cpu_s"])
        for lab in {j["lab"] for j in jobs}
    }
    first = [j for j in jobs if j["env_id"] == cheapest[j["lab"]]]
    return first + longest_first([j for j in jobs if j["env_id"] != cheapest[j["lab"]]])


def longest_first(jobs: list[dict]) -> list[dict]:
    """The jobs, the slowest envs first: that packs the runs best onto the cores."""
    return sorted(jobs, key=lambda j: -ENVS[j["env_id"]]["cpu_s"])
