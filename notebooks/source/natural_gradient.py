"""Source of the lecture notebook "The natural gradient, by hand".

tools/make_notebooks.py builds notebooks/natural_gradient.ipynb (the student
version) and notebooks/solutions/natural_gradient.ipynb from this file; edit
this file, never the notebooks. Running it as a script (python <this file>)
runs the solution top to bottom.

Answer variables (the student version has ``<name> = None  # TODO``; the grader,
``python -m grader --lab notebook_ng``, reads them by name). The policy is a
softmax over three actions with logits (θ1, θ2, 0), at θ_k = (0, 0), rewards
r = (1, 0, 0), and δ = 0.05:

    name           quantity                                        expected
    grad_j         g = ∇J(θ_k), the vanilla gradient               (2/9, −1/9)
    fisher         F = E[∇log π ∇log πᵀ] at θ_k, 2 × 2             [[2/9, −1/9], [−1/9, 2/9]]
    natural_grad   x = F⁻¹g, the natural gradient                  (1, 0)
    step_size      β = √(2δ / xᵀFx)                                0.670820
    theta_new      θ_k + β x, TRPO's full step                     (0.670820, 0)
    theta_vanilla  θ_k + √(2δ / gᵀFg) g, the same KL model budget  (0.507093, −0.253546)
    kl_new         the exact KL[π_θk ‖ π_θnew]                     0.052974
    backtracks     shrinks by 0.8 until the exact KL ≤ δ           1
    cg_x1          conjugate gradient's first iterate, from 0      (5/7, −5/14)
    cg_x2          its second iterate                              (1, 0)
"""

# %% [markdown]
# # The natural gradient, by hand
#
# TRPO (`labs/trpo.py`) steps along the *natural gradient* $F^{-1} g$ rather than the
# gradient $g$, to the edge of a trust region $\overline{KL}(\theta_k, \theta) \le \delta$,
# and finds $F^{-1} g$ by conjugate gradient without ever forming $F$. On a real network $F$
# has one row per parameter, tens of thousands of them. Here the policy has two parameters,
# so $F$ is a 2 × 2 matrix you can write down by hand, and every step of TRPO can be drawn.
#
# **How to work.** Each step names one quantity. Work it out on paper or in numpy, put it in
# place of `None` in the cell below the step, and run the check cell after it. While an
# answer is still `None` its check prints `not answered yet: <name>` and moves on, so *Run
# All* works at any time; a wrong answer stops with an `AssertionError` that says what the
# quantity is made of; a right one prints `ok: <name>`. The checks compare a fingerprint (a
# hash) of your rounded value, so this notebook does not contain the answers. The figures
# appear once the answers they draw are in.
#
# **Keep the names.** A grader reads the variables by name: `grad_j`, `fisher`,
# `natural_grad`, `step_size`, `theta_new`, `theta_vanilla`, `kl_new`, `backtracks`,
# `cg_x1`, `cg_x2`. Vectors are numpy arrays of length 2, `fisher` a 2 × 2 array.
#
# *Course staff: generated from `notebooks/source/natural_gradient.py` by
# `tools/make_notebooks.py`; edit the source, not the notebook.*

# %% [markdown]
# ## The problem
#
# One state and three actions (a bandit). The policy is a softmax over the logits
# $(\theta_1, \theta_2, 0)$: the third logit is fixed, since adding the same number to every
# logit leaves a softmax unchanged, and two free parameters are all it has.
#
# $$\pi_\theta(a) = \frac{e^{z_a}}{e^{\theta_1} + e^{\theta_2} + 1}, \qquad
#   z = (\theta_1, \theta_2, 0).$$
#
# The rewards are $r = (1, 0, 0)$, so the objective is the probability of the first action,
# $J(\theta) = \sum_a \pi_\theta(a)\, r_a$. The current policy is $\theta_k = (0, 0)$, uniform;
# the trust region's size is $\delta = 0.05$.

# %%
import matplotlib.pyplot as plt
import numpy as np

from spinup_lite.answers import check_form  # noqa: F401 - the student version's checks

