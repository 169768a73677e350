"""Source of the lecture notebook "One-step actor-critic, by hand".

tools/make_notebooks.py builds notebooks/actor_critic_by_hand.ipynb (the student
version) and notebooks/solutions/actor_critic_by_hand.ipynb from this file; edit
this file, never the notebooks. Running it as a script (python <this file>)
runs the solution top to bottom.

Answer variables. Each solution region assigns one of them; the student version
replaces the region by ``<name> = None  # TODO``. A grader reads these names,
not cell positions, so they are part of the notebook's interface:

    name              quantity                                   expected
    q_s0_a0           Q_w(s0, a0) = w0ᵀx(s0)                       0.8
    q_s1_a1           Q_w(s1, a1) = w1ᵀx(s1)                       0.0
    delta             δ = r1 + γ Q_w(s1, a1) − Q_w(s0, a0)         −0.8
    grad_w0           ∇_{w0} Q_w(s0, a0)                           (1, 0)
    grad_w1           ∇_{w1} Q_w(s0, a0)                           (0, 0)
    w0_new            w0 + α δ ∇_{w0} Q_w(s0, a0)                  (0.72, 1)
    w1_new            w1 + α δ ∇_{w1} Q_w(s0, a0)                  (0.4, 0)
    grad_log_pi       ∇θ ln π(a0|s0) = −σ(θᵀx(s0)) x(s0)           (−0.731059, 0)
    theta_new         θ + α I δ ∇θ ln π(a0|s0)                     (1.058485, 0.5)
    v_delta           δ with v̂(s, w) = wᵀx(s), w = (0.8, 1)        0.1
    w_new             w + α δ ∇_w v̂(s0, w)                         (0.81, 1)
    v_theta_new       θ + α I δ ∇θ ln π(a0|s0), that δ             (0.992689, 0.5)
    whatif_delta      δ of part 1 with a0 = 1                      −0.4
    whatif_theta_new  θ after the part 1 step with a0 = 1          (0.989242, 0.5)
"""

# %% [markdown]
# # One-step actor-critic, by hand
#
# One transition, one step of the one-step actor-critic algorithm, every number worked out by
# hand: first with an action-value critic $Q_w$ (the course's exercise), then with a
# state-value critic $\hat v$ (the algorithm as Sutton & Barto write it), then once more with
# the other action.
#
# **How to work.** Each step names one quantity. Work it out on paper, then type your number
# (or your numpy expression) in place of `None` in the cell below the step, and run the check
# cell that follows.
#
# **What the checks do.** While an answer is still `None`, its check prints
# `not answered yet: <name>` and moves on, so the whole notebook runs from top to bottom
# (*Run All*) at any time and shows which answers are missing. Once you have answered, the
# check compares your value with the answer (to about $10^{-3}$, and vectors with their
# shape): a wrong answer stops with an `AssertionError` that says what the quantity is made
# of; a right one prints `ok: <name>`. The checks compare a fingerprint (a hash) of your
# rounded value with the answer's, so this notebook does not contain the answers.
#
# **Keep the names.** A grader reads the variables by name, wherever their cells end up:
# `q_s0_a0`, `q_s1_a1`, `delta`, `grad_w0`, `grad_w1`, `w0_new`, `w1_new`, `grad_log_pi`,
# `theta_new` (part 1), `v_delta`, `w_new`, `v_theta_new` (part 2), `whatif_delta`,
# `whatif_theta_new` (part 3). Numbers are floats, vectors numpy arrays of length 2.
#
# *Course staff: this notebook is generated from `notebooks/source/actor_critic_by_hand.py`
# by `tools/make_notebooks.py`; edit the source, not the notebook.*

