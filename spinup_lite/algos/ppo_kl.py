"""PPO with an adaptive KL penalty (the update itself is the lab: ``labs/ppo_kl.py``).

Each epoch, ``update_rule`` takes ``train_pi_iters`` full-batch Adam steps on
the KL-penalised surrogate, adapts β from the KL it reached, and fits V to the
rewards-to-go. β is carried from one epoch to the next: the loop keeps what
``update_rule`` returns.
"""

import math
from dataclasses import dataclass

from .lab import Lab, LabContractError, PolicyLrSettings, setting


def update(impl, data, ctx):
    """The lab sheet's first five arguments, then π_k, β and the penalty's settings."""
    beta = impl.update_rule(
        data,
        ctx.pi_optimizer,
        ctx.vf_optimizer,
        ctx.logger,
        ctx.ac,
        ctx.pi_old,
        ctx.state["beta"],
        ctx.target_kl,
        ctx.train_pi_iters,
        ctx.train_v_iters,
    )
    if (
        isinstance(beta, bool)
        or not isinstance(beta, (int, float))
        or not (math.isfinite(beta) and beta > 0)
    ):
        raise LabContractError(
            f"update_rule must return the β for the next epoch, a positive number; "
            f"it returned {beta!r}"
        )
    ctx.state["beta"] = float(beta)


@dataclass(frozen=True)
class PPOKLSettings(PolicyLrSettings):
    init_beta: float = setting(1.0, "β, the KL penalty's coefficient, at the first epoch", low=0)
    target_kl: float = setting(
        0.01,
        "d_targ: β halves below target_kl / 1.5 and doubles above 1.5 × target_kl",
        above=0,
    )
    train_pi_iters: int = setting(80, "policy gradient steps per epoch", low=1)


LAB = Lab(
    name="ppo_kl",
    title="PPO with an adaptive KL penalty",
    update=update,
    settings=PPOKLSettings,
    columns=("Beta",),
    initial_state=lambda settings: {"beta": float(settings["init_beta"])},
    compare_with="ppo",
    results_note=(
        "The PPO paper's Table 1 compares its surrogate objectives over seven MuJoCo tasks: "
        "clipping with ε = 0.2 scored best, and the adaptive KL penalty with d_targ = 0.01 "
        "came close. Here both run with full-batch steps rather than the paper's "
        "minibatches, on short budgets."
    ),
    curves={
        "CartPole-v1": {},
        "LunarLander-v3": {},
        "InvertedPendulum-v5": {},
    },
)
