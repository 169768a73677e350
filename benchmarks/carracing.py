"""PPO from pixels on CarRacing-v3: the learning runs, their report, and the speed figures.

    python benchmarks/carracing.py --part train --dists beta gaussian --epochs 62
    python benchmarks/carracing.py --part report          # results/carracing/README.md, plot
    python benchmarks/carracing.py --part speed           # results/bench/carracing_speed.json

``train`` runs, for each ``--dists`` head, exactly what a student types, with
the reference lab and every other setting at ppo_mb's defaults (CleanRL's):

    python train.py --env CarRacing-v3 --algo ppo_mb --exp_name <dist> --dist <dist>
        --epochs <epochs> --impl solutions --data_dir results/carracing/runs --no_plot

CarRacing's preprocessing applies (spinup_lite/pixels.py): 84 × 84 grayscale,
4 frames stacked, each action held for 4 frames. So an epoch of 2048 steps is
8192 frames, and 62 epochs are 507 904 frames. The runs go one after another,
each of ``--cpu`` processes (MPI). A run's progress.txt and config.json are committed;
its model.pt (7.5 MB) is not.

``report`` writes ``results/carracing/README.md`` and ``curve.png`` from the runs
there: per run, the frames, the final return (mean AverageEpRet of the last 5
epochs), the best epoch, and the wall time from the run's own Time column.

``speed`` measures, on this machine, medians of ``--repeats``, each against the
raw rate of the preprocessed env (random actions, no network) measured in the
same run:

- collection: ``collect_experience``'s steps per second, the CNN acting on
  ``--num_envs`` 1 (in this process) or N async sub-envs (a process each);
- update: ppo_mb's ``update_rule`` on a collected rollout (10 passes, minibatches
  of 64), in rollout steps per second;
- training: whole epochs of ``train.py``, collection and update, with ``--cpu 1``,
  ``--cpu 2`` and ``--num_envs 2 --vector async``, from their Time columns.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks import record  # noqa: E402
from spinup_lite.plot import read_progress  # noqa: E402

ENV = "CarRacing-v3"
OUT = ROOT / "results" / "carracing"
RUNS = OUT / "runs"
LAST = 5  # epochs averaged for the final return, and for the goal
GOAL, GOAL_FRAMES = 500.0, 1_000_000


def frames_per_step(config: dict) -> int:
    from spinup_lite.pixels import frames_per_action

    return frames_per_action(config.get("wrappers"))


def train_command(dist: str, epochs: int, cpu: int, data_dir: Path = RUNS) -> list[str]:
    return [
        sys.executable, str(ROOT / "train.py"), "--env", ENV, "--algo", "ppo_mb",
        "--exp_name", dist, "--dist", dist, "--epochs", str(epochs), "--impl", "solutions",
        "--data_dir", str(data_dir), "--no_plot", "--progress", "bar", "--cpu", str(cpu),
        "--overwrite",
    ]  # fmt: skip


def record_machine(run: Path) -> None:
    """``<run>/machine.json``: the CPU, its cores and the versions the run was made with."""
    from spinup_lite.machine import machine

    about = {**machine(), "cores": os.cpu_count(), "versions": record.versions()}
    (run / "machine.json").write_text(json.dumps(about, indent=1, sort_keys=True) + "\n")


def train_part(dists, epochs, cpu):
    """One run after another, each of ``cpu`` processes (2 fill a 2-core machine)."""
    for dist in dists:
        subprocess.run(train_command(dist, epochs, cpu), check=True, cwd=ROOT)
        record_machine(RUNS / dist / f"{dist}_s0")


def summarise(run: Path) -> dict:
    """One run's figures, from its progress.txt and config.json."""
    rows = read_progress(str(run / "progress.txt"))
    config = json.loads((run / "config.json").read_text())
    per_step = frames_per_step(config)
    returns = np.asarray(rows["AverageEpRet"], dtype=float)
    steps = np.asarray(rows["TotalEnvInteracts"], dtype=float)
    best = int(np.nanargmax(returns))
    frames = steps * per_step
    within = returns[frames <= GOAL_FRAMES]
    means = np.convolve(within, np.ones(LAST) / LAST, mode="valid") if len(within) >= LAST else []
    machine = json.loads((run / "machine.json").read_text())
    return {
        "machine": f"{machine['cpu']} ({machine['cores']} cores)",
        "dist": config["dist"],
        "epochs": len(returns),
        "steps": int(steps[-1]),
        "frames": int(steps[-1]) * per_step,
        "final_return": float(np.nanmean(returns[-LAST:])),
        "best_return": float(returns[best]),
        "best_frames": int(steps[best]) * per_step,
        "best_mean": float(np.max(means)) if len(means) else float("nan"),
        "wall_minutes": float(rows["Time"][-1]) / 60,
        "cpu": config.get("num_procs", 1),
        "returns": returns.tolist(),
        "frames_axis": frames.tolist(),
    }


def runs() -> list[Path]:
    return sorted(p.parent for p in RUNS.glob("*/*/progress.txt"))


