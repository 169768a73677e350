"""REINFORCE, the Monte-Carlo policy gradient with no baseline (the update is the lab:
``labs/reinforce.py``).

Each epoch, ``update_rule`` gets the steps of the episodes that ended in it
(``Lab.batch = "episodes"``: a path the epoch's end cut is dropped), computes
the returns-to-go itself, and takes one gradient step on
−mean(log π(a_t|s_t) G_t). There is no critic: no V columns, no value steps.
With several envs an episode may begin in one epoch and end in the next: its
steps in the later epoch are kept, since their returns-to-go are whole, and its
earlier ones went with that epoch's cut path.
"""

import warnings

from .lab import Lab, PolicyLrSettings

COLUMNS = ("LossPi", "DeltaLossPi", "KL", "Entropy")


def update(impl, data, ctx):
    """The policy's optimiser, the logger, the actor-critic and γ.

    An epoch in which no episode ended (in any process) has nothing to learn from:
    the update is skipped everywhere, since its gradient average is collective, and
    the row's loss columns are NaN.
    """
    from ..mpi import mpi_sum  # here: reading the registry must not import torch

    if mpi_sum(float(len(data["rew"]) == 0)) > 0:
        warnings.warn(
            "REINFORCE: no episode ended in this epoch's steps (per env, per process), so "
            "the update is skipped; raise --steps_per_epoch or lower --num_envs",
            stacklevel=2,
        )
        ctx.logger.store(**{key: [] for key in COLUMNS})
        return
    impl.update_rule(data, ctx.pi_optimizer, ctx.logger, ctx.ac, ctx.gamma)


# One policy step per epoch, as VPG: the curves use VPG's learning rates, so that the
# two labs differ only by the baseline.
LAB = Lab(
    name="reinforce",
    title="REINFORCE (no baseline)",
    update=update,
    functions=("discounted_returns", "loss_pi_fn", "update_rule"),
    optimizers={"pi_optimizer": ("pi", "pi_lr", "adam")},
    settings=PolicyLrSettings,
    batch="episodes",
    critic=False,
    compare_with="vpg",
    results_note=(
        "REINFORCE weighs each step by its return-to-go; VPG by an advantage measured "
        "against a learned baseline, which lowers the gradient's variance."
    ),
    curves={
        "CartPole-v1": dict(pi_lr=1e-2),
        "LunarLander-v3": dict(pi_lr=3e-3),
        "InvertedPendulum-v5": dict(pi_lr=1e-2),
    },
)
