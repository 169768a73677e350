"""What a lab is: one declaration that the training loop, train.py, the lab generator and
the grader all read.

A lab is the part of an algorithm that the student writes (``labs/<name>.py``,
generated from ``solutions/<name>.py``) plus a :class:`Lab` declaration in
``spinup_lite/algos/<name>.py`` saying

- which functions the student completes;
- its settings: a dataclass extending the loop's (:class:`LoopSettings`), a typed
  field each with its default and help, which train.py's flags, the docs' flag table
  and the grader all read;
- which optimisers it needs, and over which network;
- how the loop calls the student's ``update_rule`` once per epoch (``update``),
  and what it carries from one epoch to the next (``initial_state``);
- the columns it logs beyond the ones every lab logs;
- which view of the rollout its ``update_rule`` gets (``batch``), whether it
  has a critic, and how many envs it steps by default;
- its settings for the grader's learning-curve checks, per env.

Its numbers checks live in the grader, in ``grader/labs/<name>.py``, and its
mutants and correct alternatives in ``grader/selftest/<name>.py``. The one
registration is the ``LABS`` tuple in ``spinup_lite/algos/__init__.py``.
"""

from __future__ import annotations

import numbers
import typing
from collections.abc import Callable, Mapping
from dataclasses import Field, asdict, dataclass, field, fields
from types import SimpleNamespace
from typing import TYPE_CHECKING

from ..spaces import DISTRIBUTIONS, UnsupportedSpaceError, check_supported, image_shape

if TYPE_CHECKING:
    import torch

# torch is imported where a network is trained, not here: reading the registry (as the
# grader's own process does, to size its checks) needs no torch.


def setting(default, help: str, **meta):
    """A field of a settings dataclass: its default, a line of help for ``train.py --help``,
    and what else it accepts: ``choices=(...)``, where the values are few, or a range,
    ``low=`` and ``high=`` (inclusive) or ``above=`` (exclusive), where others make no sense
    (0 epochs, γ = 1.5, a learning rate of 0). A value out of range is a settings error
    before anything runs, never a student function's failure halfway through training."""
    return field(default=default, metadata={"help": help, **meta})


@dataclass(frozen=True)
class LoopSettings:
    """The settings of the loop itself, which every lab has: Spinning Up's defaults, with
    the lab sheet's lam, and the actor-critic's shape.

    A lab's settings are a subclass: its own fields after these, and any of these given
    its own default (``PPOMBSettings.lam = 0.95``). Making one checks every value against
    its field's type (:meth:`__post_init__`), so that a setting typed wrongly (``"False"``
    for a yes/no, ``2.5`` epochs) is an error, not a silent change of meaning.
    """

    epochs: int = setting(
        50,
        "number of epochs; each collects steps_per_epoch steps, then updates (A2C: every n_steps)",
        low=1,
    )
    steps_per_epoch: int = setting(
        4000, "environment steps per epoch, summed over all processes", low=1
    )
    gamma: float = setting(0.99, "discount factor γ", low=0, high=1)
    lam: float = setting(
        0.97, "GAE-λ: 0 gives one-step TD advantages, 1 gives Monte Carlo ones", low=0, high=1
    )
    vf_lr: float = setting(1e-3, "learning rate of the value function's Adam optimiser", above=0)
    train_v_iters: int = setting(80, "value-function gradient steps per epoch", low=1)
    max_ep_len: int = setting(
        1000,
        "episodes are cut (and bootstrapped from V) after this many steps, or at the env's own "
        "time limit if that comes first (BipedalWalker-v3's is 1600: give 1600 for whole ones)",
        low=1,
    )
    # Opt-in practice of PPO on continuous control (spinup_lite/normalize.py); all off by
    # default, so that every lab's numbers stay Spinning Up's.
    norm_obs: bool = setting(
        False, "normalise observations by their running mean and std (saved in model.pt)"
    )
    norm_reward: bool = setting(False, "scale rewards by the running std of the discounted return")
    anneal_lr: bool = setting(
        False, "decay every learning rate linearly to 0 over the run's updates"
    )
    # The actor-critic's (spinup_lite.actor_critic.MLPActorCritic's keywords)
    hidden_sizes: tuple[int, ...] = setting(
        (32, 32), "hidden layer widths of actor and critic: --hid 64 64 or --hid [64,64]"
    )
    init: str = setting(
        "default",
        "the networks' initial weights: PyTorch's own (Spinning Up's), or orthogonal ones "
        "(OpenAI Baselines')",
        choices=("default", "orthogonal"),
    )
    log_std: float = setting(-0.5, "where a Gaussian policy's log standard deviation starts")
    dist: str = setting(
        "gaussian",
        "the policy's head for Box actions: a diagonal Gaussian (its samples clipped to the "
        "bounds by the env) or a Beta distribution scaled to the bounds",
        choices=DISTRIBUTIONS,
    )

    def __post_init__(self):
        hints = typing.get_type_hints(type(self))
        for f in fields(self):
            value = _checked(type(self), f.name, hints[f.name], getattr(self, f.name))
            object.__setattr__(self, f.name, value)


