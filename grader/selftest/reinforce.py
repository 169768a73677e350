"""The reinforce lab's self-test: edits of solutions/reinforce.py that the grader must fail or pass.

Kept apart from the checks (grader/labs/reinforce.py) because they hold pieces of the
reference solution: neither the autograder nor the student handout carries them
(grader/package.py).
"""

from __future__ import annotations

_LOOP = (
    "    ret = torch.zeros_like(rew)\n"
    "    future = 0.0\n"
    "    for t in reversed(range(len(rew))):\n"
    "        if episode_end[t] > 0:\n"
    "            future = 0.0  # t is its episode's last step: nothing of the next one counts\n"
    "        future = rew[t] + gamma * future\n"
    "        ret[t] = future\n"
)

# Known-wrong: (what it is, [(old, new), ...]). Each must fail at least its MUST_CATCH checks.
MUTANTS = {
    "reinforce_policy_never_moves": (
        "Mutant: the update never moves the policy (what the untrained policy plays, at "
        "every snapshot).",
        [("    pi_optimizer.step()\n", "")],
    ),
    "reinforce_not_to_go": (
        "Mutant: every step weighed by its whole episode's return, not the return to go.",
        [
            (
                _LOOP,
                "    ret = torch.zeros_like(rew)\n"
                "    start = 0\n"
                "    for t in range(len(rew)):\n"
                "        if episode_end[t] > 0:\n"
                "            discount = gamma ** torch.arange(t + 1 - start, dtype=rew.dtype)\n"
                "            ret[start : t + 1] = (rew[start : t + 1] * discount).sum()\n"
                "            start = t + 1\n",
            )
        ],
    ),
    "reinforce_discount_twice": (
        "Mutant: the discount applied twice, γ² a step.",
        [
            (
                "        future = rew[t] + gamma * future\n",
                "        future = rew[t] + gamma * gamma * future\n",
            )
        ],
    ),
    "reinforce_across_episodes": (
        "Mutant: the return runs on into the next episode.",
        [
            (
                "        if episode_end[t] > 0:\n"
                "            future = 0.0  # t is its episode's last step: nothing of the next one counts\n",
                "",
            )
        ],
    ),
    "reinforce_no_minus": (
        "Mutant: the loss without its minus sign, so the step descends J.",
        [("    loss_pi = -(logp * ret).mean()\n", "    loss_pi = (logp * ret).mean()\n")],
    ),
    "reinforce_no_zero_grad": (
        "Mutant: pi_optimizer.zero_grad() removed.",
        [("    pi_optimizer.zero_grad()\n", "")],
    ),
}

MUST_CATCH = {
    "reinforce_policy_never_moves": {"reinforce/update/parameters"},
    "reinforce_not_to_go": {"reinforce/returns", "reinforce/update/parameters"},
    "reinforce_discount_twice": {"reinforce/returns", "reinforce/returns/gamma"},
    "reinforce_across_episodes": {"reinforce/returns"},
    "reinforce_no_minus": {"reinforce/loss_pi/discrete", "reinforce/update/parameters"},
    "reinforce_no_zero_grad": {"reinforce/update/parameters"},  # the updates run twice
}

# Known-right, written differently: each must score every point.
ALTERNATIVES = {
    "reinforce_vectorised_returns": (
        "Alternative: the returns-to-go as one masked, discounted sum, no loop.",
        [
            (
                _LOOP,
                "    steps = torch.arange(len(rew))\n"
                "    episode = torch.cumsum(episode_end, 0) - episode_end  # each step's episode\n"
                "    same = (episode[None] == episode[:, None]) & (steps[None] >= steps[:, None])\n"
                "    discount = gamma ** (steps[None] - steps[:, None]).clamp(min=0).double()\n"
                "    ret = (same * discount * rew[None].double()).sum(1).float()\n",
            )
        ],
    ),
    "reinforce_returns_per_episode": (
        "Alternative: each episode's returns from a reversed cumulative sum, episode by episode.",
        [
            (
                _LOOP,
                "    ends = (torch.nonzero(episode_end).flatten() + 1).tolist()\n"
                "    pieces, start = [], 0\n"
                "    for end in ends:\n"
                "        r = rew[start:end].double()\n"
                "        scale = gamma ** torch.arange(len(r), dtype=torch.float64)\n"
                "        pieces.append(torch.flip(torch.cumsum(torch.flip(r * scale, [0]), 0), [0]) / scale)\n"
                "        start = end\n"
                "    ret = torch.cat(pieces).float()\n",
            )
        ],
    ),
}

READINGS = {
    "reinforce_entropy_per_dimension": (
        "Reading: the entropy as the mean over the batch and every action dimension, "
        "pi.entropy().mean() (for Box actions the whole action's entropy / act_dim).",
        [("ent=ac.pi.entropy(pi).mean().item()", "ent=pi.entropy().mean().item()")],
        ("Entropy", "pi_info:ent"),
    ),
}
