"""Lab: the vanilla policy gradient (REINFORCE with a learned baseline) update rule.

Complete the three functions below. The training loop
(``spinup_lite/algos/loop.py``) collects an epoch of experience, then calls
``update_rule`` once per epoch.

The policy gradient theorem gives

    ∇θ J(θ) = E[ ∇θ log π_θ(a_t|s_t) A_t ],

so the loss whose gradient is −∇θ J on a batch is

    loss_pi = −mean_t( log π_θ(a_t|s_t) A_t ),

where A_t comes from the learned baseline V (GAE-λ, already computed and
normalised by the buffer). VPG takes one gradient step per batch: the data
was collected by the current policy, and after one step it no longer is.

What is logged each epoch (the columns of the table). "Before" means from the
loss_pi_fn / loss_v_fn call before the step; where an entry says "also
accepted", the grader takes either reading, and the reference logs the first:
    LossPi       the policy loss before the step
    LossV        the value loss before the value steps
    DeltaLossPi  the policy loss recomputed after the step, minus LossPi (negative: J went up)
    DeltaLossV   the value loss at the last value step (the last loss_v_fn call in the
                 loop, before its step) minus LossV; also accepted: recomputed after the loop
    KL           approximate KL(π_old ‖ π_new) = mean(logp_old − logp), recomputed after
                 the step
    Entropy      mean entropy (``ac.pi.entropy(pi)``) of the policy before the step

Spinning Up's vpg.py (and the lab sheet's transcript) takes DeltaLossPi and KL
from the loss computed before the step instead, so it always shows 0 there
(DeltaLossPi 0, KL −1e-09): that convention is accepted too. The reference
measures them after the step, so that they say how far the step went.

The batch ``data`` is a dict of float tensors (N steps in this process),
float32 in training and float64 in the grader (make new ones with ``zeros_like``
or no dtype). Don't write into them
(``data['adv'] -= ...`` changes the caller's batch): make new tensors, or add a key. They are:
    data['obs']   [N, obs_dim]  observations (or [N] for a Discrete observation space)
    data['act']   [N] (Discrete actions) or [N, act_dim] (Box actions)
    data['adv']   [N]  advantages, normalised to mean 0, std 1 by the training loop (the
                      grader's batches need not be: don't normalise them again)
    data['logp']  [N]  log π_old(a_t|s_t), from when the action was taken
    data['ret']   [N]  rewards-to-go, the critic's target

The actor-critic ``ac``:
    pi, logp = ac.pi(obs, act)   pi: a torch distribution; logp: [N]
    ac.pi.entropy(pi)            [N] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [N, act_dim] there)
                                 (for pi_info and the log, pi.entropy().mean() is accepted too)
    ac.v(obs)                    [N] value estimates
"""

from spinup_lite.mpi import mpi_avg_grads


def loss_pi_fn(data, ac):
    """The policy-gradient loss, and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with ``kl``
    (approximate KL to the policy that collected the data)
    and ``ent`` (the mean over the batch of ``ac.pi.entropy(pi)``).
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    ### BEGIN SOLUTION
    pi, logp = ac.pi(obs, act)
    loss_pi = -(logp * adv).mean()

    # Diagnostics only: floats, outside the graph.
    approx_kl = (logp_old - logp).mean().item()
    ent = ac.pi.entropy(pi).mean().item()
    pi_info = dict(kl=approx_kl, ent=ent)
    ### END SOLUTION
    return loss_pi, pi_info


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["ret"]
    ### BEGIN SOLUTION
    return ((ac.v(obs) - ret) ** 2).mean()
    ### END SOLUTION


def update_rule(data, pi_optimizer, vf_optimizer, logger, ac, train_v_iters):
    """One VPG update on the epoch's batch.

    1. Record the losses before updating (LossPi, LossV, and the entropy).
    2. One policy step: zero_grad, loss_pi_fn, backward, ``mpi_avg_grads(ac.pi)``, step.
    3. ``train_v_iters`` value steps: zero_grad, loss_v_fn, backward,
       ``mpi_avg_grads(ac.v)``, step.
    4. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=...,
       DeltaLossPi=..., DeltaLossV=...)`` with floats.
    """
    ### BEGIN SOLUTION
    pi_optimizer.zero_grad()
    loss_pi, pi_info_old = loss_pi_fn(data, ac)
    pi_l_old = loss_pi.item()
    loss_pi.backward()
    mpi_avg_grads(ac.pi)
    pi_optimizer.step()

    v_l_old = loss_v_fn(data, ac).item()
    for _ in range(train_v_iters):
        vf_optimizer.zero_grad()
        loss_v = loss_v_fn(data, ac)
        loss_v.backward()
        mpi_avg_grads(ac.v)
        vf_optimizer.step()

    # After the step: how far the policy moved, and how much the loss fell.
    loss_pi_new, pi_info = loss_pi_fn(data, ac)
    logger.store(
        LossPi=pi_l_old,
        LossV=v_l_old,
        KL=pi_info["kl"],
        Entropy=pi_info_old["ent"],
        DeltaLossPi=loss_pi_new.item() - pi_l_old,
        DeltaLossV=loss_v.item() - v_l_old,
    )
    ### END SOLUTION
