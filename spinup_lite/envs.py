"""Making environments from Gymnasium ids, including the lab sheet's old ones."""

from __future__ import annotations

import difflib
import sys

import gymnasium as gym
from gymnasium import spaces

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


def make_env(env_id: str, render_mode: str | None = None, quiet: bool = False, **kwargs):
    """``gym.make`` for any Gymnasium id, old ids included.

    Continuous actions are clipped to the action space's bounds by
    ``gymnasium.wrappers.ClipAction``: a Gaussian policy can sample any real
    number, and the agent learns from the action it sampled, not the clipped one.
    """
    env = gym.make(resolve_env_id(env_id, quiet), render_mode=render_mode, **kwargs)
    if isinstance(env.action_space, spaces.Box):
        env = gym.wrappers.ClipAction(env)
    return env
