"""PPO-Clip (the update itself is the lab: ``labs/ppo.py``).

Each epoch, ``update_rule`` maximises the clipped surrogate over the epoch's
batch with up to ``train_pi_iters`` full-batch Adam steps, stopping early once
the KL passes 1.5 × target_kl, then fits V to the rewards-to-go.
"""

from dataclasses import dataclass

from .lab import Lab, PolicyLrSettings, setting


def update(impl, data, ctx):
    """The lab sheet's signature of update_rule, unchanged."""
    impl.update_rule(
        data,
        ctx.pi_optimizer,
        ctx.vf_optimizer,
        ctx.logger,
        ctx.ac,
        ctx.clip_ratio,
        ctx.train_pi_iters,
        ctx.train_v_iters,
        ctx.target_kl,
    )


@dataclass(frozen=True)
class PPOSettings(PolicyLrSettings):
    clip_ratio: float = setting(0.2, "ε: the ratio is clipped to [1 − ε, 1 + ε]", above=0)
    train_pi_iters: int = setting(
        80, "most policy gradient steps per epoch (fewer if KL stops them)", low=1
    )
    target_kl: float = setting(
        0.01, "policy steps stop once the KL exceeds 1.5 × target_kl", above=0
    )


LAB = Lab(
    name="ppo",
    title="PPO-Clip",
    update=update,
    settings=PPOSettings,
    columns=("ClipFrac", "StopIter"),
    curves={
        "CartPole-v1": {},
        "LunarLander-v3": {},
        "InvertedPendulum-v5": {},
    },
)
