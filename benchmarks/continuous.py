"""Continuous control: this lab's PPO (ppo_mb) against A2C, REINFORCE, lesson-10 PPO, ACKTR
and TRPO.

    python benchmarks/continuous.py                                  # every algo, env, seed
    python benchmarks/continuous.py --algos ppo_mb --envs HalfCheetah-v5 Hopper-v5 Walker2d-v5
    python benchmarks/continuous.py --algos ppo_mb --envs Pendulum-v1 --seeds 5
    python benchmarks/continuous.py --algos acktr trpo --envs HalfCheetah-v5   # beside A2C's runs
    python benchmarks/continuous.py --peers --envs Pendulum-v1 HalfCheetah-v5  # SB3 beside it
    python benchmarks/continuous.py --report                         # only rewrite the report

Every run trains ``solutions/<algo>.py`` with the lab's own defaults (ppo_mb's are
CleanRL's continuous settings) on one env for the env's step budget (``BUDGETS``:
equal for every algo), one process and one torch thread each, ``--procs`` at a
time. Episodes are the env's own: ``max_ep_len`` is its Gymnasium time limit, not
the core's 1000 (which would cut BipedalWalker-v3's 1600-step episodes; it is the
same thing for the other five, whose limits are at most 1000). A run's table goes
to ``results/continuous/runs/<env>/<algo>/seed<k>/``; a run whose table is
complete is not redone, so an interrupted benchmark resumes.

Then ``results/continuous/README.md`` is written from every run there: final
return (the mean AverageEpRet of the last 5 epochs), learning score (the mean
AverageEpRet over all epochs) and wall time, as mean ± std over the seeds; the
first step at which the mean AverageEpRet of the last 5 epochs reached the
issue's target (an epoch of BipedalWalker-v3 holds one or two episodes, too few
to call one epoch a success); one plot per env; and an IQM over envs of the
return normalised so that a random policy is 0 and the target is 1, with a 95%
stratified-bootstrap interval (rliable's,
when the ``bench`` extra is installed: ``pip install -e ".[bench]"``).

``--peers`` also trains Stable-Baselines3's PPO with the RL Zoo's settings for the
env (the ``bench`` extra), and ppo_mb beside it, at ``--peer_steps`` each (a
reduced budget), same seeds, same machine, and reports the ratio of wall times
and of returns at equal steps. CleanRL's published 1M-step MuJoCo figures are
quoted as a reference row.

Targets (issue 12): HalfCheetah-v5, Hopper-v5 and Walker2d-v5 at 1M steps, the mean
over 3 seeds at or above CleanRL's, each run ≤ 6 min here; Pendulum-v1 ≥ −200
within 200k steps on 4 of 5 seeds; BipedalWalker-v3 ≥ 250 within 3M steps on 2 of 3.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spinup_lite.plot import read_progress  # noqa: E402

OUT = ROOT / "results" / "continuous"
ALGOS = ("ppo_mb", "a2c", "reinforce", "ppo", "acktr", "trpo")
# Steps per run, the same for every algo; and the return each env's target asks for.
BUDGETS = {
    "Pendulum-v1": 200_000,
    "LunarLanderContinuous-v3": 1_000_000,
    "BipedalWalker-v3": 3_000_000,
    "HalfCheetah-v5": 1_000_000,
    "Hopper-v5": 1_000_000,
    "Walker2d-v5": 1_000_000,
}
TARGETS = {
    "Pendulum-v1": -200.0,  # the "solved"
    "LunarLanderContinuous-v3": 200.0,  # Gymnasium's reward_threshold
    "BipedalWalker-v3": 250.0,  # the issue's
    "HalfCheetah-v5": 1442.0,  # CleanRL's 1M-step figures (below)
    "Hopper-v5": 2383.0,
    "Walker2d-v5": 2288.0,
}
# CleanRL's published ppo_continuous_action.py results on MuJoCo v4, 1M steps: mean ± std
# over seeds, and wall minutes (https://docs.cleanrl.dev/rl-algorithms/ppo/).
CLEANRL = {
    "HalfCheetah-v5": (1442.0, 46.0, 25.4),
    "Hopper-v5": (2383.0, 272.0, 25.7),
    "Walker2d-v5": (2288.0, 572.0, 24.3),
}
FINAL_EPOCHS = 5


def run_dir(env_id: str, algo: str, seed: int, folder: str = "runs") -> Path:
    return OUT / folder / env_id / algo / f"seed{seed}"


def epochs_for(algo: str, steps: int) -> int:
    from spinup_lite.algos import get_lab

    return steps // get_lab(algo).resolve({})["steps_per_epoch"]


def episode_limit(env_id: str) -> int:
    """The env's own time limit, which every run keeps (the same for SB3's runs)."""
    import gymnasium as gym

    return gym.spec(env_id).max_episode_steps


def train_one(algo: str, env_id: str, seed: int, steps: int, folder: str) -> dict:
    """One run of ``solutions/<algo>.py`` (in a worker process): its summary."""
    import torch

    from spinup_lite.algos import get_lab, train
    from spinup_lite.impl import load_impl

    torch.set_num_threads(1)
    out = run_dir(env_id, algo, seed, folder)
    shutil.rmtree(out, ignore_errors=True)  # an interrupted run starts again
    train(
        get_lab(algo),
        load_impl(algo, "solutions"),
        env_id,
        seed=seed,
        epochs=epochs_for(algo, steps),
        output_dir=str(out),
        quiet=True,
        max_ep_len=episode_limit(env_id),
    )
    (out / "model.pt").unlink(missing_ok=True)  # the tables are what the report reads
    (out / "model_best.pt").unlink(missing_ok=True)
    (out / "resume.pt").unlink(missing_ok=True)
    return summarise_run(out)


def zoo_settings(env_id: str) -> dict:
    """The RL Zoo's PPO hyperparameters for ``env_id`` (its v4 entry for a MuJoCo v5 env),
    read from the rl_zoo3 package's hyperparams/ppo.yml without importing the zoo."""
    import importlib.util

    import yaml

    spec = importlib.util.find_spec("rl_zoo3")
    if spec is None:
        raise SystemExit('--peers needs the bench extra: pip install -e ".[bench]"')
    table = yaml.safe_load(
        (Path(spec.submodule_search_locations[0]) / "hyperparams" / "ppo.yml").read_text()
    )
    for key in (env_id, env_id.replace("-v5", "-v4"), env_id.replace("-v3", "-v2")):
        if key in table:
            return dict(table[key], zoo_entry=key)
    raise SystemExit(f"the RL Zoo has no PPO settings for {env_id}")


