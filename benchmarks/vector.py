"""What do vector envs (--num_envs N) buy: the rollout's cost per env step, and PPO's speed.

Two parts, each against a baseline measured in the same run, medians over
``--repeats``:

- ``rollout``: one epoch of experience (acting, stepping, GAE) with N = 1, 4, 16
  sub-envs, in env steps per second, beside the raw vector env's rate (the same
  N, random actions, no network) and the raw rate of one plain env. The
  policy acts on all N observations with one forward pass, so its cost per env
  step falls as N grows.
- ``train``: PPO on CartPole-v1 with ``--num_envs 8`` against ``--num_envs 1``,
  seeds 0-4, 4000 steps per epoch: training steps per second from the runs' own
  Time columns, and the learning score (mean AverageEpRet over the epochs) at
  equal steps.

    python benchmarks/vector.py                        # both parts
    python benchmarks/vector.py --part rollout --envs CartPole-v1 --repeats 5
    python benchmarks/vector.py --part train --epochs 20

Goal (issue 11): the rollout's cost per env step falls as N grows; ``--num_envs 8``
PPO trains at ≥ 1.5× the steps/s of ``--num_envs 1`` and learns as well.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks import record  # noqa: E402
from benchmarks.speed import raw_env_rate  # noqa: E402
from spinup_lite.algos import get_lab, train  # noqa: E402
from spinup_lite.algos.common import (  # noqa: E402
    close_run,
    collect_experience,
    start_episodes,
    start_run,
)
from spinup_lite.envs import make_vector_env  # noqa: E402
from spinup_lite.impl import load_impl  # noqa: E402

STEPS = 4000


def raw_vector_rate(
    env_id: str, num_envs: int, steps: int = STEPS, vector: str = "sync", wrappers=None
) -> float:
    """Env steps per second of the vector env alone (``wrappers``: its preprocessing):
    random actions, no network."""
    envs = make_vector_env(env_id, num_envs, vector, quiet=True, wrappers=wrappers)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps // num_envs):
        envs.step(envs.action_space.sample())
    rate = steps / (time.perf_counter() - start)
    envs.close()
    return rate


def rollout_rate(env_id: str, num_envs: int, steps: int = STEPS) -> float:
    """Env steps per second of collect_experience: the policy acting on every sub-env."""
    config = dict(
        get_lab("ppo").resolve({"steps_per_epoch": steps}),
        algo="ppo",
        impl="solutions",
        env_id=env_id,
        hidden_sizes=[32, 32],
        activation="tanh",
        seed=0,
        num_envs=num_envs,
        vector="sync",
        output_dir=None,
        quiet=True,
    )
    run = start_run(config)
    start_episodes(run)
    collect_experience(run)  # warm up
    run.buf.get()
    start = time.perf_counter()
    collect_experience(run)
    rate = steps / (time.perf_counter() - start)
    run.buf.get()
    close_run(run)
    return rate


def rollout_part(env_ids, counts, repeats):
    figures, said = {}, []
    for env_id in env_ids:
        plain = statistics.median(raw_env_rate(env_id, STEPS) for _ in range(repeats))
        print(f"\n{env_id}: one plain env, random actions: {plain:,.0f} steps/s")
        header = ["raw vector env", "rollout", "µs per step", "raw / rollout"]
        print(f"{'N':>3} {header[0]:>16} {header[1]:>12} {header[2]:>12} {header[3]:>14}")
        us, raw_us = [], []
        for n in counts:
            raw = statistics.median(raw_vector_rate(env_id, n) for _ in range(repeats))
            rate = statistics.median(rollout_rate(env_id, n) for _ in range(repeats))
            print(f"{n:>3} {raw:>16,.0f} {rate:>12,.0f} {1e6 / rate:>12.1f} {raw / rate:>14.2f}")
            us.append(1e6 / rate)
            raw_us.append(1e6 / raw)
        figures[env_id] = {"num_envs": counts, "rollout_us_per_step": us,
                           "raw_vector_env_us_per_step": raw_us}  # fmt: skip
        said.append(
            f"{env_id} {', '.join(f'{u:.1f}' for u in us)} µs a step "
            f"(the raw vector env: {', '.join(f'{u:.1f}' for u in raw_us)})"
        )
    record.save(
        "vector_rollout",
        f"the rollout's cost per env step with --num_envs {', '.join(map(str, counts))} "
        f"(medians of {repeats})",
        "; ".join(said),
        figures,
    )


def ppo_run(num_envs: int, seed: int, epochs: int):
    rows = train(
        get_lab("ppo"),
        load_impl("ppo", "solutions"),
        "CartPole-v1",
        seed=seed,
        epochs=epochs,
        num_envs=num_envs,
        quiet=True,
    )
    returns = [r["AverageEpRet"] for r in rows]
    return rows[-1]["TotalEnvInteracts"] / rows[-1]["Time"], float(np.nanmean(returns))


def train_part(seeds, epochs):
    results = {n: [ppo_run(n, seed, epochs) for seed in seeds] for n in (1, 8)}
    print(f"\nPPO on CartPole-v1, {epochs} epochs of {STEPS} steps, seeds {seeds}:")
    for n, runs in results.items():
        rates = [r for r, _ in runs]
        scores = [s for _, s in runs]
        print(
            f"--num_envs {n}: {statistics.median(rates):,.0f} training steps/s (median), "
            f"learning score {np.mean(scores):.1f} ± {np.std(scores, ddof=1):.1f} "
            f"(per seed: {', '.join(f'{s:.0f}' for s in scores)})"
        )
    ratio = statistics.median(r for r, _ in results[8]) / statistics.median(
        r for r, _ in results[1]
    )
    scores = {n: [s for _, s in runs] for n, runs in results.items()}
    record.save(
        "vector_train",
        f"PPO --num_envs 8 against --num_envs 1, CartPole-v1, seeds "
        f"{', '.join(map(str, seeds))}, {epochs} epochs",
        f"{ratio:.2f}× the training steps/s; learning score "
        + " against ".join(f"{np.mean(s):.1f} ± {np.std(s, ddof=1):.1f}" for s in scores.values()),
        {"steps_per_s_ratio": ratio, "learning_scores": {str(n): s for n, s in scores.items()}},
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=["rollout", "train", "all"], default="all")
    parser.add_argument("--envs", nargs="+", default=["CartPole-v1", "LunarLander-v3"])
    parser.add_argument("--counts", nargs="+", type=int, default=[1, 4, 16])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--epochs", type=int, default=20)
    args = parser.parse_args()
    if args.part in ("rollout", "all"):
        rollout_part(args.envs, args.counts, args.repeats)
    if args.part in ("train", "all"):
        train_part(args.seeds, args.epochs)


if __name__ == "__main__":
    main()
