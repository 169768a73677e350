"""The a2c lab's self-test: edits of solutions/a2c.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/a2c.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

_LOOP = (
    "    ret = torch.zeros_like(rew)\n"
    "    future = torch.zeros_like(rew[0])  # R_{t+1}, for each env\n"
    "    for t in reversed(range(rew.shape[0])):\n"
    "        future = torch.where(done[t] > 0, next_val[t], future)\n"
    "        future = rew[t] + gamma * (1 - terminated[t]) * future\n"
    "        ret[t] = future\n"
)
_STEP = "    (loss_pi + vf_coef * loss_v).backward()\n"
_CLIP = "    torch.nn.utils.clip_grad_norm_(ac.parameters(), max_grad_norm)\n"

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "a2c_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("    optimizer.step()\n", "")],
    ),
    "a2c_entropy_sign": (
        "Mutant: the entropy bonus with the wrong sign, a penalty on exploring.",
        [
            (
                "    loss_pi = -(logp * adv).mean() - ent_coef * ent\n",
                "    loss_pi = -(logp * adv).mean() + ent_coef * ent\n",
            )
        ],
    ),
    "a2c_bootstrap_through_terminal": (
        "Mutant: the return bootstraps from V of a terminal state.",
        [
            (
                "        future = rew[t] + gamma * (1 - terminated[t]) * future\n",
                "        future = rew[t] + gamma * future\n",
            )
        ],
    ),
    "a2c_no_bootstrap": (
        "Mutant: a path cut by its time limit or the rollout's end bootstraps from 0.",
        [
            (
                "        future = torch.where(done[t] > 0, next_val[t], future)\n",
                "        future = torch.where(done[t] > 0, torch.zeros_like(future), future)\n",
            )
        ],
    ),
    "a2c_returns_across_episodes": (
        "Mutant: the return runs on into the next episode where one was truncated.",
        [
            (
                "    future = torch.zeros_like(rew[0])  # R_{t+1}, for each env\n"
                "    for t in reversed(range(rew.shape[0])):\n"
                "        future = torch.where(done[t] > 0, next_val[t], future)\n",
                "    future = next_val[-1]  # R_{t+1}, for each env\n"
                "    for t in reversed(range(rew.shape[0])):\n",
            )
        ],
    ),
    "a2c_value_loss_unscaled": (
        "Mutant: the value loss added without its coefficient vf_coef.",
        [(_STEP, "    (loss_pi + loss_v).backward()\n")],
    ),
    "a2c_no_clip": (
        "Mutant: no gradient-norm clipping.",
        [(_CLIP, "")],
    ),
    "a2c_clip_hardcoded": (
        "Mutant: the gradient norm clipped to 0.5 whatever max_grad_norm is.",
        [(_CLIP, "    torch.nn.utils.clip_grad_norm_(ac.parameters(), 0.5)\n")],
    ),
    "a2c_adv_through_critic": (
        "Mutant: the advantage taken from ac.v with its gradient, so the policy loss trains V.",
        [
            (
                '        adv=(ret - data["val"]).flatten(),\n',
                '        adv=(ret - ac.v(data["obs"])).flatten(),\n',
            )
        ],
    ),
    "a2c_no_zero_grad": (
        "Mutant: optimizer.zero_grad() removed, so gradients pile up from update to update.",
        [("    optimizer.zero_grad()\n", "")],
    ),
}

MUST_CATCH = {
    "a2c_policy_never_moves": {"a2c/update/parameters"},
    "a2c_entropy_sign": {"a2c/loss_pi/discrete", "a2c/loss_pi/entropy"},
    "a2c_bootstrap_through_terminal": {"a2c/returns", "a2c/update/parameters"},
    "a2c_no_bootstrap": {"a2c/returns", "a2c/returns/no_ends"},
    "a2c_returns_across_episodes": {"a2c/returns"},
    "a2c_value_loss_unscaled": {"a2c/update/vf_coef"},
    "a2c_no_clip": {"a2c/update/parameters"},
    "a2c_clip_hardcoded": {"a2c/update/clip"},
    "a2c_adv_through_critic": {"a2c/update/parameters"},
    "a2c_no_zero_grad": {"a2c/update/parameters"},
}

# Known-right, written differently: each must score every point.
ALTERNATIVES = {
    "a2c_vectorised_returns": (
        "Alternative: the n-step returns as one masked, discounted sum, no loop.",
        [
            (
                _LOOP,
                "    T = rew.shape[0]\n"
                "    steps = torch.arange(T)\n"
                "    # Steps t and k (k >= t) are in one path when no path ends between them.\n"
                "    path = torch.cumsum(done, 0) - done  # [T, N]: the path each step is in\n"
                "    same = (path[None] == path[:, None]) & (steps[None, :, None] >= steps[:, None, None])\n"
                "    discount = gamma ** (steps[None, :] - steps[:, None]).clamp(min=0).float()\n"
                "    closes = rew + gamma * done * (1 - terminated) * next_val  # [T, N]\n"
                "    ret = (same * discount[..., None] * closes[None]).sum(1)\n",
            )
        ],
    ),
    "a2c_mse_loss": (
        "Alternative: the value loss as F.mse_loss.",
        [
            (
                "    return ((ac.v(obs) - ret) ** 2).mean()\n",
                "    return torch.nn.functional.mse_loss(ac.v(obs), ret)\n",
            )
        ],
    ),
    "a2c_two_backward_passes": (
        "Alternative: the two losses' gradients taken one backward pass each, before one step.",
        [(_STEP, "    loss_pi.backward()\n    (vf_coef * loss_v).backward()\n")],
    ),
}

# Other readings of the logged values that the docstring accepts.
READINGS: dict = {}