rewards = np.array([1.0, 0.0, 0.0])
theta_k = np.array([0.0, 0.0])
delta = 0.05  # δ, --delta in train.py (TRPO's default is 0.01; 0.05 is easier to see)
backtrack_coef = 0.8  # --backtrack_coef

TOL = 1e-3


def policy(theta):
    """π_θ, the probabilities of the three actions: shape [3]."""
    z = np.array([theta[0], theta[1], 0.0])
    e = np.exp(z - z.max())
    return e / e.sum()


def objective(theta):
    """J(θ) = Σ_a π_θ(a) r_a."""
    return policy(theta) @ rewards


def answered(name):
    """True once ``name`` holds an answer; while it is still None, say so and return False."""
    if globals().get(name) is None:
        print(f"not answered yet: {name}")
        return False
    return True


def close(value, expected):
    """``value`` equals ``expected`` within TOL, with the same shape."""
    value, expected = np.asarray(value, dtype=float), np.asarray(expected, dtype=float)
    return value.shape == expected.shape and np.allclose(value, expected, atol=TOL)


def have(*names):
    """True when every one of ``names`` is answered (for the figures; it prints nothing)."""
    return all(globals().get(name) is not None for name in names)


p_k = policy(theta_k)  # (1/3, 1/3, 1/3)

# %% [markdown]
# ## Step 1: the vanilla gradient $g = \nabla_\theta J(\theta_k)$
#
# For a softmax, $\partial \log \pi_\theta(a) / \partial z_b = [a = b] - \pi_\theta(b)$, so
# $$\frac{\partial J}{\partial \theta_i} = \sum_a \pi_\theta(a)\, r_a\,
#   \frac{\partial \log \pi_\theta(a)}{\partial \theta_i}
#   = \pi_\theta(i)\,\big(r_i - J(\theta)\big), \qquad i = 1, 2.$$
# This is the policy gradient theorem with one state: the expectation of
# $r_a \nabla \log \pi(a)$. A vector of length 2.

# %%
### BEGIN SOLUTION
grad_j = p_k[:2] * (rewards[:2] - objective(theta_k))
### END SOLUTION

# %%
if answered("grad_j"):
    assert close(grad_j, [0.222222, -0.111111]), (
        f"grad_j = {grad_j!r}: ∂J/∂θ_i = π(i)·(r_i − J(θ_k)) for the two free logits, "
        "with π_θk uniform and J(θ_k) = 1/3"
    )
    print("ok: grad_j")

# %% [markdown]
# ## Step 2: the Fisher matrix $F$
#
# $$F = \mathbb{E}_{a \sim \pi_{\theta_k}}\!\big[\nabla \log \pi(a)\, \nabla \log \pi(a)^\top\big]$$
# is also the Hessian of $\overline{KL}(\theta_k, \theta)$ at $\theta = \theta_k$: near
# $\theta_k$, $KL \approx \tfrac12 d^\top F d$ for a step $d$. For a softmax it has a closed
# form, $F = \operatorname{diag}(p) - p\,p^\top$ with $p$ the probabilities of the free logits'
# actions, $p = (\pi(1), \pi(2))$. A 2 × 2 array.

# %%
### BEGIN SOLUTION
fisher = np.diag(p_k[:2]) - np.outer(p_k[:2], p_k[:2])
### END SOLUTION

# %%
if answered("fisher"):
    assert close(fisher, [[0.222222, -0.111111], [-0.111111, 0.222222]]), (
        f"fisher = {fisher!r}: F = diag(p) − p pᵀ with p the probabilities of the first two "
        "actions at θ_k; a 2 × 2 array, symmetric, with p(1 − p) on its diagonal"
    )
    print("ok: fisher")

# %% [solution]
# F is the KL's Hessian and g is J's gradient: checked with autograd.
import torch  # noqa: E402


def torch_policy(theta):
    return torch.softmax(torch.cat([theta, theta.new_zeros(1)]), dim=0)


