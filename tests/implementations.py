"""Known-wrong and known-right implementations, as edits of solutions/.

Each entry is (lab, what it is, [(old, new), ...]): the solution file with each
``old`` text replaced by ``new``. Kept as edits, not copies, so that they follow
every change to the reference; ``materialise`` writes one out as a submission
folder. tests/test_grader.py checks that the grader fails every mutant on the
checks that should catch it and gives every alternative full marks.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MUTANTS = {
    "ppo_clip_hardcoded": (
        "ppo",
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
        "ppo",
        "Mutant: clip fraction counts only ratio > 1 + clip_ratio (misses ratio < 1 - clip_ratio).",
        [
            (
                "    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)\n",
                "    clipped = ratio.gt(1 + clip_ratio)\n",
            ),
        ],
    ),
    "ppo_early_stop_wrong_threshold": (
        "ppo",
        "Mutant: early stop at kl > target_kl instead of kl > 1.5 * target_kl.",
        [
            (
                '        if mpi_avg(pi_info["kl"]) > 1.5 * target_kl:\n',
                '        if mpi_avg(pi_info["kl"]) > target_kl:\n',
            ),
        ],
    ),
    "ppo_logp_detached": (
        "ppo",
        "Mutant: logp detached before the ratio, so the loss carries no gradient.",
        [
            (
                "    pi, logp = ac.pi(obs, act)\n",
                "    pi, logp = ac.pi(obs, act)\n    logp = logp.detach()\n",
            ),
        ],
    ),
    "ppo_max_not_min": (
        "ppo",
        "Mutant: torch.max instead of torch.min in the clipped objective.",
        [
            (
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = -(torch.max(ratio * adv, clip_adv)).mean()\n",
            ),
        ],
    ),
    "ppo_no_clip": (
        "ppo",
        "Mutant: no clipping (loss = -(ratio * adv).mean()).",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = -(ratio * adv).mean()\n",
            ),
        ],
    ),
    "ppo_no_early_stop": (
        "ppo",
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
        "ppo",
        "Mutant: no minus sign (loss = +mean(min(...)), descends on L).",
        [
            (
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = (torch.min(ratio * adv, clip_adv)).mean()\n",
            ),
        ],
    ),
    "ppo_no_zero_grad": (
        "ppo",
        "Mutant: pi_optimizer.zero_grad() removed from the policy loop (grads accumulate).",
        [
            ("        pi_optimizer.zero_grad()\n", ""),
        ],
    ),
    "ppo_ratio_inverted": (
        "ppo",
        "Mutant: inverted ratio, exp(logp_old - logp).",
        [
            (
                "    ratio = torch.exp(logp - logp_old)\n",
                "    ratio = torch.exp(logp_old - logp)\n",
            ),
        ],
    ),
    "ppo_sum_not_mean": (
        "ppo",
        "Mutant: .sum() instead of .mean() in the policy loss.",
        [
            (
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    loss_pi = -(torch.min(ratio * adv, clip_adv)).sum()\n",
            ),
        ],
    ),
    "ppo_v_against_adv": (
        "ppo",
        "Mutant: value loss regresses on data['adv'] instead of ret.",
        [
            (
                '    obs, ret = data["obs"], data["ret"]\n',
                '    obs, ret = data["obs"], data["adv"]\n',
            ),
        ],
    ),
    "ppo_v_unsquared": (
        "ppo",
        "Mutant: value loss not squared, (ac.v(obs) - ret).mean().",
        [
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return (ac.v(obs) - ret).mean()\n",
            ),
        ],
    ),
    "ppo_vf_steps_policy": (
        "ppo",
        "Mutant: the value loop calls pi_optimizer.step() instead of vf_optimizer.step().",
        [
            ("        vf_optimizer.step()\n", "        pi_optimizer.step()\n"),
        ],
    ),
    "vpg_logp_detached": (
        "vpg",
        "Mutant: logp detached, so the policy loss carries no gradient.",
        [
            (
                "    pi, logp = ac.pi(obs, act)\n",
                "    pi, logp = ac.pi(obs, act)\n    logp = logp.detach()\n",
            ),
        ],
    ),
    "vpg_no_minus": (
        "vpg",
        "Mutant: no minus sign (loss = mean(logp * adv)).",
        [
            ("    loss_pi = -(logp * adv).mean()\n", "    loss_pi = (logp * adv).mean()\n"),
        ],
    ),
    "vpg_no_zero_grad": (
        "vpg",
        "Mutant: vf_optimizer.zero_grad() removed from the value loop (grads accumulate).",
        [
            ("        vf_optimizer.zero_grad()\n", ""),
        ],
    ),
    "vpg_sum_not_mean": (
        "vpg",
        "Mutant: .sum() instead of .mean() in the policy loss.",
        [
            ("    loss_pi = -(logp * adv).mean()\n", "    loss_pi = -(logp * adv).sum()\n"),
        ],
    ),
    "vpg_v_against_adv": (
        "vpg",
        "Mutant: value loss regresses on data['adv'] instead of ret.",
        [
            (
                '    obs, ret = data["obs"], data["ret"]\n',
                '    obs, ret = data["obs"], data["adv"]\n',
            ),
        ],
    ),
    "vpg_v_unsquared": (
        "vpg",
        "Mutant: value loss not squared, (ac.v(obs) - ret).mean().",
        [
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return (ac.v(obs) - ret).mean()\n",
            ),
        ],
    ),
    "vpg_vf_steps_policy": (
        "vpg",
        "Mutant: the value loop calls pi_optimizer.step() instead of vf_optimizer.step().",
        [
            ("        vf_optimizer.step()\n", "        pi_optimizer.step()\n"),
        ],
    ),
}

ALTERNATIVES = {
    "ppo_g_form": (
        "ppo",
        "Alternative (correct): Spinning Up's g(eps, A) form of the clipped objective.",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n    loss_pi = -(torch.min(ratio * adv, clip_adv)).mean()\n",
                "    g = torch.where(adv >= 0, (1 + clip_ratio) * adv, (1 - clip_ratio) * adv)\n    loss_pi = -(torch.min(ratio * adv, g)).mean()\n",
            ),
        ],
    ),
    "ppo_kl_alternative": (
        "ppo",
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
        "ppo",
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
        "ppo",
        "Alternative (correct): the clip written with torch.where instead of torch.clamp.",
        [
            (
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n",
                "    hi = torch.full_like(ratio, 1 + clip_ratio)\n    lo = torch.full_like(ratio, 1 - clip_ratio)\n    clipped_ratio = torch.where(ratio > hi, hi, torch.where(ratio < lo, lo, ratio))\n    clip_adv = clipped_ratio * adv\n",
            ),
        ],
    ),
    "vpg_kl_alternative": (
        "vpg",
        "Alternative (correct): KL written as -(logp - logp_old).mean().",
        [
            (
                "    approx_kl = (logp_old - logp).mean().item()\n",
                "    approx_kl = -(logp - logp_old).mean().item()\n",
            ),
        ],
    ),
    "vpg_mse_loss": (
        "vpg",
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


def materialise(name: str, folder: Path) -> Path:
    """Write mutant or alternative ``name`` as ``folder/<lab>.py``; returns the folder."""
    lab, what, edits = {**MUTANTS, **ALTERNATIVES}[name]
    source = "".join(
        line
        for line in (ROOT / "solutions" / f"{lab}.py").read_text().splitlines(keepends=True)
        if line.strip() not in ("### BEGIN SOLUTION", "### END SOLUTION")
    )
    for old, new in edits:
        if source.count(old) != 1:
            raise ValueError(
                f"{name}: the text to edit is no longer in solutions/{lab}.py: {old!r}"
            )
        source = source.replace(old, new)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{lab}.py").write_text(f'"""{what}"""\n' + source)
    return folder
