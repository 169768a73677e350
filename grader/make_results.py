"""Regenerate results/: the reference runs, their learning curves, and the grader's band.

    python -m grader.make_results [--lab LAB ...] [--env ID ...]

Trains solutions/ on each lab's envs (grader/curves.py's ``lab_envs``) with
each of its BAND_SEEDS and writes, under results/:

    runs/<env>/<lab>/seed<k>/progress.txt   the reference progress tables
    runs/<env>/<lab>/seed<k>/evaluation.json what the grader measured playing its snapshots
    lesson_10_results_<env>.png             every lab, mean ± std over the seeds
    bands.json                              what the curve checks compare against
    machine.json                            the CPU and versions the runs were made on
    README.md                               what was run, with which settings, how long it took

With --lab or --env only those are rerun; the others are kept as they are.

    python -m grader.make_results --verify

retrains seed 0 of every lab up to its first snapshot and, if each run is the committed one
to the digit, adds this machine to machine.json's ``reproduced_on``. Bit-for-bit
reproduction is promised on those machines only: another CPU's kernels round differently,
and a learning curve amplifies the difference (tests/test_curves.py skips there).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from spinup_lite.algos import LABS
from spinup_lite.machine import REPRODUCED_ON, machine, same_machine
from spinup_lite.plot import read_progress

from . import curves
from .curves import (
    BAND_SEEDS,
    BANDS,
    ENVS,
    SEEDS,
    Z,
    evaluation,
    lab_envs,
    sd_below,
    settings,
    threshold,
)

RESULTS = BANDS.parent
SOLUTIONS = curves.ROOT / "solutions"
MACHINE = REPRODUCED_ON  # results/machine.json


# The folders of results/ about some labs only (the handout ships each with any of them):
# the lab sheet's transcripts are PPO's and VPG's, CarRacing's and the continuous-control
# runs ppo_mb's.
RESULTS_OF_LABS = {
    "lab_sheet": ("ppo", "vpg"),
    "continuous": ("ppo_mb",),
    "carracing": ("ppo_mb",),
}


def run_dir(env_id: str, lab: str, seed: int) -> Path:
    return RESULTS / "runs" / env_id / lab / f"seed{seed}"


def band_of(lab: str, env_id: str) -> dict:
    """The band, read back from the reference runs' evaluations (and their tables' times)."""
    tables = [read_progress(run_dir(env_id, lab, seed) / "progress.txt") for seed in BAND_SEEDS]
    evaluations = [
        json.loads((run_dir(env_id, lab, seed) / "evaluation.json").read_text())
        for seed in BAND_SEEDS
    ]
    stats = [e["score"] for e in evaluations]
    # Each seed's mean return at each snapshot: the band a student's curve is drawn against.
    curves = np.array([[np.mean(s) for s in e["evaluated"]] for e in evaluations])
    return {
        "settings": settings(lab, env_id),
        "evaluation": evaluation(lab, env_id),
        "seeds": list(BAND_SEEDS),
        "stats": stats,
        "mean": float(np.mean(stats)),
        "sd": float(np.std(stats, ddof=1)),
        "sd_below": sd_below(stats),
        "threshold": threshold(stats),
        "curve": {
            "mean": [round(float(x), 2) for x in curves.mean(axis=0)],
            "sd": [round(float(x), 2) for x in curves.std(axis=0, ddof=1)],
        },
        "median_seconds": statistics.median(float(t["Time"][-1]) for t in tables),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grader.make_results", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--lab", choices=list(LABS), action="append", help="only this lab")
    parser.add_argument("--env", choices=list(ENVS), action="append", help="only this env")
    parser.add_argument(
        "--no_train",
        action="store_true",
        help="rebuild bands.json, the PNGs and README.md from the runs there",
    )
    parser.add_argument(
        "--verify",
        action="store_true",
        help="retrain seed 0 of each lab; if all reproduce, record this machine as one they do on",
    )
    args = parser.parse_args(argv)
    labs, envs = args.lab or list(LABS), args.env or list(ENVS)
    if args.verify:
        return verify()
    wall = None if args.no_train else train(labs, envs)
    if wall is False:
        return 1
    if wall is not None:
        record_machine(made=True)
    summarise(labs, envs, wall)
    return 0


def record_machine(made: bool) -> None:
    """Add this machine to machine.json's ``reproduced_on`` (``made``: the runs were made
    here, and no other machine is known to reproduce them any more)."""
    here = machine()
    record = json.loads(MACHINE.read_text()) if MACHINE.is_file() and not made else {}
    known = [m for m in record.get("reproduced_on", []) if not same_machine(m, here)]
    record["reproduced_on"] = [*known, here]
    MACHINE.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


def reproduces(lab: str, folder: Path) -> str:
    """Retrain the reference ``lab``'s seed 0 on its first env up to its first snapshot into
    ``folder``; "" if it is the committed run to the digit, else what differs.

    With --anneal_lr the learning rate of every update but the first depends on the run's
    length, so a shorter run matches the committed one only for its first two epochs (the
    first update's rate is the full one whatever the length): those two are compared, and
    the snapshot is not."""
    from spinup_lite.algos import get_lab

    env_id = lab_envs(lab)[0]
    job = dict(curves.make_job(lab, SOLUTIONS / f"{lab}.py", env_id, 0), output_dir=str(folder))
    first = job["evaluation"]["epochs"][0]
    anneals = job["settings"].get("anneal_lr", get_lab(lab).defaults()["anneal_lr"])
    job["settings"] = {**job["settings"], "epochs": 2 if anneals else first + 1}
    job["evaluation"] = {**job["evaluation"], "epochs": [] if anneals else [first]}
    (result,) = curves.train_all([job])
    if "error" in result:
        return result["error"]
    committed = read_progress(run_dir(env_id, lab, 0) / "progress.txt")["AverageEpRet"]
    ran = result["returns"]
    # progress.txt keeps 6 significant digits.
    if len(ran) < 2 or not np.allclose(ran, committed[: len(ran)], rtol=1e-5, atol=0):
        return f"{lab} on {env_id}: AverageEpRet {ran} against the committed {list(committed)}"
    if anneals:
        return ""
    evaluated = json.loads((run_dir(env_id, lab, 0) / "evaluation.json").read_text())
    if not np.allclose(result["evaluated"][0], evaluated["evaluated"][0]):
        return f"{lab} on {env_id}: the first snapshot plays differently"
    return ""


def verify() -> int:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        failed = [d for d in (reproduces(lab, Path(tmp) / lab) for lab in LABS) if d]
    if failed:
        print("the committed runs do not reproduce here:\n" + "\n".join(failed), file=sys.stderr)
        return 1
    record_machine(made=False)
    print(f"every lab's seed 0 reproduces here: added to {MACHINE}")
    return 0


def graded_pairs(labs, envs) -> list[tuple[str, str]]:
    """``(env_id, lab)`` for each of ``labs`` on each of ``envs`` that grades it."""
    return [(env_id, lab) for env_id in envs for lab in labs if env_id in lab_envs(lab)]


def train(labs, envs):
    """Run the reference on every BAND_SEED; the wall time, or False if a run failed."""
    jobs = []
    for env_id, lab in graded_pairs(labs, envs):
        shutil.rmtree(RESULTS / "runs" / env_id / lab, ignore_errors=True)
        jobs += [
            curves.make_job(
                lab, SOLUTIONS / f"{lab}.py", env_id, seed, str(run_dir(env_id, lab, seed))
            )
            for seed in BAND_SEEDS
        ]
    return run_reference(curves.longest_first(jobs))


def run_reference(jobs: list[dict]):
    """Train reference ``jobs`` into their output_dir, keeping the tables but not model.pt
    or model_best.pt (the tables are what results/ promises; the weights are big). The wall
    time, or False if a run failed (each failure is printed)."""
    start = time.time()
    results = curves.train_all(
        jobs, progress=lambda job, result: print(curves.describe(job, result), flush=True)
    )
    wall = time.time() - start
    for job, result in zip(jobs, results):
        for weights in ("model.pt", "model_best.pt", "resume.pt"):
            (Path(job["output_dir"]) / weights).unlink(missing_ok=True)
        if "score" in result:
            evaluated = {k: result[k] for k in ("evaluated", "score")}
            record = {**job["evaluation"], **evaluated}
            (Path(job["output_dir"]) / "evaluation.json").write_text(json.dumps(record) + "\n")
    failed = [r["error"] for r in results if "error" in r]
    if failed:
        print("error: the reference failed to train:\n" + "\n".join(failed), file=sys.stderr)
        return False
    return wall


def summarise(labs, envs, wall) -> None:
    bands = json.loads(BANDS.read_text()) if BANDS.is_file() else {}
    bands.update(z=Z, grading_seeds=len(SEEDS), band_seeds=len(BAND_SEEDS))
    bands.setdefault("wall_seconds", {})
    # A lab or env that no longer grades is dropped, with its runs and its plot.
    bands["labs"] = {
        lab: {e: band for e, band in by_env.items() if e in lab_envs(lab)}
        for lab, by_env in bands.get("labs", {}).items()
        if lab in LABS
    }
    for folder in sorted((RESULTS / "runs").glob("*/*")):
        env_id, lab = folder.parent.name, folder.name
        if lab not in LABS or env_id not in lab_envs(lab):
            shutil.rmtree(folder)
    for folder in sorted((RESULTS / "runs").glob("*")):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    bands["wall_seconds"] = {  # a time that includes runs no longer kept
        what: s
        for what, s in bands["wall_seconds"].items()
        if all(e in ENVS for e in what.split(" on ", 1)[1].split(", "))
    }
    for png in RESULTS.glob("lesson_10_results_*.png"):
        if png.stem.removeprefix("lesson_10_results_") not in ENVS:
            png.unlink()
    for env_id, lab in graded_pairs(labs, envs):
        bands["labs"].setdefault(lab, {})[env_id] = band_of(lab, env_id)
    if wall is not None:
        # This run's time replaces those of earlier runs it redid.
        bands["wall_seconds"] = {
            what: s for what, s in bands["wall_seconds"].items() if not _overlaps(what, labs, envs)
        }
        graded = dict.fromkeys(env_id for env_id, _ in graded_pairs(labs, envs))
        trained = dict.fromkeys(lab for _, lab in graded_pairs(labs, envs))
        bands["wall_seconds"][", ".join(trained) + " on " + ", ".join(graded)] = round(wall)
    BANDS.write_text(json.dumps(bands, indent=1) + "\n")

    from spinup_lite.plot import plot_experiments  # matplotlib: only once there is a plot to draw

    for env_id in {env_id for env_id, _ in graded_pairs(LABS, ENVS)}:
        folders = [
            RESULTS / "runs" / env_id / lab
            for lab in LABS
            if (RESULTS / "runs" / env_id / lab).is_dir()
        ]
        plot_experiments(
            folders,
            output=RESULTS / f"lesson_10_results_{env_id}.png",
            title=f"{env_id}: AverageEpRet, mean ± std over {len(BAND_SEEDS)} seeds",
        )
    (RESULTS / "README.md").write_text(readme(bands))
    print(f"Wrote {RESULTS}")


def _overlaps(what: str, labs, envs) -> bool:
    """Whether the run ``what`` (``"lab, lab on env, env"``) redid some of ``labs`` on ``envs``."""
    their_labs, their_envs = (part.split(", ") for part in what.split(" on ", 1))
    return bool(set(their_labs) & set(labs)) and bool(set(their_envs) & set(envs))


def train_command(lab: str, env_id: str, seed: int = 0, impl: str = "solutions") -> str:
    """The train.py command line that trains ``impl`` (the reference; the student's lab:
    ``"labs"``, train.py's default) with these settings."""
    flags = {"hidden_sizes": "--hid"}
    args = []
    for key, value in settings(lab, env_id).items():
        value = " ".join(map(str, value)) if isinstance(value, list) else value
        args.append(f"{flags.get(key, '--' + key)} {value}")
    name = f"ref_{lab}_{env_id.split('-')[0].lower()}"
    return (
        f"python train.py --env {env_id} --algo {lab} --exp_name {name} "
        + ("" if impl == "labs" else f"--impl {impl} ")
        + f"{' '.join(args)} --seed {seed}"
    )


def final_returns(lab: str, env_id: str) -> list[float]:
    """The last AverageEpRet of each reference run: its last epoch's, or the last epoch's in
    which an episode ended (with several envs a long episode can span a whole epoch)."""
    finals = []
    for seed in BAND_SEEDS:
        returns = read_progress(run_dir(env_id, lab, seed) / "progress.txt")["AverageEpRet"]
        ended = returns[np.isfinite(returns)]
        finals.append(float(ended[-1]) if len(ended) else float("nan"))
    return finals


def comparisons(bands: dict) -> str:
    """For each lab that names a lab to compare with (``Lab.compare_with``), the two
    learning scores on each env, with the lab's own note on what to expect."""
    sections = []
    for lab in bands["labs"]:
        declared, other = LABS[lab], LABS[lab].compare_with
        if other is None or other not in bands["labs"]:
            continue
        rows = [f"| env | {other} | {lab} | difference, in pooled sds |", "|---|---|---|---|"]
        for env_id in ENVS:
            a, b = bands["labs"][other].get(env_id), bands["labs"][lab].get(env_id)
            if a is None or b is None:
                continue
            sd = float(np.hypot(a["sd"], b["sd"]) / np.sqrt(2))
            rows.append(
                f"| {env_id} | {a['mean']:.1f} ± {a['sd']:.1f} | {b['mean']:.1f} ± "
                f"{b['sd']:.1f} | {(b['mean'] - a['mean']) / sd:+.2f} |"
            )
        sections.append(
            f"\n## {declared.title} against {LABS[other].title}\n\n{declared.results_note}\n\n"
            f"Learning score, mean ± sd over {len(BAND_SEEDS)} seeds, with the settings above; "
            f"the last column is {lab} minus {other} in units of the two bands' pooled sd "
            f"(positive: {lab} learns faster).\n\n" + "\n".join(rows) + "\n"
        )
    return "".join(sections)


def readme(bands: dict, student_labs=None) -> str:
    """results/README.md; with ``student_labs``, the student handout's copy: for those labs,
    its commands train the student's own lab, and it names no instructor's command."""
    student = student_labs is not None
    rows = [
        "| env | lab | settings (beyond the lab defaults) | learning score, mean ± sd | "
        "final AverageEpRet, mean ± sd | grading threshold | median s per run |",
        "|---|---|---|---|---|---|---|",
    ]
    for env_id in ENVS:
        for lab in LABS:
            b = bands["labs"].get(lab, {}).get(env_id)
            if b is None:
                continue
            knobs = ", ".join(f"{k}={v}" for k, v in b["settings"].items())
            final = final_returns(lab, env_id)
            rows.append(
                f"| {env_id} | {lab} | {knobs} | {b['mean']:.1f} ± {b['sd']:.1f} | "
                f"{np.mean(final):.1f} ± {np.std(final, ddof=1):.1f} | "
                f"{b['threshold']:.1f} | {b['median_seconds']:.1f} |"
            )
    pairs = graded_pairs(bands["labs"], ENVS)
    commands = [
        f"    {train_command(lab, env_id, impl='labs' if student else 'solutions')}"
        for env_id, lab in pairs
        if not student or lab in student_labs
    ]
    walls = "\n".join(f"- {what}: {s} s wall" for what, s in bands["wall_seconds"].items())
    solutions = ", ".join(f"`solutions/{lab}.py`" for lab in bands["labs"])
    if student:
        solutions = "the course's own solution of each lab"
    made = (
        "What this folder holds:"
        if student
        else "Everything here comes from one command (on 2 cores; it runs two trainings at a "
        "time):\n\n    python -m grader.make_results"
    )
    verify = "" if student else " (`python -m grader.make_results --verify` adds one)"
    sheet = "" if student else " (`python -m grader.lab_sheet`)"
    calibration = (
        ""
        if student
        else " (`python -m grader.calibrate`; the tables are in\n  `grader/README.md`)"
    )
    feedback = (
        ""
        if student
        else " `feedback.json`: how many wrong implementations the feedback sends to\n"
        "  the function their mistake is in (`python -m grader.feedback`)."
    )
    # A student's copy lists the folders about some labs only where its handout ships them.
    folders = {
        "lab_sheet": f"- `lab_sheet/`: the lab sheet's CartPole-v1 transcripts, reproduced{sheet}.",
        "continuous": "- `continuous/`: ppo_mb's longer runs on MuJoCo and Box2D tasks, beside "
        "other\n  labs' (its README.md).",
        "carracing": "- `carracing/`: ppo_mb from pixels on CarRacing-v3 (its README.md).",
        "calibration": "- `calibration/`: how often the reference fails these checks, and which "
        f"wrong\n  implementations they catch{calibration}.{feedback}",
    }
    folders = "\n".join(
        text
        for name, text in folders.items()
        if not student or set(RESULTS_OF_LABS.get(name, LABS)) & set(student_labs)
    )
    train_yours = (
        "To train your lab with the reference's settings (seed 0 here):"
        if student
        else "To train one of these yourself (seed 0 here; your own lab with `--impl labs`,\n"
        "the default, once it is written):"
    )
    return f"""# Expected results

What the reference solutions do on the envs the grader trains them on:
{solutions}, with the settings of `grader/curves.py` (`ENVS`) and each lab's
`curves` (`spinup_lite/algos/<lab>.py`), {len(BAND_SEEDS)} seeds each (0 to
{len(BAND_SEEDS) - 1}). Your own run of `python train.py` with the same
settings and seed gives the same curve, digit for digit, on a machine that
`machine.json` lists; on another CPU it parts from it after a few epochs, which
is rounding, not a bug. `python -m spinup_lite.compare RUN REFERENCE` says which,
and from which epoch (RUN: your run's folder, data/<exp>/<exp>_s0; REFERENCE:
results/runs/<env>/<lab>/seed0).

{made}

- `lesson_10_results_<env>.png`: AverageEpRet against TotalEnvInteracts, every
  lab, mean ± std over the seeds. The legend names the settings in which the
  labs' runs differ (VPG's larger pi_lr, say).
- `runs/<env>/<lab>/seed<k>/progress.txt` and `config.json`: each reference run.
- `machine.json`: the CPUs and versions on which these runs reproduce bit for
  bit{verify}. Elsewhere the same seed gives
  a curve from the same distribution, not the same digits: another CPU's kernels
  round differently, and training amplifies it.
- `bands.json`: what the grader's learning-curve checks compare with. The
  *learning score* of a run is the mean return the grader measures by playing
  the policy the run saved after a few epochs (`evaluation.json` beside each
  run's table); a submission passes when its score averaged over the grading seeds
  ({", ".join(map(str, SEEDS))}) reaches mean − {Z:g} · sd₋ / √{len(SEEDS)}, where sd₋
  (`sd_below`) is the spread of the seeds below the mean, scaled to estimate the sd.
{folders}

{chr(10).join(rows)}
{comparisons(bands)}
How long it took on this machine (2 cores, both busy):
{walls}

{train_yours}

{chr(10).join(commands)}
"""


if __name__ == "__main__":
    sys.exit(main())
