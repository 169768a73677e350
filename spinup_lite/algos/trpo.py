"""TRPO: one natural-gradient step per epoch, kept inside a KL trust region (the update
itself is the lab: ``labs/trpo.py``).

Each epoch, ``update_rule`` finds the natural gradient direction by conjugate
gradient on Fisher-vector products, steps to the edge of the trust region
KL ≤ δ, backtracks until the real KL and surrogate agree, and fits V to the
rewards-to-go. The policy has no optimiser: the step is computed, not taken
by Adam. The settings are Spinning Up's TRPO defaults.
"""

from dataclasses import dataclass

from .lab import Lab, LoopSettings, setting


def update(impl, data, ctx):
    """The value optimiser, logger, actor-critic and π_k, then the trust region's settings."""
    impl.update_rule(
        data,
        ctx.vf_optimizer,
        ctx.logger,
        ctx.ac,
        ctx.pi_old,
        ctx.delta,
        ctx.cg_iters,
        ctx.damping,
        ctx.backtrack_coef,
        ctx.backtrack_iters,
        ctx.train_v_iters,
    )


@dataclass(frozen=True)
class TRPOSettings(LoopSettings):
    delta: float = setting(
        0.01, "δ, the trust region: the mean KL[π_k ‖ π_θ] a step may reach", above=0
    )
    cg_iters: int = setting(10, "conjugate-gradient iterations for x ≈ F⁻¹g", low=1)
    damping: float = setting(
        0.1, "added to F's diagonal, so that CG solves (F + damping·I) x = g", low=0
    )
    backtrack_coef: float = setting(
        0.8, "the line search shrinks the step by this factor each try", above=0, high=1
    )
    backtrack_iters: int = setting(10, "the line search's tries before it keeps θ_k", low=1)


LAB = Lab(
    name="trpo",
    title="TRPO",
    update=update,
    functions=(
        "loss_pi_fn",
        "kl_fn",
        "fisher_vector_product",
        "conjugate_gradient",
        "loss_v_fn",
        "update_rule",
    ),
    optimizers={"vf_optimizer": ("v", "vf_lr", "adam")},
    settings=TRPOSettings,
    columns=("BacktrackIters",),
    compare_with="ppo",
    results_note=(
        "TRPO takes one step per epoch, the largest that the quadratic model of the KL "
        "allows, where PPO takes up to 80 first-order steps inside a clipped objective. "
        "Spinning Up's benchmarks have PPO ahead of TRPO on most MuJoCo tasks at equal "
        "steps; here the budgets are short and PPO's steps full-batch."
    ),
    curves={
        "CartPole-v1": {},
        "LunarLander-v3": {},
        "InvertedPendulum-v5": {},
    },
)