# %% [markdown]
# ## The problem
#
# An environment with two actions, $a \in \{0, 1\}$, and a 2-d state representation
# $x(s) \in \mathbb{R}^2$.
#
# **Policy**, a logistic (sigmoid) policy:
# $$\pi_\theta(a = 1 \mid s) = \sigma\big(\theta^\top x(s)\big)
#   = \frac{1}{1 + e^{-\theta^\top x(s)}}, \qquad
#   \pi_\theta(a = 0 \mid s) = 1 - \sigma\big(\theta^\top x(s)\big).$$
#
# **Action-value approximators**, one weight vector per action:
# $$Q_w(s, a = 0) = w_0^\top x(s), \qquad Q_w(s, a = 1) = w_1^\top x(s).$$
#
# **Given**
#
# - $w_0 = (0.8,\ 1)^\top$, $w_1 = (0.4,\ 0)^\top$, $\theta_0 = (1,\ 0.5)^\top$;
# - $\alpha_w = \alpha_\theta = \alpha = 0.1$ and $\gamma = 0.9$;
# - the transition $x(s_0) = (1,\ 0)^\top$, $a_0 = 0$, $r_1 = 0$, $x(s_1) = (0,\ 1)^\top$,
#   $a_1 = 1$.
#
# **Task.** Compute the new $w_0$, $w_1$ and $\theta$ after this transition with the one-step
# actor-critic algorithm.

# %% [markdown]
# ## The algorithm
#
# Sutton & Barto (*Reinforcement Learning: An Introduction*, 2nd ed., §13.5), episodic:
#
# $$
# \begin{array}{|l|}
# \hline
# \textbf{One-step Actor-Critic (episodic), for estimating } \pi_\theta \approx \pi_* \\
# \hline
# \text{Input: a differentiable policy parameterization } \pi(a \mid s, \theta) \\
# \text{Input: a differentiable state-value function parameterization }
#   \hat v(s, \mathbf{w}) \\
# \text{Parameters: step sizes } \alpha^{\theta} > 0,\ \alpha^{\mathbf{w}} > 0 \\
# \text{Initialize policy parameter } \theta \in \mathbb{R}^{d'}
#   \text{ and state-value weights } \mathbf{w} \in \mathbb{R}^{d}
#   \text{ (e.g., to } \mathbf{0}) \\
# \text{Loop forever (for each episode):} \\
# \quad \text{Initialize } S \text{ (first state of episode)} \\
# \quad I \leftarrow 1 \\
# \quad \text{Loop while } S \text{ is not terminal (for each time step):} \\
# \qquad A \sim \pi(\cdot \mid S, \theta) \\
# \qquad \text{Take action } A, \text{ observe } S', R \\
# \qquad \delta \leftarrow R + \gamma \hat v(S', \mathbf{w}) - \hat v(S, \mathbf{w})
#   \quad (\text{if } S' \text{ is terminal, then } \hat v(S', \mathbf{w}) \doteq 0) \\
# \qquad \mathbf{w} \leftarrow \mathbf{w} + \alpha^{\mathbf{w}} \delta
#   \nabla \hat v(S, \mathbf{w}) \\
# \qquad \theta \leftarrow \theta + \alpha^{\theta} I \delta \nabla \ln \pi(A \mid S, \theta) \\
# \qquad I \leftarrow \gamma I \\
# \qquad S \leftarrow S' \\
# \hline
# \end{array}
# $$
#
# **With $Q_w$ in place of $\hat v$** (parts 1 and 3) the step for our transition reads
#
# $$\delta = r_1 + \gamma\, Q_w(s_1, a_1) - Q_w(s_0, a_0),$$
# $$w_{a_0} \leftarrow w_{a_0} + \alpha\, \delta\, \nabla_{w_{a_0}} Q_w(s_0, a_0)
#   \quad \text{(only the weights of the action taken have a nonzero gradient)},$$
# $$\theta \leftarrow \theta + \alpha\, I\, \delta\, \nabla_\theta \ln \pi(a_0 \mid s_0),
#   \qquad I = 1 \text{ at the first step.}$$

# %% [markdown]
# The given values, as numpy arrays. Run this cell first.

# %%
import numpy as np