def train_sb3(env_id: str, seed: int, steps: int) -> dict:
    """Stable-Baselines3's PPO with the Zoo's settings for ``env_id``, ``steps`` steps."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize
    from torch import nn

    torch.set_num_threads(1)
    hp = zoo_settings(env_id)
    entry = hp.pop("zoo_entry")
    for key in ("n_timesteps", "env_wrapper", "frame_stack", "callback"):
        hp.pop(key, None)
    normalize = hp.pop("normalize", False)
    n_envs = hp.pop("n_envs", 1)
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = eval(hp["policy_kwargs"], {"nn": nn, "dict": dict})  # noqa: S307
    for key, value in hp.items():  # "lin_3e-4": a rate annealed linearly to 0
        if isinstance(value, str) and value.startswith("lin_"):
            start = float(value[4:])
            hp[key] = lambda progress, start=start: progress * start
    env = make_vec_env(env_id, n_envs=n_envs, seed=seed)
    if normalize:
        env = VecNormalize(env, **(normalize if isinstance(normalize, dict) else {}))
    start = time.time()
    model = PPO(env=env, seed=seed, device="cpu", verbose=0, **hp)
    model.learn(total_timesteps=steps)
    wall = time.time() - start
    returns = [ep["r"] for ep in model.ep_info_buffer]  # the last 100 episodes
    return {"final": float(np.mean(returns[-10:])), "seconds": wall, "zoo_entry": entry}


def summarise_run(folder: Path) -> dict:
    table = read_progress(folder / "progress.txt")
    ret, steps = table["AverageEpRet"], table["TotalEnvInteracts"]
    return {
        "final": float(np.nanmean(ret[-FINAL_EPOCHS:])),
        "score": float(np.nanmean(ret)),
        "seconds": float(table["Time"][-1]),
        "steps": steps.astype(int).tolist(),
        "returns": ret.tolist(),
    }


def complete(env_id: str, algo: str, seed: int, steps: int, folder: str = "runs") -> bool:
    path = run_dir(env_id, algo, seed, folder) / "progress.txt"
    if not path.is_file():
        return False
    try:
        return len(read_progress(path)["Epoch"]) == epochs_for(algo, steps)
    except (KeyError, ValueError, OSError):
        return False


def random_return(env_id: str, episodes: int = 10) -> float:
    """The mean return of uniformly random actions, seeded: the 0 of the normalised score."""
    from spinup_lite.envs import make_env

    env = make_env(env_id, quiet=True)
    env.action_space.seed(0)
    total = []
    for i in range(episodes):
        env.reset(seed=i)
        ret, over = 0.0, False
        while not over:
            _, r, terminated, truncated, _ = env.step(env.action_space.sample())
            ret, over = ret + float(r), terminated or truncated
        total.append(ret)
    env.close()
    return float(np.mean(total))


def iqm_interval(scores: np.ndarray, reps: int = 2000) -> tuple[float, float, float]:
    """The interquartile mean of ``scores`` ``[runs, envs]`` and its 95% stratified-bootstrap
    interval: rliable's, when it is installed, else the same estimate in numpy."""
    try:
        from rliable import library as rly
        from rliable import metrics

        point, ci = rly.get_interval_estimates(
            {"x": scores}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps
        )
        return float(point["x"][0]), float(ci["x"][0][0]), float(ci["x"][1][0])
    except ImportError:
        pass

    def iqm(x):
        x = np.sort(x.reshape(-1))
        cut = len(x) // 4
        return float(np.mean(x[cut : len(x) - cut]))

    rng = np.random.default_rng(0)
    runs = scores.shape[0]
    boot = [
        iqm(np.stack([scores[rng.integers(runs, size=runs), j] for j in range(scores.shape[1])], 1))
        for _ in range(reps)
    ]
    return iqm(scores), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def mean_sd(values) -> str:
    values = [v for v in values if np.isfinite(v)]
    if not values:
        return "-"
    sd = f" ± {np.std(values, ddof=1):.0f}" if len(values) > 1 else ""
    return f"{np.mean(values):.0f}{sd}"


