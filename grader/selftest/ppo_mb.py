"""The ppo_mb lab's self-test: edits of solutions/ppo_mb.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/ppo_mb.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

_NORM = "    adv = (adv - adv.mean()) / (adv.std() + 1e-8)\n"
_CLIP = "            torch.nn.utils.clip_grad_norm_(ac.parameters(), max_grad_norm)\n"
_LOOP = (
    "    for _ in range(update_epochs):\n"
    "        for idx in minibatches():\n"
    "            mb = {k: v[idx] for k, v in data.items()}\n"
)
_LOSS = "            loss = loss_pi + vf_coef * loss_v_fn(mb, ac, clip_ratio, clip_vloss)\n"
_V_CLIP = "        loss = torch.max(loss, (v_clipped - ret) ** 2)\n"
_SURROGATE = "    loss_pi = -torch.min(ratio * adv, clip_adv).mean() - ent_coef * entropy\n"

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "ppo_mb_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("            optimizer.step()\n", "")],
    ),
    "ppo_mb_no_adv_norm": (
        "Mutant: the advantages are not normalised.",
        [(_NORM, "")],
    ),
    "ppo_mb_adv_norm_whole_rollout": (
        "Mutant: the advantages are normalised once over the whole rollout, not per minibatch.",
        [
            (_NORM, ""),
            (
                "    clip_fracs = []\n",
                "    clip_fracs = []\n"
                '    adv = data["adv"]\n'
                '    data = {**data, "adv": (adv - adv.mean()) / (adv.std() + 1e-8)}\n',
            ),
        ],
    ),
    "ppo_mb_entropy_sign": (
        "Mutant: the entropy bonus with the wrong sign, a penalty on exploring.",
        [(_SURROGATE, _SURROGATE.replace("- ent_coef", "+ ent_coef"))],
    ),
    "ppo_mb_vloss_never_clipped": (
        "Mutant: the value loss is never clipped, whatever clip_vloss says.",
        [(_V_CLIP, "")],
    ),
    "ppo_mb_vloss_min": (
        "Mutant: the clipped value loss takes the smaller of the two errors, not the larger.",
        [(_V_CLIP, _V_CLIP.replace("torch.max", "torch.min"))],
    ),
    "ppo_mb_vloss_no_half": (
        "Mutant: the value loss without its ½.",
        [("    return 0.5 * loss.mean()\n", "    return loss.mean()\n")],
    ),
    "ppo_mb_no_grad_clip": (
        "Mutant: no gradient-norm clipping.",
        [(_CLIP, "")],
    ),
    "ppo_mb_clip_hardcoded": (
        "Mutant: the gradient norm clipped to 0.5 whatever max_grad_norm is.",
        [(_CLIP, _CLIP.replace("max_grad_norm)", "0.5)"))],
    ),
    "ppo_mb_vf_coef_ignored": (
        "Mutant: the value loss added without its coefficient vf_coef.",
        [(_LOSS, _LOSS.replace("vf_coef * ", ""))],
    ),
    "ppo_mb_one_shuffle": (
        "Mutant: one shuffle for every pass: minibatches() called once, outside the loop.",
        [
            (
                _LOOP,
                "    batches = minibatches()\n"
                "    for _ in range(update_epochs):\n"
                "        for idx in batches:\n"
                "            mb = {k: v[idx] for k, v in data.items()}\n",
            )
        ],
    ),
    "ppo_mb_whole_batch_steps": (
        "Mutant: each step on the whole rollout, not on a minibatch.",
        [(_LOOP, _LOOP.replace("{k: v[idx] for k, v in data.items()}", "data"))],
    ),
    "ppo_mb_one_pass": (
        "Mutant: one pass over the rollout, whatever update_epochs is.",
        [(_LOOP, _LOOP.replace("range(update_epochs)", "range(1)"))],
    ),
    "ppo_mb_no_zero_grad": (
        "Mutant: optimizer.zero_grad() removed, so gradients pile up from step to step.",
        [("            optimizer.zero_grad()\n", "")],
    ),
}

MUST_CATCH = {
    "ppo_mb_policy_never_moves": {"ppo_mb/update/parameters"},
    "ppo_mb_no_adv_norm": {"ppo_mb/loss_pi/discrete", "ppo_mb/loss_pi/box"},
    "ppo_mb_adv_norm_whole_rollout": {"ppo_mb/loss_pi/discrete", "ppo_mb/update/parameters"},
    "ppo_mb_entropy_sign": {"ppo_mb/loss_pi/entropy"},
    "ppo_mb_vloss_never_clipped": {"ppo_mb/loss_v"},
    "ppo_mb_vloss_min": {"ppo_mb/loss_v"},
    "ppo_mb_vloss_no_half": {"ppo_mb/loss_v", "ppo_mb/loss_v/unclipped"},
    "ppo_mb_no_grad_clip": {"ppo_mb/update/one_step", "ppo_mb/update/parameters"},
    "ppo_mb_clip_hardcoded": {"ppo_mb/update/clip"},
    "ppo_mb_vf_coef_ignored": {"ppo_mb/update/vf_coef"},
    "ppo_mb_one_shuffle": {"ppo_mb/update/parameters"},
    "ppo_mb_whole_batch_steps": {"ppo_mb/update/parameters"},
    "ppo_mb_one_pass": {"ppo_mb/update/parameters"},
    "ppo_mb_no_zero_grad": {"ppo_mb/update/parameters"},
}

# Known-right, written differently: each must score every point.
ALTERNATIVES = {
    "ppo_mb_cleanrl_style": (
        "Alternative: CleanRL's way: the larger of two negated surrogates, the log-ratio "
        "exponentiated, the clip fraction from |ratio − 1|, the value loss as two named terms.",
        [
            (
                "    ratio = torch.exp(logp - logp_old)\n"
                "    clip_adv = torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio) * adv\n"
                "    entropy = ac.pi.entropy(pi).mean()\n" + _SURROGATE + "\n"
                "    clipped = ratio.gt(1 + clip_ratio) | ratio.lt(1 - clip_ratio)\n",
                "    logratio = logp - logp_old\n"
                "    ratio = logratio.exp()\n"
                "    pg_loss1 = -adv * ratio\n"
                "    pg_loss2 = -adv * torch.clamp(ratio, 1 - clip_ratio, 1 + clip_ratio)\n"
                "    entropy = ac.pi.entropy(pi).mean()\n"
                "    loss_pi = torch.max(pg_loss1, pg_loss2).mean() - ent_coef * entropy\n"
                "\n"
                "    clipped = (ratio - 1.0).abs() > clip_ratio\n",
            ),
            (
                "    v = ac.v(obs)\n"
                "    loss = (v - ret) ** 2\n"
                "    if clip_vloss:\n"
                "        v_clipped = val_old + torch.clamp(v - val_old, -clip_ratio, clip_ratio)\n"
                + _V_CLIP
                + "    return 0.5 * loss.mean()\n",
                "    newvalue = ac.v(obs)\n"
                "    if not clip_vloss:\n"
                "        return 0.5 * torch.nn.functional.mse_loss(newvalue, ret)\n"
                "    v_loss_unclipped = (newvalue - ret) ** 2\n"
                "    v_clipped = val_old + torch.clamp(newvalue - val_old, -clip_ratio, clip_ratio)\n"
                "    v_loss_clipped = (v_clipped - ret) ** 2\n"
                "    return 0.5 * torch.max(v_loss_unclipped, v_loss_clipped).mean()\n",
            ),
        ],
    ),
    "ppo_mb_box_entropy_by_hand": (
        "Alternative: the entropy of a Gaussian action summed over its dimensions by hand.",
        [
            (
                "    entropy = ac.pi.entropy(pi).mean()\n",
                "    ent = pi.entropy()\n"
                "    entropy = (ent.sum(-1) if ent.dim() > 1 else ent).mean()\n",
            )
        ],
    ),
    "ppo_mb_two_backward_passes": (
        "Alternative: the two losses' gradients taken one backward pass each, before one step.",
        [
            (
                _LOSS + "            loss.backward()\n",
                "            loss_pi.backward()\n"
                "            (vf_coef * loss_v_fn(mb, ac, clip_ratio, clip_vloss)).backward()\n",
            )
        ],
    ),
    "ppo_mb_clip_both_networks_by_name": (
        "Alternative: the clip over the actor's and the critic's parameters, listed by hand.",
        [
            (
                _CLIP,
                "            params = [*ac.pi.parameters(), *ac.v.parameters()]\n"
                "            torch.nn.utils.clip_grad_norm_(params, max_grad_norm)\n",
            )
        ],
    ),
}

# Other readings of the logged values that the docstring accepts.
READINGS: dict = {}
