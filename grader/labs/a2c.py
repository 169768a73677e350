"""The A2C lab's numbers checks: the n-step returns on [T, N] rollouts, the losses, the update."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    judge_params,
    judge_vector,
    shared_checks,
    value_tasks,
)

LAB = "a2c"
LOSS_PI_ARGS = ("data", "ac", "ent_coef")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "DeltaLossPi", "DeltaLossV")


def _update(case, calls=1, **settings):
    defaults = dict(lr=7e-4, gamma=0.99, ent_coef=0.01, vf_coef=0.5, max_grad_norm=0.5)
    return {
        "kind": "update",
        "case": case,
        "calls": calls,
        "settings": {**defaults, **settings},
    }


TASKS = value_tasks(
    {
        # The [T, N] rollouts (grader/cases.py): episodes end mid-rollout in three of the four
        # envs, some terminated, some truncated; a terminal state's next_val is large, so a
        # return that bootstraps through it shows.
        **{
            f"ret:{case}:{gamma}": {
                "kind": "returns",
                "function": "n_step_returns",
                "case": f"steps_{case}",
                "gamma": gamma,
            }
            for case, gamma in [
                ("discrete", 0.99),
                ("box", 0.99),
                ("discrete", 0.9),
                ("no_ends", 0.99),
            ]
        },
        "pi:discrete": {"kind": "loss_pi", "case": "discrete", "ent_coef": 0.01},
        "pi:box": {"kind": "loss_pi", "case": "box", "ent_coef": 0.01},
        "pi:entropy": {"kind": "loss_pi", "case": "discrete", "ent_coef": 0.5},
        "pi:no_entropy": {"kind": "loss_pi", "case": "box", "ent_coef": 0.0},
        # RMSprop's first steps hardly depend on the gradient's scale, so the updates run
        # several times from the frozen network: then the clip and vf_coef show.
        "update:discrete": _update("steps_discrete", calls=4),
        "update:box": _update("steps_box", calls=4, ent_coef=0.0, lr=1e-3),
        "update:unclipped": _update("steps_discrete", calls=4, max_grad_norm=100.0),
        "update:vf_coef": _update("steps_box", calls=4, vf_coef=2.0, max_grad_norm=1.0),
    }
)

CHECKS = check_points(
    LAB,
    [
        Check(
            "a2c/returns",
            LAB,
            8,
            V,
            ["ret:discrete:0.99", "ret:box:0.99"],
            "n_step_returns on [T, N] rollouts with episodes ending mid-rollout in several envs",
            judge_vector("n_step_returns"),
        ),
        Check(
            "a2c/returns/gamma",
            LAB,
            4,
            H,
            ["ret:discrete:0.9"],
            "n_step_returns with gamma 0.9 (a hard-coded 0.99 fails)",
            judge_vector("n_step_returns"),
        ),
        Check(
            "a2c/returns/no_ends",
            LAB,
            4,
            V,
            ["ret:no_ends:0.99"],
            "n_step_returns when no episode ends: every return bootstraps from the last value",
            judge_vector("n_step_returns"),
        ),
        Check(
            "a2c/loss_pi/discrete",
            LAB,
            6,
            V,
            ["pi:discrete"],
            "loss_pi value, Discrete actions, ent_coef 0.01",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "a2c/loss_pi/box",
            LAB,
            6,
            V,
            ["pi:box"],
            "loss_pi value, Box actions (2-d), ent_coef 0.01",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "a2c/loss_pi/entropy",
            LAB,
            4,
            V,
            ["pi:entropy"],
            "loss_pi with ent_coef 0.5: the entropy bonus lowers the loss",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "a2c/loss_pi/no_entropy",
            LAB,
            3,
            H,
            ["pi:no_entropy"],
            "loss_pi with ent_coef 0 (a hard-coded coefficient fails)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "a2c/pi_info",
            LAB,
            4,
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
            dict(pi_grad=4, pi_graph=2, v=4, v_grad=2, v_graph=1, data=2, params=6, logged=4),
            update_extra=[
                Check(
                    "a2c/update/clip",
                    LAB,
                    3,
                    H,
                    ["update:unclipped"],
                    "update_rule clips the gradient norm to the max_grad_norm it is given",
                    judge_params,
                ),
                Check(
                    "a2c/update/vf_coef",
                    LAB,
                    3,
                    V,
                    ["update:vf_coef"],
                    "update_rule weighs the value loss by the vf_coef it is given",
                    judge_params,
                ),
            ],
        ),
    ],
)
