"""Alternative (correct): torch.mean(-(logp * adv)) and F.mse_loss for the value loss."""

import torch
import torch.nn.functional as F

from spinup_lite.mpi import mpi_avg_grads


def loss_pi_fn(data, ac):
    """The policy-gradient loss, and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with ``kl``
    (approximate KL to the policy that collected the data) and ``ent`` (mean entropy).
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    pi, logp = ac.pi(obs, act)
    loss_pi = torch.mean(-(logp * adv))

    # Diagnostics only: floats, outside the graph.
    approx_kl = (logp_old - logp).mean().item()
    ent = pi.entropy().mean().item()
    pi_info = dict(kl=approx_kl, ent=ent)
    return loss_pi, pi_info


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["ret"]
    return F.mse_loss(ac.v(obs), ret)


def update_rule(data, pi_optimizer, vf_optimizer, logger, ac, train_v_iters):
    """One VPG update on the epoch's batch.

    1. Record the losses before updating (LossPi, LossV, and the entropy).
    2. One policy step: zero_grad, loss_pi_fn, backward, ``mpi_avg_grads(ac.pi)``, step.
    3. ``train_v_iters`` value steps: zero_grad, loss_v_fn, backward,
       ``mpi_avg_grads(ac.v)``, step.
    4. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=...,
       DeltaLossPi=..., DeltaLossV=...)`` with floats.
    """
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