from spinup_lite.answers import check_form  # noqa: F401 - the student version's checks

w0 = np.array([0.8, 1.0])  # Q_w(s, a=0) = w0ᵀx(s)
w1 = np.array([0.4, 0.0])  # Q_w(s, a=1) = w1ᵀx(s)
theta = np.array([1.0, 0.5])  # θ0: π(a=1|s) = σ(θᵀx(s))
alpha, gamma = 0.1, 0.9
x_s0, a0, r1, x_s1, a1 = np.array([1.0, 0.0]), 0, 0.0, np.array([0.0, 1.0]), 1
I = 1.0  # the algorithm box's I, which is 1 at the first step

TOL = 1e-3


def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


def answered(name):
    """True once ``name`` holds an answer; while it is still None, say so and return False."""
    if globals().get(name) is None:
        print(f"not answered yet: {name}")
        return False
    return True


def close(value, expected):
    """``value`` equals ``expected`` within TOL, with the same shape (a number or a vector)."""
    value, expected = np.asarray(value, dtype=float), np.asarray(expected, dtype=float)
    return value.shape == expected.shape and np.allclose(value, expected, atol=TOL)


# %% [markdown]
# ## Part 1: the action-value critic $Q_w$
#
# ### Step 1: the critic's estimate of where we were, $Q_w(s_0, a_0)$
#
# $Q_w(s_0, a_0) = w_{a_0}^\top x(s_0)$: the weight vector of the action that was taken,
# $a_0$, times the features of $s_0$. A number.

# %%
### BEGIN SOLUTION
q_s0_a0 = w0 @ x_s0  # a0 = 0: the weights of action 0
### END SOLUTION

# %%
if answered("q_s0_a0"):
    assert close(q_s0_a0, 0.8), (
        f"q_s0_a0 = {q_s0_a0!r}: a0 = 0, so Q_w(s0, a0) = w0ᵀx(s0), "
        "the weights of action 0 times the features of s0"
    )
    print("ok: q_s0_a0")

# %% [markdown]
# ### Step 2: the estimate of where we went, $Q_w(s_1, a_1)$
#
# The next state $s_1$ and the next action $a_1$ (the one the policy picks there):
# $Q_w(s_1, a_1) = w_{a_1}^\top x(s_1)$. A number.

# %%
### BEGIN SOLUTION
q_s1_a1 = w1 @ x_s1  # a1 = 1: the weights of action 1
### END SOLUTION

# %%
if answered("q_s1_a1"):
    assert close(q_s1_a1, 0.0), (
        f"q_s1_a1 = {q_s1_a1!r}: a1 = 1, so Q_w(s1, a1) = w1ᵀx(s1), "
        "the weights of action 1 (not action 0) times the features of s1"
    )
    print("ok: q_s1_a1")

# %% [markdown]
# ### Step 3: the TD error $\delta$
#
# $\delta = r_1 + \gamma\, Q_w(s_1, a_1) - Q_w(s_0, a_0)$: what the transition says the
# value was, minus what the critic expected. A number.

# %%
### BEGIN SOLUTION
delta = r1 + gamma * q_s1_a1 - q_s0_a0
### END SOLUTION

# %%
if answered("delta"):
    assert close(delta, -0.8), (
        f"delta = {delta!r}: δ = r1 + γ·Q_w(s1, a1) − Q_w(s0, a0), "
        "the target r1 + γ·Q_w(s1, a1) minus the estimate Q_w(s0, a0)"
    )
    print("ok: delta")

# %% [markdown]
# ### Step 4: the critic's gradients, $\nabla_{w_0} Q_w(s_0, a_0)$ and $\nabla_{w_1} Q_w(s_0, a_0)$
#
# The critic's update moves its weights along the gradient of its estimate at the state and
# action the TD error is about, $Q_w(s_0, a_0)$. It is linear in the weights, so each gradient
# is either $x(s_0)$ or the zero vector. Two vectors of length 2, one per cell.

