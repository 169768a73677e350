"""ACKTR, A2C's update along a K-FAC natural gradient (the update itself is the lab:
``labs/acktr.py``; the recording of each layer's inputs and gradients is the core's,
``spinup_lite/kfac.py``).

N envs step together (8 by default). Every ``n_steps`` steps of each (20), the
loop hands ``update_rule`` the rollout, flattened, with A2C's n-step returns
(the core's GAE with λ = 1: ``Lab.batch = "gae"``, advantages raw), and
``update_rule`` takes one step on both networks: the A2C loss's gradient,
preconditioned layer by layer with running Kronecker factors of the Fisher,
scaled into a trust region, stepped by SGD with momentum. The defaults are
ikostrikov's ``KFACOptimizer`` (pytorch-a2c-ppo-acktr-gail): lr 0.25, momentum
0.9, stat_decay 0.99, damping 0.01, the inverses refreshed every 10 updates;
ent_coef 0.01 and vf_coef 0.5 as its A2C; kl_clip 0.01, where it has 0.001. The loop's value
steps (``vf_lr``, ``train_v_iters``) are not used: the critic learns in the
same step as the actor.
"""

from dataclasses import dataclass

from .lab import Lab, LoopSettings, setting


def update(impl, data, ctx):
    """The optimiser over both networks, the logger, the actor-critic, the lab's state,
    then ACKTR's settings."""
    impl.update_rule(
        data, ctx.optimizer, ctx.logger, ctx.ac, ctx.state, ctx.lr, ctx.ent_coef,
        ctx.vf_coef, ctx.stat_decay, ctx.damping, ctx.kl_clip, ctx.inverse_every,
    )  # fmt: skip


@dataclass(frozen=True)
class ACKTRSettings(LoopSettings):
    # The loop's: λ = 1 makes the core's GAE advantages A2C's n-step ones.
    lam: float = 1.0
    lr: float = setting(
        0.25, "the step's learning rate: SGD with momentum 0.9 steps lr · (1 − 0.9)", above=0
    )
    n_steps: int = setting(20, "steps of each env per update: the n of the n-step returns", low=1)
    ent_coef: float = setting(0.01, "weight of the entropy bonus in the policy loss", low=0)
    vf_coef: float = setting(0.5, "weight of the value loss in the summed loss", low=0)
    stat_decay: float = setting(
        0.99, "the Kronecker factors' running averages keep this much of the old", low=0, high=1
    )
    damping: float = setting(0.01, "λ, split between the two factors (factored Tikhonov)", above=0)
    # Ten times ikostrikov's 0.001, which was set for Atari: with it, CartPole's runs take
    # most of their budget to learn (benchmarks/learning_cartpole.py --algo acktr).
    kl_clip: float = setting(
        0.01, "the trust region: lr² ν² Σ⟨∇, F̂⁻¹∇⟩ is at most this (2δ)", above=0
    )
    inverse_every: int = setting(
        10, "the damped inverses are recomputed every this many updates", low=1
    )


LAB = Lab(
    name="acktr",
    title="ACKTR",
    update=update,
    functions=(
        "kronecker_factors",
        "running_average",
        "damped_inverses",
        "precondition",
        "trust_region_scale",
        "loss_pi_fn",
        "loss_v_fn",
        "update_rule",
    ),
    optimizers={"optimizer": ("ac", "lr", "kfac_sgd")},
    settings=ACKTRSettings,
    columns=("StepScale",),
    batch="gae",
    num_envs=8,
    # K-FAC's factors are a linear layer's, recorded once per network's pass: a CNN torso
    # that both networks run has neither.
    images=False,
    compare_with="a2c",
    results_note=(
        "ACKTR takes A2C's steps along K-FAC's natural gradient, inside a trust region "
        "of the KL: the same losses and rollouts, a preconditioned step."
    ),
    curves={
        "CartPole-v1": {},
        "LunarLander-v3": {},
        "InvertedPendulum-v5": {},
    },
)
