"""How fast does training run, next to the raw environment in the same run?

Measures, on this machine, with medians over ``--repeats`` runs:

- the raw env step rate: random actions, no network (the ceiling);
- ``python train.py`` wall time and training steps/s with ``--cpu 1`` and ``--cpu 2``;
- the peak resident memory of a run.

    python benchmarks/speed.py                     # PPO, CartPole-v1, 50 epochs, 3 repeats
    python benchmarks/speed.py --algo vpg --epochs 20 --repeats 1

Goals (see the README): PPO CartPole 50 epochs ≤ 30 s wall on one process,
``--cpu 2`` ≥ 1.6× the steps/s of ``--cpu 1``, peak RSS ≤ 600 MB.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import gymnasium as gym

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from benchmarks import record  # noqa: E402
from spinup_lite.plot import read_progress  # noqa: E402


def raw_env_rate(env_id: str, steps: int = 100_000) -> float:
    """Env steps per second with random actions and nothing else."""
    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def timed_train(algo, env_id, epochs, cpu, data_dir) -> tuple[float, float, float, float]:
    """``(wall s, training steps/s, peak RSS MB, policy steps per epoch)`` of one train.py run."""
    name = f"bench_{algo}_cpu{cpu}_{time.monotonic_ns()}"
    cmd = [
        sys.executable,
        os.path.join(ROOT, "train.py"),
        "--env",
        env_id,
        "--algo",
        algo,
        "--exp_name",
        name,
        "--impl",
        "solutions",
        "--epochs",
        str(epochs),
        "--cpu",
        str(cpu),
        "--data_dir",
        data_dir,
        "--no_plot",
    ]
    env = dict(os.environ, MPLBACKEND="Agg")
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env, cwd=ROOT)
    wall = time.perf_counter() - start
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    table = read_progress(os.path.join(data_dir, name, f"{name}_s0", "progress.txt"))
    # PPO's policy loop stops early on KL, so runs that learn differently do different
    # amounts of work: report the mean number of policy steps per epoch beside the speed.
    pi_steps = float((table["StopIter"] + 1).mean()) if "StopIter" in table else 1.0
    steps_per_s = table["TotalEnvInteracts"][-1] / table["Time"][-1]
    # ru_maxrss only grows, so a run smaller than an earlier one reports the earlier peak.
    return wall, steps_per_s, peak_kb / 1024, pi_steps


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--epochs", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cpus", nargs="+", type=int, default=[1, 2])
    args = parser.parse_args()

    raw = statistics.median(raw_env_rate(args.env) for _ in range(args.repeats))
    print(f"{args.env}: raw env step rate (random actions, no network): {raw:,.0f} steps/s")
    runs = {cpu: [] for cpu in args.cpus}
    with tempfile.TemporaryDirectory() as data_dir:
        for _ in range(args.repeats):  # interleaved, so drift in machine load hits all alike
            for cpu in args.cpus:
                runs[cpu].append(timed_train(args.algo, args.env, args.epochs, cpu, data_dir))
    results, figures, said = {}, {"raw_env_steps_per_s": raw}, []
    for cpu, rs in runs.items():
        wall = statistics.median(r[0] for r in rs)
        rate = statistics.median(r[1] for r in rs)
        results[cpu] = rate
        figures[f"cpu{cpu}"] = {
            "wall_s": {"median": wall, "runs": [r[0] for r in rs]},
            "steps_per_s": {"median": rate, "runs": [r[1] for r in rs]},
            "peak_rss_mb": max(r[2] for r in rs),
            "policy_steps_per_epoch": statistics.median(r[3] for r in rs),
        }
        said.append(
            f"--cpu {cpu}: {wall:.1f} s wall, {rate:,.0f} steps/s (the raw env rate / "
            f"{raw / rate:.0f}), peak RSS {max(r[2] for r in rs):.0f} MB"
        )
    if 1 in results:
        for cpu, rate in results.items():
            if cpu != 1:
                figures[f"cpu{cpu}_over_cpu1_steps_per_s"] = rate / results[1]
                said.append(f"--cpu {cpu} gives {rate / results[1]:.2f}× --cpu 1's steps/s")
    record.save(
        "speed",
        f"{args.algo} on {args.env}, {args.epochs} epochs, with each --cpu "
        f"(medians of {args.repeats})",
        f"raw env {raw:,.0f} steps/s; " + "; ".join(said),
        figures,
    )


if __name__ == "__main__":
    main()
