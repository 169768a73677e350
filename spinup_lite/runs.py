"""The run folders that train.py writes, read back: finding a run, describing its policy,
playing it.

Used by ``test.py`` and the robustness evaluation (``python -m spinup_lite.evaluate``).
"""

from __future__ import annotations

import os
import sys


def find_run(data_dir: str, exp_name: str, seed: int | None) -> str:
    """The run folder of ``exp_name`` (the given seed, or the lowest one), or exit with the list."""
    exp_dir = os.path.join(data_dir, exp_name)
    runs = (
        sorted(
            d for d in os.listdir(exp_dir) if os.path.isfile(os.path.join(exp_dir, d, "model.pt"))
        )
        if os.path.isdir(exp_dir)
        else []
    )
    if seed is not None:
        wanted = f"{exp_name}_s{seed}"
        runs = [r for r in runs if r == wanted]
    if not runs:
        sys.exit(
            f"error: no trained model for experiment {exp_name!r}"
            + (f" with seed {seed}" if seed is not None else "")
            + f" in {data_dir}/.\n"
            + (tables_only(exp_dir) or list_experiments(data_dir))
        )
    if len(runs) > 1:
        print(f"{exp_name} has {len(runs)} runs; testing {runs[0]} (choose with --seed).")
    return os.path.join(exp_dir, runs[0])


def tables_only(exp_dir: str) -> str:
    """What to say of runs that kept their table but not their weights ("" if none): a
    committed run (results/) ships progress.txt and config.json, not model.pt."""
    if not os.path.isdir(exp_dir):
        return ""
    kept = sorted(
        d for d in os.listdir(exp_dir) if os.path.isfile(os.path.join(exp_dir, d, "progress.txt"))
    )
    if not kept:
        return ""
    return (
        f"{', '.join(kept)} kept its progress.txt and config.json but not its weights "
        "(model.pt): plot its curve with python -m spinup_lite.plot, or train it again with "
        "the settings in its config.json to watch it."
    )


def list_experiments(data_dir: str) -> str:
    found = []
    if os.path.isdir(data_dir):
        for exp in sorted(os.listdir(data_dir)):
            exp_dir = os.path.join(data_dir, exp)
            if not os.path.isdir(exp_dir):
                continue
            seeds = [
                d.rsplit("_s", 1)[-1]
                for d in sorted(os.listdir(exp_dir))
                if os.path.isfile(os.path.join(exp_dir, d, "model.pt"))
            ]
            if seeds:
                found.append(f"  {exp}  (seeds {', '.join(seeds)})")
    if not found:
        return "There are no trained experiments yet: run train.py first."
    return "Experiments with a trained model:\n" + "\n".join(found)


def describe_policy(ckpt: dict) -> str:
    """Which policy model.pt holds, in the terms of the epoch table."""
    epoch = ckpt.get("epoch", "?")
    measured = ckpt.get("AverageEpRet")
    if measured is None:
        return f"the policy after epoch {epoch}"
    return (
        f"the policy that collected epoch {epoch}, whose AverageEpRet in progress.txt was "
        f"{measured:.2f}"
    )


def load_policy(run: str, best: bool = False):
    """``(ac, ckpt, path)`` of a run's model.pt, or of model_best.pt with ``best``; a run
    without that file exits with a clear error."""
    from .checkpoint import load_actor_critic

    path = os.path.join(run, "model_best.pt" if best else "model.pt")
    if not os.path.isfile(path):
        sys.exit(
            f"error: {run} has no {os.path.basename(path)}"
            + (
                ": no epoch of it finished an episode, so none had a best AverageEpRet "
                "(or it was trained before there was one); play model.pt instead"
                if best
                else ""
            )
        )
    ac, ckpt = load_actor_critic(path)
    return ac, ckpt, path


def require_moviepy() -> None:
    """``--video`` records through Gymnasium's RecordVideo, which needs moviepy."""
    try:
        import moviepy  # noqa: F401
    except ImportError:
        sys.exit("error: --video needs moviepy: pip install moviepy")


def play_episode(ac, env, obs, deterministic: bool) -> tuple[float, int]:
    """Play one episode of ``ac`` from ``obs``, the observation ``env`` was just reset to:
    its return and length."""
    ep_ret, ep_len, done = 0.0, 0, False
    while not done:
        obs, r, terminated, truncated, _ = env.step(ac.act(obs, deterministic))
        ep_ret += float(r)
        ep_len += 1
        done = terminated or truncated
    return ep_ret, ep_len
