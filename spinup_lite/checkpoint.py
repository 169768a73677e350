"""Saving and loading trained actor-critics.

A checkpoint (``model.pt``) is a plain dict of tensors, numbers and strings:

    {"state_dict": ac.state_dict(),
     "ac_kwargs": {"hidden_sizes": [32, 32], "activation": "tanh"},
     "observation_space": {"type": "Box", "shape": [4], ...},
     "action_space": {"type": "Discrete", "n": 2},
     "env_id": "CartPole-v1", "epoch": 49,
     "AverageEpRet": 470.2,          # what progress.txt measured for these weights
     "settings": {"norm_obs": False, "gamma": 0.99, ...},   # what changes its meaning
     "wrappers": [],                 # the env's preprocessing (spinup_lite/pixels.py)
     "obs_norm": None}               # or --norm_obs's {"mean", "var", "count"}

so it loads with ``torch.load(path)`` and its default ``weights_only=True``:
no pickled classes, nothing that breaks when the code changes. Rebuild the
network with :func:`load_actor_critic`.
"""

from __future__ import annotations

import os

import numpy as np
import torch
from gymnasium import spaces

from .actor_critic import ACTIVATIONS, MLPActorCritic


def space_to_dict(space: spaces.Space) -> dict:
    """A space as plain data. A Box's bounds are one number where every entry shares it
    (an image's 0 and 255: not 28 224 of each), and its dtype is kept (uint8 for images)."""
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.Box):

        def bound(values):
            same = values.size > 1 and bool(np.all(values == values.flat[0]))
            return float(values.flat[0]) if same else values.astype(float).tolist()

        return {
            "type": "Box",
            "shape": list(space.shape),
            "low": bound(space.low),
            "high": bound(space.high),
            "dtype": str(space.dtype),
        }
    raise ValueError(f"can't save space {space}")


def space_from_dict(d: dict) -> spaces.Space:
    if d["type"] == "Discrete":
        return spaces.Discrete(d["n"], start=d.get("start", 0))
    dtype = np.dtype(d.get("dtype", "float32"))
    shape = tuple(d["shape"])
    low = np.broadcast_to(np.array(d["low"], dtype), shape)
    high = np.broadcast_to(np.array(d["high"], dtype), shape)
    return spaces.Box(low, high, shape=shape, dtype=dtype)


def save_checkpoint(
    path: str, ac: MLPActorCritic, ac_kwargs: dict, env, state_dict=None, **extra
) -> None:
    """Write ``ac`` (or ``state_dict``, weights of it) to ``path`` atomically: a Ctrl-C
    mid-write leaves the previous file intact."""
    ckpt = {
        "state_dict": ac.state_dict() if state_dict is None else state_dict,
        "ac_kwargs": dict(ac_kwargs),
        "observation_space": space_to_dict(env.observation_space),
        "action_space": space_to_dict(env.action_space),
        **extra,
    }
    tmp = path + ".tmp"
    torch.save(ckpt, tmp)
    os.replace(tmp, path)


def load_actor_critic(path: str) -> tuple[MLPActorCritic, dict]:
    """Rebuild the actor-critic saved at ``path``; returns ``(ac, checkpoint_dict)``."""
    ckpt = torch.load(path, weights_only=True)
    kwargs = dict(ckpt["ac_kwargs"])
    kwargs["activation"] = ACTIVATIONS[kwargs.get("activation", "tanh")]
    ac = MLPActorCritic(
        space_from_dict(ckpt["observation_space"]), space_from_dict(ckpt["action_space"]), **kwargs
    )
    ac.load_state_dict(ckpt["state_dict"])
    ac.eval()
    return ac, ckpt


def policy_env(ckpt: dict, render_mode: str | None = None, wrap=None, **make_kwargs):
    """The env a checkpoint's policy plays, as in training: ``ckpt['env_id']`` (with
    ``make_kwargs``) in training's preprocessing stack (``ckpt['wrappers']``), cut at
    training's ``max_ep_len`` where the env's own limit is longer,
    and, for a ``--norm_obs`` policy, its saved observation statistics applied, frozen.
    ``wrap(env)``, if given, goes between the env and the normalisation: a perturbation of
    what the env shows (noise on its observations) or does."""
    from .envs import cut_at, make_env
    from .normalize import frozen_observations

    env = make_env(
        ckpt["env_id"],
        render_mode=render_mode,
        quiet=True,
        wrappers=ckpt.get("wrappers"),
        **make_kwargs,
    )
    env = cut_at(env, ckpt.get("settings", {}).get("max_ep_len"))
    if wrap is not None:
        env = wrap(env)
    return frozen_observations(env, ckpt.get("obs_norm"))
