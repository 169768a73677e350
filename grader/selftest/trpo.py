"""The trpo lab's self-test: edits of solutions/trpo.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/trpo.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

_FVP = (
    "    params = list(ac.pi.parameters())\n"
    "    grad_kl = flat_grad(kl_fn(data, ac, old), params, create_graph=True)"
    "  # [P], a function of θ\n"
    "    return flat_grad(grad_kl @ v, params) + damping * v\n"
)
_CG_RETURN = "        r_dot = r_dot_new\n    return x\n"
_ACCEPT = "        if kl <= delta and pi_l_new <= pi_l_old:\n"
_RESTORE = (
    "    else:  # no step was good enough: keep θ_k\n"
    "        set_flat_params(ac.pi, theta_old)\n"
    "        j, kl, pi_l_new = backtrack_iters, 0.0, pi_l_old\n"
)
_KL = (
    '    pi, _ = ac.pi(data["obs"])\n    kl = kl_divergence(old, pi)\n    if kl.dim() > 1:\n'
    "        kl = kl.sum(-1)  # Box actions: [N, act_dim] -> [N]\n    return kl.mean()\n"
)

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "trpo_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("    step = torch.sqrt(2 * delta / (x @ fvp(x))) * x\n", "    step = 0 * x\n")],
    ),
    "trpo_gradient_sign": (
        "Mutant: g taken as the loss's gradient, so the step goes downhill in L.",
        [
            (
                "    g = mpi_avg(-flat_grad(loss_pi, params))\n",
                "    g = mpi_avg(flat_grad(loss_pi, params))\n",
            )
        ],
    ),
    "trpo_no_damping": (
        "Mutant: the Fisher-vector product without the damping term.",
        [(_FVP, _FVP.replace(" + damping * v\n", "\n"))],
    ),
    "trpo_step_without_sqrt": (
        "Mutant: the full step 2δ / (xᵀFx) · x, without the square root.",
        [
            (
                "    step = torch.sqrt(2 * delta / (x @ fvp(x))) * x\n",
                "    step = 2 * delta / (x @ fvp(x)) * x\n",
            )
        ],
    ),
    "trpo_kl_reversed": (
        "Mutant: the reversed KL, KL[π_θ ‖ π_k].",
        [("    kl = kl_divergence(old, pi)\n", "    kl = kl_divergence(pi, old)\n")],
    ),
    "trpo_accept_on_kl_alone": (
        "Mutant: the line search accepts the first step inside the trust region, improved or not.",
        [(_ACCEPT, "        if kl <= delta:\n")],
    ),
    "trpo_never_restores": (
        "Mutant: after a failed line search the parameters stay at the last, smallest try.",
        [(_RESTORE, _RESTORE.replace("        set_flat_params(ac.pi, theta_old)\n", ""))],
    ),
    "trpo_cg_returns_residual": (
        "Mutant: conjugate_gradient returns the residual r instead of x.",
        [(_CG_RETURN, "        r_dot = r_dot_new\n    return r\n")],
    ),
    "trpo_cg_fixed_iterations": (
        "Mutant: conjugate_gradient always runs 10 iterations, whatever it is given.",
        [
            (
                "    for _ in range(iters):\n        Ap = Avp(p)\n",
                "    for _ in range(10):\n        Ap = Avp(p)\n",
            )
        ],
    ),
}

MUST_CATCH = {
    "trpo_policy_never_moves": {"trpo/update/parameters"},
    "trpo_gradient_sign": {"trpo/update/parameters", "trpo/update/logged"},
    "trpo_no_damping": {"trpo/fvp/fisher", "trpo/fvp/away"},
    "trpo_step_without_sqrt": {"trpo/update/parameters", "trpo/update/logged"},
    "trpo_kl_reversed": {"trpo/kl/discrete", "trpo/kl/box", "trpo/kl/gradients"},
    "trpo_accept_on_kl_alone": {"trpo/update/rejected"},
    "trpo_never_restores": {"trpo/update/rejected"},
    "trpo_cg_returns_residual": {"trpo/cg/iterations", "trpo/cg/exact"},
    "trpo_cg_fixed_iterations": {"trpo/cg/iterations", "trpo/cg/iters_given"},
}

# Known-right, written differently: each must score every point.
ALTERNATIVES = {
    "trpo_fvp_autograd_functional": (
        "Alternative: the Fisher-vector product through torch.autograd.functional.hvp.",
        [
            (
                _FVP,
                "    params = list(ac.pi.parameters())\n"
                "    theta = get_flat_params(ac.pi)\n"
                "    shapes = [p.shape for p in params]\n\n"
                "    def kl_at(flat):\n"
                "        chunks = torch.split(flat, [p.numel() for p in params])\n"
                "        weights = {\n"
                "            name: chunk.view(shape)\n"
                "            for (name, _), chunk, shape in zip(ac.pi.named_parameters(), chunks, shapes)\n"
                "        }\n"
                "        pi = torch.func.functional_call(ac.pi, weights, (data['obs'],))[0]\n"
                "        kl = kl_divergence(old, pi)\n"
                "        return (kl.sum(-1) if kl.dim() > 1 else kl).mean()\n\n"
                "    _, hv = torch.autograd.functional.hvp(kl_at, theta, v)\n"
                "    return hv + damping * v\n",
            )
        ],
    ),
    "trpo_cg_with_tolerance": (
        "Alternative: conjugate gradient that stops once the residual is below 1e-10.",
        [
            (
                "        r_dot = r_dot_new\n    return x\n",
                "        r_dot = r_dot_new\n        if r_dot < 1e-10:\n            break\n    return x\n",
            )
        ],
    ),
    "trpo_cg_unguarded": (
        "Alternative: conjugate gradient without the ε in its denominators, as the docstring "
        "writes it.",
        [
            (
                "        alpha = r_dot / (p @ Ap + 1e-8)  # ε: no division by 0 once r is 0\n",
                "        alpha = r_dot / (p @ Ap)\n",
            ),
            (
                "        p = r + (r_dot_new / (r_dot + 1e-8)) * p\n",
                "        p = r + (r_dot_new / r_dot) * p\n",
            ),
        ],
    ),
    "trpo_kl_by_hand": (
        "Alternative: the KL written out by hand, from the probabilities or the means and stds.",
        [
            (
                _KL,
                '    pi, _ = ac.pi(data["obs"])\n'
                "    if isinstance(pi, torch.distributions.Categorical):\n"
                "        p = old.probs\n"
                "        kl = (p * (torch.log(p) - torch.log(pi.probs))).sum(-1)\n"
                "    else:\n"
                "        mu0, s0, mu1, s1 = old.loc, old.scale, pi.loc, pi.scale\n"
                "        kl = (torch.log(s1 / s0) + (s0**2 + (mu0 - mu1) ** 2) / (2 * s1**2) - 0.5).sum(-1)\n"
                "    return kl.mean()\n",
            )
        ],
    ),
}

# Other readings of the logged values that the docstring accepts.
READINGS = {
    "trpo_entropy_per_dimension": (
        "Reading: the entropy as the mean over the batch and every action dimension, "
        "pi.entropy().mean() (for Box actions the whole action's entropy / act_dim).",
        [("ent=ac.pi.entropy(pi).mean().item()", "ent=pi.entropy().mean().item()")],
        ("Entropy", "pi_info:ent"),
    ),
    "trpo_spinup_backtrack_iters": (
        "Reading: BacktrackIters = backtrack_iters - 1 when no step passes, as Spinning Up logs it.",
        [
            (
                "        j, kl, pi_l_new = backtrack_iters, 0.0, pi_l_old\n",
                "        j, kl, pi_l_new = backtrack_iters - 1, 0.0, pi_l_old\n",
            )
        ],
        ("BacktrackIters",),
    ),
    "trpo_delta_loss_v_after": (
        "Reading: DeltaLossV recomputed after the value steps, minus LossV.",
        [
            (
                "        DeltaLossV=loss_v.item() - v_l_old,\n",
                "        DeltaLossV=loss_v_fn(data, ac).item() - v_l_old,\n",
            )
        ],
        ("DeltaLossV",),
    ),
}