# %%
### BEGIN SOLUTION
grad_w0 = x_s0  # Q_w(s0, a0) = w0ᵀx(s0) depends on w0 through x(s0)
### END SOLUTION

# %%
if answered("grad_w0"):
    assert close(grad_w0, [1.0, 0.0]), (
        f"grad_w0 = {grad_w0!r}: Q_w(s0, a0) = w0ᵀx(s0) (a0 = 0), and the gradient of wᵀx "
        "with respect to w is x; a vector of length 2"
    )
    print("ok: grad_w0")

# %%
### BEGIN SOLUTION
grad_w1 = np.zeros(2)  # Q_w(s0, a0) does not involve w1 at all
### END SOLUTION

# %%
if answered("grad_w1"):
    assert close(grad_w1, [0.0, 0.0]), (
        f"grad_w1 = {grad_w1!r}: Q_w(s0, a0) with a0 = 0 is w0ᵀx(s0); "
        "does it depend on w1? a vector of length 2"
    )
    print("ok: grad_w1")

# %% [markdown]
# ### Step 5: the new critic weights
#
# $w_0 \leftarrow w_0 + \alpha\, \delta\, \nabla_{w_0} Q_w(s_0, a_0)$ and the same for $w_1$.
# Two vectors, one per cell.

# %%
### BEGIN SOLUTION
w0_new = w0 + alpha * delta * grad_w0
### END SOLUTION

# %%
if answered("w0_new"):
    assert close(w0_new, [0.72, 1.0]), (
        f"w0_new = {w0_new!r}: w0 + α·δ·∇_{{w0}}Q_w(s0, a0), with δ from step 3 "
        "and the gradient from step 4"
    )
    print("ok: w0_new")

# %%
### BEGIN SOLUTION
w1_new = w1 + alpha * delta * grad_w1
### END SOLUTION

# %%
if answered("w1_new"):
    assert close(w1_new, [0.4, 0.0]), (
        f"w1_new = {w1_new!r}: w1 + α·δ·∇_{{w1}}Q_w(s0, a0); "
        "the action taken was a0 = 0, so what does the gradient of step 4 do to w1?"
    )
    print("ok: w1_new")

# %% [markdown]
# ### Step 6: the score, $\nabla_\theta \ln \pi(a_0 \mid s_0)$
#
# Write $z = \theta^\top x(s)$, so $\pi(1 \mid s) = \sigma(z)$ and $\nabla_\theta z = x(s)$.
# The sigmoid's derivative is $\sigma'(z) = \sigma(z)\,\big(1 - \sigma(z)\big)$. By the chain
# rule,
#
# $$\nabla_\theta \ln \pi(1 \mid s) = \nabla_\theta \ln \sigma(z)
#   = \frac{\sigma(z)\,(1 - \sigma(z))}{\sigma(z)}\, x(s) = \big(1 - \sigma(z)\big)\, x(s),$$
#
# $$\nabla_\theta \ln \pi(0 \mid s) = \nabla_\theta \ln\big(1 - \sigma(z)\big)
#   = \frac{-\sigma(z)\,(1 - \sigma(z))}{1 - \sigma(z)}\, x(s) = -\sigma(z)\, x(s).$$
#
# Both are "(the action's indicator minus the probability of action 1) times $x(s)$":
# $\nabla_\theta \ln \pi(a \mid s) = \big(a - \sigma(z)\big)\, x(s)$.
#
# Here $a_0 = 0$ and $z = \theta_0^\top x(s_0) = 1$ (the notebook defines `sigmoid`). A
# vector of length 2.

# %%
### BEGIN SOLUTION
grad_log_pi = -sigmoid(theta @ x_s0) * x_s0  # a0 = 0: −σ(θᵀx(s0)) x(s0)
### END SOLUTION

# %%
if answered("grad_log_pi"):
    assert close(grad_log_pi, [-0.7311, 0.0]), (
        f"grad_log_pi = {grad_log_pi!r}: for a = 0, ∇θ ln π(0|s) = −σ(θᵀx(s))·x(s); "
        "here θᵀx(s0) = 1"
    )
    print("ok: grad_log_pi")

