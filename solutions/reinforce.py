"""Lab: REINFORCE, the Monte-Carlo policy gradient with no baseline.

Complete the three functions below. The training loop
(``spinup_lite/algos/loop.py``) collects an epoch of experience and hands
``update_rule`` the steps of the episodes that ended in it: an episode that the
epoch's end cut is dropped, since without a critic nothing can stand for the
rest of its return. ``update_rule`` takes one gradient step per epoch.

The policy gradient theorem with the return-to-go as the weight:

    ∇θ J(θ) = E[ Σ_t ∇θ log π_θ(a_t|s_t) G_t ],   G_t = Σ_{k≥t} γ^(k−t) r_k

where the sum runs to the end of t's own episode. The loss whose gradient is
−∇θ J on a batch of B steps is

    loss_pi = −mean_t( log π_θ(a_t|s_t) G_t ).

Only the rewards that come after a_t count ("to go"): the earlier ones are
noise that a_t could not have changed. VPG (``labs/vpg.py``) replaces G_t with
an advantage measured against a learned baseline V; the results/ plots show
what that buys.

What is logged each epoch (there is no critic, so no V columns):
    LossPi       the policy loss before the step
    DeltaLossPi  the policy loss recomputed after the step, minus LossPi
    KL           approximate KL(π_old ‖ π_new) = mean(logp_old − logp), after the step, with
                 logp_old = data['logp'], from the policy that collected the episodes
    Entropy      mean entropy (``ac.pi.entropy(pi)``) of the policy before the step

The batch ``data`` is a dict of float tensors, B steps of whole episodes, each
episode's steps in order, float32 in training and float64 in the grader (make new
ones with ``zeros_like`` or no dtype). Don't write into them
(``data['adv'] -= ...`` changes the caller's batch): make new tensors, or add a key. They are:
    data['obs']          [B, obs_dim]  observations (or [B] for a Discrete observation space)
    data['act']          [B] (Discrete actions) or [B, act_dim] (Box actions)
    data['rew']          [B]  rewards
    data['logp']         [B]  log π_old(a_t|s_t), from when the action was taken
    data['episode_end']  [B]  1.0 at the last step of each episode

The actor ``ac.pi``:
    pi, logp = ac.pi(obs, act)   pi: a torch distribution; logp: [B]
    ac.pi.entropy(pi)            [B] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [B, act_dim] there)
                                 (for pi_info and the log, pi.entropy().mean() is accepted too)
"""

import torch

from spinup_lite.mpi import mpi_avg_grads


def discounted_returns(data, gamma):
    """G_t, the discounted return-to-go within each episode: a [B] tensor."""
    rew, episode_end = data["rew"], data["episode_end"]
    ### BEGIN SOLUTION
    ret = torch.zeros_like(rew)
    future = 0.0
    for t in reversed(range(len(rew))):
        if episode_end[t] > 0:
            future = 0.0  # t is its episode's last step: nothing of the next one counts
        future = rew[t] + gamma * future
        ret[t] = future
    ### END SOLUTION
    return ret


def loss_pi_fn(data, ac):
    """The REINFORCE loss, and diagnostics.

    ``data['ret']`` holds G_t. Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar
    tensor whose gradient reaches the actor's parameters; ``pi_info`` a dict of
    floats with ``kl`` (approximate KL to the policy that collected the data) and
    ``ent`` (the mean over the batch of ``ac.pi.entropy(pi)``).
    """
    obs, act, ret, logp_old = data["obs"], data["act"], data["ret"], data["logp"]
    ### BEGIN SOLUTION
    pi, logp = ac.pi(obs, act)
    loss_pi = -(logp * ret).mean()

    # Diagnostics only: floats, outside the graph.
    pi_info = dict(kl=(logp_old - logp).mean().item(), ent=ac.pi.entropy(pi).mean().item())
    ### END SOLUTION
    return loss_pi, pi_info


def update_rule(data, pi_optimizer, logger, ac, gamma):
    """One REINFORCE update on the epoch's episodes.

    1. G_t (``discounted_returns``), into a batch with the rest of ``data`` as ``ret``.
    2. One policy step: zero_grad, loss_pi_fn, backward, ``mpi_avg_grads(ac.pi)``, step.
    3. ``logger.store(LossPi=..., KL=..., Entropy=..., DeltaLossPi=...)`` with floats.
    """
    ### BEGIN SOLUTION
    batch = dict(data, ret=discounted_returns(data, gamma))
    pi_optimizer.zero_grad()
    loss_pi, pi_info_old = loss_pi_fn(batch, ac)
    loss_pi.backward()
    mpi_avg_grads(ac.pi)
    pi_optimizer.step()

    with torch.no_grad():
        loss_pi_new, pi_info = loss_pi_fn(batch, ac)
    logger.store(
        LossPi=loss_pi.item(),
        KL=pi_info["kl"],
        Entropy=pi_info_old["ent"],
        DeltaLossPi=loss_pi_new.item() - loss_pi.item(),
    )
    ### END SOLUTION
