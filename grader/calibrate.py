"""Measure how well the curve checks separate right code from wrong code.

    python -m grader.calibrate [--fresh N] [--lab LAB ...] [--env ID ...] [--variant NAME ...]
                               [--no_train]

Two measurements, with the settings, band and threshold the grader uses:

1. False failures: solutions/ trained with N fresh seeds per lab and env
   (``FRESH_SEED0`` on: never a band or grading seed). A grading trial averages
   ``len(SEEDS)`` seeds, so every such subset of the fresh seeds is a trial; the
   false-failure rate is the fraction of those trials below the threshold.
2. Power: solutions/ itself and every known-wrong and known-right
   implementation of each lab's self-test (grader/selftest/<lab>.py), trained
   with the grading seeds: which curve checks fail. The reference must pass
   every one (tests/test_curves.py reads it here, rather than training it again).

Each finished run is appended to results/calibration/runs.jsonl at once, with
its settings, so an interrupted calibration resumes where it stopped and a change
to curves.ENVS redoes the runs it affects (delete the file to redo everything,
e.g. after changing solutions/ or a mutant). The summary goes to
results/calibration/summary.json and into grader/README.md between its markers.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from spinup_lite.algos import LABS

from . import curves
from .curves import BAND_SEEDS, BANDS, ENVS, SEEDS, lab_envs
from .implementations import materialise
from .selftest import ALTERNATIVES, MUTANTS, READINGS

FRESH_SEED0 = 2000
OUT = BANDS.parent / "calibration"
RUNS = OUT / "runs.jsonl"
README = Path(__file__).resolve().parent / "README.md"
BEGIN, END = "<!-- calibration: python -m grader.calibrate -->", "<!-- end of calibration -->"


def done_runs() -> dict[tuple, dict]:
    """``{(impl, lab, env_id, seed): record}`` of every run in RUNS."""
    if not RUNS.is_file():
        return {}
    records = [json.loads(line) for line in RUNS.read_text().splitlines() if line.strip()]
    # A run made with other settings than curves.ENVS's, or on an env that no longer
    # grades its lab, is stale: it is done again, or left out.
    return {
        (r["impl"], r["lab"], r["env_id"], r["seed"]): r
        for r in records
        if r["lab"] in LABS
        and r["env_id"] in lab_envs(r["lab"])
        and r.get("settings") == curves.settings(r["lab"], r["env_id"])
        and r.get("evaluation") == curves.evaluation(r["lab"], r["env_id"])
    }


def reference_name(lab: str) -> str:
    """The power table's row for the reference itself, trained with the grading seeds."""
    return f"solutions/{lab}.py"


def trained_variants() -> dict:
    """The mutants and alternatives whose curves are calibrated: a reading of the logged
    values (``READINGS``) trains exactly as the reference does, so it is left out."""
    return {name: v for name, v in {**MUTANTS, **ALTERNATIVES}.items() if name not in READINGS}


def train(labs, envs, fresh: int, variants=None) -> None:
    """Train what is not in RUNS yet: ``fresh`` reference seeds, and the self-test's
    implementations (only ``variants``, when given; ``[]``: none)."""
    done = done_runs()
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="calibrate_") as tmp:
        jobs = []
        for lab in labs:
            graded = lab_envs(lab, envs)
            for env_id in graded:
                jobs += [
                    dict(
                        curves.make_job(lab, curves.ROOT / "solutions" / f"{lab}.py", env_id, seed),
                        impl="reference",
                    )
                    for seed in [*range(FRESH_SEED0, FRESH_SEED0 + fresh), *SEEDS]
                ]
            for name, (mlab, _, _) in trained_variants().items():
                if mlab == lab and (variants is None or name in variants):
                    path = materialise(name, Path(tmp) / name) / f"{lab}.py"
                    jobs += [
                        dict(curves.make_job(lab, path, env_id, seed), impl=name)
                        for env_id in graded
                        for seed in SEEDS
                    ]
        jobs = [j for j in jobs if (j["impl"], j["lab"], j["env_id"], j["seed"]) not in done]
        # An implementation's seeds on one env train in one process, as in grading (a
        # process costs about 2 s to start); the sort is stable, so they stay together.
        for job in jobs:  # the lab too: every lab's reference is impl "reference"
            job["batch"] = f"{job['impl']} {job['lab']} {job['env_id']}"
        # The reference's runs first (the false-failure rates are what the band stands on),
        # each group's slowest envs first (both sorts are stable).
        jobs = sorted(curves.longest_first(jobs), key=lambda j: j["impl"] != "reference")
        print(f"{len(jobs)} runs to do", flush=True)
        with open(RUNS, "a") as log:

            def record(job, result):
                score = result.get("score")
                log.write(
                    json.dumps(
                        {
                            "impl": job["impl"],
                            "lab": job["lab"],
                            "env_id": job["env_id"],
                            "seed": job["seed"],
                            "settings": job["settings"],
                            "evaluation": job["evaluation"],
                            "score": score,
                            "error": result.get("error"),
                        }
                    )
                    + "\n"
                )
                log.flush()
                print(
                    f"{job['impl']} {job['lab']} {job['env_id']} {job['seed']}: {score}", flush=True
                )

            # A timeout skips the rest of that implementation's runs, not everybody's.
            for job in jobs:
                job["group"] = f"{job['impl']} {job['lab']}"
            curves.train_all(jobs, progress=record)


