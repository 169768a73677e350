"""Which Gymnasium spaces the actor-critics take, and what each gives the networks.

Kept apart from the torch networks (``actor_critic.py``) so that code that
never builds one, such as the grader's own process, can read a policy's
shape without importing torch.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

SUPPORTED = (
    "Supported: observation spaces Box with one dimension, Discrete, or an image, a uint8 "
    "Box(H, W, C); action spaces Discrete or Box with one dimension."
)

# The policy heads for Box actions (spinup_lite.actor_critic: GaussianActor, BetaActor).
DISTRIBUTIONS = ("gaussian", "beta")
# The smallest image the Nature CNN's three convolutions (8×8 stride 4, 4×4 stride 2, 3×3
# stride 1) leave at least one pixel of.
MIN_IMAGE_SIDE = 36
# More channels than this in the last axis, and fewer in the first: a channels-first stack.
MAX_CHANNELS = 16


class UnsupportedSpaceError(ValueError):
    """Raised for an observation or action space that the MLP builders can't handle."""


def image_shape(space: spaces.Space) -> tuple[int, int, int] | None:
    """``(H, W, C)`` for an image observation space (a Box of three dimensions), None for
    any other; an image the CNN can't take is an :class:`UnsupportedSpaceError` that says
    why: the wrong dtype, a channels-first layout, too small a frame."""
    if not isinstance(space, spaces.Box) or len(space.shape) not in (2, 3, 4):
        return None
    if len(space.shape) != 3 and space.dtype != np.uint8:
        return None  # a table of numbers, not frames
    shape = tuple(int(n) for n in space.shape)
    fix = (
        "spinup_lite.pixels' stack ends in one image, channels last: grayscale frames "
        "(GrayscaleObservation(keep_dim=False)), stacked (FrameStackObservation), the stack "
        "moved last (its channels_last step)"
    )
    if len(shape) == 2:
        raise UnsupportedSpaceError(
            f"Observation space {space} is one channel without its channel axis: the CNN "
            f"takes an image (H, W, C). Stack such frames: {fix}. {SUPPORTED}"
        )
    if len(shape) == 4:
        raise UnsupportedSpaceError(
            f"Observation space {space} is a stack of images {shape[1:]}: the CNN takes one "
            f"image (H, W, C), its channels last. {fix}. {SUPPORTED}"
        )
    if space.dtype != np.uint8:
        raise UnsupportedSpaceError(
            f"Observation space {space} looks like an image but is {space.dtype}: the CNN "
            f"takes uint8 pixels, 0-255, and scales them to [0, 1] itself. {SUPPORTED}"
        )
    if shape[0] <= MAX_CHANNELS < shape[2]:
        raise UnsupportedSpaceError(
            f"Observation space {space} looks channels-first (C, H, W) = {shape}: the CNN "
            f"takes (H, W, C), Gymnasium's layout for images. {fix}. {SUPPORTED}"
        )
    if min(shape[:2]) < MIN_IMAGE_SIDE:
        raise UnsupportedSpaceError(
            f"Observation space {space}: a {shape[0]} × {shape[1]} image is smaller than the "
            f"CNN's smallest, {MIN_IMAGE_SIDE} × {MIN_IMAGE_SIDE}. {SUPPORTED}"
        )
    return shape  # type: ignore[return-value]


def observation_input(space: spaces.Space) -> tuple[int, int | None]:
    """Network input size for ``space`` and, for Discrete spaces, the one-hot size (an
    image's goes through :func:`image_shape` and a CNN instead)."""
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
        raise UnsupportedSpaceError(
            f"Observation space {space} has shape {space.shape}: neither a vector nor an "
            f"image; a wrapper such as gymnasium.wrappers.FlattenObservation makes it a "
            f"vector. {SUPPORTED}"
        )
    raise UnsupportedSpaceError(f"Observation space {space} is not supported. {SUPPORTED}")


def check_supported(observation_space, action_space, dist: str = "gaussian") -> None:
    """An :class:`UnsupportedSpaceError` for spaces the actor-critic can't be built on."""
    if image_shape(observation_space) is None:
        observation_input(observation_space)
    head, _ = action_output(action_space)
    if dist == "beta" and head != "box":
        raise UnsupportedSpaceError(
            f"dist 'beta' is a head for Box actions; action space {action_space} is not one"
        )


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
