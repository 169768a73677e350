# Course staff: this file is generated from solutions/trpo.py by tools/make_labs.py.
# Edit the solution and regenerate; don't edit the lab by hand.
"""Lab: TRPO, Trust Region Policy Optimization (Schulman et al., 2015).

Complete the six functions below, each graded on its own. The training loop
(``spinup_lite/algos/loop.py``) collects an epoch of experience with the
current policy π_k, then calls ``update_rule`` once, handing it ``pi_old``,
π_k's action distribution on the batch.

The problem. With N steps collected by π_k and the policy's P parameters θ,

    maximise    L(θ)  = mean_t[ r_t(θ) A_t ]          r_t(θ) = π_θ(a_t|s_t) / π_k(a_t|s_t)
    subject to  KL̄(θ) = mean_t KL[ π_k(·|s_t) ‖ π_θ(·|s_t) ]  ≤  δ

PPO handles the constraint with a clip or a penalty and many small steps;
TRPO takes one step that respects it.

The model. Near θ_k, to second order in the step s = θ − θ_k:

    L(θ_k + s)   ≈  L(θ_k) + gᵀ s               g = ∇L(θ_k)          [P]
    KL̄(θ_k + s)  ≈  ½ sᵀ F s                    F = ∇²KL̄(θ_k)        [P, P]

KL̄ and its gradient are both 0 at θ_k (two equal distributions are as close
as can be), so its first term is the quadratic one. F, the Hessian of the
KL there, is the Fisher information matrix of the policy.

Why F⁻¹g. Maximising gᵀs subject to ½ sᵀFs ≤ δ (a Lagrange multiplier does
it) gives s ∝ F⁻¹g, the *natural gradient*. The plain gradient g is the
steepest direction when every parameter counts the same; F⁻¹g is the
steepest when distance is measured in how much the *policy* changes, which
is what the constraint limits. Parameters that barely move the policy get
large steps, and ones that move it a lot get small ones.

Why conjugate gradient. P is about 1,200 for CartPole's [32, 32] actor and
4,600 for Pendulum's [64, 64]: F has P² entries, and inverting it costs P³.
Conjugate gradient solves F x = g using only products F·v, and each of those
costs two backward passes through the KL: F·v = ∇( (∇KL̄)·v ). Ten
iterations give an x good enough to step along. CG needs F to be positive
definite; F is only semi-definite (some directions don't change the policy at
all), so it solves (F + damping·I) x = g instead.

Why that length. Along x, the step β x with ½ β² xᵀFx = δ reaches the edge of
the trust region in the model:

    s = √( 2δ / (xᵀ F x) ) · x

Here, as in Spinning Up, xᵀFx is taken with the same damped product that
conjugate gradient used, xᵀ(F + damping·I)x: one more call of
``fisher_vector_product(..., x, damping)``. The damping makes the step a
little shorter than the undamped model's.

Why a line search still. The model is only a model: the full step can break
the real constraint or fail to improve the real L. So try the steps
s, c·s, c²·s, ... (c = ``backtrack_coef``, 0.8) for at most
``backtrack_iters`` tries, keep the first with KL̄ ≤ δ *and* L no worse than at
θ_k (−L ≤ LossPi), and if none passes, keep θ_k.

A worked case, with δ = 0.01 and c = 0.8. Say the full step's real KL̄ is
0.020 (the model promised δ) and L improves on every try. While the KL is
close to quadratic it shrinks by c² = 0.64 a try: 0.020 at j = 0 and 0.0128 at
j = 1 both fail, 0.0082 at j = 2 passes, so θ = θ_k + 0.64 s and
BacktrackIters = 2. Had L got worse at j = 2, the search would go on to j = 3.

What is logged each epoch (the columns of the table). "Before" means before
the policy step; where a second reading is just as reasonable, the grader
accepts it too, and the reference logs the first:
    LossPi          −L (the surrogate loss) before the step
    LossV           the value loss before any value step
    DeltaLossPi     −L after the update minus LossPi (0 when no step was accepted)
    DeltaLossV      the value loss at the last value step (before it) minus LossV;
                    also accepted: recomputed after the loop
    KL              KL̄ after the update: of the accepted step, 0 when none was
    Entropy         mean entropy (``ac.pi.entropy(pi)``) of π_k (before the step)
    BacktrackIters  j, the number of times the step was shrunk before one was
                    accepted (0: the full step was); ``backtrack_iters`` when none
                    was; also accepted: ``backtrack_iters`` − 1 then, as Spinning Up logs it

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

``old`` (``pi_old``) is π_k's action distribution on data['obs'], outside the
autograd graph: a ``Categorical`` with batch shape [N] (Discrete actions) or a
``Normal`` with batch shape [N, act_dim] (Box actions).

The actor-critic ``ac``:
    pi, logp = ac.pi(obs, act)   pi: the same kind of distribution, for π_θ; logp: [N]
    pi, _ = ac.pi(obs)           just the distribution
    ac.pi.entropy(pi)            [N] the entropy of the whole action: for Box actions the
                                 sum over its dimensions (pi.entropy() is [N, act_dim] there)
                                 (for pi_info and the log, pi.entropy().mean() is accepted too)
    ac.v(obs)                    [N] value estimates
    ac.pi.parameters()           θ, the P numbers the natural gradient moves

The plumbing, from ``spinup_lite.flat``: ``flat_grad(y, params)`` is the
gradient of the scalar ``y`` as one [P] vector (``create_graph=True`` keeps it
differentiable); ``get_flat_params(ac.pi)`` reads θ as a [P] vector, and
``set_flat_params(ac.pi, theta)`` writes one back. Under MPI each process
holds its own batch: average g, F·v, and the line search's KL and loss over
the processes with ``mpi_avg``.
"""

