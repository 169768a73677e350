"""The on-policy experience buffer, with GAE-λ advantages.

For a path of T steps with rewards r_0..r_{T-1}, values V(s_0)..V(s_{T-1})
and a bootstrap value V(s_T) (``last_val``):

    δ_t     = r_t + γ V(s_{t+1}) − V(s_t)
    Â_t     = Σ_k (γλ)^k δ_{t+k}              (GAE-λ advantage)
    R̂_t     = Σ_k γ^k r_{t+k} + γ^{T−t} V(s_T)  (reward-to-go, the critic's target)

``last_val`` is 0 when the episode terminated (there is no future after a
terminal state) and V(s_T) when the path was cut short, by the env's time
limit (``truncated``), by ``max_ep_len`` or by the end of the epoch: the
episode would have gone on, so the critic estimates the rest.

With N sub-envs (``--num_envs``) the buffer holds ``[T, N]`` steps, T per
sub-env, and each sub-env's paths are finished, and their GAE computed, on
their own.

Four views of the same steps, one per kind of lab (``Lab.batch``):

- :meth:`GAEBuffer.get`: every step, flattened, with GAE advantages and
  rewards-to-go (PPO, VPG, TRPO);
- :meth:`GAEBuffer.get_steps`: ``[T, N]``, with how each path ended, for a lab
  that bootstraps its own returns (A2C's n-step returns);
- :meth:`GAEBuffer.get_episodes`: only the steps of episodes that ended, for
  Monte-Carlo returns with no critic (REINFORCE);
- :meth:`GAEBuffer.get_gae`: every step with its raw GAE advantage and the
  λ-return ``adv + val`` as the critic's target, for PPO as CleanRL and SB3 run
  it (minibatches normalise their own advantages).
"""

from __future__ import annotations

import numpy as np
import torch

from .mpi import mpi_statistics_scalar


def discount_cumsum(x: np.ndarray, discount: float) -> np.ndarray:
    """``y[t] = x[t] + discount * x[t+1] + discount**2 * x[t+2] + ...``"""
    y = np.zeros(len(x), dtype=np.float64)
    running = 0.0
    for t in range(len(x) - 1, -1, -1):
        running = x[t] + discount * running
        y[t] = running
    return y


