"""The REINFORCE lab's numbers checks: the returns-to-go on whole episodes, the loss, the update."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    judge_vector,
    shared_checks,
    value_tasks,
)

LAB = "reinforce"
LOSS_PI_ARGS = ("data", "ac")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent")  # what pi_info must hold
LOGGED = ("LossPi", "KL", "Entropy", "DeltaLossPi")


def _returns(case, gamma):
    return {"kind": "returns", "function": "discounted_returns", "case": case, "gamma": gamma}


TASKS = value_tasks(
    {
        # Whole episodes of 5, 17, 1, 9 and 32 steps (and 12, 3 and 25), one after another.
        "ret:discrete:0.99": _returns("episodes_discrete", 0.99),
        "ret:box:0.99": _returns("episodes_box", 0.99),
        "ret:discrete:0.9": _returns("episodes_discrete", 0.9),
        "pi:discrete": {"kind": "loss_pi", "case": "discrete"},
        "pi:box": {"kind": "loss_pi", "case": "box"},
        "update:discrete": {
            "kind": "update",
            "case": "episodes_discrete",
            "calls": 2,
            "settings": dict(pi_lr=1e-2, gamma=0.99),
        },
        "update:box": {
            "kind": "update",
            "case": "episodes_box",
            "calls": 2,
            "settings": dict(pi_lr=3e-3, gamma=0.9),
        },
    },
    critic=False,
)

CHECKS = check_points(
    LAB,
    [
        Check(
            "reinforce/returns",
            LAB,
            10,
            V,
            ["ret:discrete:0.99"],
            "discounted_returns: the return-to-go within each of five episodes",
            judge_vector("discounted_returns"),
        ),
        Check(
            "reinforce/returns/box",
            LAB,
            6,
            V,
            ["ret:box:0.99"],
            "discounted_returns on three more episodes",
            judge_vector("discounted_returns"),
        ),
        Check(
            "reinforce/returns/gamma",
            LAB,
            5,
            H,
            ["ret:discrete:0.9"],
            "discounted_returns with gamma 0.9 (a hard-coded 0.99 fails)",
            judge_vector("discounted_returns"),
        ),
        Check(
            "reinforce/loss_pi/discrete",
            LAB,
            8,
            V,
            ["pi:discrete"],
            "loss_pi value -mean(logp G), Discrete actions",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "reinforce/loss_pi/box",
            LAB,
            8,
            V,
            ["pi:box"],
            "loss_pi value, Box actions (2-d)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "reinforce/pi_info",
            LAB,
            5,
            V,
            ["pi:discrete", "pi:box"],
            "pi_info kl and ent",
            judge_info(INFO_KEYS),
        ),
        *shared_checks(
            LAB,
            ["pi:discrete", "pi:box"],
            TASKS,
            LOGGED,
            dict(pi_grad=6, pi_graph=3, data=3, params=10, logged=6),
            critic=False,
        ),
    ],
)
