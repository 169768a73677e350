"""Mutant: value loss regresses on data['adv'] instead of ret."""

import torch

from spinup_lite.mpi import mpi_avg, mpi_avg_grads


def loss_pi_fn(data, ac, clip_ratio):
    """The PPO-Clip policy loss, and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with
    ``kl`` (approximate KL), ``ent`` (mean entropy) and ``cf`` (clip fraction).

    Hints: ``torch.exp`` for the ratio, ``torch.clamp(x, lo, hi)`` for the clip,
    ``torch.min(a, b)`` for the elementwise minimum, ``.mean()`` over the batch,
    and ``.item()`` to turn a 0-d tensor into a float for ``pi_info``.
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    pi, logp = ac.pi(obs, act)
    ratio = torch.exp(logp - logp_old)
    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv
    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()

    # Diagnostics only: floats, outside the graph.
    approx_kl = (logp_old - logp).mean().item()
    ent = pi.entropy().mean().item()
    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)
    clipfrac = clipped.float().mean().item()
    pi_info = dict(kl=approx_kl, ent=ent, cf=clipfrac)
    return loss_pi, pi_info


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["adv"]
    return ((ac.v(obs) - ret) ** 2).mean()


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
    3. ``train_v_iters`` value steps in the same way, with ``mpi_avg_grads(ac.v)``.
    4. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=..., ClipFrac=...,
       DeltaLossPi=..., DeltaLossV=..., StopIter=...)`` with floats.
    """
    pi_l_old, pi_info_old = loss_pi_fn(data, ac, clip_ratio)
    pi_l_old = pi_l_old.item()
    v_l_old = loss_v_fn(data, ac).item()

    for i in range(train_pi_iters):
        pi_optimizer.zero_grad()
        loss_pi, pi_info = loss_pi_fn(data, ac, clip_ratio)
        if mpi_avg(pi_info["kl"]) > 1.5 * target_kl:
            break  # early stopping: the policy moved far enough from π_k
        loss_pi.backward()
        mpi_avg_grads(ac.pi)
        pi_optimizer.step()

    for _ in range(train_v_iters):
        vf_optimizer.zero_grad()
        loss_v = loss_v_fn(data, ac)
        loss_v.backward()
        mpi_avg_grads(ac.v)
        vf_optimizer.step()

    logger.store(
        LossPi=pi_l_old,
        LossV=v_l_old,
        KL=pi_info["kl"],
        Entropy=pi_info_old["ent"],
        ClipFrac=pi_info["cf"],
        DeltaLossPi=loss_pi.item() - pi_l_old,
        DeltaLossV=loss_v.item() - v_l_old,
        StopIter=i,
    )
