"""The acktr lab's self-test: edits of solutions/acktr.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/acktr.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

_FISHER = "    stats = record.statistics(logp.mean() + v.mean())\n"
_FACTORS = (
    "    a_bar = torch.cat([a, torch.ones_like(a[:, :1])], dim=1)  # [B, in + 1]\n"
    "    batch = a.shape[0]\n"
    "    return a_bar.T @ a_bar / batch, g.T @ g / batch\n"
)
_INVERSES = (
    "    return torch.linalg.inv(A + pi * root * eye_a), torch.linalg.inv(G + root / pi * eye_g)\n"
)
_SCALE = "    return min(1.0, math.sqrt(kl_clip / (lr**2 * vg)))\n"
_AVERAGE = "    return decay * average + (1 - decay) * new\n"
_REFRESH = "    refresh = updates % inverse_every == 0\n"
_PRECONDITION = "    return G_inv @ grad @ A_inv\n"
_FOLD = (
    '        state["A"][name] = running_average(state["A"].get(name), mpi_avg(A), stat_decay)\n'
    '        state["G"][name] = running_average(state["G"].get(name), mpi_avg(G), stat_decay)\n'
)
_NATURAL = '        precondition(grad, state["A_inv"][name], state["G_inv"][name])\n'

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "acktr_policy_never_moves": (
        "Mutant: the update never moves the networks (what the untrained policy plays, at "
        "every snapshot).",
        [("    optimizer.step()\n\n    # 6.", "\n    # 6.")],
    ),
    "acktr_empirical_fisher": (
        "Mutant: the empirical Fisher: the factors from the gradients of the real loss "
        "(advantage-weighted, at the real returns), not of the model's own log-likelihood.",
        [
            (
                _FISHER,
                "    stats = record.statistics(\n"
                '        -(logp * data["adv"]).mean() + vf_coef * ((v - data["ret"]) ** 2).mean()\n'
                "    )\n",
            )
        ],
    ),
    "acktr_factors_swapped": (
        "Mutant: the factors swapped in the natural gradient, A⁻¹ on the left and G⁻¹ on "
        "the right.",
        [(_NATURAL, '        precondition(grad, state["G_inv"][name], state["A_inv"][name])\n')],
    ),
    "acktr_no_damping": (
        "Mutant: the inverses without damping, A⁻¹ and G⁻¹.",
        [(_INVERSES, "    return torch.linalg.inv(A), torch.linalg.inv(G)\n")],
    ),
    "acktr_damping_unsplit": (
        "Mutant: λ added to both factors as it is, not split by π.",
        [
            (
                _INVERSES,
                "    return torch.linalg.inv(A + damping * eye_a), "
                "torch.linalg.inv(G + damping * eye_g)\n",
            )
        ],
    ),
    "acktr_damping_pi_inverted": (
        "Mutant: the split the wrong way round: √λ/π on A and π√λ on G.",
        [
            (
                _INVERSES,
                "    return torch.linalg.inv(A + root / pi * eye_a), "
                "torch.linalg.inv(G + pi * root * eye_g)\n",
            )
        ],
    ),
    "acktr_no_bias_column": (
        "Mutant: A from the inputs alone, without the column of ones for the bias.",
        [(_FACTORS, _FACTORS.replace("torch.cat([a, torch.ones_like(a[:, :1])], dim=1)", "a"))],
    ),
    "acktr_factors_summed": (
        "Mutant: the factors as sums over the batch, not means.",
        [(_FACTORS, _FACTORS.replace(" / batch, g.T @ g / batch", ", g.T @ g"))],
    ),
    "acktr_scale_without_sqrt": (
        "Mutant: the trust region's scale without the square root.",
        [(_SCALE, "    return min(1.0, kl_clip / (lr**2 * vg))\n")],
    ),
    "acktr_scale_without_lr": (
        "Mutant: the trust region's scale without the lr², as if the step were F̂⁻¹∇ itself.",
        [(_SCALE, "    return min(1.0, math.sqrt(kl_clip / vg))\n")],
    ),
    "acktr_average_decay_swapped": (
        "Mutant: the running average keeps 1 − decay of the old and decay of the new.",
        [(_AVERAGE, "    return (1 - decay) * average + decay * new\n")],
    ),
    "acktr_average_starts_at_zero": (
        "Mutant: the running average starts from 0, not from the first value.",
        [
            (
                "    if average is None:\n        return new\n",
                "    if average is None:\n        average = torch.zeros_like(new)\n",
            )
        ],
    ),
    "acktr_stale_inverse": (
        "Mutant: the inverses computed at the first update and never refreshed.",
        [(_REFRESH, "    refresh = updates == 0\n")],
    ),
    "acktr_inverse_every_update": (
        "Mutant: the inverses recomputed at every update, whatever inverse_every says.",
        [(_REFRESH, "    refresh = True\n")],
    ),
    "acktr_critic_with_actor_factors": (
        "Mutant: the critic's layers preconditioned with the actor's factors (layer by "
        "layer, in order).",
        [
            (
                _NATURAL,
                "        precondition(grad, *_actor_factors(state, name, layers))\n",
            ),
            (
                "def update_rule(\n",
                "def _actor_factors(state, name, layers):\n"
                "    names = list(layers)\n"
                "    actor = [n for n in names if n.startswith('pi.')]\n"
                "    if name.startswith('v.'):\n"
                "        name = actor[[n for n in names if n.startswith('v.')].index(name)]\n"
                "    return state['A_inv'][name], state['G_inv'][name]\n\n\n"
                "def update_rule(\n",
            ),
        ],
    ),
    "acktr_no_trust_region": (
        "Mutant: the natural gradient stepped as it is, ν always 1.",
        [("    nu = trust_region_scale(grads, nat_grads, lr, kl_clip)\n", "    nu = 1.0\n")],
    ),
    "acktr_entropy_after_step": (
        "Mutant: the entropy logged after the step, not before it.",
        [('        Entropy=pi_info_old["ent"],\n', '        Entropy=pi_info["ent"],\n')],
    ),
    "acktr_entropy_in_fisher": (
        "Mutant: the entropy bonus added to the Fisher's loss: the factors of the real "
        "objective's entropy term, not of the model's log-likelihood alone.",
        [
            (
                '        _, logp = ac.pi(data["obs"], data["act"])\n        v = ac.v(data["obs"])\n'
                + _FISHER,
                '        dist, logp = ac.pi(data["obs"], data["act"])\n        v = ac.v(data["obs"])\n'
                "    stats = record.statistics(logp.mean() + ent_coef * dist.entropy().mean()"
                " + v.mean())\n",
            )
        ],
    ),
    "acktr_factors_not_averaged": (
        "Mutant: each update's own factors, never averaged with the earlier ones.",
        [(_FOLD, '        state["A"][name], state["G"][name] = mpi_avg(A), mpi_avg(G)\n')],
    ),
    "acktr_decay_inverted_in_update": (
        "Mutant: the update folds its factors in with 1 − stat_decay as the decay: the new "
        "batch's factors weigh stat_decay.",
        [(_FOLD, _FOLD.replace("stat_decay)", "1 - stat_decay)"))],
    ),
    "acktr_inverses_of_batch_factors": (
        "Mutant: the damped inverses of this batch's factors, not of the running averages.",
        [
            (
                '                state["A"][name], state["G"][name], damping\n',
                "                A, G, damping\n",
            )
        ],
    ),
    "acktr_average_only_on_refresh": (
        "Mutant: the factors folded into the running averages only on the updates that "
        "refresh the inverses.",
        [(_FOLD, "        if refresh:\n" + _FOLD.replace("        state", "            state"))],
    ),
    "acktr_refresh_counted_from_one": (
        "Mutant: the refresh schedule counted from 1: the inverses are refreshed on the "
        "first update and then on updates inverse_every − 1, 2·inverse_every − 1, ...",
        [(_REFRESH, "    refresh = updates == 0 or (updates + 1) % inverse_every == 0\n")],
    ),
    "acktr_no_zero_grad": (
        "Mutant: optimizer.zero_grad() removed: gradients pile up across updates.",
        [("    optimizer.zero_grad()\n    loss_pi, pi_info_old", "    loss_pi, pi_info_old")],
    ),
}

MUST_CATCH = {
    "acktr_policy_never_moves": {"acktr/update/parameters"},
    "acktr_empirical_fisher": {"acktr/update/parameters", "acktr/update/inside"},
    "acktr_factors_swapped": {"acktr/update/parameters"},
    "acktr_no_damping": {"acktr/inverses", "acktr/inverses/damping"},
    "acktr_damping_unsplit": {"acktr/inverses", "acktr/inverses/damping"},
    "acktr_damping_pi_inverted": {"acktr/inverses", "acktr/inverses/damping"},
    "acktr_no_bias_column": {"acktr/factors", "acktr/factors/shape"},
    "acktr_factors_summed": {"acktr/factors", "acktr/factors/shape"},
    "acktr_scale_without_sqrt": {"acktr/scale", "acktr/scale/settings"},
    "acktr_scale_without_lr": {"acktr/scale", "acktr/scale/settings"},
    "acktr_average_decay_swapped": {"acktr/average", "acktr/average/decay"},
    "acktr_average_starts_at_zero": {"acktr/average/first"},
    "acktr_stale_inverse": {"acktr/update/refresh"},
    "acktr_inverse_every_update": {"acktr/update/refresh"},
    "acktr_critic_with_actor_factors": {"acktr/update/parameters", "acktr/update/inside"},
    "acktr_no_trust_region": {"acktr/update/parameters", "acktr/update/logged"},
    "acktr_no_zero_grad": {"acktr/update/parameters"},
    "acktr_entropy_after_step": {"acktr/update/logged"},
    "acktr_entropy_in_fisher": {"acktr/update/parameters"},
    "acktr_factors_not_averaged": {"acktr/update/refresh"},
    "acktr_decay_inverted_in_update": {"acktr/update/refresh"},
    "acktr_inverses_of_batch_factors": {"acktr/update/refresh"},
    "acktr_average_only_on_refresh": {"acktr/update/refresh"},
    "acktr_refresh_counted_from_one": {"acktr/update/refresh"},
}

# Known-right, written differently: each must score every point.
ALTERNATIVES = {
    "acktr_inverses_by_solve": (
        "Alternative: the damped inverses by torch.linalg.solve against the identity.",
        [
            (
                _INVERSES,
                "    return (\n"
                "        torch.linalg.solve(A + pi * root * eye_a, eye_a),\n"
                "        torch.linalg.solve(G + root / pi * eye_g, eye_g),\n"
                "    )\n",
            )
        ],
    ),
    "acktr_inverses_by_cholesky": (
        "Alternative: the damped inverses through a Cholesky factorisation.",
        [
            (
                _INVERSES,
                "    damped_a = torch.linalg.cholesky(A + pi * root * eye_a)\n"
                "    damped_g = torch.linalg.cholesky(G + root / pi * eye_g)\n"
                "    return torch.cholesky_inverse(damped_a), torch.cholesky_inverse(damped_g)\n",
            )
        ],
    ),
    "acktr_eigen_form": (
        "Alternative: Baselines' eigen-decomposition route to the same damped inverses: "
        "Q diag(1 / (d + λ_factor)) Qᵀ for each factor.",
        [
            (
                _INVERSES,
                "    d_a, q_a = torch.linalg.eigh(A)\n"
                "    d_g, q_g = torch.linalg.eigh(G)\n"
                "    inv_a = q_a @ torch.diag(1 / (d_a + pi * root)) @ q_a.T\n"
                "    inv_g = q_g @ torch.diag(1 / (d_g + root / pi)) @ q_g.T\n"
                "    return inv_a, inv_g\n",
            )
        ],
    ),
    "acktr_precondition_by_kronecker": (
        "Alternative: the natural gradient as (A⁻¹ ⊗ G⁻¹) vec(∇W), the Kronecker product "
        "formed explicitly.",
        [
            (
                _PRECONDITION,
                "    vec = grad.T.reshape(-1)  # columns stacked\n"
                "    nat = torch.kron(A_inv, G_inv) @ vec\n"
                "    return nat.reshape(grad.shape[1], grad.shape[0]).T\n",
            )
        ],
    ),
    "acktr_factors_by_einsum": (
        "Alternative: the factors by einsum over the batch, the bias column by padding.",
        [
            (
                _FACTORS,
                "    a_bar = torch.nn.functional.pad(a, (0, 1), value=1.0)\n"
                "    return (\n"
                "        torch.einsum('bi,bj->ij', a_bar, a_bar) / len(a),\n"
                "        torch.einsum('bi,bj->ij', g, g) / len(g),\n"
                "    )\n",
            )
        ],
    ),
    "acktr_scale_as_tensor": (
        "Alternative: the trust region's scale as a 0-d tensor, clamped.",
        [
            (
                "    vg = sum(float((g * n).sum()) for g, n in zip(grads, nat_grads))\n" + _SCALE,
                "    vg = sum((g * n).sum() for g, n in zip(grads, nat_grads))\n"
                "    return torch.clamp(torch.sqrt(kl_clip / (lr**2 * vg)), max=1.0)\n",
            )
        ],
    ),
}

# Other readings of the logged values that the docstring accepts: none.
READINGS: dict = {}
