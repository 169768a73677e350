"""Making environments from Gymnasium ids, including the lab sheet's old ones."""

from __future__ import annotations

import difflib
import functools
import os
import sys

import gymnasium as gym
import numpy as np

# MuJoCo renders through GLFW by default, which needs a display; with none (a server, CI)
# its EGL backend renders off-screen, so --video works there too. Set before MuJoCo loads.
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")
from gymnasium import spaces
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import batch_space

from .pixels import apply_stack

# Ids from the lab sheet and from Gym-era tutorials, and what Gymnasium calls them now.
ALIASES = {
    "LunarLander-v2": "LunarLander-v3",
    "LunarLanderContinuous-v2": "LunarLanderContinuous-v3",
    "BipedalWalker-v2": "BipedalWalker-v3",
    "BipedalWalkerHardcore-v2": "BipedalWalkerHardcore-v3",
    "Pendulum-v0": "Pendulum-v1",
    "FrozenLake-v0": "FrozenLake-v1",
    "FrozenLake8x8-v0": "FrozenLake8x8-v1",
    "Acrobot-v0": "Acrobot-v1",
    "CarRacing-v0": "CarRacing-v3",
    "CarRacing-v2": "CarRacing-v3",
    "Taxi-v3": "Taxi-v4",
    "CliffWalking-v0": "CliffWalking-v1",
}


class UnknownEnvError(ValueError):
    """The env id is neither registered with Gymnasium nor a known old id."""


def resolve_env_id(env_id: str, quiet: bool = False) -> str:
    """The current Gymnasium id for ``env_id``; prints a one-line notice for an old id."""
    registry = gym.envs.registry
    if env_id in ALIASES and env_id not in registry:
        new_id = ALIASES[env_id]
        if not quiet:
            print(
                f"Note: {env_id} is now called {new_id} in Gymnasium; using {new_id}.",
                file=sys.stderr,
            )
        return new_id
    if env_id in registry:
        return env_id
    known = sorted(set(registry) | set(ALIASES))
    close = difflib.get_close_matches(env_id, known, n=5, cutoff=0.5)
    if not close:  # compare case-insensitively, names only
        lowered = {k.lower(): k for k in known}
        close = [lowered[k] for k in difflib.get_close_matches(env_id.lower(), lowered, n=5)]
    hint = f" Did you mean: {', '.join(close)}?" if close else ""
    raise UnknownEnvError(
        f"Unknown environment id {env_id!r}.{hint} "
        "See https://gymnasium.farama.org for the list of environments."
    )


def make_env(
    env_id: str, render_mode: str | None = None, quiet: bool = False, wrappers=None, **kwargs
):
    """``gym.make`` for any Gymnasium id, old ids included, then the preprocessing
    ``wrappers`` (a stack of :mod:`spinup_lite.pixels`; none by default).

    Continuous actions are clipped to the action space's bounds by
    ``gymnasium.wrappers.ClipAction``: a Gaussian policy can sample any real
    number, and the agent learns from the action it sampled, not the clipped one.
    """
    env = gym.make(resolve_env_id(env_id, quiet), render_mode=render_mode, **kwargs)
    env = apply_stack(env, wrappers)
    if isinstance(env.action_space, spaces.Box):
        env = gym.wrappers.ClipAction(env)
    return env


def bounded_action_space(env_id: str) -> spaces.Space:
    """The env's own action space, bounds and all: ClipAction's is (-inf, inf), as any
    action is valid once clipped, but a Beta policy's samples span the bounds themselves."""
    env = gym.make(resolve_env_id(env_id, quiet=True))
    space = env.action_space
    env.close()
    return space


# How the sub-envs of --num_envs N step: one after another in this process, or each in a
# subprocess of its own (worth it when one env step costs more than the round trip).
VECTOR_MODES = {"sync": SyncVectorEnv, "async": AsyncVectorEnv}


def cut_at(env, max_ep_len: int | None):
    """``env`` with its episodes truncated after ``max_ep_len`` steps (None: as it is)."""
    own_limit = env.spec.max_episode_steps if env.spec is not None else None
    if max_ep_len is None or (own_limit is not None and own_limit <= max_ep_len):
        return env  # the env's own time limit comes first: a second one would never fire
    return gym.wrappers.TimeLimit(env, max_ep_len)


def _sub_env(env_id: str, max_ep_len: int | None, wrappers=None):
    return cut_at(make_env(env_id, quiet=True, wrappers=wrappers), max_ep_len)


