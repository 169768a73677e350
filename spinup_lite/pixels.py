"""Preprocessing for environments observed through pixels: a stack of Gymnasium wrappers.

A stack is a list of steps, ``[name, {arguments}]``, each one wrapper of
:data:`STEPS`, applied in order. It is plain data so that config.json and
model.pt record it, and ``test.py``, ``--video`` and the robustness evaluator
rebuild exactly the env the policy was trained on (:func:`apply_stack`).

CarRacing's stack (:data:`PREPROCESSING`) is the assignment's recipe:

1. ``skip_first_frames`` 50: an episode's first 50 frames only zoom in on the car;
2. ``crop`` to rows 0-84 and columns 6-90: 84 × 84, without the indicator bar;
3. ``grayscale``: colour says little here (Gymnasium's ``GrayscaleObservation``);
4. ``action_repeat`` 4: each action is held for 4 frames, rewards summed
   (Gymnasium's ``MaxAndSkipObservation``, which also takes the maximum of the
   last two frames); the network then runs once every 4 frames;
5. ``frame_stack`` 4: the last 4 observations, so that the policy sees motion
   (Gymnasium's ``FrameStackObservation``; an episode's first stack repeats its
   first frame);
6. ``channels_last``: ``[4, 84, 84]`` as ``[84, 84, 4]``, the ``(H, W, C)``
   image that the actor-critic's CNN takes, as it takes CarRacing's raw
   ``[96, 96, 3]`` frames.

One step is not Gymnasium's: no wrapper of Gymnasium skips frames at the start
of an episode, so :class:`SkipFirstFrames` does, in a few lines.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import (
    FrameStackObservation,
    GrayscaleObservation,
    MaxAndSkipObservation,
    TransformObservation,
)


class SkipFirstFrames(gym.Wrapper):
    """Start each episode ``frames`` steps in, after stepping it with the no-op action
    (zeros: no steering, no gas, no brake); their rewards are dropped."""

    def __init__(self, env: gym.Env, frames: int):
        super().__init__(env)
        self.frames = frames
        space = env.action_space
        self.noop = 0 if isinstance(space, spaces.Discrete) else np.zeros(space.shape, space.dtype)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        for _ in range(self.frames):
            obs, _, terminated, truncated, info = self.env.step(self.noop)
            if terminated or truncated:
                raise RuntimeError(
                    f"the episode ended within the {self.frames} frames skipped at its start"
                )
        return obs, info


def crop(env: gym.Env, rows: list[int], cols: list[int]) -> gym.Env:
    """Keep ``obs[rows[0]:rows[1], cols[0]:cols[1]]`` of an image observation."""
    (top, bottom), (left, right) = rows, cols
    space = env.observation_space
    box = spaces.Box(
        space.low[top:bottom, left:right], space.high[top:bottom, left:right], dtype=space.dtype
    )
    return TransformObservation(env, lambda obs: obs[top:bottom, left:right], box)


def channels_last(env: gym.Env) -> gym.Env:
    """A stack of frames ``[C, H, W]`` (FrameStackObservation's) as one image ``[H, W, C]``."""
    space = env.observation_space
    low, high = (np.moveaxis(bound, 0, -1) for bound in (space.low, space.high))
    box = spaces.Box(low, high, dtype=space.dtype)
    return TransformObservation(env, lambda obs: np.ascontiguousarray(np.moveaxis(obs, 0, -1)), box)


# Each step of a stack: its name, and what builds it from the env and the step's arguments.
STEPS = {
    "skip_first_frames": lambda env, frames: SkipFirstFrames(env, frames),
    "crop": crop,
    "grayscale": lambda env: GrayscaleObservation(env, keep_dim=False),
    "action_repeat": lambda env, repeat: MaxAndSkipObservation(env, skip=repeat),
    "frame_stack": lambda env, frames: FrameStackObservation(env, frames),
    "channels_last": channels_last,
}

# The stack that --preprocess applies, by env id (resolved: CarRacing-v2 is CarRacing-v3's).
PREPROCESSING = {
    "CarRacing-v3": [
        ["skip_first_frames", {"frames": 50}],
        ["crop", {"rows": [0, 84], "cols": [6, 90]}],
        ["grayscale", {}],
        ["action_repeat", {"repeat": 4}],
        ["frame_stack", {"frames": 4}],
        ["channels_last", {}],
    ],
}


def preprocessing(env_id: str, preprocess: bool = True) -> list:
    """The stack for ``env_id`` (empty for an env that has none, or with ``preprocess`` off)."""
    if not preprocess:
        return []
    return [[name, dict(kwargs)] for name, kwargs in PREPROCESSING.get(env_id, [])]


def apply_stack(env: gym.Env, stack) -> gym.Env:
    """``env`` wrapped in each step of ``stack`` in turn; an unknown step is an error."""
    for name, kwargs in stack or ():
        if name not in STEPS:
            raise ValueError(
                f"unknown preprocessing step {name!r}; the known ones are {', '.join(STEPS)}"
            )
        env = STEPS[name](env, **kwargs)
    return env


def frames_per_action(stack) -> int:
    """How many of the env's frames each action of a policy behind ``stack`` lasts."""
    repeats = [kwargs["repeat"] for name, kwargs in stack or () if name == "action_repeat"]
    return int(np.prod(repeats))