class GAEBuffer:
    """Stores one epoch of steps for one process: T steps of each of N sub-envs.

    Args:
        obs_shape: shape of one observation (``()`` for a Discrete space).
        act_shape: shape of one action (``()`` for a Discrete space).
        size: steps this process collects per epoch, over all its sub-envs (N · T).
        num_envs: N, the sub-envs that step together.
        obs_dtype: how observations are kept: float32, or uint8 for images (a quarter of
            the bytes; their tensors stay uint8 too, and the network scales them).

    Each array is ``[T, N, ...]``: ``obs[t, i]`` is sub-env i's observation at step t.
    """

    def __init__(
        self, obs_shape, act_shape, size: int, gamma: float, lam: float, num_envs=1,
        obs_dtype=np.float32,
    ):  # fmt: skip
        if size % num_envs:
            raise ValueError(f"{size} steps do not divide evenly among {num_envs} sub-envs")
        steps = size // num_envs
        self.obs = np.zeros((steps, num_envs, *obs_shape), dtype=obs_dtype)
        self.act = np.zeros((steps, num_envs, *act_shape), dtype=np.float32)
        self.rew = np.zeros((steps, num_envs), dtype=np.float32)
        self.val = np.zeros((steps, num_envs), dtype=np.float32)
        self.logp = np.zeros((steps, num_envs), dtype=np.float32)
        self.adv = np.zeros((steps, num_envs), dtype=np.float32)
        self.ret = np.zeros((steps, num_envs), dtype=np.float32)
        # How each path ended (end_path): at its last step, V of the next observation, and
        # whether the episode terminated there; for each step, whether its episode ended.
        self.next_val = np.zeros((steps, num_envs), dtype=np.float32)
        self.terminated = np.zeros((steps, num_envs), dtype=np.float32)
        self.done = np.zeros((steps, num_envs), dtype=np.float32)
        self.episode_ended = np.zeros((steps, num_envs), dtype=np.float32)
        self.gamma, self.lam = gamma, lam
        self.ptr, self.max_size = 0, steps
        self.path_start = np.zeros(num_envs, dtype=np.int64)

    def store(self, obs, act, rew, val, logp) -> None:
        """Append one step of every sub-env: ``obs [N, *obs_shape]``, ``act [N, *act_shape]``,
        ``rew, val, logp [N]`` (with one sub-env, a single step's values also do)."""
        if self.ptr >= self.max_size:
            raise RuntimeError(f"GAEBuffer is full ({self.max_size} steps); call get() first")
        i = self.ptr
        self.obs[i] = obs  # [N, ...], or one step's values, which broadcast to N = 1
        self.act[i] = act
        self.rew[i] = rew
        self.val[i] = val
        self.logp[i] = logp
        self.ptr += 1

    def finish_path(self, last_val: float = 0.0, env: int = 0) -> None:
        """Close sub-env ``env``'s current path: compute its advantages and rewards-to-go.

        ``last_val`` is 0 if the episode terminated, else V(s_T) of the state the path was cut at.
        """
        path = slice(self.path_start[env], self.ptr)
        rews = np.append(self.rew[path, env], last_val)
        vals = np.append(self.val[path, env], last_val)
        deltas = rews[:-1] + self.gamma * vals[1:] - vals[:-1]
        self.adv[path, env] = discount_cumsum(deltas, self.gamma * self.lam)
        self.ret[path, env] = discount_cumsum(rews, self.gamma)[:-1]
        self.path_start[env] = self.ptr

    def end_path(self, env: int, how: str, next_val: float) -> None:
        """Close sub-env ``env``'s path and record how it ended.

        ``how`` is ``"terminated"`` (GAE bootstraps from 0), ``"truncated"`` (the
        episode was cut by its time limit or by max_ep_len) or ``"cut"`` (the
        rollout's end cut it mid-episode); the last two bootstrap from
        ``next_val``, V of the observation after the path's last step. For a
        terminated path ``next_val`` is still V of the terminal observation: a lab
        that bootstraps by hand (A2C) must mask it out itself.
        """
        last = self.ptr - 1
        self.next_val[last, env] = next_val
        self.terminated[last, env] = how == "terminated"
        self.done[last, env] = 1.0
        self.episode_ended[self.path_start[env] : self.ptr, env] = how != "cut"
        self.finish_path(0.0 if how == "terminated" else next_val, env)

    def _take(self) -> None:
        """Check that the buffer is full and every path finished, then empty it."""
        if self.ptr != self.max_size:
            raise RuntimeError(f"get() needs a full buffer: {self.ptr} of {self.max_size} steps")
        if (self.path_start != self.ptr).any():
            raise RuntimeError("get() called with an unfinished path: call finish_path() first")
        self.ptr = 0
        self.path_start[:] = 0

    def _clear_ends(self) -> None:
        for record in (self.next_val, self.terminated, self.done, self.episode_ended):
            record[:] = 0.0

    def get_steps(self) -> dict[str, torch.Tensor]:
        """Return the rollout's steps as ``[T, N]`` tensors and empty the buffer.

        ``obs [T, N, *obs_shape]``, ``act [T, N, *act_shape]``, and ``[T, N]``:
        ``rew``, ``val`` (V(s_t)), ``logp``, ``next_val`` (V(s_{t+1}), of the real
        next state: the final observation where an episode ended), ``terminated``
        (1 where the episode terminated at step t) and ``done`` (1 where a path
        ends at step t: its episode ended, or the rollout's end cut it).
        """
        self._take()
        next_val = self.next_val.copy()
        # Inside a path the next state is the next step's own, and so is its value.
        inside = self.done[:-1] == 0
        next_val[:-1][inside] = self.val[1:][inside]
        data = dict(
            obs=self.obs,
            act=self.act,
            rew=self.rew,
            val=self.val,
            logp=self.logp,
            next_val=next_val,
            terminated=self.terminated,
            done=self.done,
        )
        out = as_tensors(data)
        self._clear_ends()
        return out

    def get_episodes(self) -> dict[str, torch.Tensor]:
        """Return the steps of the episodes that ended, flattened sub-env by sub-env (each
        episode's steps in order), and empty the buffer. Paths that the epoch's end cut
        mid-episode are dropped: without a critic, nothing can stand for their rest.

        ``obs [B, *obs_shape]``, ``act [B, *act_shape]``, and ``[B]``: ``rew``,
        ``logp`` and ``episode_end`` (1 at the last step of each episode).
        """
        self._take()
        keep = by_env(self.episode_ended) > 0
        data = dict(obs=self.obs, act=self.act, rew=self.rew, logp=self.logp, episode_end=self.done)
        out = as_tensors({k: by_env(v)[keep] for k, v in data.items()})
        self._clear_ends()
        return out

    def get_gae(self) -> dict[str, torch.Tensor]:
        """Return every step, flattened as :meth:`get` does, and empty the buffer: the GAE
        advantages as they are (not normalised), the λ-return target ``ret = adv + val``
        (the critic's target in CleanRL and SB3, where :meth:`get`'s is the reward-to-go),
        and ``val``, V(s_t) when the step was taken (for a clipped value loss).

        ``obs [B, *obs_shape]``, ``act [B, *act_shape]``, ``adv, ret, val, logp [B]``.
        """
        self._take()
        self._clear_ends()
        data = dict(
            obs=self.obs, act=self.act, adv=self.adv, ret=self.adv + self.val, val=self.val,
            logp=self.logp,
        )  # fmt: skip
        return as_tensors({k: by_env(v) for k, v in data.items()})

    def get(self) -> dict[str, torch.Tensor]:
        """Return the epoch's data and empty the buffer.

        Advantages are normalised to mean 0 and std 1 over all MPI processes.
        Shapes, with B = N · T steps, sub-env 0's T steps first, then sub-env 1's, and
        so on (each path's steps stay together): ``obs [B, *obs_shape]``,
        ``act [B, *act_shape]``, ``ret, adv, logp [B]``.
        """
        self._take()
        self._clear_ends()
        adv_mean, adv_std = mpi_statistics_scalar(self.adv)
        adv = (self.adv - adv_mean) / (adv_std + 1e-8)
        data = dict(obs=self.obs, act=self.act, ret=self.ret, adv=adv, logp=self.logp)
        return as_tensors({k: by_env(v) for k, v in data.items()})


def as_tensors(data: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    """Copies as float32 tensors, except uint8 image observations, which stay uint8."""
    return {
        k: torch.tensor(v) if v.dtype == np.uint8 else torch.tensor(v, dtype=torch.float32)
        for k, v in data.items()
    }


def by_env(x: np.ndarray) -> np.ndarray:
    """``[T, N, ...]`` as ``[N · T, ...]``, sub-env by sub-env."""
    return x.swapaxes(0, 1).reshape(-1, *x.shape[2:])