def make_vector_env(
    env_id: str,
    num_envs: int = 1,
    vector: str = "sync",
    max_ep_len: int | None = None,
    quiet: bool = False,
    wrappers=None,
) -> gym.vector.VectorEnv:
    """``num_envs`` copies of :func:`make_env`'s env, stepping together (Gymnasium's vector API).

    Each sub-env resets itself in the step that ends its episode
    (``AutoresetMode.SAME_STEP``): that step returns the next episode's first
    observation, and the ended episode's last one in ``infos["final_obs"]``,
    which is the state a truncated path bootstraps from. ``max_ep_len`` is a
    ``TimeLimit`` on each sub-env, so a path cut by it ends as the env's own
    time limit ends one: ``truncated``. ``wrappers`` is :func:`make_env`'s.
    """
    if vector not in VECTOR_MODES:
        raise ValueError(f"--vector must be one of {', '.join(VECTOR_MODES)}, not {vector!r}")
    if num_envs < 1:
        raise ValueError(f"--num_envs must be at least 1, not {num_envs}")
    make_one = functools.partial(_sub_env, resolve_env_id(env_id, quiet), max_ep_len, wrappers)
    if num_envs == 1 and vector == "sync":
        return OneEnv(make_one)
    kwargs = dict(autoreset_mode=AutoresetMode.SAME_STEP)
    if vector == "async":
        # spawn, not fork: a forked copy of a process that holds MPI and torch state is fragile.
        kwargs["context"] = "spawn"
    return VECTOR_MODES[vector]([make_one] * num_envs, **kwargs)


def sub_env_seeds(seed: int, num_envs: int) -> list[int]:
    """A seed for each sub-env: ``seed`` itself for the first (so one env is seeded as a
    plain env always was), and for the others seeds drawn from ``SeedSequence(seed)``,
    unrelated to those of any other run's ``seed``."""
    others = np.random.SeedSequence(seed).generate_state(max(num_envs - 1, 0), dtype=np.uint32)
    return [seed, *map(int, others)]


class OneEnv(VectorEnv):
    """One env behind the vector API: exactly what ``SyncVectorEnv([env_fn])`` returns with
    ``AutoresetMode.SAME_STEP``, at a fraction of its cost per step.

    SyncVectorEnv steps any number of envs of any space generically (iterating the
    actions and concatenating the observations through the spaces, copying them),
    which doubles the time of a rollout with a single fast env such as CartPole's
    (``python benchmarks/vector.py``). One env, the default of every run and of
    the grader, needs none of that. ``tests/test_envs.py`` steps both side by
    side and checks that every observation, reward, flag and info agrees.
    """

    def __init__(self, env_fn):
        self.env = env_fn()
        self.num_envs = 1
        self.single_observation_space = self.env.observation_space
        self.single_action_space = self.env.action_space
        self.observation_space = batch_space(self.single_observation_space, 1)
        self.action_space = batch_space(self.single_action_space, 1)
        self.metadata = {**self.env.metadata, "autoreset_mode": AutoresetMode.SAME_STEP}
        self.render_mode = self.env.render_mode

    def _batch(self, obs):
        return np.asarray([obs], dtype=self.observation_space.dtype)

    def get_attr(self, name: str) -> tuple:
        """As SyncVectorEnv's: the attribute of each sub-env (its random stream, say)."""
        return (getattr(self.env, name),)

    def set_attr(self, name: str, values) -> None:
        """As SyncVectorEnv's: one value for each sub-env, or one for all."""
        setattr(self.env, name, values[0] if isinstance(values, list | tuple) else values)

    def reset(self, *, seed=None, options=None):
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None and not np.any(mask):
            raise ValueError("`options['reset_mask']` must contain at least one True value")
        if isinstance(seed, (list, tuple)):
            (seed,) = seed
        obs, info = self.env.reset(seed=seed, options=options or None)
        return self._batch(obs), self._add_info({}, info, 0)

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions[0])
        infos = {}
        if terminated or truncated:
            infos = self._add_info(infos, {"final_obs": obs, "final_info": info}, 0)
            obs, info = self.env.reset()
        if info:  # most envs' steps have none, and this is the rollout's inner loop
            infos = self._add_info(infos, info, 0)
        return (
            self._batch(obs),
            np.array([reward], dtype=np.float64),
            np.array([terminated], dtype=np.bool_),
            np.array([truncated], dtype=np.bool_),
            infos,
        )

    def render(self):
        return self.env.render()

    def close_extras(self, **kwargs):
        self.env.close()
