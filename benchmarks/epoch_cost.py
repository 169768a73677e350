"""What does one epoch of each lab cost, and how much of it is the update?

Trains each lab's reference solution in this process (one torch thread, as
train.py runs) and times every epoch, and inside it the lab's ``update_rule``;
the rest of the epoch is the rollout (acting, stepping the env, GAE) and the
logging. The baseline, measured in the same run, is the raw env: the same
number of steps with random actions and no network. Medians over every epoch of
every repeat (seeds 0, 1, ...), the labs interleaved so drift in machine load
hits them alike.

    python benchmarks/epoch_cost.py                          # ppo, trpo, vpg on CartPole-v1
    python benchmarks/epoch_cost.py --env LunarLander-v3 --algos ppo trpo --epochs 5

Goal (issue 10): a TRPO epoch costs at most 2× a PPO epoch. Its update makes
10 conjugate-gradient iterations, each a Fisher-vector product (a double
backward pass), and up to 10 line-search forward passes, where PPO makes up to
80 Adam steps on the clipped surrogate (fewer when the KL stops it).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import types

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks import record  # noqa: E402
from benchmarks.speed import raw_env_rate  # noqa: E402
from spinup_lite.algos import LABS, get_lab, train  # noqa: E402
from spinup_lite.impl import load_impl  # noqa: E402


def timed(impl, seconds: list):
    """``impl`` with its ``update_rule`` timed, each call's seconds appended to ``seconds``."""

    def update_rule(*args, **kwargs):
        start = time.perf_counter()
        try:
            return impl.update_rule(*args, **kwargs)
        finally:
            seconds.append(time.perf_counter() - start)

    proxy = types.SimpleNamespace(**vars(impl))
    proxy.update_rule = update_rule
    return proxy


def epoch_costs(algo: str, env_id: str, epochs: int, seed: int) -> tuple[list, list]:
    """``(epoch seconds, update seconds)``, one of each per epoch of one run."""
    updates: list[float] = []
    rows = train(
        get_lab(algo),
        timed(load_impl(algo, "solutions"), updates),
        env_id,
        seed=seed,
        epochs=epochs,
        quiet=True,
    )
    times = np.array([0.0] + [row["Time"] for row in rows])
    return list(np.diff(times)), updates


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", default=["ppo", "trpo", "vpg"], choices=list(LABS))
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--epochs", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    steps = get_lab(args.algos[0]).defaults()["steps_per_epoch"]
    raw = statistics.median(raw_env_rate(args.env, steps) for _ in range(args.repeats))
    raw_epoch = steps / raw
    costs = {algo: ([], []) for algo in args.algos}
    for seed in range(args.repeats):
        for algo in args.algos:
            epoch_s, update_s = epoch_costs(algo, args.env, args.epochs, seed)
            costs[algo][0].extend(epoch_s)
            costs[algo][1].extend(update_s)
    print(
        f"{args.env}, {steps} steps per epoch, {args.epochs} epochs × {args.repeats} seeds; "
        f"the raw env takes {raw_epoch * 1000:.0f} ms for those steps (random actions)"
    )
    base = args.algos[0]
    base_epoch = statistics.median(costs[base][0])
    base_update = statistics.median(costs[base][1])
    print(
        f"{'lab':<8} {'epoch ms':>9} {'update ms':>10} {'rest ms':>8} "
        f"{'epoch / raw env':>16} {f'epoch / {base}':>12} {f'update / {base}':>13}"
    )
    figures, said = {"raw_env_epoch_ms": raw_epoch * 1000}, []
    for algo, (epoch_s, update_s) in costs.items():
        epoch, update = statistics.median(epoch_s), statistics.median(update_s)
        rest = epoch - update
        print(
            f"{algo:<8} {epoch * 1000:>9.0f} {update * 1000:>10.0f} {rest * 1000:>8.0f} "
            f"{epoch / raw_epoch:>16.1f} {epoch / base_epoch:>12.2f} {update / base_update:>13.2f}"
        )
        figures[algo] = {"epoch_ms": epoch * 1000, "update_ms": update * 1000,
                         "epoch_over_raw_env": epoch / raw_epoch,
                         f"epoch_over_{base}": epoch / base_epoch}  # fmt: skip
        said.append(f"{algo} {epoch * 1000:.0f} ms ({epoch / base_epoch:.2f}× {base}'s)")
    record.save(
        "epoch_cost",
        f"one epoch of each lab on {args.env} (medians over {args.epochs} epochs × "
        f"{args.repeats} seeds)",
        "; ".join(said) + f"; the raw env takes {raw_epoch * 1000:.0f} ms for the epoch's steps",
        figures,
    )


if __name__ == "__main__":
    main()
