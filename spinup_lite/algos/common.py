"""What every lab shares: setting up a run, collecting an epoch of experience, logging it."""

from __future__ import annotations

import os
import random
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import torch
from gymnasium import spaces

from ..actor_critic import ACTIVATIONS, MLPActorCritic
from ..buffer import GAEBuffer
from ..checkpoint import save_checkpoint
from ..envs import bounded_action_space, make_vector_env, sub_env_seeds
from ..logger import EpochLogger
from ..mpi import mpi_sum, num_procs, proc_id, sync_params
from ..normalize import ObsNormalizer, RewardScaler, check_normalizable
from ..numpy_policy import NumpyActorCritic, has_numpy_version
from ..spaces import UnsupportedSpaceError, image_shape
from .lab import Lab


def seed_everything(seed: int) -> None:
    """Seed Python, numpy and torch (the env is seeded through ``reset`` and its action space)."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


@dataclass
class Run:
    """Everything one training run holds, set up identically for every algorithm.

    ``env`` is a Gymnasium vector env of ``num_envs`` sub-envs (one by default).
    """

    env: object
    action_space: spaces.Space  # the actor's: the env's, or its bounds for a Beta head
    ac: MLPActorCritic
    buf: GAEBuffer
    logger: EpochLogger
    ac_kwargs: dict
    env_id: str
    steps_per_epoch: int
    rollouts_per_epoch: int
    output_dir: str | None
    rng: np.random.Generator
    obs_norm: ObsNormalizer | None = None  # --norm_obs
    reward_scale: RewardScaler | None = None  # --norm_reward
    settings: dict = field(default_factory=dict)  # the flags that model.pt records
    wrappers: list = field(default_factory=list)  # the env's preprocessing stack, also recorded
    episodes: Episodes | None = None  # from start_episodes
    best_ret: float = -np.inf  # the highest AverageEpRet so far: model_best.pt's
    start_time: float = field(default_factory=time.time)
    history: list = field(default_factory=list)
    resumable: bool = True  # False once its state failed to save (spinup_lite.algos.resume)


class _DeferredCtrlC:
    """Under MPI, Ctrl-C takes effect at the end of the epoch, in every process at once.

    A process interrupted inside a collective call would leave the others
    waiting in it forever; so each process only notes the signal, and at the end
    of each epoch they agree to stop together (a second Ctrl-C aborts at once).
    """

    requested = False

    @classmethod
    def install(cls):
        signal.signal(signal.SIGINT, lambda *_: setattr(cls, "requested", True))

    @classmethod
    def stop_now(cls) -> bool:
        return num_procs() > 1 and mpi_sum(float(cls.requested)) > 0


def epoch_layout(
    steps_per_epoch: int, procs: int, num_envs: int, n_steps: int | None = None
) -> tuple[int, int]:
    """``(steps of each env per epoch, steps of each env per rollout)``, or a ValueError
    that names the flags when the epoch does not split evenly: among ``procs`` processes
    × ``num_envs`` envs, then into rollouts of ``n_steps`` (A2C's; None: one rollout)."""
    if procs < 1 or num_envs < 1:
        raise ValueError("--num_envs and --cpu must be at least 1")
    copies = procs * num_envs
    if steps_per_epoch % copies:
        raise ValueError(
            f"--steps_per_epoch {steps_per_epoch} does not divide evenly among "
            f"--cpu {procs} × --num_envs {num_envs} = {copies} env copies"
        )
    per_env = steps_per_epoch // copies
    if n_steps is not None and (n_steps < 1 or per_env % n_steps):
        raise ValueError(
            f"each env's {per_env} steps per epoch do not divide into rollouts of "
            f"--n_steps {n_steps}"
        )
    return per_env, n_steps or per_env


def start_run(
    config: dict, rollout_steps: int | None = None, lab: Lab | None = None, resume: bool = False
) -> Run:
    """Seed, build the env, the actor-critic, the buffer and the logger from an algorithm's args.

    ``config["wrappers"]`` is the env's preprocessing stack (:mod:`spinup_lite.pixels`).
    ``lab`` (None: a lab with an optimiser per network) says whether it can train on the
    env's spaces, checked before anything is written, and whether an image's CNN learns
    from the critic's loss too (:meth:`Lab.one_loss`).

    The buffer holds one rollout: ``rollout_steps`` steps of each sub-env (A2C's
    n_steps), or by default the whole epoch's share of this process.

    Each MPI process gets its own seed (``seed + 10000 * rank``) so that the
    processes explore differently, and the networks start from process 0's weights.
    Each of its sub-envs is seeded from that (:func:`~spinup_lite.envs.sub_env_seeds`).
    """
    # One thread per process: the same numbers on every run, and --cpu N gives each
    # process a core of its own instead of N processes fighting over every core.
    torch.set_num_threads(1)
    if num_procs() > 1:
        _DeferredCtrlC.install()
    num_envs = config["num_envs"]
    per_env, rollout_steps = epoch_layout(
        config["steps_per_epoch"], num_procs(), num_envs, rollout_steps
    )
    seed = config["seed"] + 10000 * proc_id()
    seed_everything(seed)
    env = make_vector_env(
        config["env_id"],
        num_envs,
        config["vector"],
        config["max_ep_len"],
        quiet=proc_id() != 0,
        wrappers=config.get("wrappers"),
    )
    env.reset(seed=sub_env_seeds(seed, num_envs))  # later resets continue these RNG streams
    env.action_space.seed(seed)
    obs_space, act_space = env.single_observation_space, env.single_action_space
    if config.get("dist") == "beta" and isinstance(act_space, spaces.Box):
        act_space = bounded_action_space(config["env_id"])
    if lab is not None:
        try:
            lab.check_spaces(obs_space, act_space, config.get("dist", "gaussian"))
        except UnsupportedSpaceError:
            env.close()
            raise
    images = image_shape(obs_space) is not None
    if config.get("norm_obs") and images:
        # The CNN scales pixels to [0, 1] itself; a running mean and std of each pixel would
        # turn the frames into noise around 0, which a uint8 buffer can't even hold.
        if proc_id() == 0 and not config["quiet"]:
            print("Note: --norm_obs does not apply to images; off for this run.", file=sys.stderr)
        config = {**config, "norm_obs": False}
    if config.get("norm_obs"):
        check_normalizable(obs_space)

    ac_kwargs = {"hidden_sizes": list(config["hidden_sizes"]), "activation": config["activation"]}
    ac_kwargs.update({k: config[k] for k in ("init", "log_std", "dist") if k in config})
    if images:
        ac_kwargs["critic_trains_torso"] = lab is not None and lab.one_loss()
    ac = MLPActorCritic(
        obs_space, act_space, **{**ac_kwargs, "activation": ACTIVATIONS[config["activation"]]}
    )
    sync_params(ac)

    act_shape = () if act_space.shape is None else act_space.shape
    obs_shape = () if obs_space.shape is None else obs_space.shape
    buf = GAEBuffer(
        obs_shape, act_shape, rollout_steps * num_envs, config["gamma"], config["lam"], num_envs,
        obs_dtype=obs_space.dtype if images else np.float32,
    )  # fmt: skip

    logger = EpochLogger(
        config["output_dir"],
        quiet=config["quiet"],
        progress=config.get("progress", "table"),
        tensorboard=config.get("tensorboard", False),
        epochs=config.get("epochs"),
        resume=resume,
    )
    paths = {k: here_relative(config[k]) for k in ("impl", "output_dir") if config.get(k)}
    logger.save_config({**config, **paths, "num_procs": num_procs()})
    return Run(
        env,
        act_space,
        ac,
        buf,
        logger,
        ac_kwargs,
        config["env_id"],
        config["steps_per_epoch"],
        per_env // rollout_steps,
        config["output_dir"],
        rng=np.random.default_rng(seed),
        obs_norm=ObsNormalizer(obs_shape) if config.get("norm_obs") else None,
        reward_scale=RewardScaler(num_envs, config["gamma"]) if config.get("norm_reward") else None,
        settings={k: config[k] for k in RECORDED_SETTINGS if k in config},
        wrappers=list(config.get("wrappers") or []),
    )


def here_relative(path) -> str:
    """``path`` relative to the working folder where it is inside it (as config.json records
    it: a run committed to results/ names no machine's folders), else as it is."""
    path = os.path.abspath(path)
    here = os.getcwd()
    return os.path.relpath(path, here) if path.startswith(here + os.sep) else path


# The settings that change what a saved policy means, recorded in model.pt beside config.json.
RECORDED_SETTINGS = ("norm_obs", "norm_reward", "anneal_lr", "ent_coef", "gamma", "max_ep_len")


@dataclass
class Episodes:
    """The episode each sub-env is in: its current observation ``[N, *obs_shape]``, and the
    return and length ``[N]`` so far."""

    obs: np.ndarray
    ret: np.ndarray
    len: np.ndarray


def start_episodes(run: Run) -> None:
    """Start an epoch's episodes.

    With one env per process every epoch starts afresh, as Spinning Up's loop
    does (and every reference run in results/ was made so). With N envs, each
    collects only steps_per_epoch / N steps of an epoch, and starting afresh
    would cut every episode longer than that: their episodes run on from one
    epoch into the next, and only the first epoch resets them.
    """
    # Declare the episode columns up front: an epoch in which no episode
    # finished then logs NaN for them instead of failing.
    run.logger.store(EpRet=[], EpLen=[])
    if run.episodes is not None and run.env.num_envs > 1:
        return
    obs, _ = run.env.reset()
    n = run.env.num_envs
    run.episodes = Episodes(obs, np.zeros(n), np.zeros(n, dtype=np.int64))


def collect_experience(run: Run) -> None:
    """Run the current policy for ``run.buf.max_size`` steps of each sub-env, filling ``run.buf``.

    Each path ends in one of four ways, and the value it bootstraps from says why:
    ``terminated`` (0: nothing comes after a terminal state), ``truncated`` by the
    env's time limit or by ``max_ep_len`` (V of the episode's last observation,
    ``infos["final_obs"]``: the sub-env has already reset), or the end of the
    rollout (V of the current observation: the episode would have gone on, and
    goes on in the next rollout of the epoch, if there is one). Only the first
    three count as finished episodes in EpRet and EpLen.

    The policy acts through a numpy copy of its weights, taken once per rollout,
    on the N sub-envs' observations at once: same distribution, a fraction of
    torch's per-call cost on small batches.

    With ``--norm_obs`` the policy, the buffer and the bootstrap values all see
    normalised observations (each step's are counted into the statistics first);
    with ``--norm_reward`` the buffer gets scaled rewards. EpRet is always the
    env's own return.
    """
    env, buf, logger, ep = run.env, run.buf, run.logger, run.episodes
    ac = acting_copy(run.ac, run.rng)
    seen = run.obs_norm or (lambda obs, update=True: obs)  # what the policy sees
    n = env.num_envs
    for t in range(buf.max_size):
        if t % 64 == 0:  # where the rollout is, for the heartbeat: no cost a step
            logger.collecting(t * n, buf.max_size * n)
        obs = seen(ep.obs)
        a, v, logp = ac.step_batch(obs)
        obs_next, r, terminated, truncated, infos = env.step(a)
        ep.ret += r
        ep.len += 1
        done = terminated | truncated
        buf.store(obs, a, r if run.reward_scale is None else run.reward_scale(r, done), v, logp)
        ep.obs = obs_next

        if not done.any():
            continue
        ended = np.flatnonzero(done)
        final_obs = seen(np.stack(infos["final_obs"][ended]), update=False)
        # The bootstrap values come from step_batch, whose sampled actions are dropped:
        # the policy's random stream stays what it was with one env and no batching.
        # A terminal state's value (which only A2C's data shows, masked) draws nothing.
        cut = ~terminated[ended]
        next_vals = np.zeros(len(ended))
        if cut.any():
            next_vals[cut] = ac.step_batch(final_obs[cut])[1]
        if not cut.all():
            next_vals[~cut] = ac.value_batch(final_obs[~cut])
        for i, next_val in zip(ended, next_vals):
            buf.end_path(i, "terminated" if terminated[i] else "truncated", next_val)
            logger.store(EpRet=float(ep.ret[i]), EpLen=int(ep.len[i]))
            ep.ret[i], ep.len[i] = 0.0, 0
    # The end of the rollout cuts the paths still running.
    running = np.flatnonzero(ep.len > 0)
    if len(running):
        for i, next_val in zip(running, ac.step_batch(seen(ep.obs[running], update=False))[1]):
            buf.end_path(i, "cut", next_val)
    logger.store(VVals=buf.val)


def acting_copy(ac, rng: np.random.Generator):
    """What acts during a rollout: a numpy copy of the networks (:class:`NumpyActorCritic`),
    or, where numpy has no version of them (a CNN, a Beta head), the torch networks
    themselves, sampling from torch's seeded generator (:class:`TorchActing`)."""
    if has_numpy_version(ac):
        return NumpyActorCritic(ac, rng)
    return TorchActing(ac)


class TorchActing:
    """``step_batch`` and ``value_batch`` of :class:`NumpyActorCritic`, on the torch networks.

    For a CNN the convolutions dominate each step, and torch runs them far faster
    than numpy could; its per-call overhead, which the numpy copy exists to avoid
    on small MLPs, is small beside them.
    """

    def __init__(self, ac):
        self.ac = ac

    def step_batch(self, obs):
        a, v, logp = self.ac.step(obs)
        return a, v.astype(np.float64), logp.astype(np.float64)

    def value_batch(self, obs):
        with torch.inference_mode():
            return self.ac.v(torch.as_tensor(obs, dtype=torch.float32)).numpy().astype(np.float64)


def stop_episodes(run: Run) -> None:
    """End an epoch's episodes: with one env, reset it if the epoch's end cut its episode
    (the next epoch starts afresh); with several, they run on."""
    running = run.episodes.len > 0
    if run.env.num_envs == 1 and running.any():
        run.env.reset(options={"reset_mask": running})


def end_epoch(
    run: Run, epoch: int, extra_columns: tuple[str, ...] = (), measured=None, critic: bool = True
) -> dict:
    """Save model.pt, then log the epoch's row (Spinning Up's columns plus ``extra_columns``).

    model.pt holds ``measured``, the weights of the policy that collected this
    epoch, as Spinning Up saves it before its update: so the row's AverageEpRet
    and ``python test.py`` measure the same policy. It is saved before the row
    is written, so a Ctrl-C between the two never leaves progress.txt with an
    epoch that model.pt lacks. model_best.pt is the same for the epoch with the
    highest AverageEpRet so far. Both hold the observation statistics of
    ``--norm_obs``, pooled over the processes (as ``--norm_reward``'s are). A lab without a critic
    (``critic=False``: REINFORCE) has no V columns.
    """
    for statistics in (run.obs_norm, run.reward_scale):
        if statistics is not None:
            statistics.sync()
    lg = run.logger
    lg.log_tabular("Epoch", epoch)
    lg.log_tabular("EpRet", with_min_and_max=True)
    lg.log_tabular("EpLen", average_only=True)
    if critic:
        lg.log_tabular("VVals", with_min_and_max=True)
    lg.log_tabular("TotalEnvInteracts", (epoch + 1) * run.steps_per_epoch)
    for key in ("LossPi", "LossV", "DeltaLossPi", "DeltaLossV", "Entropy", "KL", *extra_columns):
        if critic or key not in ("LossV", "DeltaLossV"):
            lg.log_tabular(key, average_only=True)
    lg.log_tabular("Time", time.time() - run.start_time)
    if proc_id() == 0 and run.output_dir is not None:
        save_policies(run, epoch, measured, lg.row["AverageEpRet"])
    row = lg.dump_tabular()
    run.history.append(row)
    if _DeferredCtrlC.stop_now():
        raise KeyboardInterrupt
    return row


def save_policies(run: Run, epoch: int, measured, ep_ret: float) -> None:
    """model.pt, and model_best.pt when ``ep_ret`` beats every earlier epoch's."""
    path = os.path.join(run.output_dir, "model.pt")
    save_checkpoint(
        path,
        run.ac,
        run.ac_kwargs,
        SimpleNamespace(
            observation_space=run.env.single_observation_space,
            action_space=run.action_space,
        ),
        state_dict=measured,
        env_id=run.env_id,
        epoch=epoch,
        AverageEpRet=ep_ret,
        settings=run.settings,
        wrappers=run.wrappers,
        obs_norm=None if run.obs_norm is None else run.obs_norm.state_dict(),
    )
    if ep_ret > run.best_ret:  # NaN (no episode ended) never is
        run.best_ret = ep_ret
        shutil.copyfile(path, os.path.join(run.output_dir, "model_best.pt.tmp"))
        os.replace(
            os.path.join(run.output_dir, "model_best.pt.tmp"),
            os.path.join(run.output_dir, "model_best.pt"),
        )


def close_run(run: Run) -> None:
    run.logger.close()
    run.env.close()