def first_reaching(summary: dict, target: float):
    """The first step count at which the mean AverageEpRet of the last FINAL_EPOCHS epochs
    (the window of the final return) is ≥ target (None: never)."""
    returns = np.asarray(summary["returns"], dtype=float)
    for end in range(FINAL_EPOCHS, len(returns) + 1):
        window = returns[end - FINAL_EPOCHS : end]
        if np.isfinite(window).any() and np.nanmean(window) >= target:
            return summary["steps"][end - 1]
    return None


def finished_runs() -> dict:
    """``{(env_id, algo): {seed: summary}}`` for every complete run under runs/."""
    runs: dict = {}
    for env_id in BUDGETS:
        for algo in ALGOS:
            seeds = sorted(
                int(p.name[4:])
                for p in (OUT / "runs" / env_id / algo).glob("seed*")
                if complete(env_id, algo, int(p.name[4:]), BUDGETS[env_id])
            )
            if seeds:
                runs[(env_id, algo)] = {s: summarise_run(run_dir(env_id, algo, s)) for s in seeds}
    return runs


def results_table(runs: dict) -> str:
    """The report's main table: one row per env and algo, and CleanRL's quoted rows."""
    rows = [
        "| env | algo | steps | seeds | final return | learning score | wall s per run | "
        "target | reached it (seeds) | first step at target, per seed |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (env_id, algo), by_seed in runs.items():
        target = TARGETS[env_id]
        firsts = [first_reaching(s, target) for s in by_seed.values()]
        rows.append(
            f"| {env_id} | {algo} | {BUDGETS[env_id]:,} | {len(by_seed)} | "
            f"{mean_sd([s['final'] for s in by_seed.values()])} | "
            f"{mean_sd([s['score'] for s in by_seed.values()])} | "
            f"{mean_sd([s['seconds'] for s in by_seed.values()])} | {target:g} | "
            f"{sum(f is not None for f in firsts)} of {len(firsts)} | "
            + ", ".join("never" if f is None else f"{f:,}" for f in firsts)
            + " |"
        )
        if algo == "ppo_mb" and env_id in CLEANRL:
            mean, sd, minutes = CLEANRL[env_id]
            rows.append(
                f"| {env_id} | CleanRL (quoted, MuJoCo v4) | 1,000,000 | - | {mean:.0f} ± {sd:.0f} "
                f"| - | {minutes * 60:.0f} | - | - | - |"
            )
    return "\n".join(rows)


def report() -> None:
    """results/continuous/README.md, summary.json and the plots, from every run there."""
    runs = finished_runs()
    peers = json.loads((OUT / "peers.json").read_text()) if (OUT / "peers.json").is_file() else {}
    aggregate = ["| algo | envs | runs per env | IQM of normalised final return [95% CI] |"]
    aggregate.append("|---|---|---|---|")
    randoms = {env_id: random_return(env_id) for env_id in {e for e, _ in runs} | set(peers)}

    def normalised(env_id, value):
        return (value - randoms[env_id]) / (TARGETS[env_id] - randoms[env_id])

    for algo in ALGOS:
        envs = [e for (e, a) in runs if a == algo]
        if not envs:
            continue
        n = min(len(runs[(e, algo)]) for e in envs)
        scores = np.array(
            [[normalised(e, s["final"]) for s in list(runs[(e, algo)].values())[:n]] for e in envs]
        ).T
        point, low, high = iqm_interval(scores)
        aggregate.append(
            f"| {algo} | {', '.join(envs)} | {n} | {point:.2f} [{low:.2f}, {high:.2f}] |"
        )
    peer_rows = [
        "| env | steps | seeds | ppo_mb final | SB3 PPO (Zoo) final | normalised-return ratio | "
        "ppo_mb s | SB3 s | wall-time ratio (SB3 / ppo_mb) | Zoo entry |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id, p in peers.items():
        ours, theirs = p["ppo_mb"], p["sb3"]
        ratio = np.mean([t["seconds"] for t in theirs]) / np.mean([o["seconds"] for o in ours])
        back = normalised(env_id, np.mean([o["final"] for o in ours])) / normalised(
            env_id, np.mean([t["final"] for t in theirs])
        )
        peer_rows.append(
            f"| {env_id} | {p['steps']:,} | {len(ours)} | {mean_sd([o['final'] for o in ours])} | "
            f"{mean_sd([t['final'] for t in theirs])} | {back:.2f} | "
            f"{mean_sd([o['seconds'] for o in ours])} | "
            f"{mean_sd([t['seconds'] for t in theirs])} | "
            f"{ratio:.2f} | {theirs[0]['zoo_entry']} |"
        )
    from spinup_lite.plot import plot_experiments

    for env_id in {e for e, _ in runs}:
        folders = [OUT / "runs" / env_id / a for a in ALGOS if (env_id, a) in runs]
        plot_experiments(folders, output=OUT / f"{env_id}.png", title=f"{env_id}: AverageEpRet")
    summary = {f"{e} {a}": by_seed for (e, a), by_seed in runs.items()}
    (OUT / "summary.json").write_text(json.dumps({"runs": summary, "random": randoms}) + "\n")
    (OUT / "README.md").write_text(
        README.format(
            made=MADE,
            table=results_table(runs),
            aggregate="\n".join(aggregate),
            randoms=", ".join(f"{e} {r:.0f}" for e, r in sorted(randoms.items())),
            peers="\n".join(peer_rows) if peers else "Not run yet (`--peers`).",
        )
    )
    print((OUT / "README.md").read_text())


# How README.md says it was made; the handout's copy (student_copy) names no instructor's tool.
MADE = (
    "Written by `python benchmarks/continuous.py --report` from the runs under `runs/`\n"
    "(each run: `solutions/<algo>.py`,"
)
MADE_FOR_STUDENTS = "From the runs under `runs/`\n(each run: the reference lab `<algo>`,"


def student_copy(readme: str) -> str:
    """The handout's copy of README.md (``readme``): the same figures, no instructor's tool."""
    return readme.replace(MADE, MADE_FOR_STUDENTS, 1)


README = """# Continuous control: ppo_mb, its baselines, and its peers

{made} the lab's defaults, one process, one torch thread,
this machine: 2 cores, two runs at a time). Final return: mean AverageEpRet of the
last {final} epochs; learning score: mean AverageEpRet over every epoch; both as mean
± sd over the seeds. The target is the issue's (CleanRL's published 1M-step figures
for MuJoCo); a run reached it at the first step where the mean AverageEpRet of its
last {final} epochs was at or above it. Episodes end at the env's own time limit
(1600 steps for BipedalWalker-v3).

{table}

## Aggregate

The final return normalised per env so that a random policy scores 0 (its mean return
over 10 seeded episodes: {randoms}) and the target scores 1; the interquartile mean
over every run of every env the algo ran, with a 95% stratified-bootstrap interval.

{aggregate}

## Peer: Stable-Baselines3's PPO with the RL Zoo's settings

At a reduced budget, same seeds, in the same run (`--peers`): SB3's final return is
the mean return of its last 10 episodes; the return ratio is ppo_mb's over SB3's,
each normalised as above (a ratio of raw returns means nothing where they are
negative); the wall-time ratio is SB3's over ppo_mb's. The Zoo's settings are tuned
per env (for HalfCheetah: 256 × 256 ReLU networks, log-std starting at −2, 20
passes); ppo_mb keeps CleanRL's, which are the same for every env.

{peers}

Per-env plots: `<env>.png`.
""".replace("{final}", str(FINAL_EPOCHS))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", choices=ALGOS, default=list(ALGOS))
    parser.add_argument("--envs", nargs="+", choices=list(BUDGETS), default=list(BUDGETS))
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1")
    parser.add_argument("--procs", type=int, default=2, help="runs at a time")
    parser.add_argument("--peers", action="store_true", help="SB3's PPO and ppo_mb, reduced budget")
    parser.add_argument("--peer_steps", type=int, default=100_000)
    parser.add_argument("--report", action="store_true", help="only rewrite the report")
    args = parser.parse_args(argv)
    if not args.report:
        jobs = [
            (train_one, (algo, env_id, seed, BUDGETS[env_id], "runs"))
            for env_id in args.envs
            for algo in args.algos
            for seed in range(args.seeds)
            if not complete(env_id, algo, seed, BUDGETS[env_id])
        ]
        if args.peers:
            zoo = {env_id: zoo_settings(env_id) for env_id in args.envs}  # fail before training
            jobs += [
                (f, (env_id, seed, args.peer_steps) if f is train_sb3 else
                 ("ppo_mb", env_id, seed, args.peer_steps, "peer_runs"))
                for env_id in zoo
                for seed in range(args.seeds)
                for f in (train_one, train_sb3)
            ]  # fmt: skip
        print(f"{len(jobs)} runs to do", flush=True)
        peers: dict = {}
        with ProcessPoolExecutor(args.procs, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(f, *a): (f, a) for f, a in jobs}
            for future in as_completed(futures):
                f, a = futures[future]
                out = future.result()
                print(
                    f"{f.__name__}{a}: final {out['final']:.1f}, {out['seconds']:.0f} s", flush=True
                )
                if f is train_sb3 or a[-1] == "peer_runs":
                    env_id = a[0] if f is train_sb3 else a[1]
                    entry = peers.setdefault(
                        env_id, {"steps": args.peer_steps, "ppo_mb": [], "sb3": []}
                    )
                    entry["sb3" if f is train_sb3 else "ppo_mb"].append(
                        {k: out[k] for k in ("final", "seconds", "zoo_entry") if k in out}
                    )
        if peers:
            path = OUT / "peers.json"
            old = json.loads(path.read_text()) if path.is_file() else {}
            path.write_text(json.dumps({**old, **peers}, indent=1) + "\n")
    report()
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    sys.exit(main())