def kl_from_k(theta):
    p, q = torch_policy(torch.as_tensor(theta_k)), torch_policy(theta)
    return (p * (p.log() - q.log())).sum()


at_k = torch.tensor(theta_k, requires_grad=True)
hessian = torch.autograd.functional.hessian(kl_from_k, at_k).numpy()
(gradient,) = torch.autograd.grad(torch_policy(at_k) @ torch.as_tensor(rewards), at_k)
assert np.allclose(hessian, fisher) and np.allclose(gradient.numpy(), grad_j)
print(f"fisher by hand {fisher.round(6).tolist()} = autograd's Hessian of the KL")
print(f"grad_j by hand {grad_j.round(6).tolist()} = autograd's gradient of J")

# %% [markdown]
# ## Step 3: the natural gradient $x = F^{-1} g$
#
# Maximise the linear model of $J$ under the quadratic model of the KL:
# $$\max_d\ g^\top d \quad \text{subject to} \quad \tfrac12 d^\top F d \le \delta.$$
# The Lagrangian's stationary point is $d \propto F^{-1} g$: the natural gradient. It measures a
# step by how much it changes the *policy*, not the parameters. A vector of length 2.

# %%
### BEGIN SOLUTION
natural_grad = np.linalg.solve(fisher, grad_j)
### END SOLUTION

# %%
if answered("natural_grad"):
    assert close(natural_grad, [1.0, 0.0]), (
        f"natural_grad = {natural_grad!r}: x solves F x = g (np.linalg.solve, not F @ g)"
    )
    print("ok: natural_grad")

# %% [markdown]
# Compare $x$ with $g$: which logits does each one move? At the uniform policy, where does
# lowering $\theta_2$ move probability to, and does the objective care?

# %% [markdown solution]
# Here $F^{-1} g = (1, 0)$: raise $\theta_1$ only. The vanilla gradient also lowers
# $\theta_2$, but at the uniform policy lowering $\theta_2$ mostly moves probability to the
# third action, which the objective does not care about, and it spends KL doing so.

# %% [markdown]
# ## Step 4: the step to the edge of the trust region
#
# The step $\beta x$ reaches the quadratic model's boundary, $\tfrac12 \beta^2 x^\top F x =
# \delta$, when
# $$\beta = \sqrt{\frac{2\delta}{x^\top F x}},$$
# and TRPO's full step is $\theta_k + \beta x$. A number (`step_size`), then a vector
# (`theta_new`).

# %%
### BEGIN SOLUTION
step_size = np.sqrt(2 * delta / (natural_grad @ fisher @ natural_grad))
### END SOLUTION

# %%
if answered("step_size"):
    assert close(step_size, 0.670820), (
        f"step_size = {step_size!r}: β = √(2δ / xᵀFx), with x the natural gradient and "
        "xᵀFx = xᵀg; no square root gives a step that is far too long"
    )
    print("ok: step_size")

# %%
### BEGIN SOLUTION
theta_new = theta_k + step_size * natural_grad
### END SOLUTION

# %%
if answered("theta_new"):
    assert close(theta_new, [0.670820, 0.0]), (
        f"theta_new = {theta_new!r}: θ_k + β·x, the full step along the natural gradient"
    )
    print("ok: theta_new")

# %% [markdown]
# ## Step 5: the vanilla gradient, on the same budget
#
# For comparison, step along $g$ to the same quadratic KL, $\tfrac12 \beta_g^2\, g^\top F g =
# \delta$. Which of the two steps improves $J$ more? A vector of length 2.

# %%
### BEGIN SOLUTION
theta_vanilla = theta_k + np.sqrt(2 * delta / (grad_j @ fisher @ grad_j)) * grad_j
### END SOLUTION

# %%
if answered("theta_vanilla"):
    assert close(theta_vanilla, [0.507093, -0.253546]), (
        f"theta_vanilla = {theta_vanilla!r}: θ_k + √(2δ / gᵀFg)·g, the gradient g itself "
        "scaled to the same quadratic KL"
    )
    print("ok: theta_vanilla")
