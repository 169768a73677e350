"""Source of the lecture notebook "PPO's clipped objective".

tools/make_notebooks.py builds notebooks/ppo_clip_objective.ipynb (the student
version) and notebooks/solutions/ppo_clip_objective.ipynb from this file; edit
this file, never the notebooks.

Answer variables (the student version has ``<name> = None  # TODO``), with ε = 0.2:

    name           quantity                       expected
    l_pos_at_1_5   L^CLIP at r = 1.5, A = +1      1.2   (clipped: the cap 1 + ε)
    l_neg_at_0_5   L^CLIP at r = 0.5, A = −1      −0.8  (clipped: the floor 1 − ε)
    l_neg_at_1_5   L^CLIP at r = 1.5, A = −1      −1.5  (not clipped: min keeps the worse one)
"""

# %% [markdown]
# # PPO's clipped objective
#
# For one step $(s_t, a_t)$ with advantage $A$, PPO-Clip maximises
#
# $$L^{CLIP}(r) = \min\big(r A,\ \operatorname{clip}(r, 1 - \epsilon, 1 + \epsilon)\, A\big),
#   \qquad r = \frac{\pi_\theta(a_t \mid s_t)}{\pi_{\theta_k}(a_t \mid s_t)},$$
#
# averaged over the batch; `loss_pi_fn` in `labs/ppo.py` returns minus that average. The lab
# sheet writes it in Spinning Up's simpler form,
#
# $$L^{CLIP}(r) = \min\big(r A,\ g(\epsilon, A)\big), \qquad
#   g(\epsilon, A) = \begin{cases} (1 + \epsilon) A & A \ge 0 \\ (1 - \epsilon) A & A < 0.
#   \end{cases}$$
#
# This notebook draws the objective for $A > 0$ and $A < 0$, shows where its gradient is zero,
# watches a tiny policy stop moving once it is past $1 \pm \epsilon$, and checks that the two
# forms agree. Three cells ask you for a number: while one is still `None` its check prints
# `not answered yet: <name>`; a wrong answer fails the check's assert with a hint.
#
# *Course staff: generated from `notebooks/source/ppo_clip_objective.py` by
# `tools/make_notebooks.py`; edit the source, not the notebook.*

# %%
import matplotlib.pyplot as plt
import torch
from torch.distributions import Categorical

EPS = 0.2  # ε, --clip_ratio in train.py


def l_clip(ratio, adv, eps=EPS):
    """The clamp form: min(r·A, clip(r, 1 − ε, 1 + ε)·A), elementwise."""
    return torch.min(ratio * adv, torch.clamp(ratio, 1 - eps, 1 + eps) * adv)


def g(eps, adv):
    """The lab sheet's g(ε, A): (1 + ε)·A if A ≥ 0, else (1 − ε)·A."""
    return torch.where(adv >= 0, (1 + eps) * adv, (1 - eps) * adv)


def l_clip_g(ratio, adv, eps=EPS):
    """The g form: min(r·A, g(ε, A))."""
    return torch.min(ratio * adv, g(eps, adv))


def answered(name):
    """True once ``name`` holds an answer; while it is still None, say so and return False."""
    if globals().get(name) is None:
        print(f"not answered yet: {name}")
        return False
    return True


# %% [markdown]
# ## The objective against the ratio
#
# Autograd gives $\partial L^{CLIP} / \partial r$ at every point of the grid; the shaded band
# is where it is exactly zero. With $A > 0$ the objective rewards making the action more
# likely only until $r = 1 + \epsilon$; with $A < 0$ it rewards making it less likely only
# until $r = 1 - \epsilon$. On the other side of 1 nothing is clipped: the $\min$ keeps the
# unclipped, worse value, so a step that went the wrong way is still corrected.

# %%
r = torch.linspace(0.0, 2.0, 401, dtype=torch.float64, requires_grad=True)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
for ax, adv in zip(axes, (1.0, -1.0)):
    objective = l_clip(r, torch.tensor(adv, dtype=torch.float64))
    (slope,) = torch.autograd.grad(objective.sum(), r)
    rr, obj = r.detach().numpy(), objective.detach().numpy()
    flat = (slope == 0).numpy()
    # Zero gradient exactly where the clip is active: r > 1 + ε for A > 0, r < 1 − ε for A < 0.
    inside = (rr > 1 + EPS + 1e-9) if adv > 0 else (rr < 1 - EPS - 1e-9)
    outside = (rr < 1 + EPS - 1e-9) if adv > 0 else (rr > 1 - EPS + 1e-9)
    assert flat[inside].all() and not flat[outside].any()
    ax.plot(rr, obj, lw=2, label=r"$L^{CLIP}$")
    ax.plot(rr, rr * adv, ls=":", color="gray", label=r"$rA$ (unclipped)")
    ax.fill_between(rr, -2.2, 2.2, where=flat, color="tab:red", alpha=0.12, label="gradient 0")
    for edge in (1 - EPS, 1 + EPS):
        ax.axvline(edge, color="tab:red", lw=0.8, ls="--")
    ax.axvline(1.0, color="black", lw=0.6)
    ax.set(title=f"A = {adv:+g}", xlabel="ratio r", ylim=(-2.2, 2.2))
    ax.legend(loc="upper left" if adv > 0 else "lower left", fontsize=8)
axes[0].set_ylabel(r"$L^{CLIP}(r)$, $\epsilon$ = " + f"{EPS}")
fig.tight_layout()

# %% [markdown]
# ### Read it off the figure
#
# With $\epsilon = 0.2$: what is $L^{CLIP}$ at $r = 1.5$ for $A = +1$, at $r = 0.5$ for
# $A = -1$, and at $r = 1.5$ for $A = -1$? One number per cell.

