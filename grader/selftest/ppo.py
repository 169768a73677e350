"""The ppo lab's self-test: edits of solutions/ppo.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/ppo.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "ppo_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("        pi_optimizer.step()\n", "")],
    ),
    "ppo_clip_hardcoded": (
        "Mutant: loss_pi_fn ignores clip_ratio and uses 0.2 (in the clip and the clip fraction).",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n",
                "    clip_adv = torch.clamp(ratio, 1 - 0.2, 1 + 0.2) * adv\n",
            ),
            (
                "    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)\n",
                "    clipped = ratio.gt(1 + 0.2) | ratio.lt(1 - 0.2)\n",
            ),
        ],
    ),
    "ppo_clipfrac_wrong": (
        "Mutant: clip fraction counts only ratio > 1 + clip_ratio (misses ratio < 1 - clip_ratio).",
        [
            (
                "    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)\n",
                "    clipped = ratio.gt(1 + clip_ratio)\n",
            ),
        ],
    ),
    "ppo_early_stop_wrong_threshold": (
        "Mutant: early stop at kl > target_kl instead of kl > 1.5 * target_kl.",
        [
            (
                '        if mpi_avg(pi_info["kl"]) > 1.5 * target_kl:\n',
                '        if mpi_avg(pi_info["kl"]) > target_kl:\n',
            ),
        ],
    ),
    "ppo_logp_detached": (
        "Mutant: logp detached before the ratio, so the loss carries no gradient.",
        [
            (
                "    pi, logp = ac.pi(obs, act)\n",
                "    pi, logp = ac.pi(obs, act)\n    logp = logp.detach()\n",
            ),
        ],
    ),
    "ppo_max_not_min": (
        "Mutant: torch.max instead of torch.min in the clipped objective.",
        [
            (
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = -(torch.max(ratio * adv, clip_adv)).mean()\n",
            ),
        ],
    ),
    "ppo_no_clip": (
        "Mutant: no clipping (loss = -(ratio * adv).mean()).",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = -(ratio * adv).mean()\n",
            ),
        ],
    ),
    "ppo_no_early_stop": (
        "Mutant: the KL early-stopping check is removed.",
        [
            (
                "from spinup_lite.mpi import mpi_avg, mpi_avg_grads\n",
                "from spinup_lite.mpi import mpi_avg_grads\n",
            ),
            (
                '        if mpi_avg(pi_info["kl"]) > 1.5 * target_kl:\n            break  # early stopping: the policy moved far enough from π_k\n',
                "",
            ),
        ],
    ),
    "ppo_no_minus": (
        "Mutant: no minus sign (loss = +mean(min(...)), descends on L).",
        [
            (
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = (torch.min(ratio * adv, clip_adv)).mean()\n",
            ),
        ],
    ),
    "ppo_no_zero_grad": (
        "Mutant: pi_optimizer.zero_grad() removed from the policy loop (grads accumulate).",
        [
            ("        pi_optimizer.zero_grad()\n", ""),
        ],
    ),
    "ppo_ratio_inverted": (
        "Mutant: inverted ratio, exp(logp_old - logp).",
        [
            (
                "    ratio = torch.exp(logp - logp_old)\n",
                "    ratio = torch.exp(logp_old - logp)\n",
            ),
        ],
    ),
    "ppo_ratio_of_logs": (
        "Mutant: the ratio as logp / logp_old (a ratio of log-probabilities, not of "
        "probabilities: exp(logp - logp_old) is the one).",
        [
            (
                "    ratio = torch.exp(logp - logp_old)\n",
                "    ratio = logp / logp_old\n",
            ),
        ],
    ),
    "ppo_sum_not_mean": (
        "Mutant: .sum() instead of .mean() in the policy loss.",
        [
            (
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).sum()\n",
            ),
        ],
    ),
    "ppo_v_against_adv": (
        "Mutant: value loss regresses on data['adv'] instead of ret.",
        [
            (
                '    obs, ret = data["obs"], data["ret"]\n',
                '    obs, ret = data["obs"], data["adv"]\n',
            ),
        ],
    ),
    "ppo_v_unsquared": (
        "Mutant: value loss not squared, (ac.v(obs) - ret).mean().",
        [
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return (ac.v(obs) - ret).mean()\n",
            ),
        ],
    ),
    "ppo_vf_steps_policy": (
        "Mutant: the value loop calls pi_optimizer.step() instead of vf_optimizer.step().",
        [
            ("        vf_optimizer.step()\n", "        pi_optimizer.step()\n"),
        ],
    ),
}

# Other readings of the logged values that the docstring accepts (each is a correct
# alternative too): (what it is, [(old, new), ...], the logged keys it adds accepted values to).
READINGS = {
    "ppo_entropy_per_dimension": (
        "Reading: the entropy as the mean over the batch and every action dimension, "
        "pi.entropy().mean() (for Box actions the whole action's entropy / act_dim).",
        [("ent = ac.pi.entropy(pi).mean().item()", "ent = pi.entropy().mean().item()")],
        ("Entropy", "pi_info:ent"),
    ),
    "ppo_logged_after_the_loop": (
        "Alternative (correct): DeltaLossPi, DeltaLossV, KL, ClipFrac and Entropy recomputed "
        "after both loops.",
        [
            (
                "    logger.store(\n",
                "    loss_pi, pi_info = loss_pi_fn(data, ac, clip_ratio)  # after every step\n"
                "    loss_v = loss_v_fn(data, ac)\n    logger.store(\n",
            ),
            ('        Entropy=pi_info_old["ent"],\n', '        Entropy=pi_info["ent"],\n'),
        ],
        ("DeltaLossPi", "DeltaLossV", "KL", "ClipFrac", "Entropy"),
    ),
    "ppo_entropy_at_the_last_step": (
        "Alternative (correct): Entropy from the last loss_pi_fn call in the policy loop.",
        [('        Entropy=pi_info_old["ent"],\n', '        Entropy=pi_info["ent"],\n')],
        ("Entropy",),
    ),
}

MUST_CATCH = {
    "ppo_policy_never_moves": {"ppo/update/parameters"},
    "ppo_clip_hardcoded": {"ppo/loss_pi/clip_ratio_0.1", "ppo/loss_pi/clip_ratio_0.3"},
    "ppo_clipfrac_wrong": {"ppo/pi_info"},
    "ppo_early_stop_wrong_threshold": {"ppo/update/early_stop"},
    "ppo_logp_detached": {"ppo/loss_pi/gradients", "ppo/loss_pi/graph"},
    "ppo_max_not_min": {"ppo/loss_pi/clipped_below_negative_adv", "ppo/loss_pi/discrete"},
    "ppo_no_clip": {"ppo/loss_pi/clipped_above_positive_adv", "ppo/loss_pi/gradients"},
    "ppo_no_early_stop": {"ppo/update/early_stop", "ppo/update/parameters"},
    "ppo_no_minus": {"ppo/loss_pi/gradients", "ppo/loss_pi/ratio_one"},
    "ppo_no_zero_grad": {"ppo/update/parameters"},
    "ppo_ratio_inverted": {"ppo/loss_pi/discrete", "ppo/loss_pi/gradients"},
    "ppo_ratio_of_logs": {"ppo/loss_pi/discrete", "ppo/loss_pi/box"},
    "ppo_sum_not_mean": {"ppo/loss_pi/discrete", "ppo/loss_pi/ratio_one"},
    "ppo_v_against_adv": {"ppo/loss_v"},
    "ppo_v_unsquared": {"ppo/loss_v", "ppo/loss_v/gradients"},
    "ppo_vf_steps_policy": {"ppo/update/parameters"},
}

# Known-right, written differently: (what it is, [(old, new), ...]). Each must score everything.
ALTERNATIVES = {
    "ppo_spinup_stop_iter": (
        "Alternative (correct): Spinning Up's loop, which logs its loop index as StopIter.",
        [
            (
                "    steps = 0\n    for _ in range(train_pi_iters):\n",
                "    for i in range(train_pi_iters):\n",
            ),
            ("        pi_optimizer.step()\n        steps += 1\n", "        pi_optimizer.step()\n"),
            ("        StopIter=steps,\n", "        StopIter=i,\n"),
        ],
    ),
    "ppo_g_form": (
        "Alternative (correct): Spinning Up's g(eps, A) form of the clipped objective.",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    g = torch.where(adv >= 0, (1 + clip_ratio) * adv, (1 - clip_ratio) * adv)\n    loss_pi = -(torch.min(ratio * adv, g)).mean()\n",
            ),
        ],
    ),
    "ppo_approx_kl_negated": (
        "Alternative (correct): KL as -(logp - logp_old).mean(), clip fraction via |ratio - 1|.",
        [
            (
                "    approx_kl = (logp_old - logp).mean().item()\n",
                "    approx_kl = -(logp - logp_old).mean().item()\n",
            ),
            (
                "    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)\n",
                "    clipped = (ratio - 1).abs() > clip_ratio\n",
            ),
        ],
    ),
    "ppo_mse_loss": (
        "Alternative (correct): value loss via torch.nn.functional.mse_loss.",
        [
            ("import torch\n", "import torch\nimport torch.nn.functional as F\n"),
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return F.mse_loss(ac.v(obs), ret)\n",
            ),
        ],
    ),
    "ppo_torch_where": (
        "Alternative (correct): the clip written with torch.where instead of torch.clamp.",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n",
                "    hi = torch.full_like(ratio, 1 + clip_ratio)\n    lo = torch.full_like(ratio, 1 - clip_ratio)\n    clipped_ratio = torch.where(ratio > hi, hi, torch.where(ratio < lo, lo, ratio))\n    clip_adv = clipped_ratio * adv\n",
            ),
        ],
    ),
}
