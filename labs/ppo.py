# Course staff: this file is generated from solutions/ppo.py by tools/make_labs.py.
# Edit the solution and regenerate; don't edit the lab by hand.
"""Lab: the PPO-Clip update rule.

Complete the three functions below. The training loop
(``spinup_lite/algos/loop.py``) collects an epoch of experience, then calls
``update_rule`` once per epoch.

The objective. For a batch of N steps collected with the old policy π_k,

    r_t(θ) = π_θ(a_t|s_t) / π_k(a_t|s_t)                         (the ratio)
    L(θ)   = mean_t  min( r_t(θ) A_t,  clip(r_t(θ), 1 − ε, 1 + ε) A_t )

and PPO takes gradient *ascent* steps on L, so the loss to minimise is −L.
The lab sheet writes the same thing in Spinning Up's simpler form,

    L(θ) = mean_t  min( r_t(θ) A_t,  g(ε, A_t) ),
    g(ε, A) = (1 + ε) A  if A ≥ 0,   (1 − ε) A  if A < 0.

With A > 0 the objective grows as the action becomes more likely, until r
reaches 1 + ε; with A < 0 it grows as the action becomes less likely, until r
falls to 1 − ε. Past those points the gradient is zero, so one batch can't
push the new policy far from the old one.

Why exp(logp − logp_old)? The buffer stores log-probabilities, and
π_θ/π_k = exp(ln π_θ − ln π_k). Subtracting logs and exponentiating once is
more stable than dividing two tiny probabilities.

What is logged each epoch (the columns of the table). "Before" means from the
loss_pi_fn / loss_v_fn call before any step; "at the last step" means from the
last call inside the loop (the one whose KL was checked, before its step).
Where a second reading is just as reasonable, the grader accepts it too:
    LossPi       the policy loss −L before any policy step
    LossV        the value loss before any value step
    DeltaLossPi  the policy loss at the last policy step minus LossPi (negative: L went up);
                 also accepted: the loss recomputed after the loop
    DeltaLossV   the value loss at the last value step minus LossV; also accepted: the
                 loss recomputed after the loop
    KL           approximate KL(π_k ‖ π_θ) = mean(logp_old − logp), at the last policy step
                 (the value the early stop looked at); also accepted: recomputed after the loop
    Entropy      mean entropy (``ac.pi.entropy(pi)``) of the policy before any step (π_k);
                 also accepted: at the last policy step, or recomputed after the loop
    ClipFrac     the fraction of the batch whose ratio lies outside [1 − ε, 1 + ε], at the
                 last policy step; also accepted: recomputed after the loop
    StopIter     the number of policy steps taken: train_pi_iters, or fewer when the KL
                 stopped the loop early (Spinning Up logs its loop index instead, which is
                 the same after an early stop and train_pi_iters − 1 without one; the
                 grader accepts both)
The reference logs the first reading of each: it is what Spinning Up's ppo.py logs.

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

The actor-critic ``ac``:
    pi, logp = ac.pi(obs, act)   pi: a torch distribution; logp: [N]
    ac.pi.entropy(pi)            [N] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [N, act_dim] there)
                                 (for pi_info and the log, pi.entropy().mean() is accepted too)
    ac.v(obs)                    [N] value estimates
"""

import torch

from spinup_lite.mpi import mpi_avg, mpi_avg_grads


def loss_pi_fn(data, ac, clip_ratio):
    """The PPO-Clip policy loss, and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with
    ``kl`` (approximate KL),
    ``ent`` (the mean over the batch of ``ac.pi.entropy(pi)``) and ``cf`` (clip fraction).

    Hints: ``torch.exp`` for the ratio, ``torch.clamp(x, lo, hi)`` for the clip,
    ``torch.min(a, b)`` for the elementwise minimum, ``.mean()`` over the batch,
    and ``.item()`` to turn a 0-d tensor into a float for ``pi_info``.
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    # TODO: write loss_pi_fn here (the docstring says what it does).
    raise NotImplementedError("loss_pi_fn in labs/ppo.py is not written yet")
    return loss_pi, pi_info


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["ret"]
    # TODO: write loss_v_fn here (the docstring says what it does).
    raise NotImplementedError("loss_v_fn in labs/ppo.py is not written yet")


def update_rule(
    data,
    pi_optimizer,
    vf_optimizer,
    logger,
    ac,
    clip_ratio,
    train_pi_iters,
    train_v_iters,
    target_kl,
):
    """One PPO update on the epoch's batch.

    1. Record the losses before updating (LossPi, LossV).
    2. Up to ``train_pi_iters`` policy steps: zero_grad, loss_pi_fn, backward,
       ``mpi_avg_grads(ac.pi)``, step. Before each step, stop early once
       ``mpi_avg(pi_info['kl']) > 1.5 * target_kl``: the new policy has moved far enough.
       For example, with target_kl = 0.01 and KLs of 0, 0.006, 0.012 and 0.016 at the
       first four iterations' loss_pi_fn calls, three steps are taken, the fourth call
       stops the loop before its step, and StopIter = 3.
    3. ``train_v_iters`` value steps in the same way, with ``mpi_avg_grads(ac.v)``.
    4. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=..., ClipFrac=...,
       DeltaLossPi=..., DeltaLossV=..., StopIter=...)`` with floats.
    """
    # TODO: write update_rule here (the docstring says what it does).
    raise NotImplementedError("update_rule in labs/ppo.py is not written yet")