# %% [markdown]
# ### Step 7: the new policy parameters
#
# $\theta \leftarrow \theta + \alpha\, I\, \delta\, \nabla_\theta \ln \pi(a_0 \mid s_0)$,
# with $I = 1$. A vector of length 2.

# %%
### BEGIN SOLUTION
theta_new = theta + alpha * I * delta * grad_log_pi
### END SOLUTION

# %%
if answered("theta_new"):
    assert close(theta_new, [1.0585, 0.5]), (
        f"theta_new = {theta_new!r}: θ + α·I·δ·∇θ ln π(a0|s0), with I = 1, δ from step 3 "
        "and the score from step 6 (mind the two minus signs)"
    )
    print("ok: theta_new")

# %% [markdown solution]
# So $w_0 = (0.72,\ 1)^\top$, $w_1 = (0.4,\ 0)^\top$ is unchanged, and
# $\theta = (1.0585,\ 0.5)^\top$: only the first components move, because $x(s_0) = (1, 0)$.
# The critic expected $0.8$ and got $0$, so $\delta < 0$: action 0 turned out worse than
# expected, and the actor makes it less likely in $s_0$ ($\pi(0 \mid s_0)$ goes from
# $0.269$ to $0.258$).

# %% [markdown solution]
# ### Cross-check with autograd
#
# The same step in torch: the policy is a `Bernoulli` distribution with logit $\theta^\top x$,
# the critic a weight matrix whose row $a$ is $w_a$. Autograd takes every gradient, so nothing
# here uses the formulas above; every number must match the hand calculation.

# %% [solution]
import torch
from torch.distributions import Bernoulli


def autograd_step(a0, critic):
    """One step of the algorithm box for the given transition, with autograd's gradients.

    critic="q": Q_w(s, a) = w_aᵀx(s), weights W of shape (2, 2) with row a = w_a (parts 1, 3);
    critic="v": v̂(s, w) = wᵀx(s), weights W = w (part 2).
    """
    X0, X1 = torch.tensor(x_s0), torch.tensor(x_s1)
    th = torch.tensor(theta, requires_grad=True)
    if critic == "q":
        W = torch.tensor(np.stack([w0, w1]), requires_grad=True)
        value_s0, value_s1 = W[a0] @ X0, W[a1] @ X1
    else:
        W = torch.tensor(w, requires_grad=True)
        value_s0, value_s1 = W @ X0, W @ X1
    d = (r1 + gamma * value_s1 - value_s0).detach()  # δ is a number: not differentiated
    value_s0.backward()  # W.grad: the gradient of the critic's estimate at s0
    log_pi = Bernoulli(logits=th @ X0).log_prob(torch.tensor(float(a0)))
    log_pi.backward()  # th.grad: ∇θ ln π(a0|s0)
    with torch.no_grad():
        out = dict(
            value_s0=value_s0,
            value_s1=value_s1,
            delta=d,
            grad_w=W.grad,
            w_new=W + alpha * d * W.grad,
            grad_log_pi=th.grad,
            theta_new=th + alpha * I * d * th.grad,
        )
    return {key: value.detach().numpy() for key, value in out.items()}


def compare(pairs):
    """Assert that each answer variable equals autograd's number, and print both."""
    for name, reference in pairs.items():
        mine = np.asarray(globals()[name], dtype=float)
        assert mine.shape == reference.shape and np.allclose(mine, reference, atol=1e-12), (
            f"{name}: by hand {mine}, autograd {reference}"
        )
        print(f"{name:17} by hand {np.round(mine, 6)!s:22} autograd {np.round(reference, 6)}")


