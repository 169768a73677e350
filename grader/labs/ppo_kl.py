"""The adaptive-KL PPO lab's numbers checks, and the mistakes and correct variants they are
tested on."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    judge_state,
    shared_checks,
    value_tasks,
)

LAB = "ppo_kl"
LOSS_PI_ARGS = ("data", "ac", "pi_old", "beta")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "DeltaLossPi", "DeltaLossV", "Beta")


def _update(case, beta, pi_lr, target_kl=0.01, train_pi_iters=10, train_v_iters=2, calls=1):
    settings = dict(
        pi_lr=pi_lr,
        vf_lr=1e-3,
        target_kl=target_kl,
        train_pi_iters=train_pi_iters,
        train_v_iters=train_v_iters,
    )
    return {
        "kind": "update",
        "case": case,
        "settings": settings,
        "state": {"beta": beta},
        "calls": calls,
    }


# The β cases start where the training loop does, with π_θ = π_k (the ratio_one batch),
# and their pi_lr puts the KL after 10 steps well inside each region: d = 0.0038
# (halve), 0.0118 (keep), 0.046 (double) and 0.019 (halve with target_kl 0.05, double
# with 0.01). The carried case's first call doubles β (d = 0.17), its second halves it.
TASKS = value_tasks(
    {
        **{
            f"pi:{case}:{beta}": {"kind": "loss_pi", "case": case, "beta": beta}
            for case, beta in [
                ("kl_discrete", 1.0),
                ("kl_box", 1.0),
                ("kl_discrete", 3.0),
                ("ratio_one", 1.0),
            ]
        },
        "update:discrete": _update("kl_discrete", 1.0, 3e-3, train_v_iters=10),
        "update:box": _update("kl_box", 1.0, 3e-3, train_v_iters=10),
        "update:halve": _update("ratio_one", 1.0, 1e-3),
        "update:keep": _update("ratio_one", 1.0, 2e-3),
        "update:double": _update("ratio_one", 0.5, 4e-3),
        "update:target_kl": _update("ratio_one", 1.0, 4e-3, target_kl=0.05),
        "update:carried": _update("kl_discrete", 1.0, 1e-3, train_pi_iters=10, calls=2),
    }
)

_beta = judge_state("beta", "β", "Beta")

CHECKS = check_points(
    LAB,
    [
        Check(
            "ppo_kl/loss_pi/discrete",
            LAB,
            7,
            V,
            ["pi:kl_discrete:1.0"],
            "loss_pi value, Discrete actions, β = 1, π_k ≠ π_θ",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo_kl/loss_pi/box",
            LAB,
            7,
            V,
            ["pi:kl_box:1.0"],
            "loss_pi value, Box actions (2-d), β = 1, π_k ≠ π_θ",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo_kl/loss_pi/same_policy",
            LAB,
            3,
            V,
            ["pi:ratio_one:1.0"],
            "π_θ = π_k: the KL is 0 and the loss is -mean(adv)",
            judge_loss_value(
                "loss_pi_fn", extra=", where π_θ = π_k, so the KL is 0 and the loss is -mean(adv)"
            ),
            # A special case a simpler formula gets right: it counts once the general case does.
            requires=("ppo_kl/loss_pi/discrete",),
        ),
        Check(
            "ppo_kl/loss_pi/beta_3",
            LAB,
            3,
            H,
            ["pi:kl_discrete:3.0"],
            "β = 3 (a hard-coded β fails)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo_kl/pi_info",
            LAB,
            6,
            V,
            ["pi:kl_discrete:1.0", "pi:kl_box:1.0", "pi:ratio_one:1.0"],
            "pi_info kl (the exact KL[π_k ‖ π_θ]) and ent",
            judge_info(("kl", "ent")),
        ),
        *shared_checks(
            LAB,
            ["pi:kl_discrete:1.0", "pi:kl_box:1.0"],
            TASKS,
            LOGGED,
            dict(pi_grad=6, pi_graph=2, v=4, v_grad=2, v_graph=1, data=1, params=8, logged=4),
            update_extra=[
                Check(
                    "ppo_kl/update/beta_halves",
                    LAB,
                    3,
                    V,
                    ["update:halve"],
                    "β halves when the KL after the update is below target_kl / 1.5",
                    _beta,
                    # A no-op update can hit this outcome: it counts once the update is right.
                    requires=("ppo_kl/update/parameters",),
                ),
                Check(
                    "ppo_kl/update/beta_stays",
                    LAB,
                    3,
                    V,
                    ["update:keep"],
                    "β stays when the KL is within [target_kl / 1.5, 1.5 target_kl]",
                    _beta,
                    requires=("ppo_kl/update/parameters",),
                ),
                Check(
                    "ppo_kl/update/beta_doubles",
                    LAB,
                    3,
                    V,
                    ["update:double"],
                    "β doubles when the KL is above 1.5 target_kl",
                    _beta,
                    requires=("ppo_kl/update/parameters",),
                ),
                Check(
                    "ppo_kl/update/beta_carried",
                    LAB,
                    4,
                    V,
                    ["update:carried"],
                    "two calls in a row: the second uses the β the first returned",
                    _beta,
                    requires=("ppo_kl/update/parameters",),
                ),
                Check(
                    "ppo_kl/update/target_kl_0.05",
                    LAB,
                    3,
                    H,
                    ["update:target_kl"],
                    "target_kl 0.05 (a hard-coded 0.01 fails)",
                    _beta,
                    requires=("ppo_kl/update/parameters",),
                ),
            ],
        ),
    ],
)
