"""Vanilla policy gradient, REINFORCE with a learned baseline (the update is the lab:
``labs/vpg.py``).

Each epoch, ``update_rule`` takes one gradient step on −mean(log π(a_t|s_t) A_t),
then fits V to the rewards-to-go.
"""

from .lab import Lab, PolicyLrSettings


def update(impl, data, ctx):
    """The lab sheet's signature of update_rule, unchanged."""
    impl.update_rule(
        data, ctx.pi_optimizer, ctx.vf_optimizer, ctx.logger, ctx.ac, ctx.train_v_iters
    )


# VPG takes one policy step per epoch, so the grader's short curve budgets (20-25 epochs)
# need a larger pi_lr than the lab default to learn anything.
LAB = Lab(
    name="vpg",
    title="VPG, REINFORCE with a learned baseline",
    update=update,
    settings=PolicyLrSettings,
    curves={
        "CartPole-v1": dict(pi_lr=1e-2),
        "LunarLander-v3": dict(pi_lr=1e-2),
        "InvertedPendulum-v5": dict(pi_lr=2e-2),
    },
)
