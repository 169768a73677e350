"""The ppo_kl lab's self-test: edits of solutions/ppo_kl.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/ppo_kl.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

_KL = (
    "    kl = kl_divergence(pi_old, pi)\n    if kl.dim() > 1:\n"
    "        kl = kl.sum(-1)  # Box actions: [N, act_dim] -> [N]\n    kl = kl.mean()\n"
)
_ADAPT = (
    "    if d < target_kl / 1.5:\n        new_beta = beta / 2\n"
    "    elif d > target_kl * 1.5:\n        new_beta = beta * 2\n"
    "    else:\n        new_beta = beta\n"
)

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "ppo_kl_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("        pi_optimizer.step()\n", "")],
    ),
    "ppo_kl_kl_reversed": (
        "Mutant: the reversed KL, KL[π_θ ‖ π_k], in the penalty.",
        [("    kl = kl_divergence(pi_old, pi)\n", "    kl = kl_divergence(pi, pi_old)\n")],
    ),
    "ppo_kl_sample_kl": (
        "Mutant: the sample estimate mean(logp_old - logp) in place of the exact KL.",
        [
            (_KL, "    kl = (logp_old - logp).mean()\n"),
            ("from torch.distributions import kl_divergence\n", ""),
        ],
    ),
    "ppo_kl_kl_not_summed": (
        "Mutant: a Box action's KL averaged over its dimensions instead of summed.",
        [
            (
                "        kl = kl.sum(-1)  # Box actions: [N, act_dim] -> [N]\n",
                "        kl = kl.mean(-1)\n",
            )
        ],
    ),
    "ppo_kl_penalty_sign": (
        "Mutant: the penalty subtracted from the loss, so the KL is rewarded.",
        [
            (
                "    loss_pi = -(ratio * adv).mean() + beta * kl\n",
                "    loss_pi = -(ratio * adv).mean() - beta * kl\n",
            )
        ],
    ),
    "ppo_kl_beta_wrong_direction": (
        "Mutant: β doubles when the KL is small and halves when it is large.",
        [
            (
                _ADAPT,
                _ADAPT.replace("beta / 2", "BETA_HALF")
                .replace("beta * 2", "beta / 2")
                .replace("BETA_HALF", "beta * 2"),
            )
        ],
    ),
    "ppo_kl_beta_not_carried": (
        "Mutant: β starts again at 1 every epoch, ignoring the β it is given.",
        [
            (
                "    pi_l_old, pi_info_old = loss_pi_fn(data, ac, pi_old, beta)\n",
                "    beta = 1.0\n    pi_l_old, pi_info_old = loss_pi_fn(data, ac, pi_old, beta)\n",
            )
        ],
    ),
    "ppo_kl_target_hardcoded": (
        "Mutant: β adapts around 0.01 whatever target_kl is.",
        [(_ADAPT, _ADAPT.replace("target_kl", "0.01"))],
    ),
    "ppo_kl_no_zero_grad": (
        "Mutant: pi_optimizer.zero_grad() removed from the policy loop (grads accumulate).",
        [("        pi_optimizer.zero_grad()\n", "")],
    ),
}

# Other readings of the logged values that the docstring accepts (each is a correct
# alternative too): (what it is, [(old, new), ...], the logged keys it adds accepted values to).
READINGS = {
    "ppo_kl_entropy_per_dimension": (
        "Reading: the entropy as the mean over the batch and every action dimension, "
        "pi.entropy().mean() (for Box actions the whole action's entropy / act_dim).",
        [("ent=ac.pi.entropy(pi).mean().item()", "ent=pi.entropy().mean().item()")],
        ("Entropy", "pi_info:ent"),
    ),
    "ppo_kl_logged_after_the_loop": (
        "Alternative (correct): DeltaLossV recomputed after the value loop, Entropy after the "
        "policy steps.",
        [
            ("    logger.store(\n", "    loss_v = loss_v_fn(data, ac)\n    logger.store(\n"),
            ('        Entropy=pi_info_old["ent"],\n', '        Entropy=pi_info["ent"],\n'),
        ],
        ("DeltaLossV", "Entropy"),
    ),
    "ppo_kl_delta_at_the_last_step": (
        "Alternative (correct): DeltaLossPi from the last loss_pi_fn call in the policy loop.",
        [
            (
                "    loss_pi, pi_info = loss_pi_fn(data, ac, pi_old, beta)\n    d = ",
                "    last_loss_pi = loss_pi\n    _, pi_info = loss_pi_fn(data, ac, pi_old, beta)\n"
                "    loss_pi = last_loss_pi\n    d = ",
            ),
        ],
        ("DeltaLossPi",),
    ),
}

MUST_CATCH = {
    "ppo_kl_policy_never_moves": {"ppo_kl/update/parameters"},
    "ppo_kl_kl_reversed": {"ppo_kl/loss_pi/discrete", "ppo_kl/pi_info"},
    "ppo_kl_sample_kl": {"ppo_kl/loss_pi/discrete", "ppo_kl/loss_pi/gradients"},
    "ppo_kl_kl_not_summed": {"ppo_kl/loss_pi/box"},
    "ppo_kl_penalty_sign": {"ppo_kl/loss_pi/discrete", "ppo_kl/loss_pi/gradients"},
    "ppo_kl_beta_wrong_direction": {"ppo_kl/update/beta_halves", "ppo_kl/update/beta_doubles"},
    "ppo_kl_beta_not_carried": {"ppo_kl/update/beta_carried", "ppo_kl/update/beta_doubles"},
    "ppo_kl_target_hardcoded": {"ppo_kl/update/target_kl_0.05"},
    "ppo_kl_no_zero_grad": {"ppo_kl/update/parameters"},
}

# Known-right, written differently: (what it is, [(old, new), ...]). Each must score everything.
ALTERNATIVES = {
    "ppo_kl_kl_by_hand": (
        "Alternative (correct): the exact KL written out from the logits, or the means and stds.",
        [
            (
                _KL,
                (
                    "    if isinstance(pi, torch.distributions.Categorical):\n"
                    "        kl = (pi_old.probs * (pi_old.logits - pi.logits)).sum(-1)\n"
                    "    else:\n"
                    "        var, var_old = pi.scale**2, pi_old.scale**2\n"
                    "        kl = (torch.log(pi.scale / pi_old.scale)\n"
                    "              + (var_old + (pi_old.loc - pi.loc) ** 2) / (2 * var) - 0.5).sum(-1)\n"
                    "    kl = kl.mean()\n"
                ),
            )
        ],
    ),
    "ppo_kl_mse_and_inline_beta": (
        "Alternative (correct): F.mse_loss, and β adapted in one conditional expression.",
        [
            ("import torch\n", "import torch\nimport torch.nn.functional as F\n"),
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return F.mse_loss(ac.v(obs), ret)\n",
            ),
            (
                _ADAPT,
                "    new_beta = beta * 2 if d > 1.5 * target_kl else "
                "beta / 2 if d < target_kl / 1.5 else beta\n",
            ),
        ],
    ),
}
