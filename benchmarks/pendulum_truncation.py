"""Why does CleanRL's default continuous PPO not solve Pendulum-v1? ppo_mb, three ways.

    python benchmarks/pendulum_truncation.py

Seeds 0-2, 200k steps each: CleanRL's defaults (with the time limit bootstrapped from
V, as this core does), the same with gamma 0.9, and the same with the time limit
treated as termination (what CleanRL's ``next_done = terminations | truncations``
does). Prints, per run: final AverageEpRet, the mean of the last 5 epochs, the first
epoch at or above -200 (None: never) and the wall time.
"""

import argparse
import json
import multiprocessing as mp

import gymnasium as gym
import numpy as np


class TimeoutAsTerminal(gym.Wrapper):
    def step(self, action):
        obs, rew, terminated, truncated, info = self.env.step(action)
        return obs, rew, terminated or truncated, False, info


def timeout_terminal(**kwargs):
    return TimeoutAsTerminal(gym.make("Pendulum-v1", **kwargs))


def job(args):
    name, env_id, settings, seed = args
    if "PendulumTT" in env_id and env_id not in gym.registry:
        gym.register(env_id, entry_point=timeout_terminal)
    from spinup_lite.algos import get_lab, train
    from spinup_lite.impl import load_impl

    lab, impl = get_lab("ppo_mb"), load_impl("ppo_mb", "solutions")
    rows = train(lab, impl, env_id, seed=seed, quiet=True, epochs=98, **settings)
    rets = [r["AverageEpRet"] for r in rows]
    solved = next((i for i, r in enumerate(rets) if r >= -200), None)
    return name, seed, rets[-1], float(np.mean(rets[-5:])), solved, rows[-1]["Time"]


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    variants = {
        "cleanrl_defaults": ("Pendulum-v1", {}),
        "gamma_0.9": ("Pendulum-v1", {"gamma": 0.9}),
        "timeout_as_terminal": ("PendulumTT-v0", {}),
    }
    jobs = [(n, e, s, seed) for n, (e, s) in variants.items() for seed in range(3)]
    with mp.get_context("spawn").Pool(2) as pool:
        for out in pool.imap_unordered(job, jobs):
            print(json.dumps(out), flush=True)
