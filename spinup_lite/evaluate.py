"""Robustness evaluation: how a trained policy's return falls as its env is perturbed.

    python -m spinup_lite.evaluate --exp_name ll                     # every perturbation
    python -m spinup_lite.evaluate --exp_name ll --perturb wind obs_noise --episodes 50
    python -m spinup_lite.evaluate --exp_name ll --perturb gravity --levels -11 -10 -6 -2
    python -m spinup_lite.evaluate --exp_name pend --success -200    # Pendulum has no threshold
    python -m spinup_lite.evaluate --exp_name ll --video             # a few perturbed episodes

For each perturbation (``spinup_lite/perturbations.py``) and each strength it
plays ``--episodes`` episodes and reports the mean return and the success
rate: the share of episodes whose return reaches the env's
``reward_threshold`` (or ``--success``). Everything is seeded: episode i
starts from ``reset(seed=test_seed + i)`` at every strength, so the levels
differ only by the perturbation, and the same command gives the same numbers.
A ``--norm_obs`` policy plays with its saved statistics, frozen (noise is added
before them: the sensor is what is noisy).

It writes ``robustness.json`` and ``robustness.png`` (return and success rate
against strength, one panel per perturbation) into ``<run>/robustness/``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .perturbations import Perturbation, UnknownPerturbationError, for_env, lookup
from .runs import describe_policy, find_run, load_policy, play_episode, require_moviepy


def evaluate_level(ac, ckpt, perturbation: Perturbation, strength: float, level: int, args,
                   video_dir: str | None = None) -> list[float]:  # fmt: skip
    """The returns of ``args.episodes`` seeded episodes at one strength."""
    import torch

    from .checkpoint import policy_env

    rng = np.random.default_rng([args.test_seed, level])  # the noise of this level

    def perturb(env):
        env = perturbation.wrap(env, strength, rng)
        if video_dir is not None:
            from gymnasium.wrappers import RecordVideo

            keep = lambda episode: episode < args.video_episodes  # noqa: E731
            env = RecordVideo(env, video_dir, episode_trigger=keep, disable_logger=True)
        return env

    render_mode = "rgb_array" if video_dir is not None else None
    env = policy_env(ckpt, render_mode, perturb, **perturbation.make_kwargs(strength))
    returns = []
    try:
        for i in range(args.episodes):
            torch.manual_seed(args.test_seed + i)  # the policy's sampled actions
            obs, _ = env.reset(seed=args.test_seed + i)
            returns.append(play_episode(ac, env, obs, args.deterministic)[0])
    finally:
        env.close()
    return returns


def success_threshold(env_id: str, given: float | None) -> float | None:
    import gymnasium as gym

    return given if given is not None else gym.spec(env_id).reward_threshold


def summarise(returns: list[float], threshold: float | None) -> dict:
    out = {"mean": float(np.mean(returns)), "std": float(np.std(returns)), "returns": returns}
    out["success"] = None if threshold is None else float(np.mean(np.array(returns) >= threshold))
    return out


def print_table(name: str, help_: str, rows: list[dict]) -> None:
    print(f"\n{name}: {help_}")
    print(f"{'strength':>10}  {'return':>10}  {'± std':>8}  {'success':>7}")
    for row in rows:
        success = "n/a" if row["success"] is None else f"{100 * row['success']:.0f}%"
        print(f"{row['strength']:>10g}  {row['mean']:>10.2f}  {row['std']:>8.2f}  {success:>7}")


def plot(results: dict, threshold: float | None, path: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names):
        rows = results[name]["levels"]
        x = [r["strength"] for r in rows]
        mean, std = np.array([r["mean"] for r in rows]), np.array([r["std"] for r in rows])
        ax.plot(x, mean, "o-", color="C0", label="return")
        ax.fill_between(x, mean - std, mean + std, color="C0", alpha=0.2)
        ax.axvline(results[name]["nominal"], color="grey", lw=0.8, ls=":")
        ax.set_xlabel(name)
        ax.set_ylabel("return", color="C0")
        if threshold is not None:
            twin = ax.twinx()
            twin.plot(x, [100 * r["success"] for r in rows], "s--", color="C3")
            twin.set_ylim(-5, 105)
            twin.set_ylabel(f"success % (return ≥ {threshold:g})", color="C3")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="Play a trained policy under perturbations of its env and report how its "
        "return and success rate fall.",
    )
    parser.add_argument("--exp_name", required=True, help="the experiment to load")
    parser.add_argument("--seed", type=int, help="which run of it (default: the lowest seed)")
    parser.add_argument("--data_dir", default="data", help="where experiment folders are")
    parser.add_argument("--best", action="store_true", help="load model_best.pt")
    parser.add_argument(
        "--perturb",
        nargs="+",
        metavar="NAME",
        help="which perturbations (default: all the env has)",
    )
    parser.add_argument(
        "--levels", nargs="+", type=float, help="the strengths (default: each perturbation's own)"
    )
    parser.add_argument("--episodes", type=int, default=20, help="episodes per strength")
    parser.add_argument("--test_seed", type=int, default=0, help="seeds episodes and noise")
    parser.add_argument("--deterministic", action="store_true", help="the policy's mean action")
    parser.add_argument(
        "--success", type=float, help="success is a return at least this (default: the env's "
        "reward_threshold)"
    )  # fmt: skip
    parser.add_argument(
        "--video", action="store_true",
        help="record the first --video_episodes episodes at each perturbation's strongest level",
    )  # fmt: skip
    parser.add_argument("--video_episodes", type=int, default=2)
    parser.add_argument("--out", help="where the table and plot go (default: <run>/robustness)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    run = find_run(args.data_dir, args.exp_name, args.seed)
    import torch

    torch.set_num_threads(1)
    ac, ckpt, model = load_policy(run, args.best)
    env_id = ckpt["env_id"]
    try:
        chosen = lookup(env_id, args.perturb) if args.perturb else list(for_env(env_id).values())
    except UnknownPerturbationError as exc:
        sys.exit(f"error: {exc}")
    if args.video:
        require_moviepy()
    threshold = success_threshold(env_id, args.success)
    out = args.out or os.path.join(run, "robustness")
    os.makedirs(out, exist_ok=True)

    mode = "deterministic" if args.deterministic else "sampled"
    print(f"Evaluating {run} on {env_id}: {describe_policy(ckpt)}")
    print(
        f"{args.episodes} episodes per strength (--test_seed {args.test_seed}), {mode} actions; "
        + (
            f"success: return ≥ {threshold:g}"
            if threshold is not None
            else f"{env_id} has no reward_threshold: pass --success R for a success rate"
        )
    )
    results = {}
    for p in chosen:
        levels = sorted(set(args.levels)) if args.levels else list(p.levels)
        strongest = max(levels, key=lambda s: abs(s - p.nominal))
        rows = []
        for j, strength in enumerate(levels):
            video_dir = (
                os.path.join(out, "videos", f"{p.name}_{strength:g}")
                if args.video and strength == strongest
                else None
            )
            returns = evaluate_level(ac, ckpt, p, strength, j, args, video_dir)
            rows.append({"strength": strength, **summarise(returns, threshold)})
        results[p.name] = {"help": p.help, "nominal": p.nominal, "levels": rows}
        print_table(p.name, p.help, rows)

    report = dict(
        env_id=env_id, model=model, success_threshold=threshold, episodes=args.episodes,
        test_seed=args.test_seed, deterministic=args.deterministic, perturbations=results,
    )  # fmt: skip
    with open(os.path.join(out, "robustness.json"), "w") as f:
        json.dump(report, f, indent=1)
    png = os.path.join(out, "robustness.png")
    plot(results, threshold, png, f"{env_id}: {os.path.basename(run)}")
    print(f"\nWrote {os.path.join(out, 'robustness.json')} and {png}")
    if args.video:
        print(f"Videos in {os.path.join(out, 'videos')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