ref = autograd_step(a0=0, critic="q")
compare(
    {
        "q_s0_a0": ref["value_s0"],
        "q_s1_a1": ref["value_s1"],
        "delta": ref["delta"],
        "grad_w0": ref["grad_w"][0],
        "grad_w1": ref["grad_w"][1],
        "w0_new": ref["w_new"][0],
        "w1_new": ref["w_new"][1],
        "grad_log_pi": ref["grad_log_pi"],
        "theta_new": ref["theta_new"],
    }
)

# %% [markdown]
# ## Part 2: the state-value critic $\hat v(s, \mathbf{w}) = \mathbf{w}^\top x(s)$
#
# Now the algorithm exactly as the box writes it: one weight vector for the critic, which
# estimates the value of a *state*, whatever the action. Take $\mathbf{w} = (0.8,\ 1)^\top$
# (the numbers of $w_0$), the same $\theta_0$, $\alpha$, $\gamma$ and the same transition.
# Then $\hat v(s_0, \mathbf{w}) = \mathbf{w}^\top x(s_0)$,
# $\hat v(s_1, \mathbf{w}) = \mathbf{w}^\top x(s_1)$ and
# $\nabla_{\mathbf{w}} \hat v(s_0, \mathbf{w}) = x(s_0)$.

# %%
w = np.array([0.8, 1.0])  # v̂(s, w) = wᵀx(s)

# %% [markdown]
# $\delta = r_1 + \gamma\, \hat v(s_1, \mathbf{w}) - \hat v(s_0, \mathbf{w})$. A number.

# %%
### BEGIN SOLUTION
v_delta = r1 + gamma * (w @ x_s1) - w @ x_s0
### END SOLUTION

# %%
if answered("v_delta"):
    assert close(v_delta, 0.1), (
        f"v_delta = {v_delta!r}: δ = r1 + γ·v̂(s1, w) − v̂(s0, w) with v̂(s, w) = wᵀx(s); "
        "no action enters it"
    )
    print("ok: v_delta")

# %% [markdown]
# $\mathbf{w} \leftarrow \mathbf{w}
#   + \alpha\, \delta\, \nabla_{\mathbf{w}} \hat v(s_0, \mathbf{w})$. A vector of length 2.

# %%
### BEGIN SOLUTION
w_new = w + alpha * v_delta * x_s0
### END SOLUTION

# %%
if answered("w_new"):
    assert close(w_new, [0.81, 1.0]), (
        f"w_new = {w_new!r}: w + α·δ·∇_w v̂(s0, w), where ∇_w v̂(s0, w) = x(s0) and δ is v_delta"
    )
    print("ok: w_new")

# %% [markdown]
# $\theta \leftarrow \theta + \alpha\, I\, \delta\, \nabla_\theta \ln \pi(a_0 \mid s_0)$ with
# this $\delta$. The score is the one of step 6: the policy has not changed. A vector of
# length 2.

# %%
### BEGIN SOLUTION
v_theta_new = theta + alpha * I * v_delta * grad_log_pi
### END SOLUTION

# %%
if answered("v_theta_new"):
    assert close(v_theta_new, [0.9927, 0.5]), (
        f"v_theta_new = {v_theta_new!r}: θ + α·I·δ·∇θ ln π(a0|s0) with δ = v_delta "
        "and the score of step 6"
    )
    print("ok: v_theta_new")

# %% [markdown solution]
# **How the two versions differ.** With $\hat v$ the critic judges a *state*: its TD error
# $\delta = r_1 + \gamma \hat v(s_1) - \hat v(s_0)$ needs no action at all, and, to the extent
# that $\hat v \approx v_\pi$, it is a one-sample estimate of the advantage
# $q_\pi(s_0, a_0) - v_\pi(s_0)$: how much better $a_0$ was than the policy's average in $s_0$.
# That is what the actor's step should be scaled by, and here it is positive ($+0.1$), so
# $a_0 = 0$ becomes more likely and $\theta_1$ goes *down* (to $0.9927$). With $Q_w$ the
# critic judges a state *and an action*: $\delta$ needs the next action $a_1$ (a SARSA-style
# target), and only the weights of the action taken learn. Its $\delta$ is the critic's error
# about $Q(s_0, a_0)$, not an advantage: if $Q_w$ were exact it would average to zero whatever
# $a_0$ was worth, so the actor's step follows the critic's mistakes. Here it is $-0.8$, and
# $\theta_1$ goes *up*. Same transition, opposite steps for the actor. That is why the usual
# Q actor-critic scales the actor's step by $Q_w(s_0, a_0)$, or by an advantage
# $Q_w - \hat v$, and uses $\delta$ only to train the critic.

