"""What a lab is: one declaration that the training loop, train.py, the lab generator and
the grader all read.

A lab is the part of an algorithm that the student writes (``labs/<name>.py``,
generated from ``solutions/<name>.py``) plus a :class:`Lab` declaration in
``spinup_lite/algos/<name>.py`` saying

- which functions the student completes;
- its settings beyond the loop's own (:data:`LOOP_SETTINGS`), with their defaults;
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

from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

# torch is imported where a network is trained, not here: reading the registry (as the
# grader's own process does, to size its checks) needs no torch.


@dataclass(frozen=True)
class Setting:
    """One setting of a lab: its default and a line of help for ``train.py --help``."""

    default: float | int | bool
    help: str


# The settings of the loop itself, which every lab has (Spinning Up's defaults, with the
# lab sheet's lam).
LOOP_SETTINGS = {
    "epochs": Setting(
        50,
        "number of epochs; each collects steps_per_epoch steps, then updates (A2C: every n_steps)",
    ),
    "steps_per_epoch": Setting(4000, "environment steps per epoch, summed over all processes"),
    "gamma": Setting(0.99, "discount factor γ"),
    "lam": Setting(0.97, "GAE-λ: 0 gives one-step TD advantages, 1 gives Monte Carlo ones"),
    "vf_lr": Setting(1e-3, "learning rate of the value function's Adam optimiser"),
    "train_v_iters": Setting(80, "value-function gradient steps per epoch"),
    "max_ep_len": Setting(
        1000,
        "episodes are cut (and bootstrapped from V) after this many steps, or at the env's own "
        "time limit if that comes first (BipedalWalker-v3's is 1600: give 1600 for whole ones)",
    ),
    # Opt-in practice of PPO on continuous control (spinup_lite/normalize.py); all off by
    # default, so that every lab's numbers stay Spinning Up's.
    "norm_obs": Setting(
        False, "normalise observations by their running mean and std (saved in model.pt)"
    ),
    "norm_reward": Setting(False, "scale rewards by the running std of the discounted return"),
    "anneal_lr": Setting(False, "decay every learning rate linearly to 0 over the run's updates"),
}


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


# The actor-critic's optimisers: the same in training and in grading.
OPTIMIZERS = {"adam": _adam, "rmsprop": _rmsprop, "adam_eps": _adam_eps}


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
    settings: dict[str, Setting]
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
    num_envs: int = 1  # --num_envs when it is not given
    # The actor-critic's defaults (MLPActorCritic's keywords): hidden_sizes (--hid), init,
    # log_std
    network: dict = field(default_factory=dict)
    initial_state: Callable[[dict], dict] = lambda settings: {}
    # env id -> the settings the grader's curve check uses on it, beyond grader.curves.ENVS's;
    # its keys are the envs that grade the lab
    curves: dict[str, dict] = field(default_factory=dict)
    # results/README.md compares this lab's reference with that lab's, under this note
    compare_with: str | None = None
    results_note: str = ""

    def batch_of(self, buf) -> Callable[[], dict]:
        """The buffer's method that gives this lab's view of a rollout."""
        return {
            "flat": buf.get,
            "steps": buf.get_steps,
            "episodes": buf.get_episodes,
            "gae": buf.get_gae,
        }[self.batch]

    def network_defaults(self) -> dict:
        """The actor-critic's keywords when none are given: 32 × 32, or the lab's own."""
        return {"hidden_sizes": (32, 32), **self.network}

    def all_settings(self) -> dict[str, Setting]:
        """Every setting of this lab, the loop's first."""
        return {**LOOP_SETTINGS, **self.settings}

    def resolve(self, overrides: dict) -> dict:
        """The defaults with ``overrides`` applied; an unknown name is an error naming the known."""
        known = self.all_settings()
        unknown = sorted(set(overrides) - set(known))
        if unknown:
            raise TypeError(
                f"the {self.name} lab has no setting {', '.join(unknown)}; "
                f"its settings are {', '.join(known)}"
            )
        return {name: overrides.get(name, s.default) for name, s in known.items()}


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


def anneal_learning_rates(lab: Lab, ctx, settings: dict, frac: float) -> None:
    """``--anneal_lr``: set each optimiser's learning rate to its setting × ``frac``, the
    fraction of the run's updates still to come (1 for the first, 1/updates for the last:
    CleanRL's schedule)."""
    for arg, (_net, lr_setting, _kind) in lab.optimizers.items():
        for group in getattr(ctx, arg).param_groups:
            group["lr"] = frac * settings[lr_setting]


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
