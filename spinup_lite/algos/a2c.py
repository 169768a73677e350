"""A2C, the synchronous advantage actor-critic (the update itself is the lab: ``labs/a2c.py``).

N envs step together (8 by default). Every ``n_steps`` steps of each, the loop
hands ``update_rule`` the rollout as [T, N] steps (``Lab.batch = "steps"``),
and ``update_rule`` bootstraps the n-step returns itself and takes one
gradient step on both networks, under one RMSprop optimiser. The defaults are
Stable-Baselines3's A2C: lr 7e-4, γ 0.99, n_steps 5 × 8 envs, value
coefficient 0.5, entropy coefficient 0, gradient norm clipped at 0.5. The
loop's GAE (``lam``) and its value steps (``vf_lr``, ``train_v_iters``) are
not used: the returns are the student's, and the critic learns in the same
step as the actor.
"""

from dataclasses import dataclass

from .lab import Lab, LoopSettings, setting


def update(impl, data, ctx):
    """The optimiser over both networks, the logger, the actor-critic, then A2C's settings."""
    impl.update_rule(
        data, ctx.optimizer, ctx.logger, ctx.ac, ctx.gamma, ctx.ent_coef, ctx.vf_coef,
        ctx.max_grad_norm,
    )  # fmt: skip


@dataclass(frozen=True)
class A2CSettings(LoopSettings):
    lr: float = setting(7e-4, "learning rate of the RMSprop optimiser over both networks", above=0)
    n_steps: int = setting(5, "steps of each env per update: the n of the n-step returns", low=1)
    ent_coef: float = setting(0.0, "weight of the entropy bonus in the policy loss", low=0)
    vf_coef: float = setting(0.5, "weight of the value loss in the summed loss", low=0)
    max_grad_norm: float = setting(
        0.5, "the global gradient norm over both networks is clipped to this", above=0
    )


LAB = Lab(
    name="a2c",
    title="A2C",
    update=update,
    functions=("n_step_returns", "loss_pi_fn", "loss_v_fn", "update_rule"),
    optimizers={"optimizer": ("ac", "lr", "rmsprop")},
    settings=A2CSettings,
    batch="steps",
    num_envs=8,
    compare_with="ppo",
    results_note=(
        "A2C takes 100 small steps per epoch on 40 fresh steps each, where PPO takes up "
        "to 80 on the whole epoch's batch. It runs with Stable-Baselines3's defaults, "
        "which are not tuned for budgets this short."
    ),
    curves={
        "CartPole-v1": {},
        "LunarLander-v3": {},
        "InvertedPendulum-v5": {},
    },
)