def described(settings: type[LoopSettings], name: str) -> Mapping:
    """Setting ``name``'s help (and choices): its field's own, or, where a subclass only
    gave it another default (``lam: float = 0.95``), the base class's."""
    for cls in settings.__mro__:
        own = cls.__dict__.get("__dataclass_fields__", {}).get(name)
        if own is not None and own.metadata:
            return own.metadata
    return {}


def _checked(settings, name: str, kind, value):
    """``value`` as setting ``name``'s type ``kind``, or an error that names the setting: a
    TypeError for the wrong type, a ValueError for a number out of its range."""

    def wrong(expected):
        return TypeError(f"setting {name} must be {expected}, not {value!r}")

    if kind is bool:
        if not isinstance(value, bool):
            raise wrong("True or False")
        return value
    if kind in (int, float):
        if kind is int and (isinstance(value, bool) or not isinstance(value, numbers.Integral)):
            raise wrong("a whole number")
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise wrong("a number")
        meta = described(settings, name)
        low, high, above = meta.get("low"), meta.get("high"), meta.get("above")
        if above is not None and not value > above:
            raise ValueError(f"setting {name} must be above {above}, not {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            within = f"between {low} and {high}" if high is not None else f"at least {low}"
            raise ValueError(f"setting {name} must be {within}, not {value!r}")
        return kind(value)
    if kind is str:
        choices = described(settings, name).get("choices")
        if not isinstance(value, str) or (choices and value not in choices):
            raise wrong(" or ".join(map(repr, choices)) if choices else "a string")
        return value
    # tuple[int, ...]: layer widths
    if (
        not isinstance(value, list | tuple)
        or not value
        or not all(
            isinstance(n, numbers.Integral) and not isinstance(n, bool) and n >= 1 for n in value
        )
    ):
        raise wrong("a list of positive whole numbers")
    return tuple(int(n) for n in value)


@dataclass(frozen=True)
class PolicyLrSettings(LoopSettings):
    """The loop's, and the learning rate of the policy's own Adam optimiser (PPO, VPG, ...)."""

    pi_lr: float = setting(3e-4, "learning rate of the policy's Adam optimiser", above=0)


def _adam(params, lr):
    from torch.optim import Adam

    return Adam(params, lr=lr, fused=True)


def _rmsprop(params, lr):
    from torch.optim import RMSprop

    # Stable-Baselines3's A2C settings (alpha 0.99, eps 1e-5), as in the A2C paper's code.
    return RMSprop(params, lr=lr, alpha=0.99, eps=1e-5)


def _adam_eps(params, lr):
    from torch.optim import Adam

    # eps 1e-5, as OpenAI Baselines' ppo2, CleanRL and Stable-Baselines3 use it for PPO.
    return Adam(params, lr=lr, eps=1e-5, fused=True)


KFAC_MOMENTUM = 0.9


def _kfac_sgd(params, lr):
    from torch.optim import SGD

    # ACKTR's (OpenAI Baselines' and ikostrikov's): momentum 0.9 and the learning rate
    # times 1 - 0.9, so that a step repeated many times comes to lr times the gradient.
    return SGD(params, lr=lr * (1 - KFAC_MOMENTUM), momentum=KFAC_MOMENTUM)


# The actor-critic's optimisers: the same in training and in grading.
OPTIMIZERS = {
    "adam": _adam,
    "rmsprop": _rmsprop,
    "adam_eps": _adam_eps,
    "kfac_sgd": _kfac_sgd,
}


@dataclass(frozen=True)
class Lab:
    """One lab, declared once.

    ``update(impl, data, ctx)`` calls the student's ``update_rule`` with the
    arguments its signature names, taken from ``ctx`` (an :class:`UpdateContext`).
    ``initial_state(settings)`` gives what the lab carries from epoch to epoch
    (``ctx.state``: adaptive KL's β, say); most labs carry nothing.
    """

    name: str
    title: str
    update: Callable
    # its settings: LoopSettings, or a subclass with the lab's own fields and defaults
    settings: type[LoopSettings] = LoopSettings
    functions: tuple[str, ...] = ("loss_pi_fn", "loss_v_fn", "update_rule")
    # optimiser argument name -> (network of ac, learning-rate setting, kind of OPTIMIZERS);
    # the network "ac" is the whole actor-critic, both networks under one optimiser
    optimizers: dict[str, tuple[str, str, str]] = field(
        default_factory=lambda: {
            "pi_optimizer": ("pi", "pi_lr", "adam"),
            "vf_optimizer": ("v", "vf_lr", "adam"),
        }
    )
    columns: tuple[str, ...] = ()
    # What update_rule gets (spinup_lite/buffer.py): "flat", every step of the rollout with
    # GAE advantages and rewards-to-go; "steps", [T, N] steps with how each path ended;
    # "episodes", the steps of the episodes that ended; "gae", every step with its raw GAE
    # advantage, the λ-return target and V at collection time.
    batch: str = "flat"
    critic: bool = True  # False: no V columns in the table
    images: bool = True  # False: the lab can't train a CNN (image observations are refused)
    num_envs: int = 1  # --num_envs when it is not given
    initial_state: Callable[[dict], dict] = lambda settings: {}
    # env id -> the settings the grader's curve check uses on it, beyond grader.curves.ENVS's;
    # its keys are the envs that grade the lab
    curves: dict[str, dict] = field(default_factory=dict)
    # results/README.md compares this lab's reference with that lab's, under this note
    compare_with: str | None = None
    results_note: str = ""

    def one_loss(self) -> bool:
        """Whether one optimiser steps the whole actor-critic on one summed loss: then the
        critic's part of it trains an image's shared CNN too."""
        return any(net == "ac" for net, _, _ in self.optimizers.values())

    def check_spaces(self, observation_space, action_space, dist: str) -> None:
        """An :class:`~spinup_lite.spaces.UnsupportedSpaceError` where this lab can't train
        on these spaces: an actor-critic that can't be built, or images for a lab without
        ``images``."""
        check_supported(observation_space, action_space, dist)
        if not self.images and image_shape(observation_space) is not None:
            from . import LABS  # the registry imports this module

            raise UnsupportedSpaceError(
                f"the {self.name} lab does not train on images (the observations are "
                f"{observation_space}); the labs that do: "
                + ", ".join(name for name, lab in LABS.items() if lab.images)
            )

    def batch_of(self, buf) -> Callable[[], dict]:
        """The buffer's method that gives this lab's view of a rollout."""
        return {
            "flat": buf.get,
            "steps": buf.get_steps,
            "episodes": buf.get_episodes,
            "gae": buf.get_gae,
        }[self.batch]

    def setting_fields(self) -> dict[str, Field]:
        """Every setting of this lab as its dataclass field (type, default, help), the
        loop's first."""
        return {f.name: f for f in fields(self.settings)}

    def defaults(self) -> dict:
        """Every setting's default for this lab."""
        return asdict(self.settings())

    def resolve(self, overrides: dict) -> dict:
        """The defaults with ``overrides`` applied, each checked against its field's type;
        an unknown name is an error naming the known."""
        known = self.setting_fields()
        unknown = sorted(set(overrides) - set(known))
        if unknown:
            raise TypeError(
                f"the {self.name} lab has no setting {', '.join(unknown)}; "
                f"its settings are {', '.join(known)}"
            )
        return asdict(self.settings(**overrides))


class UnknownLabError(ValueError):
    """A lab name that is not registered."""


class LabContractError(TypeError):
    """The student's code broke the lab's contract with the loop (say, returned the wrong thing)."""


def make_optimizers(lab: Lab, ac, settings: dict) -> dict:
    """``{argument name: optimiser}`` for ``lab``, e.g. ``pi_optimizer`` over ``ac.pi``."""
    return {
        name: OPTIMIZERS[kind]((ac if net == "ac" else getattr(ac, net)).parameters(), settings[lr])
        for name, (net, lr, kind) in lab.optimizers.items()
    }


def anneal_learning_rates(lab: Lab, ctx, frac: float) -> None:
    """``--anneal_lr``: set each optimiser's learning rate to its first one × ``frac``, the
    fraction of the run's updates still to come (1 for the first, 1/updates for the last:
    CleanRL's schedule)."""
    for arg in lab.optimizers:
        for group in getattr(ctx, arg).param_groups:
            # The first rate is not always the setting's: ACKTR's SGD runs at lr · (1 − momentum).
            group["lr"] = frac * group.setdefault("initial_lr", group["lr"])


def old_policy(ac, data: dict) -> torch.distributions.Distribution:
    """π_k, the policy that collected ``data``, on ``data['obs']``: frozen, outside the graph.

    Its batch shape is ``[N]`` (Categorical) or ``[N, act_dim]`` (Normal).
    """
    import torch

    with torch.no_grad():
        return ac.pi.distribution(data["obs"])


class UpdateContext(SimpleNamespace):
    """Everything ``Lab.update`` may hand to the student's ``update_rule``, by argument name.

    ``ac``, ``logger``, ``pi_old`` (:func:`old_policy`), each optimiser by its
    argument name (``pi_optimizer``, ``vf_optimizer``), each setting by its
    name (``clip_ratio``, ``target_kl``, ...), and ``state``, the dict the lab
    carries from one epoch to the next.
    """

    @classmethod
    def build(cls, lab: Lab, ac, logger, settings: dict, state: dict | None = None):
        # A copy: the lab's state changes every epoch, and a caller's dict (a grading task's
        # starting state, say) must stay what it was.
        state = lab.initial_state(settings) if state is None else dict(state)
        return cls(
            ac=ac,
            logger=logger,
            pi_old=None,
            state=state,
            **make_optimizers(lab, ac, settings),
            **settings,
        )
