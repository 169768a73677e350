"""Observation and reward normalisation, the two opt-in flags ``--norm_obs`` and ``--norm_reward``.

Both keep running statistics in Gymnasium's own ``RunningMeanStd`` and apply
the rule of Gymnasium's ``NormalizeObservation`` and Stable-Baselines3's
``VecNormalize``, with values clipped to ±10 as both CleanRL and SB3 do.
They act inside the rollout rather than as env wrappers, for three reasons:
the bootstrap value of a truncated episode needs its final observation
normalised too (``infos["final_obs"]`` bypasses a wrapper); EpRet must stay the
env's own return while the buffer gets the scaled reward; and the statistics
must go into model.pt, so that ``test.py`` and the evaluators play the policy
on what it was trained on (:func:`frozen_observations` there).

With several MPI processes each keeps its own statistics during an epoch, and
``sync`` (:func:`pool`) pools them at the epoch's end: every process then
normalises and scales the same way, and the saved statistics are all
processes' data.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from gymnasium.wrappers import TransformObservation
from gymnasium.wrappers.utils import RunningMeanStd

from .mpi import mpi_avg, num_procs
from .numpy_policy import CLIP, EPS, normalized


def pool(rms: RunningMeanStd) -> None:
    """Make ``rms`` the statistics of every MPI process's samples together.

    Each process has seen as many samples, so the pooled mean is the average of the
    means, and the pooled variance the average of each one's variance about it. The
    count stays each process's own: next epoch each process adds its own share of
    the samples against it, and pooling those again weighs old and new as one
    process that saw them all would.
    """
    if num_procs() == 1:
        return
    mean = mpi_avg(rms.mean)
    rms.var = mpi_avg(rms.var + (rms.mean - mean) ** 2)
    rms.mean = mean


class ObsNormalizer:
    """``clip((obs − mean) / sqrt(var + 1e-8), ±10)``, with the mean and variance of every
    observation seen in training so far.

    Args:
        shape: the shape of one observation.
    """

    def __init__(self, shape: tuple[int, ...]):
        self.rms = RunningMeanStd(shape=shape)

    def __call__(self, obs: np.ndarray, update: bool = True) -> np.ndarray:
        """``obs`` ``[N, *shape]`` normalised (float32); with ``update``, counted first."""
        obs = np.asarray(obs, dtype=np.float64)
        if update:
            self.rms.update(obs)
        return normalized(obs, self.rms.mean, self.rms.var)

    def sync(self) -> None:
        """Pool the statistics of every MPI process (:func:`pool`)."""
        pool(self.rms)

    def state_dict(self) -> dict:
        """What model.pt keeps: plain tensors, loadable with ``weights_only=True``."""
        return {
            "mean": torch.as_tensor(self.rms.mean),
            "var": torch.as_tensor(self.rms.var),
            "count": float(self.rms.count),
        }


def frozen_observations(env, state: dict | None):
    """``env`` whose observations are normalised by a checkpoint's saved statistics, which
    stay as saved (None: ``env`` itself, for a policy trained without ``--norm_obs``)."""
    if state is None:
        return env
    mean, var = state["mean"].numpy(), state["var"].numpy()
    space = spaces.Box(-CLIP, CLIP, shape=mean.shape, dtype=np.float32)
    return TransformObservation(env, lambda obs: normalized(obs, mean, var), space)


class RewardScaler:
    """Each reward divided by the running std of the discounted return (clipped to ±10),
    as SB3's ``VecNormalize`` does: the scale of the value targets stays near 1 whatever
    the env's reward scale. The mean is not subtracted, since a shift would change which
    episodes' ends are worth reaching.

    Args:
        num_envs: the sub-envs, each with a discounted return of its own.
        gamma: the discount of those returns.
    """

    def __init__(self, num_envs: int, gamma: float):
        self.rms = RunningMeanStd(shape=())
        self.returns = np.zeros(num_envs)
        self.gamma = gamma

    def __call__(self, rew: np.ndarray, done: np.ndarray) -> np.ndarray:
        """``rew`` ``[N]`` scaled; ``done`` ``[N]`` marks the sub-envs whose episode ended."""
        self.returns = self.returns * self.gamma + rew
        self.rms.update(self.returns)
        self.returns[done] = 0.0
        return np.clip(rew / np.sqrt(self.rms.var + EPS), -CLIP, CLIP)

    def sync(self) -> None:
        """Pool the returns' statistics of every MPI process (:func:`pool`)."""
        pool(self.rms)


def check_normalizable(space) -> None:
    """``--norm_obs`` needs observations that are vectors of real numbers."""
    if not isinstance(space, spaces.Box):
        raise ValueError(
            f"--norm_obs needs a Box observation space; this env's is {space}, "
            "which the network already encodes (one-hot)"
        )
