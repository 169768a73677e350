"""PPO as run in practice on continuous control (the update itself is the lab: ``labs/ppo_mb.py``).

Each rollout of ``steps_per_epoch`` steps (2048), ``update_rule`` takes
``update_epochs`` (10) passes of ``num_minibatches`` (32) minibatch Adam steps
over both networks: the clipped surrogate with an entropy bonus plus the
(clipped) value loss, the global gradient norm clipped at 0.5. The defaults are
CleanRL's ``ppo_continuous_action.py``: lr 3e-4 annealed to 0, γ 0.99, λ 0.95,
observations and rewards normalised, 64×64 tanh networks with orthogonal
initialisation and the log-std starting at 0.

The advantages reach ``update_rule`` raw (``Lab.batch = "gae"``), with the
λ-return target ``adv + val`` and the values at collection time, and the
minibatch order comes from ``minibatches()``: one draw of the run's seeded
torch RNG per update seeds a generator of its own, so the order is the same
whatever the student's code draws, in training and in the grader.
"""

from dataclasses import dataclass

from .lab import Lab, LoopSettings, setting


def minibatch_indices(size: int, num_minibatches: int):
    """``minibatches()`` for one update: each call, a fresh shuffle of ``range(size)``
    split into ``num_minibatches`` index tensors of equal size."""
    import torch  # here, not at the top: the grader's process reads this module without torch

    if size % num_minibatches:
        raise ValueError(
            f"the rollout's {size} steps do not split into --num_minibatches {num_minibatches}"
        )
    generator = torch.Generator().manual_seed(int(torch.randint(2**62, ())))

    def minibatches():
        return list(torch.randperm(size, generator=generator).split(size // num_minibatches))

    return minibatches


def update(impl, data, ctx):
    """The optimiser over both networks, the logger, the actor-critic, the minibatches,
    then the update's settings."""
    minibatches = minibatch_indices(len(data["adv"]), ctx.num_minibatches)
    impl.update_rule(
        data, ctx.optimizer, ctx.logger, ctx.ac, minibatches, ctx.update_epochs,
        ctx.clip_ratio, ctx.ent_coef, ctx.vf_coef, ctx.max_grad_norm, ctx.clip_vloss,
    )  # fmt: skip


@dataclass(frozen=True)
class PPOMBSettings(LoopSettings):
    # The loop's, with CleanRL's values
    steps_per_epoch: int = 2048
    lam: float = 0.95
    norm_obs: bool = True
    norm_reward: bool = True
    anneal_lr: bool = True
    hidden_sizes: tuple[int, ...] = (64, 64)
    init: str = "orthogonal"
    log_std: float = 0.0
    # The update's
    lr: float = setting(3e-4, "learning rate of the Adam optimiser over both networks", above=0)
    update_epochs: int = setting(10, "passes over the rollout per update", low=1)
    num_minibatches: int = setting(32, "minibatches per pass", low=1)
    clip_ratio: float = setting(
        0.2, "ε: the ratio (and, with clip_vloss, V) is clipped by it", above=0
    )
    ent_coef: float = setting(0.0, "weight of the entropy bonus in the policy loss", low=0)
    vf_coef: float = setting(0.5, "weight of the value loss in the summed loss", low=0)
    max_grad_norm: float = setting(0.5, "the global gradient norm is clipped to this", above=0)
    clip_vloss: bool = setting(True, "clip the value loss around the old values, as PPO's code")


LAB = Lab(
    name="ppo_mb",
    title="PPO with minibatches, as run on continuous control",
    update=update,
    optimizers={"optimizer": ("ac", "lr", "adam_eps")},
    settings=PPOMBSettings,
    columns=("ClipFrac",),
    batch="gae",
    # Graded on one classic-control env and one MuJoCo env; 30 updates of 2048 steps each,
    # the learning rate annealed over them.
    curves={"Pendulum-v1": dict(epochs=30), "HalfCheetah-v5": {}},
)
