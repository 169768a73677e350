# Course staff: this file is generated from solutions/a2c.py by tools/make_labs.py.
# Edit the solution and regenerate; don't edit the lab by hand.
"""Lab: A2C, the synchronous advantage actor-critic update rule.

Complete the four functions below. The training loop
(``spinup_lite/algos/loop.py``) steps N copies of the env together
(``--num_envs``, 8 by default). Every ``n_steps`` steps of each (5 by default)
it hands ``update_rule`` that rollout, T = n_steps steps of N envs, and
``update_rule`` takes one gradient step. An epoch of 4000 steps is 100 updates,
each on 40 fresh steps: many small steps on fresh data, where PPO takes a few
large ones on a big batch.

**The n-step return** is the critic's target, and the advantage is measured
against it. For each step t of each env, look ahead to the end of its path in
this rollout, at step t_end ≤ T − 1:

    R_t = r_t + γ r_{t+1} + ... + γ^(t_end − t) r_t_end + γ^(t_end − t + 1) V(s_{t_end + 1})

computed backwards, one step at a time, as

    R_t = r_t + γ (1 − terminated_t) · (next_val_t    if done_t
                                        R_{t+1}       otherwise)

A path ends (``done``) where its episode ended, or where the rollout does: an
episode cut by its time limit, or by the end of the rollout, bootstraps from the
critic's value of the state that came next; a terminated one from nothing, since
nothing comes after a terminal state. That mask is A2C's classic bug, which is
why the returns are yours to write here and not the core's (which computes
PPO's and VPG's): bootstrap through a terminal state and the critic learns that
falling over is worth V(s) more than it is.

**The losses**, on the rollout's T·N steps flattened into one batch:

    A_t     = R_t − data['val'][t]        (V(s_t) as the rollout recorded it: no gradient)
    loss_pi = −mean(log π(a_t|s_t) A_t) − ent_coef · mean(H[π(·|s_t)])
    loss_v  = mean((V(s_t) − R_t)²)
    loss    = loss_pi + vf_coef · loss_v

where H[π(·|s_t)] is the entropy of the whole action, ``ac.pi.entropy(pi)`` (a Box
action's dimensions summed, as Stable-Baselines3 and CleanRL take it).

**One step on both networks**: one RMSprop optimiser holds the parameters of
the actor and the critic (``optimizer``), so the two losses are summed, with
vf_coef weighing the critic's, and the global gradient norm over both networks
is clipped to ``max_grad_norm`` before the step, as Stable-Baselines3 and the
A2C paper do. The networks stay separate: the sum only shares the step.

What is logged at each update (the epoch's row averages them over its updates):
    LossPi       loss_pi before the step (entropy bonus included)
    LossV        loss_v before the step
    DeltaLossPi  loss_pi recomputed after the step, minus LossPi
    DeltaLossV   loss_v recomputed after the step, minus LossV
    KL           approximate KL(π_old ‖ π_new) = mean(logp_old − logp), after the step, with
                 logp_old = data['logp'], from the policy that collected the rollout
    Entropy      mean entropy (``ac.pi.entropy(pi)``) of the policy before the step

The rollout ``data`` is a dict of float tensors, [T, N] (T = n_steps steps of N envs),
float32 in training and float64 in the grader (make new ones with ``zeros_like``
or no dtype). Don't write into them
(``data['adv'] -= ...`` changes the caller's batch): make new tensors, or add a key. They are:
    data['obs']         [T, N, obs_dim]  observations (or [T, N] for a Discrete space)
    data['act']         [T, N] (Discrete actions) or [T, N, act_dim] (Box actions)
    data['rew']         [T, N]  rewards
    data['val']         [T, N]  V(s_t), from when the action was taken
    data['logp']        [T, N]  log π_old(a_t|s_t)
    data['next_val']    [T, N]  V(s_{t+1}) of the state that came next (where an episode
                                ended, its final state: a terminal one's value must not count)
    data['terminated']  [T, N]  1.0 where the episode terminated at step t
    data['done']        [T, N]  1.0 where a path ends at step t: its episode ended there,
                                or the rollout does (t = T − 1)

The loss functions get one flat batch of B = T·N steps, made by update_rule:
    batch['obs'] [B, obs_dim], batch['act'] [B] or [B, act_dim], and [B]:
    batch['adv'] (not normalised), batch['ret'], batch['logp']

The actor-critic ``ac``:
    pi, logp = ac.pi(obs, act)   pi: a torch distribution; logp: [B]
    ac.pi.entropy(pi)            [B] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [B, act_dim] there)
    ac.v(obs)                    [B] value estimates
"""

import torch

from spinup_lite.mpi import mpi_avg_grads


def n_step_returns(data, gamma):
    """The n-step returns R_t, bootstrapped as the module docstring says: a [T, N] tensor."""
    rew, next_val = data["rew"], data["next_val"]
    terminated, done = data["terminated"], data["done"]
    # TODO: write n_step_returns here (the docstring says what it does).
    raise NotImplementedError("n_step_returns in labs/a2c.py is not written yet")
    return ret


def loss_pi_fn(data, ac, ent_coef):
    """The policy-gradient loss with an entropy bonus, and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with ``kl``
    (approximate KL to the policy that collected the data)
    and ``ent`` (the mean over the batch of ``ac.pi.entropy(pi)``).
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    # TODO: write loss_pi_fn here (the docstring says what it does).
    raise NotImplementedError("loss_pi_fn in labs/a2c.py is not written yet")
    return loss_pi, pi_info


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["ret"]
    # TODO: write loss_v_fn here (the docstring says what it does).
    raise NotImplementedError("loss_v_fn in labs/a2c.py is not written yet")


def update_rule(data, optimizer, logger, ac, gamma, ent_coef, vf_coef, max_grad_norm):
    """One A2C update on a rollout of T steps of N envs.

    1. The n-step returns R (``n_step_returns``), the advantages A = R − data['val'],
       and the flat batch of the module docstring.
    2. One step: zero_grad; loss = loss_pi + vf_coef · loss_v; backward;
       ``mpi_avg_grads(ac)``; ``torch.nn.utils.clip_grad_norm_`` over all of
       ``ac.parameters()`` to ``max_grad_norm``; step.
    3. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=..., DeltaLossPi=...,
       DeltaLossV=...)`` with floats.
    """
    # TODO: write update_rule here (the docstring says what it does).
    raise NotImplementedError("update_rule in labs/a2c.py is not written yet")