def report_text(summaries: list[dict], student: bool = False) -> str:
    """results/carracing/README.md; with ``student``, the handout's copy: the same figures,
    with the commands that train and watch the student's own lab in the same way."""
    if student:
        made = [
            "The runs in `runs/` are ppo_mb's reference at the lab's defaults, from",
            "84 × 84 grayscale frames, 4 stacked, each action held for 4 frames",
            "(`spinup_lite/pixels.py`), one seed (0). To train your own lab the same way:",
            "",
            *(
                f"    python train.py --env {ENV} --algo ppo_mb --exp_name {s['dist']} "
                f"--dist {s['dist']} --epochs {s['epochs']} --cpu {s['cpu']}"
                for s in summaries
            ),
        ]
    else:
        made = [
            "Written by `python benchmarks/carracing.py --part report` from the runs in `runs/`.",
            "Each run is ppo_mb's reference (`--impl solutions`) at the lab's defaults, from",
            "84 × 84 grayscale frames, 4 stacked, each action held for 4 frames",
            "(`spinup_lite/pixels.py`), one seed (0), each run by",
            "",
            *(
                f"    python benchmarks/carracing.py --part train --dists {s['dist']} "
                f"--epochs {s['epochs']} --cpu {s['cpu']}"
                for s in summaries
            ),
        ]
    lines = [
        "# PPO from pixels: CarRacing-v3",
        "",
        *made,
        "",
        f"| head | frames | final return (last {LAST} epochs) | best epoch's return (at frames) "
        "| wall time | processes |",
        "|---|---|---|---|---|---|",
    ]
    for s in summaries:
        lines.append(
            f"| {s['dist']} | {s['frames']:,} | {s['final_return']:.1f} | "
            f"{s['best_return']:.1f} ({s['best_frames']:,}) | {s['wall_minutes']:.0f} min | "
            f"{s['cpu']} |"
        )
    if len(summaries) > 1:
        # The heads at equal frames: the shortest run's.
        epochs = min(s["epochs"] for s in summaries)
        frames = summaries[0]["frames_axis"][epochs - 1]
        scores = ", ".join(
            f"{s['dist']} {np.nanmean(s['returns'][:epochs]):.1f} "
            f"(its last {LAST} of them: {np.nanmean(s['returns'][epochs - LAST : epochs]):.1f})"
            for s in summaries
        )
        lines += [
            "",
            f"At equal frames, the first {epochs} epochs ({frames:,.0f} frames), the mean",
            f"AverageEpRet over them: {scores}.",
        ]
    lines += [
        "",
        "A return is AverageEpRet, the mean over the epoch's finished episodes of the",
        "env's own reward: +1000/N for each of the track's N tiles visited, −0.1 a frame;",
        "a lap in 732 frames scores 926.8. The goal set for this benchmark is 500 within 1M",
        f"frames, as the mean of {LAST} consecutive epochs. Reached: "
        + "; ".join(
            f"{s['dist']}, at most {s['best_mean']:.1f} "
            f"({'met' if s['best_mean'] >= GOAL else 'not met'})"
            for s in summaries
        )
        + ".",
        "Wall times are the runs' own Time columns, on " + summaries[0]["machine"] + ",",
        "one run at a time.",
        "",
        "![AverageEpRet against frames](curve.png)",
        "",
    ]
    if student:
        first = summaries[0]["dist"]
        lines += [
            "Each `<head>.mp4` is one episode of that run's last policy. To watch one of",
            "yours the same way, and to put its curve beside the reference's:",
            "",
            f"    python test.py --exp_name {first} --episodes 1 --video",
            f"    python -m spinup_lite.plot data/{first} results/carracing/runs/{first}",
            "",
        ]
        return "\n".join(lines)
    lines += [
        "Each `<head>.mp4` is one episode of that run's last policy, sampled actions (the",
        "command writes `videos/rl-video-episode-0.mp4` in the run's folder):",
        "",
        *(
            f"    python test.py --exp_name {s['dist']} --data_dir results/carracing/runs "
            "--episodes 1 --video"
            for s in summaries
        ),
        "",
    ]
    return "\n".join(lines)


