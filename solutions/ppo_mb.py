"""Lab: PPO as it is run in practice, on continuous control (minibatches, several epochs).

Complete the three functions below. The training loop
(``spinup_lite/algos/loop.py``) collects a rollout of ``steps_per_epoch``
steps (2048 by default), then calls ``update_rule`` once. Where the PPO-Clip
lab (``labs/ppo.py``) takes up to 80 full-batch steps on the policy and 80 on
the value function, this one does what the PPO paper's MuJoCo runs, OpenAI
Baselines' ppo2, CleanRL and Stable-Baselines3 do:

    for each of K = update_epochs passes over the rollout:
        for each minibatch (num_minibatches of them, a fresh shuffle per pass):
            normalise the minibatch's advantages
            loss = −L_clip + vf_coef · L_V − ent_coef · entropy
            one Adam step on both networks, the global gradient norm clipped

The clipped surrogate is PPO-Clip's (see ``labs/ppo.py``):

    r_t(θ) = π_θ(a_t|s_t) / π_old(a_t|s_t),
    L_clip = mean_t min( r_t A_t, clip(r_t, 1 − ε, 1 + ε) A_t ).

The value loss is half the squared error to the λ-return target R_t = A_t + V_old(s_t).
With ``clip_vloss`` it is clipped as in the paper's code: the new value may not
move more than ε from the value at collection time without the loss noticing,

    V_clip = V_old + clip(V_θ − V_old, −ε, ε),
    L_V    = ½ mean_t max( (V_θ − R_t)²,  (V_clip − R_t)² ).

Advantages are normalised per minibatch (to mean 0, std 1, with 1e-8 added to
the std; the std is torch's ``adv.std()``, the unbiased estimate, as CleanRL and
SB3 take it), not over the whole rollout: each step's weights then have the same
scale whatever the minibatch.

What is logged each update (the columns of the table):
    LossPi       loss_pi_fn's loss, −L_clip − ent_coef · mean entropy, on the whole rollout
                 before any step (advantages normalised over it)
    LossV        L_V on the whole rollout before any step
    DeltaLossPi  the same loss recomputed after the update, minus LossPi
    DeltaLossV   the same loss recomputed after the update, minus LossV
    KL           approximate KL(π_old ‖ π_θ) = mean(logp_old − logp) on the whole rollout
                 after the update
    Entropy      the policy's mean entropy (``ac.pi.entropy(pi)``) on the whole rollout before
                 any step
    ClipFrac     the fraction of steps whose ratio lies outside [1 − ε, 1 + ε], averaged
                 over every minibatch step

The batch ``data`` is a dict of float tensors (B steps in this process),
float32 in training and float64 in the grader (make new ones with ``zeros_like``
or no dtype). Don't write into them
(``data['adv'] -= ...`` changes the caller's batch): make new tensors, or add a key. They are:
    data['obs']   [B, obs_dim]  observations (normalised, with --norm_obs)
    data['act']   [B, act_dim] (Box actions) or [B] (Discrete actions)
    data['adv']   [B]  GAE-λ advantages, NOT normalised (normalise per minibatch)
    data['ret']   [B]  the λ-return targets, adv + val
    data['val']   [B]  V_old(s_t), the critic's estimate when the step was taken
    data['logp']  [B]  log π_old(a_t|s_t)

The actor-critic ``ac``:
    pi, logp = ac.pi(obs, act)   pi: a torch distribution; logp: [B]
    ac.pi.entropy(pi)            [B] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [B, act_dim] there)
    ac.v(obs)                    [B]
"""

import torch

from spinup_lite.mpi import mpi_avg_grads


