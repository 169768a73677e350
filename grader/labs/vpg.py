"""The VPG lab's numbers checks, and the mistakes and correct variants they are tested on."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    shared_checks,
    value_tasks,
)

LAB = "vpg"
LOSS_PI_ARGS = ("data", "ac")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "DeltaLossPi", "DeltaLossV")

UPDATE_SETTINGS = {
    "update:discrete": dict(pi_lr=1e-2, vf_lr=1e-3, train_v_iters=20),
    "update:box": dict(pi_lr=3e-4, vf_lr=1e-3, train_v_iters=15),
}

TASKS = value_tasks(
    {
        **{
            f"pi:{case}": {"kind": "loss_pi", "case": case}
            for case in ("discrete", "box", "ratio_one")
        },
        **{
            tid: {"kind": "update", "case": tid.split(":")[1], "settings": s}
            for tid, s in UPDATE_SETTINGS.items()
        },
    }
)

CHECKS = check_points(
    LAB,
    [
        Check(
            "vpg/loss_pi/discrete",
            LAB,
            9,
            V,
            ["pi:discrete"],
            "loss_pi value, Discrete actions",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "vpg/loss_pi/box",
            LAB,
            9,
            V,
            ["pi:box"],
            "loss_pi value, Box actions (2-d)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "vpg/loss_pi/ratio_one",
            LAB,
            4,
            H,
            ["pi:ratio_one"],
            "loss_pi value where logp_old is the current logp (kl = 0)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "vpg/pi_info",
            LAB,
            6,
            V,
            ["pi:discrete", "pi:box", "pi:ratio_one"],
            "pi_info kl and ent",
            judge_info(("kl", "ent")),
        ),
        *shared_checks(
            LAB,
            ["pi:discrete", "pi:box"],
            TASKS,
            LOGGED,
            dict(pi_grad=8, pi_graph=3, v=6, v_grad=3, v_graph=2, data=2, params=10, logged=8),
        ),
    ],
)
