"""Does the reference PPO learn CartPole-v1 fast enough with train.py's defaults?

Goal: AverageEpRet ≥ 475 at some epoch ≤ 25 in at least 4 of 5 seeds, and
VPG clearly below PPO at 200k steps.

    python benchmarks/learning_cartpole.py                 # PPO, seeds 0-4, 26 epochs
    python benchmarks/learning_cartpole.py --algo vpg --epochs 50
    python benchmarks/learning_cartpole.py --hid 64 64 --seeds 0 1 2 3 4 5 6 7 8 9
"""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks import record  # noqa: E402
from spinup_lite.algos import LABS, get_lab, train  # noqa: E402
from spinup_lite.impl import load_impl  # noqa: E402


def train_one(algo, hid, seed, epochs):
    returns = [
        row["AverageEpRet"]
        for row in train(
            get_lab(algo),
            load_impl(algo, "solutions"),
            "CartPole-v1",
            hidden_sizes=hid,
            seed=seed,
            epochs=epochs,
            quiet=True,
        )
    ]
    return seed, np.array(returns)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="ppo", choices=sorted(LABS))
    parser.add_argument("--hid", nargs="+", type=int, default=[32, 32])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--epochs", type=int, default=26)
    parser.add_argument("--target", type=float, default=475.0)
    parser.add_argument("--by_epoch", type=int, default=25)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()

    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(
            pool.map(
                train_one,
                [args.algo] * len(args.seeds),
                [args.hid] * len(args.seeds),
                args.seeds,
                [args.epochs] * len(args.seeds),
            )
        )
    hits = 0
    print(f"{args.algo} {args.hid} on CartPole-v1, {args.epochs} epochs")
    print(f"{'seed':>4} {'first epoch >= target':>22} {'final AverageEpRet':>19}")
    for seed, r in results:
        first = first_at(r[: args.by_epoch + 1], args.target)
        hits += first is not None
        print(f"{seed:>4} {first if first is not None else '-':>22} {r[-1]:>19.1f}")
    finals = np.array([r[-1] for _, r in results])
    firsts = [first_at(r[: args.by_epoch + 1], args.target) for _, r in results]
    record.save(
        "learning_cartpole",
        f"{args.algo} ({' × '.join(map(str, args.hid))}) learns CartPole-v1: seeds "
        f"{', '.join(map(str, args.seeds))}, {args.epochs} epochs",
        f"AverageEpRet ≥ {args.target:g} by epoch {args.by_epoch} in {hits} of {len(results)} "
        f"seeds (first at {', '.join('never' if f is None else str(f) for f in firsts)}); final "
        f"AverageEpRet median {np.median(finals):.1f}",
        {
            "seeds": args.seeds,
            "first_epoch_at_target": firsts,
            "final": finals.tolist(),
            "reached": hits,
        },  # fmt: skip
    )


def first_at(returns, target):
    reached = np.flatnonzero(returns >= target)
    return int(reached[0]) if len(reached) else None


if __name__ == "__main__":
    main()