def loss_pi_fn(data, ac, clip_ratio, ent_coef):
    """The clipped-surrogate loss with an entropy bonus, on one minibatch, and diagnostics.

    Normalise ``data['adv']`` over this batch first. Returns ``(loss_pi, pi_info)``:
    ``loss_pi = −L_clip − ent_coef · mean entropy``, a scalar tensor whose gradient reaches
    the actor; ``pi_info`` a dict of floats with ``kl`` (mean(logp_old − logp) on this
    minibatch), ``ent`` (the mean of ``ac.pi.entropy(pi)``) and ``cf`` (clip fraction).
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    ### BEGIN SOLUTION
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    pi, logp = ac.pi(obs, act)
    ratio = torch.exp(logp - logp_old)
    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv
    entropy = ac.pi.entropy(pi).mean()
    loss_pi = -torch.min(ratio * adv, clip_adv).mean() - ent_coef * entropy

    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)
    pi_info = dict(
        kl=(logp_old - logp).mean().item(),
        ent=entropy.item(),
        cf=clipped.float().mean().item(),
    )
    ### END SOLUTION
    return loss_pi, pi_info


def loss_v_fn(data, ac, clip_ratio, clip_vloss):
    """The value loss on one minibatch: ½ mean (V − ret)², clipped around ``data['val']``
    by ``clip_ratio`` when ``clip_vloss``. A scalar tensor."""
    obs, ret, val_old = data["obs"], data["ret"], data["val"]
    ### BEGIN SOLUTION
    v = ac.v(obs)
    loss = (v - ret) ** 2
    if clip_vloss:
        v_clipped = val_old + torch.clamp(v - val_old, -clip_ratio, clip_ratio)
        loss = torch.max(loss, (v_clipped - ret) ** 2)
    return 0.5 * loss.mean()
    ### END SOLUTION


def update_rule(
    data,
    optimizer,
    logger,
    ac,
    minibatches,
    update_epochs,
    clip_ratio,
    ent_coef,
    vf_coef,
    max_grad_norm,
    clip_vloss,
):
    """One PPO update: ``update_epochs`` passes of minibatch steps over the rollout.

    1. Record LossPi, LossV and Entropy on the whole rollout, before any step.
    2. For each pass, ``for idx in minibatches():`` (a fresh shuffle each call: a list of
       index tensors that cover the rollout once) take one step on the minibatch
       ``{k: v[idx] for k, v in data.items()}``: zero_grad; ``loss = loss_pi +
       vf_coef · loss_v``; backward; ``mpi_avg_grads(ac)``;
       clip the global gradient norm of every parameter to ``max_grad_norm``
       (``torch.nn.utils.clip_grad_norm_``); step.
    3. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=..., ClipFrac=...,
       DeltaLossPi=..., DeltaLossV=...)`` with floats (see the module docstring).
    """
    ### BEGIN SOLUTION
    with torch.no_grad():
        pi_l_old, pi_info_old = loss_pi_fn(data, ac, clip_ratio, ent_coef)
        v_l_old = loss_v_fn(data, ac, clip_ratio, clip_vloss)

    clip_fracs = []
    for _ in range(update_epochs):
        for idx in minibatches():
            mb = {k: v[idx] for k, v in data.items()}
            optimizer.zero_grad()
            loss_pi, pi_info = loss_pi_fn(mb, ac, clip_ratio, ent_coef)
            loss = loss_pi + vf_coef * loss_v_fn(mb, ac, clip_ratio, clip_vloss)
            loss.backward()
            mpi_avg_grads(ac)
            torch.nn.utils.clip_grad_norm_(ac.parameters(), max_grad_norm)
            optimizer.step()
            clip_fracs.append(pi_info["cf"])

    with torch.no_grad():
        pi_l_new, pi_info_new = loss_pi_fn(data, ac, clip_ratio, ent_coef)
        v_l_new = loss_v_fn(data, ac, clip_ratio, clip_vloss)
    logger.store(
        LossPi=pi_l_old.item(),
        LossV=v_l_old.item(),
        KL=pi_info_new["kl"],
        Entropy=pi_info_old["ent"],
        ClipFrac=sum(clip_fracs) / len(clip_fracs),
        DeltaLossPi=pi_l_new.item() - pi_l_old.item(),
        DeltaLossV=v_l_new.item() - v_l_old.item(),
    )
    ### END SOLUTION