# %%
### BEGIN SOLUTION
l_pos_at_1_5 = min(1.5 * 1.0, (1 + EPS) * 1.0)  # the clip caps r at 1 + ε
### END SOLUTION

# %%
if answered("l_pos_at_1_5"):
    assert abs(l_pos_at_1_5 - 1.2) < 1e-6, (
        f"l_pos_at_1_5 = {l_pos_at_1_5!r}: min(r·A, clip(r, 0.8, 1.2)·A) at r = 1.5, A = +1"
    )
    print("ok: l_pos_at_1_5")

# %%
### BEGIN SOLUTION
l_neg_at_0_5 = min(0.5 * -1.0, (1 - EPS) * -1.0)  # the clip floors r at 1 − ε
### END SOLUTION

# %%
if answered("l_neg_at_0_5"):
    assert abs(l_neg_at_0_5 - -0.8) < 1e-6, (
        f"l_neg_at_0_5 = {l_neg_at_0_5!r}: min(r·A, clip(r, 0.8, 1.2)·A) at r = 0.5, A = −1; "
        "with A < 0 the min picks the more negative of the two"
    )
    print("ok: l_neg_at_0_5")

# %%
### BEGIN SOLUTION
l_neg_at_1_5 = min(1.5 * -1.0, (1 + EPS) * -1.0)  # not clipped: r·A is the worse of the two
### END SOLUTION

# %%
if answered("l_neg_at_1_5"):
    assert abs(l_neg_at_1_5 - -1.5) < 1e-6, (
        f"l_neg_at_1_5 = {l_neg_at_1_5!r}: min(r·A, clip(r, 0.8, 1.2)·A) at r = 1.5, A = −1; "
        "is r·A or the clipped term smaller here?"
    )
    print("ok: l_neg_at_1_5")

# %% [markdown]
# ## A tiny policy stops once it is past $1 \pm \epsilon$
#
# A Categorical policy over 3 actions, logits $\theta = 0$ (uniform), is the old policy
# $\pi_{\theta_k}$. One sample: action 0 with advantage $A$. We take plain gradient-ascent
# steps on $L^{CLIP}$ and print the ratio, the objective and the gradient's norm before each
# step.


# %%
def ascend(adv, steps=5, lr=0.2):
    action = torch.tensor(0)
    logp_old = Categorical(logits=torch.zeros(3)).log_prob(action)
    logits = torch.zeros(3, requires_grad=True)
    print(f"A = {adv:+g}:   step   ratio   L^CLIP   |grad|")
    history = []
    for step in range(steps):
        ratio = torch.exp(Categorical(logits=logits).log_prob(action) - logp_old)
        objective = l_clip(ratio, torch.tensor(adv))
        (grad,) = torch.autograd.grad(objective, logits)
        print(f"{step:14d} {ratio.item():7.3f} {objective.item():8.3f} {grad.norm().item():8.3f}")
        history.append((ratio.item(), objective.item(), grad.norm().item()))
        with torch.no_grad():
            logits += lr * grad  # ascent: L^CLIP is maximised
    return history


for adv in (1.0, -1.0):
    history = ascend(adv)
    # Once r is past 1 + ε (A > 0) or 1 − ε (A < 0) the gradient is zero, so θ, r and L stop.
    past = [h for h in history if (h[0] > 1 + EPS if adv > 0 else h[0] < 1 - EPS)]
    assert past and all(grad == 0 for _, _, grad in past)
    assert len({(ratio, obj) for ratio, obj, _ in past}) == 1
    print()

# %% [markdown]
# The step that carries $r$ past the edge overshoots it ($r \approx 1.29$ for $A > 0$,
# $0.76$ for $A < 0$): clipping does not limit a single step, it removes the incentive to go
# further. That is why PPO also watches the KL divergence and stops the epoch's policy steps
# early (`--target_kl`).

# %% [markdown]
# ## The g form and the clamp form agree
#
# $\min(rA, \operatorname{clip}(r, 1-\epsilon, 1+\epsilon) A) = \min(rA, g(\epsilon, A))$ for
# every $r$: for $A \ge 0$ the clip's lower edge never wins the $\min$ (there $rA$ is
# smaller), and for $A < 0$ its upper edge never does. Drawn side by side, and checked on a
# grid of ratios and advantages, values and gradients.

# %%
r = torch.linspace(0.0, 2.0, 401, dtype=torch.float64, requires_grad=True)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
for ax, form, title in zip(axes, (l_clip, l_clip_g), ("clamp form", "g(ε, A) form")):
    for adv in (1.0, 0.5, -0.5, -1.0):
        curve = form(r, torch.tensor(adv, dtype=torch.float64)).detach().numpy()
        ax.plot(r.detach().numpy(), curve, label=f"A = {adv:+g}")
    ax.set(title=title, xlabel="ratio r")
    ax.legend(fontsize=8)
axes[0].set_ylabel(r"$L^{CLIP}(r)$")
fig.tight_layout()

ratios, advs = torch.meshgrid(
    r.detach(), torch.linspace(-2, 2, 41, dtype=torch.float64), indexing="ij"
)
ratios = ratios.clone().requires_grad_()
clamp_form, g_form = l_clip(ratios, advs), l_clip_g(ratios, advs)
assert torch.equal(clamp_form, g_form)
(d_clamp,) = torch.autograd.grad(clamp_form.sum(), ratios)
(d_g,) = torch.autograd.grad(g_form.sum(), ratios)
kink = ((ratios - (1 + EPS)).abs() < 1e-9) | ((ratios - (1 - EPS)).abs() < 1e-9)
assert torch.equal(d_clamp[~kink], d_g[~kink])
print(f"the two forms agree on {clamp_form.numel()} (r, A) pairs, values and gradients")