def summarise(labs, envs) -> dict:
    bands = json.loads(BANDS.read_text())["labs"]
    runs = done_runs()
    out = {"false_failures": {}, "implementations": {}}
    for lab in labs:
        for env_id in lab_envs(lab, envs):
            band = bands[lab][env_id]
            records = [
                r
                for (impl, lb, e, seed), r in sorted(runs.items())
                if (impl, lb, e) == ("reference", lab, env_id) and seed >= FRESH_SEED0
            ]
            fresh = [r["score"] for r in records if r["score"] is not None]
            trials = [np.mean(c) for c in itertools.combinations(fresh, len(SEEDS))]
            disjoint = [
                np.mean(fresh[i : i + len(SEEDS)])
                for i in range(0, len(fresh) - len(SEEDS) + 1, len(SEEDS))
            ]
            out["false_failures"][f"{lab} {env_id}"] = {
                "band_mean": band["mean"],
                "band_sd": band["sd"],
                "threshold": band["threshold"],
                "fresh_seeds": len(fresh),
                "fresh_runs_failed": len(records) - len(fresh),  # a reference run that failed
                "fresh_mean": float(np.mean(fresh)) if fresh else None,
                "trials": len(trials),
                "failed": int(sum(t < band["threshold"] for t in trials)),
                "disjoint_trials": len(disjoint),
                "disjoint_failed": int(sum(t < band["threshold"] for t in disjoint)),
                "seeds_below_threshold": int(sum(s < band["threshold"] for s in fresh)),
            }
        variants = [name for name, (mlab, _, _) in trained_variants().items() if mlab == lab]
        for name in [reference_name(lab), *variants]:
            impl = "reference" if name == reference_name(lab) else name
            verdicts = {}
            for env_id in lab_envs(lab, envs):
                records = [runs.get((impl, lab, env_id, seed)) for seed in SEEDS]
                if any(r is None for r in records):
                    verdicts[env_id] = None  # not run (yet)
                    continue
                if any(r["score"] is None for r in records):
                    verdicts[env_id] = {"score": None, "passed": False}  # a run failed
                    continue
                score = float(np.mean([r["score"] for r in records]))
                band = bands[lab][env_id]
                # More than 2 standard errors below the reference mean: visibly worse.
                worse = score < band["mean"] - 2 * band["sd"] / np.sqrt(len(SEEDS))
                verdicts[env_id] = {
                    "score": score,
                    "passed": score >= band["threshold"],
                    "visibly_worse": bool(worse),
                }
            out["implementations"][name] = {
                "lab": lab,
                "kind": kind_of(name, lab),
                "curves": verdicts,
            }
    return out


def kind_of(name: str, lab: str) -> str:
    if name == reference_name(lab):
        return "reference"
    return "alternative" if name in ALTERNATIVES else "mutant"


def markdown(summary: dict, envs) -> str:
    rows = [
        f"| lab, env | band mean ± sd (seeds 0-{len(BAND_SEEDS) - 1}) | threshold | "
        "fresh seeds: mean | "
        "trials (all seed triples) | failed | disjoint trials failed |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, f in summary["false_failures"].items():
        rate = f"{f['failed']} ({100 * f['failed'] / f['trials']:.2f}%)" if f["trials"] else "-"
        fresh = f"{f['fresh_seeds']}: {f['fresh_mean']:.1f}" if f["fresh_seeds"] else "0"
        rows.append(
            f"| {key} | {f['band_mean']:.1f} ± {f['band_sd']:.1f} | "
            f"{f['threshold']:.1f} | {fresh} | {f['trials']} | {rate} | "
            f"{f['disjoint_failed']} of {f['disjoint_trials']} |"
        )
    rows += [
        "",
        "| implementation | kind | " + " | ".join(envs) + " |",
        "|---|---|" + "---|" * len(envs),
    ]
    for name, info in summary["implementations"].items():
        cells = []
        for env_id in envs:
            v = info["curves"].get(env_id)
            if env_id not in lab_envs(info["lab"]):
                cells.append("–")  # not one of the envs that grade this lab
            elif v is None:
                cells.append("not run")
            elif v["score"] is None:
                cells.append("**FAIL** (error)")
            else:
                mark = " †" if v["passed"] and v["visibly_worse"] else ""
                cells.append(f"{'pass' if v['passed'] else '**FAIL**'} ({v['score']:.0f}){mark}")
        rows.append(f"| `{name}` | {info['kind']} | " + " | ".join(cells) + " |")
    rows += ["", "† passed, yet more than 2 standard errors (sd/√3) below the reference mean."]
    return "\n".join(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grader.calibrate", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--fresh", type=int, default=30, help="fresh reference seeds per env")
    parser.add_argument("--lab", choices=list(LABS), action="append")
    parser.add_argument("--env", choices=list(ENVS), action="append")
    parser.add_argument(
        "--variant",
        choices=["none", *trained_variants()],
        action="append",
        help="train only these mutants and alternatives (none: only the fresh seeds)",
    )
    parser.add_argument("--no_train", action="store_true", help="only summarise the runs there")
    args = parser.parse_args(argv)
    labs, envs = args.lab or list(LABS), args.env or list(ENVS)
    if not args.no_train:
        train(labs, envs, args.fresh, args.variant)
    # The summary covers every lab and env, from every run recorded so far.
    labs, envs = list(LABS), list(ENVS)
    summary = summarise(labs, envs)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    text = README.read_text()
    if BEGIN in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        README.write_text(f"{head}{BEGIN}\n{markdown(summary, envs)}\n{END}{tail}")
    print(markdown(summary, envs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
