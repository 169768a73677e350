"""The perturbations of the robustness evaluation (``python -m spinup_lite.evaluate``).

Each perturbation has a strength; strength ``nominal`` is the env as it was
trained. Three kinds:

- **observation noise**: Gaussian noise of std ``strength`` added to every
  observation the policy sees, in the env's own units (before ``--norm_obs``'s
  normalisation: it is the sensor that is noisy);
- **action noise**: Gaussian noise of std ``strength`` × half the action range
  added to each continuous action, or, for discrete actions, a uniformly random
  action with probability ``strength``;
- **physics**: one of the env's own parameters, set through its constructor or
  its attributes: gravity, wind and turbulence for LunarLander; g, m and l for
  Pendulum; gravity, the pole's mass and length and the push's force for
  CartPole; every body's mass (and inertia) and every contact's friction, as factors, for a
  MuJoCo model.

``for_env(env_id)`` lists the ones an env supports; an unknown one is an
:class:`UnknownPerturbationError` that lists them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class UnknownPerturbationError(ValueError):
    """A perturbation that the env does not support."""


@dataclass(frozen=True)
class Perturbation:
    """One axis of the evaluation.

    ``make_kwargs(strength)``: the ``gym.make`` keyword arguments it needs (physics set
    at construction); ``wrap(env, strength, rng)``: the env with it applied (noise, or
    physics set on the built env). ``levels``: the default strengths, ``nominal`` among them.
    """

    name: str
    help: str
    levels: tuple[float, ...]
    nominal: float
    wrap: Callable = lambda env, strength, rng: env
    make_kwargs: Callable[[float], dict] = lambda strength: {}


class ObservationNoise(gym.ObservationWrapper):
    def __init__(self, env, std: float, rng: np.random.Generator):
        super().__init__(env)
        self.std, self.rng = std, rng

    def observation(self, obs):
        if self.std == 0:
            return obs
        noise = self.rng.normal(0.0, self.std, size=np.shape(obs))
        return (obs + noise).astype(np.asarray(obs).dtype)


class ActionNoise(gym.ActionWrapper):
    def __init__(self, env, strength: float, rng: np.random.Generator):
        super().__init__(env)
        self.strength, self.rng = strength, rng

    def action(self, act):
        # The env's own space: ClipAction, inside this wrapper, widens its to (-inf, inf).
        space = self.unwrapped.action_space
        if self.strength == 0:
            return act
        if isinstance(space, spaces.Discrete):
            if self.rng.random() < self.strength:
                return int(space.start + self.rng.integers(space.n))
            return act
        half_range = (space.high - space.low) / 2
        return act + self.rng.normal(0.0, 1.0, size=np.shape(act)) * self.strength * half_range


def _attribute(name: str, derived: Callable | None = None):
    """A ``wrap`` that sets ``env.unwrapped.<name>`` to the strength, then ``derived(env)``
    for what the env computed from it in its constructor."""

    def wrap(env, strength, rng):
        setattr(env.unwrapped, name, strength)
        if derived is not None:
            derived(env.unwrapped)
        return env

    return wrap


def _cartpole_derived(cart) -> None:
    # CartPole derives these once, in its constructor.
    cart.total_mass = cart.masspole + cart.masscart
    cart.polemass_length = cart.masspole * cart.length


def _cartpole(name: str):
    return _attribute(name, _cartpole_derived)


def _mujoco_scale(*fields: str):
    """Scale arrays of the compiled MuJoCo model (``body_mass``, ``geom_friction``) by the
    strength, from the values the model was built with."""

    def wrap(env, strength, rng):
        for field in fields:
            array = getattr(env.unwrapped.model, field)
            array[:] = array * strength
        return env

    return wrap


NOISE = {
    "obs_noise": Perturbation(
        "obs_noise",
        "Gaussian noise of this std on every observation (the env's units)",
        (0.0, 0.01, 0.03, 0.1, 0.3),
        0.0,
        wrap=lambda env, s, rng: ObservationNoise(env, s, rng),
    ),
    "action_noise": Perturbation(
        "action_noise",
        "Gaussian noise of this std × half the action range on each action (discrete: "
        "a random action with this probability)",
        (0.0, 0.1, 0.2, 0.4, 0.8),
        0.0,
        wrap=lambda env, s, rng: ActionNoise(env, s, rng),
    ),
}

PHYSICS = {
    "CartPole": {
        "gravity": Perturbation(
            "gravity", "g (9.8)", (4.9, 9.8, 14.7, 19.6), 9.8, wrap=_cartpole("gravity")
        ),
        "masspole": Perturbation(
            "masspole",
            "the pole's mass (0.1)",
            (0.05, 0.1, 0.2, 0.4),
            0.1,
            wrap=_cartpole("masspole"),
        ),  # fmt: skip
        "length": Perturbation(
            "length",
            "half the pole's length (0.5)",
            (0.25, 0.5, 1.0, 1.5),
            0.5,
            wrap=_cartpole("length"),
        ),  # fmt: skip
        "force_mag": Perturbation(
            "force_mag",
            "the push's force (10)",
            (5.0, 7.5, 10.0, 15.0),
            10.0,
            wrap=_cartpole("force_mag"),
        ),  # fmt: skip
    },
    "LunarLander": {
        "gravity": Perturbation(
            "gravity",
            "gravity (-10; between -12 and 0)",
            (-11.9, -10.0, -8.0, -5.0, -2.0),
            -10.0,
            make_kwargs=lambda s: {"gravity": s},
        ),  # fmt: skip
        "wind": Perturbation(
            "wind",
            "wind power (0: no wind; the env's default when on is 15)",
            (0.0, 5.0, 10.0, 15.0, 20.0),
            0.0,
            make_kwargs=lambda s: {"enable_wind": s > 0, "wind_power": s, "turbulence_power": 0.0},
        ),  # fmt: skip
        "turbulence": Perturbation(
            "turbulence",
            "turbulence power, with wind on at power 0 (default when on: 1.5)",
            (0.0, 0.5, 1.0, 1.5, 2.0),
            0.0,
            make_kwargs=lambda s: {"enable_wind": s > 0, "wind_power": 0.0, "turbulence_power": s},
        ),  # fmt: skip
    },
    "Pendulum": {
        "g": Perturbation(
            "g", "gravity (10)", (5.0, 10.0, 12.5, 15.0), 10.0, make_kwargs=lambda s: {"g": s}
        ),
        "m": Perturbation(
            "m",
            "the pendulum's mass (1)",
            (0.5, 1.0, 1.25, 1.5),
            1.0,
            wrap=_attribute("m"),
        ),  # fmt: skip
        "l": Perturbation(
            "l",
            "the pendulum's length (1)",
            (0.5, 1.0, 1.25, 1.5),
            1.0,
            wrap=_attribute("l"),
        ),  # fmt: skip
    },
    "mujoco": {
        "mass": Perturbation(
            "mass",
            "every body's mass, as a factor (1); its inertia with it, as a denser body has",
            (0.5, 0.75, 1.0, 1.25, 1.5),
            1.0,
            wrap=_mujoco_scale("body_mass", "body_inertia"),
        ),  # fmt: skip
        "friction": Perturbation(
            "friction",
            "every contact's friction, as a factor (1)",
            (0.25, 0.5, 1.0, 1.5, 2.0),
            1.0,
            wrap=_mujoco_scale("geom_friction"),
        ),  # fmt: skip
    },
}


def family(env_id: str) -> str | None:
    """Which entry of :data:`PHYSICS` an env id belongs to (None: only the noises)."""
    base = env_id.split("/")[-1].split("-v")[0]
    if base.startswith("LunarLander"):
        return "LunarLander"
    if base in PHYSICS:
        return base
    spec = gym.spec(env_id)
    if "mujoco" in str(spec.entry_point):
        return "mujoco"
    return None


def for_env(env_id: str) -> dict[str, Perturbation]:
    """Every perturbation ``env_id`` supports, by name."""
    return {**NOISE, **PHYSICS.get(family(env_id), {})}


def lookup(env_id: str, names: list[str]) -> list[Perturbation]:
    """The named perturbations, or an error that lists the ones ``env_id`` supports."""
    known = for_env(env_id)
    unknown = [n for n in names if n not in known]
    if unknown:
        listing = "\n".join(f"  {p.name:13s} {p.help}" for p in known.values())
        raise UnknownPerturbationError(
            f"{env_id} has no perturbation {', '.join(unknown)}. It supports:\n{listing}"
        )
    return [known[n] for n in names]