if have("theta_new", "theta_vanilla"):
    print(
        f"J: {objective(theta_k):.4f} at θ_k, {objective(theta_new):.4f} after the natural "
        f"step, {objective(theta_vanilla):.4f} after the vanilla one"
    )

# %% [markdown]
# ## Step 6: the exact KL, and the line search
#
# The quadratic model is only a model. Compute the real
# $KL[\pi_{\theta_k} \,\|\, \pi_{\theta_{new}}] = \sum_a \pi_{\theta_k}(a) \log
# \dfrac{\pi_{\theta_k}(a)}{\pi_{\theta_{new}}(a)}$ at TRPO's full step (a number), then
# count how many times the line search multiplies the step by 0.8 before the exact KL is
# $\le \delta$ (`backtracks`, an integer; 0 if the full step is accepted). TRPO's line search
# also asks that the surrogate improved, which every one of these steps does.

# %%
### BEGIN SOLUTION
kl_new = p_k @ np.log(p_k / policy(theta_new))
### END SOLUTION

# %%
if answered("kl_new"):
    assert close(kl_new, 0.052974), (
        f"kl_new = {kl_new!r}: Σ_a π_θk(a)·log(π_θk(a) / π_θnew(a)), the old policy first "
        "(the KL is not symmetric)"
    )
    print("ok: kl_new")

# %%
### BEGIN SOLUTION
full_step = step_size * natural_grad
kls = [p_k @ np.log(p_k / policy(theta_k + backtrack_coef**j * full_step)) for j in range(10)]
backtracks = next(j for j, kl in enumerate(kls) if kl <= delta)
### END SOLUTION

# %%
if answered("backtracks"):
    assert close(backtracks, 1), (
        f"backtracks = {backtracks!r}: try θ_k + 0.8^j·(θ_new − θ_k) for j = 0, 1, 2, … and "
        "stop at the first j whose exact KL is at most δ"
    )
    print("ok: backtracks")

# %% [markdown]
# The figure: the objective's contours (grey), the exact KL's boundary
# $KL = \delta$ (solid) and the quadratic model's ellipse $\tfrac12 d^\top F d = \delta$
# (dashed). Both steps end on the ellipse; the natural one climbs $J$ further, and it
# crosses the real boundary a little, which is why TRPO checks the exact KL.

# %%
if have("fisher", "theta_new", "theta_vanilla"):
    t1, t2 = np.meshgrid(np.linspace(-1.2, 1.2, 241), np.linspace(-1.2, 1.2, 241))
    grid = np.stack([t1.ravel(), t2.ravel()], axis=1)
    j_grid = np.array([objective(t) for t in grid]).reshape(t1.shape)
    kl_grid = np.array([p_k @ np.log(p_k / policy(t)) for t in grid]).reshape(t1.shape)
    quad = 0.5 * np.einsum("ni,ij,nj->n", grid - theta_k, fisher, grid - theta_k)
    fig, ax = plt.subplots(figsize=(5.5, 5))
    shade = ax.contourf(t1, t2, j_grid, levels=12, cmap="Greys", alpha=0.5)
    fig.colorbar(shade, ax=ax, label="J(θ)")
    ax.contour(t1, t2, kl_grid, levels=[delta], colors="C0")
    ax.contour(t1, t2, quad.reshape(t1.shape), levels=[delta], colors="C0", linestyles="--")
    for end, label, color in [
        (theta_new, "natural: F⁻¹g", "C3"),
        (theta_vanilla, "vanilla: g", "C2"),
    ]:
        ax.annotate("", end, theta_k, arrowprops=dict(arrowstyle="->", color=color, lw=2))
        ax.plot(*end, "o", color=color, label=f"{label}, J = {objective(end):.3f}")
    ax.set(xlabel="θ1", ylabel="θ2", aspect="equal", title=f"steps to KL = {delta}")
    ax.legend(loc="lower left")
    plt.show()
else:
    print("the figure appears once fisher, theta_new and theta_vanilla are answered")