def report_part():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summaries = [summarise(run) for run in runs()]
    if not summaries:
        sys.exit(f"no runs under {RUNS.relative_to(ROOT)}: run --part train first")
    (OUT / "README.md").write_text(report_text(summaries))
    fig, ax = plt.subplots(figsize=(7, 4))
    for s in summaries:
        ax.plot(s["frames_axis"], s["returns"], label=f"ppo_mb, {s['dist']} head")
    ax.set_xlabel("frames")
    ax.set_ylabel("AverageEpRet")
    ax.set_title(ENV + " from pixels")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "curve.png", dpi=100, metadata={"Software": None})
    summary = {s["dist"]: {k: v for k, v in s.items() if k not in ("returns", "frames_axis")}
               for s in summaries}  # fmt: skip
    (OUT / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    print((OUT / "README.md").read_text())


# --- speed -------------------------------------------------------------------------------


def vector_mode(num_envs: int) -> str:
    """One env steps in this process; several step in a process each."""
    return "sync" if num_envs == 1 else "async"


def raw_rate(num_envs: int, steps: int) -> float:
    """Steps per second of the preprocessed env alone (async with several): random actions."""
    from benchmarks.vector import raw_vector_rate
    from spinup_lite.pixels import preprocessing

    return raw_vector_rate(ENV, num_envs, steps, vector_mode(num_envs), wrappers=preprocessing(ENV))


def collect_and_update(num_envs: int, steps: int) -> tuple[float, float]:
    """(collection steps/s, update rollout-steps/s) of ppo_mb's reference on one rollout."""
    import torch

    from spinup_lite.algos import get_lab
    from spinup_lite.algos.common import close_run, collect_experience, start_episodes, start_run
    from spinup_lite.algos.lab import UpdateContext, old_policy
    from spinup_lite.impl import load_impl
    from spinup_lite.pixels import preprocessing

    lab = get_lab("ppo_mb")
    settings = lab.resolve({"steps_per_epoch": steps, "num_minibatches": steps // 64})
    config = dict(
        settings, algo="ppo_mb", impl="solutions", env_id=ENV, activation="tanh", seed=0,
        num_envs=num_envs, vector=vector_mode(num_envs), output_dir=None,
        quiet=True, wrappers=preprocessing(ENV),
    )  # fmt: skip
    run = start_run(config, lab=lab)
    ctx = UpdateContext.build(lab, run.ac, run.logger, settings)
    start_episodes(run)
    start = time.perf_counter()
    collect_experience(run)
    collection = steps / (time.perf_counter() - start)
    data = lab.batch_of(run.buf)()
    ctx.pi_old = old_policy(run.ac, data)
    torch.set_num_threads(1)
    start = time.perf_counter()
    lab.update(load_impl("ppo_mb", "solutions"), data, ctx)
    update = steps / (time.perf_counter() - start)
    run.logger.store(EpRet=[], EpLen=[])
    close_run(run)
    return collection, update


def training_rate(flags: list[str], steps: int, epochs: int = 2) -> float:
    """Steps per second of whole train.py epochs (collection and update), from Time."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable, str(ROOT / "train.py"), "--env", ENV, "--algo", "ppo_mb",
            "--exp_name", "speed", "--impl", "solutions", "--data_dir", tmp, "--no_plot",
            "--epochs", str(epochs), "--steps_per_epoch", str(steps),
            "--num_minibatches", str(steps // 64), *flags,
        ]  # fmt: skip
        subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
        rows = read_progress(os.path.join(tmp, "speed", "speed_s0", "progress.txt"))
    return rows["TotalEnvInteracts"][-1] / rows["Time"][-1]


def speed_part(repeats: int, steps: int, counts: list[int]):
    figures, said = {}, []
    raw1 = statistics.median(raw_rate(1, steps) for _ in range(repeats))
    figures["raw_env_steps_per_s"] = raw1
    for n in counts:
        raw = raw1 if n == 1 else statistics.median(raw_rate(n, steps) for _ in range(repeats))
        measured = [collect_and_update(n, steps) for _ in range(repeats)]
        collection = statistics.median(c for c, _ in measured)
        update = statistics.median(u for _, u in measured)
        figures[f"num_envs_{n}"] = {
            "raw_env_steps_per_s": raw,
            "collection_steps_per_s": collection,
            "update_steps_per_s": update,
        }
        said.append(
            f"--num_envs {n}{' async' if n > 1 else ''}: collection {collection:.0f} steps/s "
            f"({collection / raw1:.2f}× one raw env's), update {update:.0f} steps/s"
        )
    for name, flags in (
        ("train_cpu_1", []),
        ("train_cpu_2", ["--cpu", "2"]),
        ("train_num_envs_2_async", ["--num_envs", "2", "--vector", "async"]),
    ):
        rate = statistics.median(training_rate(flags, steps) for _ in range(repeats))
        figures[name] = {"steps_per_s": rate, "ratio_to_raw_env": rate / raw1}
        said.append(f"{' '.join(flags) or '--cpu 1'}: training {rate:.0f} steps/s "
                    f"({rate / raw1:.2f}× one raw env's)")  # fmt: skip
    record.save(
        "carracing_speed",
        f"ppo_mb from pixels on {ENV} (84×84×4, action repeat 4), rollouts of {steps} steps, "
        f"medians of {repeats}; a step is 4 frames; one raw preprocessed env runs "
        f"{raw1:.0f} steps/s",
        "; ".join(said),
        figures,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=["train", "report", "speed"], required=True)
    parser.add_argument("--dists", nargs="+", default=["beta", "gaussian"])
    parser.add_argument("--epochs", type=int, default=62)
    parser.add_argument("--cpu", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=512, help="rollout steps in --part speed")
    parser.add_argument("--counts", nargs="+", type=int, default=[1, 2, 4])
    args = parser.parse_args()
    if args.part == "train":
        train_part(args.dists, args.epochs, args.cpu)
    elif args.part == "report":
        report_part()
    else:
        speed_part(args.repeats, args.steps, args.counts)


if __name__ == "__main__":
    main()