import torch
from torch.distributions import kl_divergence

from spinup_lite.flat import flat_grad, get_flat_params, set_flat_params
from spinup_lite.mpi import mpi_avg, mpi_avg_grads


def loss_pi_fn(data, ac):
    """The surrogate loss −L(θ) = −mean(r_t A_t), and diagnostics.

    Returns ``(loss_pi, pi_info)``: ``loss_pi`` a scalar tensor whose gradient
    reaches the actor's parameters; ``pi_info`` a dict of floats with ``kl``
    (the sample estimate mean(logp_old − logp))
    and ``ent`` (the mean over the batch of ``ac.pi.entropy(pi)``, for π_θ).
    """
    obs, act, adv, logp_old = data["obs"], data["act"], data["adv"], data["logp"]
    # TODO: write loss_pi_fn here (the docstring says what it does).
    raise NotImplementedError("loss_pi_fn in labs/trpo.py is not written yet")
    return loss_pi, pi_info


def kl_fn(data, ac, old):
    """KL̄(θ): the mean exact KL[π_k ‖ π_θ] over the batch, a scalar tensor with gradient to θ.

    Hints: ``kl_divergence(old, pi)`` is [N] for Discrete actions and
    [N, act_dim] for Box actions, whose dimensions are independent: their KLs
    add up. Then ``.mean()`` over the batch.
    """
    # TODO: write kl_fn here (the docstring says what it does).
    raise NotImplementedError("kl_fn in labs/trpo.py is not written yet")


def fisher_vector_product(data, ac, old, v, damping):
    """(F + damping·I) v, with F = ∇²KL̄ at the current θ, never forming F.

    ``v`` is a [P] vector; so is the result. Differentiate twice: first ∇KL̄
    with ``create_graph=True`` (so that it can be differentiated again), then
    the gradient of the scalar (∇KL̄)·v, which is F v.
    """
    # TODO: write fisher_vector_product here (the docstring says what it does).
    raise NotImplementedError("fisher_vector_product in labs/trpo.py is not written yet")


def conjugate_gradient(Avp, b, iters):
    """x ≈ A⁻¹ b after exactly ``iters`` iterations of conjugate gradient, from x = 0.

    ``Avp(v)`` returns the product A v for a [P] vector ``v``; ``b`` is [P], and
    A is symmetric positive definite. Start from x = 0, r = b (the residual
    b − Ax) and p = b (the search direction). Each iteration:

        α = rᵀr / pᵀAp        x ← x + α p        r ← r − α Ap
        β = r_newᵀr_new / rᵀr                   p ← r_new + β p

    In exact arithmetic it solves a P×P system in P iterations. The reference,
    like Spinning Up, adds ε = 1e-8 to the two denominators, against a division
    by 0 once r is 0; without it is accepted too, and so is stopping early once
    rᵀr is below 1e-10: on the graded systems neither moves x by as much as the
    tolerance.

    A worked case: A = [[2, 0], [0, 1]], b = [1, 1]. Iteration 1: α = 2/3,
    x = [2/3, 2/3], r = [−1/3, 1/3], β = 1/9, p = [−2/9, 4/9]. Iteration 2:
    α = 3/4, x = [1/2, 1], the exact solution.
    """
    # TODO: write conjugate_gradient here (the docstring says what it does).
    raise NotImplementedError("conjugate_gradient in labs/trpo.py is not written yet")


def loss_v_fn(data, ac):
    """The value loss: mean-squared error between ``ac.v(obs)`` and ``ret``. A scalar tensor."""
    obs, ret = data["obs"], data["ret"]
    # TODO: write loss_v_fn here (the docstring says what it does).
    raise NotImplementedError("loss_v_fn in labs/trpo.py is not written yet")


def update_rule(
    data,
    vf_optimizer,
    logger,
    ac,
    pi_old,
    delta,
    cg_iters,
    damping,
    backtrack_coef,
    backtrack_iters,
    train_v_iters,
):
    """One TRPO update on the epoch's batch.

    1. Record the losses before updating (LossPi, LossV) and the entropy.
    2. g = ∇L at θ_k, a [P] vector (mind the sign: the loss is −L), ``mpi_avg``-ed.
    3. x ≈ F⁻¹g: ``cg_iters`` iterations of conjugate_gradient on
       v ↦ mpi_avg(fisher_vector_product(data, ac, pi_old, v, damping)).
    4. The full step s = √(2δ / xᵀFx) · x, with Fx from one more damped product
       (the same ``fvp`` as CG's: (F + damping·I) x).
    5. The line search, for j = 0, 1, ..., ``backtrack_iters`` − 1: set θ = θ_k + cʲ s
       and, without autograd, measure KL̄ and −L (each ``mpi_avg``-ed); stop at the
       first j with KL̄ ≤ δ and −L ≤ LossPi. If none passes, set θ back to θ_k.
    6. ``train_v_iters`` value steps: zero_grad, loss_v_fn, backward,
       ``mpi_avg_grads(ac.v)``, step.
    7. ``logger.store(LossPi=..., LossV=..., KL=..., Entropy=..., DeltaLossPi=...,
       DeltaLossV=..., BacktrackIters=j)`` with floats (ints for j).
    """
    # TODO: write update_rule here (the docstring says what it does).
    raise NotImplementedError("update_rule in labs/trpo.py is not written yet")