# %% [markdown]
# ## Step 7: conjugate gradient
#
# On a network, $F$ is never formed: TRPO only has products $F v$ (a second backward pass
# through the KL), and conjugate gradient solves $F x = g$ with them alone. From $x_0 = 0$,
# with residual $r_0 = g$ and direction $p_0 = r_0$:
# $$\alpha_i = \frac{r_i^\top r_i}{p_i^\top F p_i}, \quad x_{i+1} = x_i + \alpha_i p_i, \quad
#   r_{i+1} = r_i - \alpha_i F p_i, \quad p_{i+1} = r_{i+1} + \frac{r_{i+1}^\top r_{i+1}}
#   {r_i^\top r_i}\, p_i.$$
# In exact arithmetic CG solves an $n \times n$ system in at most $n$ iterations. Give the
# first two iterates, $x_1$ and $x_2$ (vectors of length 2).

# %%
### BEGIN SOLUTION
alpha_0 = (grad_j @ grad_j) / (grad_j @ fisher @ grad_j)
cg_x1 = alpha_0 * grad_j
### END SOLUTION

# %%
if answered("cg_x1"):
    assert close(cg_x1, [0.714286, -0.357143]), (
        f"cg_x1 = {cg_x1!r}: x1 = α0·g with α0 = gᵀg / gᵀFg (the first direction is r0 = g); "
        "it points along the vanilla gradient"
    )
    print("ok: cg_x1")

# %%
### BEGIN SOLUTION
r_1 = grad_j - alpha_0 * fisher @ grad_j
p_1 = r_1 + (r_1 @ r_1) / (grad_j @ grad_j) * grad_j
cg_x2 = cg_x1 + (r_1 @ r_1) / (p_1 @ fisher @ p_1) * p_1
### END SOLUTION

# %%
if answered("cg_x2"):
    assert close(cg_x2, [1.0, 0.0]), (
        f"cg_x2 = {cg_x2!r}: r1 = g − α0·F g, p1 = r1 + (r1ᵀr1 / r0ᵀr0)·g, "
        "x2 = x1 + (r1ᵀr1 / p1ᵀF p1)·p1"
    )
    print("ok: cg_x2")

# %% [markdown]
# The first iterate is a step along the vanilla gradient (the steepest descent on the
# quadratic $\tfrac12 x^\top F x - g^\top x$, whose contours are drawn); the second lands on
# $F^{-1} g$ exactly, since $n = 2$. Steepest descent on the same quadratic zig-zags towards
# it and never quite arrives. Here $F$ is well conditioned (its condition number is 3);
# a network's Fisher matrix has eigenvalues spread over many orders of magnitude, where
# steepest descent crawls and CG's 10 iterations still find the directions that matter.

# %%
if have("fisher", "grad_j", "cg_x1", "cg_x2"):
    t1, t2 = np.meshgrid(np.linspace(-0.6, 1.6, 221), np.linspace(-1.1, 1.1, 221))
    grid = np.stack([t1.ravel(), t2.ravel()], axis=1)
    quad = 0.5 * np.einsum("ni,ij,nj->n", grid, fisher, grid) - grid @ grad_j
    steepest = [np.zeros(2)]
    for _ in range(6):
        residual = grad_j - fisher @ steepest[-1]
        step = (residual @ residual) / (residual @ fisher @ residual)
        steepest.append(steepest[-1] + step * residual)
    steepest = np.array(steepest)
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.contour(t1, t2, quad.reshape(t1.shape), levels=15, colors="0.7", linestyles="solid")
    ax.plot(steepest[:, 0], steepest[:, 1], ".-", color="C2", label="steepest descent, 6 steps")
    cg = np.array([np.zeros(2), cg_x1, cg_x2])
    ax.plot(cg[:, 0], cg[:, 1], "o-", color="C3", lw=2, label="conjugate gradient, 2 steps")
    ax.set(xlabel="x1", ylabel="x2", aspect="equal", title="solving F x = g")
    ax.legend(loc="lower left")
    plt.show()
else:
    print("the figure appears once fisher, grad_j, cg_x1 and cg_x2 are answered")
