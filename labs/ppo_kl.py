# Course staff: this file is generated from solutions/ppo_kl.py by tools/make_labs.py.
# Edit the solution and regenerate; don't edit the lab by hand.
"""Lab: PPO with an adaptive KL penalty (the PPO paper's other objective).

Complete the three functions below. The training loop
(``spinup_lite/algos/loop.py``) collects an epoch of experience, then calls
``update_rule`` once per epoch. It hands ``update_rule`` the policy that
collected the data, ``pi_old``, and the current penalty coefficient ``beta``,
and keeps the β that ``update_rule`` returns for the next epoch.

The objective. For a batch of N steps collected with the old policy π_k,

    r_t(θ)       = π_θ(a_t|s_t) / π_k(a_t|s_t)                       (the ratio)
    L^KLPEN(θ)   = mean_t[ r_t(θ) A_t ]  −  β · mean_t KL[ π_k(·|s_t) ‖ π_θ(·|s_t) ]

and the loss to minimise is −L^KLPEN. Where PPO-Clip removes the incentive to
move the ratio past 1 ± ε, this objective charges for every step away from
π_k, in proportion to β. Then, after the policy steps, with d the mean KL
between π_k and the new policy:

    d < d_targ / 1.5   →   β ← β / 2      (it barely moved: penalise less)
    d > d_targ × 1.5   →   β ← β × 2      (it moved too far: penalise more)
    otherwise              β stays

so β finds the size that keeps each update near d_targ (``target_kl``), and
carries over from one epoch to the next. With d_targ = 0.01 the two edges are
0.00667 and 0.015: from β = 1, d = 0.004 gives β = 0.5, d = 0.012 keeps β = 1,
and d = 0.02 gives β = 2. The paper starts at β = 1 with
d_targ = 0.01; in its Table 1 this scored a little below clipping with ε = 0.2.

Why the exact KL? ``data['logp']`` gives one sampled action per state, and
mean(logp_old − logp) estimates the KL from it; that estimate can be negative
and its gradient is noisy. The penalty uses the whole distributions instead:
for Discrete actions KL = Σ_a π_k(a|s) (log π_k(a|s) − log π_θ(a|s)), and for
a diagonal Gaussian it has a closed form in the means and standard deviations.
``torch.distributions.kl_divergence(pi_old, pi)`` computes both.

What is logged each epoch (the columns of the table). "Before" means from the
loss_pi_fn / loss_v_fn call before any step; where a second reading is just as
reasonable, the grader accepts it too, and the reference logs the first:
    LossPi       −L^KLPEN before any policy step
    LossV        the value loss before any value step
    DeltaLossPi  −L^KLPEN recomputed after the last policy step, minus LossPi (same β);
                 also accepted: the loss at the last policy step, before it
    DeltaLossV   the value loss at the last value step (before it) minus LossV; also
                 accepted: recomputed after the loop
    KL           d: the mean exact KL[π_k ‖ π_θ] after the last policy step (the d that
                 sets the next β)
    Entropy      mean entropy (``ac.pi.entropy(pi)``) of the policy before any step; also
                 accepted: after the last policy step
    Beta         the β this update's penalty used (the one it returns is the next epoch's)

The batch ``data`` is a dict of float tensors (N steps in this process),
float32 in training and float64 in the grader (make new ones with ``zeros_like``
or no dtype). Don't write into them
(``data['adv'] -= ...`` changes the caller's batch): make new tensors, or add a key. They are:
    data['obs']   [N, obs_dim]  observations (or [N] for a Discrete observation space)
    data['act']   [N] (Discrete actions) or [N, act_dim] (Box actions)
    data['adv']   [N]  advantages, normalised to mean 0, std 1 by the training loop (the
                      grader's batches need not be: don't normalise them again)
    data['logp']  [N]  log π_k(a_t|s_t), from when the action was taken
    data['ret']   [N]  rewards-to-go, the critic's target

``pi_old`` is π_k's action distribution on data['obs'], computed before the
update and outside the autograd graph: a ``Categorical`` with batch shape [N]
(Discrete actions) or a ``Normal`` with batch shape [N, act_dim] (Box actions).

The actor-critic ``ac``:
    pi, logp = ac.pi(obs, act)   pi: the same kind of distribution, for π_θ; logp: [N]
    ac.pi.entropy(pi)            [N] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [N, act_dim] there)
                                 (for pi_info and the log, pi.entropy().mean() is accepted too)
    ac.v(obs)                    [N] value estimates
"""

import torch
from torch.distributions import kl_divergence

from spinup_lite.mpi import mpi_avg, mpi_avg_grads


def loss_pi_fn(data, ac, pi_old, beta):
    """The KL-penalised policy loss −L^KLPEN, and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with ``kl``
    (the mean exact KL[π_k ‖ π_θ])
    and ``ent`` (the mean over the batch of ``ac.pi.entropy(pi)``, for π_θ).

    Hints: ``kl_divergence(pi_old, pi)`` is [N] for Discrete actions and
    [N, act_dim] for Box actions, whose dimensions are independent: their KLs
    add up, as ``ac.pi`` adds up their log-probs. Then ``.mean()`` over the batch.
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    # TODO: write loss_pi_fn here (the docstring says what it does).
    raise NotImplementedError("loss_pi_fn in labs/ppo_kl.py is not written yet")
    return loss_pi, pi_info


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["ret"]
    # TODO: write loss_v_fn here (the docstring says what it does).
    raise NotImplementedError("loss_v_fn in labs/ppo_kl.py is not written yet")


def update_rule(
    data,
    pi_optimizer,
    vf_optimizer,
    logger,
    ac,
    pi_old,
    beta,
    target_kl,
    train_pi_iters,
    train_v_iters,
):
    """One adaptive-KL PPO update on the epoch's batch; returns the β for the next epoch.

    1. Record the losses before updating (LossPi, LossV) and the entropy.
    2. ``train_pi_iters`` policy steps: zero_grad, loss_pi_fn, backward,
       ``mpi_avg_grads(ac.pi)``, step. No early stop: the penalty holds the
       policy near π_k.
    3. d = ``mpi_avg`` of the mean KL after the last step (one more loss_pi_fn
       gives it), and the new β from d and ``target_kl`` (d_targ), as above.
    4. ``train_v_iters`` value steps, with ``mpi_avg_grads(ac.v)``.
    5. ``logger.store(LossPi=..., LossV=..., KL=d, Entropy=..., DeltaLossPi=...,
       DeltaLossV=..., Beta=beta)`` with floats, ``beta`` being the β this update used.
    6. Return the new β (a float).
    """
    # TODO: write update_rule here (the docstring says what it does).
    raise NotImplementedError("update_rule in labs/ppo_kl.py is not written yet")
