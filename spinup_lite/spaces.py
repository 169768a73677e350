"""Which Gymnasium spaces the actor-critics take, and what each gives the networks.

Kept apart from the torch networks (``actor_critic.py``) so that code that
never builds one, such as the grader's own process, can read a policy's
shape without importing torch.
"""

from __future__ import annotations

from gymnasium import spaces

SUPPORTED = (
    "Supported: observation spaces Box with one dimension, or Discrete; "
    "action spaces Discrete or Box with one dimension."
)


class UnsupportedSpaceError(ValueError):
    """Raised for an observation or action space that the MLP builders can't handle."""


def observation_input(space: spaces.Space) -> tuple[int, int | None]:
    """Network input size for ``space`` and, for Discrete spaces, the one-hot size."""
    if isinstance(space, spaces.Discrete):
        if space.start != 0:
            raise UnsupportedSpaceError(
                f"Observation space {space} starts at {space.start}; only Discrete spaces "
                "that start at 0 are supported. " + SUPPORTED
            )
        return int(space.n), int(space.n)
    if isinstance(space, spaces.Box) and len(space.shape) == 1:
        return int(space.shape[0]), None
    if isinstance(space, spaces.Box):
        hint = (
            " It looks like an image: an MLP needs a flat vector, so this needs a CNN "
            "or a wrapper such as gymnasium.wrappers.FlattenObservation."
        )
        raise UnsupportedSpaceError(
            f"Observation space {space} has shape {space.shape}.{hint} {SUPPORTED}"
        )
    raise UnsupportedSpaceError(f"Observation space {space} is not supported. {SUPPORTED}")


def action_output(space: spaces.Space) -> tuple[str, int]:
    """The actor's head for action space ``space``: ``("discrete", n)`` (one logit per
    action) or ``("box", act_dim)`` (a diagonal Gaussian)."""
    if isinstance(space, spaces.Discrete):
        if space.start != 0:
            raise UnsupportedSpaceError(
                f"Action space {space} starts at {space.start}; "
                "only Discrete spaces that start at 0 are supported. " + SUPPORTED
            )
        return "discrete", int(space.n)
    if isinstance(space, spaces.Box) and len(space.shape) == 1:
        return "box", int(space.shape[0])
    raise UnsupportedSpaceError(f"Action space {space} is not supported. {SUPPORTED}")
