"""The vpg lab's self-test: edits of solutions/vpg.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/vpg.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "vpg_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("    pi_optimizer.step()\n", "")],
    ),
    "vpg_logp_detached": (
        "Mutant: logp detached, so the policy loss carries no gradient.",
        [
            (
                "    pi, logp = ac.pi(obs, act)\n",
                "    pi, logp = ac.pi(obs, act)\n    logp = logp.detach()\n",
            ),
        ],
    ),
    "vpg_no_minus": (
        "Mutant: no minus sign (loss = mean(logp * adv)).",
        [
            ("    loss_pi = -(logp * adv).mean()\n", "    loss_pi = (logp * adv).mean()\n"),
        ],
    ),
    "vpg_no_zero_grad": (
        "Mutant: vf_optimizer.zero_grad() removed from the value loop (grads accumulate).",
        [
            ("        vf_optimizer.zero_grad()\n", ""),
        ],
    ),
    "vpg_sum_not_mean": (
        "Mutant: .sum() instead of .mean() in the policy loss.",
        [
            ("    loss_pi = -(logp * adv).mean()\n", "    loss_pi = -(logp * adv).sum()\n"),
        ],
    ),
    "vpg_v_against_adv": (
        "Mutant: value loss regresses on data['adv'] instead of ret.",
        [
            (
                '    obs, ret = data["obs"], data["ret"]\n',
                '    obs, ret = data["obs"], data["adv"]\n',
            ),
        ],
    ),
    "vpg_v_unsquared": (
        "Mutant: value loss not squared, (ac.v(obs) - ret).mean().",
        [
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return (ac.v(obs) - ret).mean()\n",
            ),
        ],
    ),
    "vpg_vf_steps_policy": (
        "Mutant: the value loop calls pi_optimizer.step() instead of vf_optimizer.step().",
        [
            ("        vf_optimizer.step()\n", "        pi_optimizer.step()\n"),
        ],
    ),
}

# Other readings of the logged values that the docstring accepts (each is a correct
# alternative too): (what it is, [(old, new), ...], the logged keys it adds accepted values to).
READINGS = {
    "vpg_entropy_per_dimension": (
        "Reading: the entropy as the mean over the batch and every action dimension, "
        "pi.entropy().mean() (for Box actions the whole action's entropy / act_dim).",
        [("ent = ac.pi.entropy(pi).mean().item()", "ent = pi.entropy().mean().item()")],
        ("Entropy", "pi_info:ent"),
    ),
    "vpg_spinning_up_logging": (
        "Alternative (correct): Spinning Up's vpg.py, which takes DeltaLossPi and KL from the "
        "loss before the step (so DeltaLossPi is 0).",
        [
            (
                "    loss_pi_new, pi_info = loss_pi_fn(data, ac)\n",
                "    loss_pi_new, pi_info = loss_pi, pi_info_old  # measured before the step\n",
            ),
        ],
        ("DeltaLossPi", "KL"),
    ),
    "vpg_value_loss_after_the_loop": (
        "Alternative (correct): DeltaLossV from the value loss recomputed after the loop.",
        [("    logger.store(\n", "    loss_v = loss_v_fn(data, ac)\n    logger.store(\n")],
        ("DeltaLossV",),
    ),
}

MUST_CATCH = {
    "vpg_policy_never_moves": {"vpg/update/parameters"},
    "vpg_logp_detached": {"vpg/loss_pi/graph"},
    "vpg_no_minus": {"vpg/loss_pi/discrete", "vpg/loss_pi/gradients"},
    "vpg_no_zero_grad": {"vpg/update/parameters"},
    "vpg_sum_not_mean": {"vpg/loss_pi/discrete"},
    "vpg_v_against_adv": {"vpg/loss_v"},
    "vpg_v_unsquared": {"vpg/loss_v"},
    "vpg_vf_steps_policy": {"vpg/update/parameters"},
}

# Known-right, written differently: (what it is, [(old, new), ...]). Each must score everything.
ALTERNATIVES = {
    "vpg_kl_alternative": (
        "Alternative (correct): KL written as -(logp - logp_old).mean().",
        [
            (
                "    approx_kl = (logp_old - logp).mean().item()\n",
                "    approx_kl = -(logp - logp_old).mean().item()\n",
            ),
        ],
    ),
    "vpg_mse_loss": (
        "Alternative (correct): torch.mean(-(logp * adv)) and F.mse_loss for the value loss.",
        [
            (
                "\nfrom spinup_lite.mpi import mpi_avg_grads\n",
                "\nimport torch\nimport torch.nn.functional as F\n\nfrom spinup_lite.mpi import mpi_avg_grads\n",
            ),
            ("    loss_pi = -(logp * adv).mean()\n", "    loss_pi = torch.mean(-(logp * adv))\n"),
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return F.mse_loss(ac.v(obs), ret)\n",
            ),
        ],
    ),
}