# %% [solution]
ref = autograd_step(a0=0, critic="v")
compare({"v_delta": ref["delta"], "w_new": ref["w_new"], "v_theta_new": ref["theta_new"]})

# %% [markdown]
# ## Part 3: what if $a_0 = 1$?
#
# Back to the $Q_w$ critic of part 1, with its original weights, and the same transition
# except that the agent took action $a_0 = 1$ in $s_0$. Now $Q_w(s_0, a_0) = w_1^\top x(s_0)$
# and the score is $\nabla_\theta \ln \pi(1 \mid s_0) = \big(1 - \sigma(\theta^\top x(s_0))\big)
# x(s_0)$. First $\delta$ (a number):

# %%
### BEGIN SOLUTION
whatif_delta = r1 + gamma * (w1 @ x_s1) - w1 @ x_s0
### END SOLUTION

# %%
if answered("whatif_delta"):
    assert close(whatif_delta, -0.4), (
        f"whatif_delta = {whatif_delta!r}: δ = r1 + γ·Q_w(s1, a1) − Q_w(s0, a0), "
        "and now a0 = 1, so Q_w(s0, a0) = w1ᵀx(s0)"
    )
    print("ok: whatif_delta")

# %% [markdown]
# then the new $\theta$ (a vector of length 2):

# %%
### BEGIN SOLUTION
whatif_theta_new = theta + alpha * I * whatif_delta * (1 - sigmoid(theta @ x_s0)) * x_s0
### END SOLUTION

# %%
if answered("whatif_theta_new"):
    assert close(whatif_theta_new, [0.9892, 0.5]), (
        f"whatif_theta_new = {whatif_theta_new!r}: θ + α·I·δ·∇θ ln π(1|s0), "
        "with ∇θ ln π(1|s) = (1 − σ(θᵀx(s)))·x(s) and δ = whatif_delta"
    )
    print("ok: whatif_theta_new")

# %% [markdown solution]
# **The sign of the step.** $\delta$ is negative again ($-0.4$): the critic expected
# $Q_w(s_0, 1) = 0.4$ and the transition says $0$, so the action taken looks worse than
# expected, and the actor makes *the action taken* less likely. The score points the way
# that makes $a_0$ more likely, so $\alpha I \delta$ times it points the other way. For
# $a_0 = 0$ (part 1) the score is $-\sigma\, x(s_0)$: making action 0 less likely means
# making action 1 more likely, i.e. raising $\theta^\top x(s_0)$, and $\theta_1$ went *up*.
# For $a_0 = 1$ the score is $+(1 - \sigma)\, x(s_0)$: making action 1 less likely means
# lowering $\theta^\top x(s_0)$, and $\theta_1$ goes *down*, to $0.9892$. The step is also
# smaller: $|\delta|$ is half as large, and $1 - \sigma(1) = 0.27 < \sigma(1) = 0.73$, because
# action 1 was already the likely one ($\pi(1 \mid s_0) = 0.73$), and a likely action's
# log-probability changes less per unit of $\theta$. $\theta_2$ stays at $0.5$ in every case:
# the second feature of $s_0$ is 0. (The critic would update $w_1$, to $(0.36,\ 0)^\top$,
# and leave $w_0$ alone.)

# %% [solution]
ref = autograd_step(a0=1, critic="q")
compare({"whatif_delta": ref["delta"], "whatif_theta_new": ref["theta_new"]})
