"""The PPO-Clip lab's numbers checks, and the mistakes and correct variants they are tested on."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    judge_stop_iter,
    shared_checks,
    value_tasks,
)

LAB = "ppo"
LOSS_PI_ARGS = ("data", "ac", "clip_ratio")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent", "cf")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "ClipFrac", "DeltaLossPi", "DeltaLossV")

UPDATE_SETTINGS = {
    # pi_lr is large so that the KL early stop happens within the loop.
    "update:discrete": dict(
        pi_lr=1e-2, vf_lr=1e-3, clip_ratio=0.2, train_pi_iters=40, train_v_iters=20, target_kl=0.01
    ),
    "update:box": dict(
        pi_lr=3e-4, vf_lr=1e-3, clip_ratio=0.3, train_pi_iters=15, train_v_iters=15, target_kl=10.0
    ),
}

_CLIP_CASES = [
    ("discrete", 0.2),
    ("box", 0.2),
    ("ratio_one", 0.2),
    ("above_pos", 0.2),
    ("above_neg", 0.2),
    ("below_pos", 0.2),
    ("below_neg", 0.2),
    ("discrete", 0.1),
    ("box", 0.3),
]
TASKS = value_tasks(
    {
        **{
            f"pi:{case}:{clip}": {"kind": "loss_pi", "case": case, "clip_ratio": clip}
            for case, clip in _CLIP_CASES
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
            "ppo/loss_pi/discrete",
            LAB,
            5,
            V,
            ["pi:discrete:0.2"],
            "loss_pi value, Discrete actions, clip_ratio 0.2",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo/loss_pi/box",
            LAB,
            5,
            V,
            ["pi:box:0.2"],
            "loss_pi value, Box actions (2-d), clip_ratio 0.2",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo/loss_pi/ratio_one",
            LAB,
            4,
            V,
            ["pi:ratio_one:0.2"],
            "every ratio is exactly 1: loss = -mean(adv)",
            judge_loss_value(
                "loss_pi_fn", extra=", where every ratio is 1 and the loss is -mean(adv)"
            ),
            # A special case a simpler formula gets right: it counts once the general case does.
            requires=("ppo/loss_pi/discrete",),
        ),
        Check(
            "ppo/pi_info/ratio_one",
            LAB,
            2,
            V,
            ["pi:ratio_one:0.2"],
            "every ratio is 1: kl = 0 and cf = 0",
            judge_info(("kl", "cf")),
            requires=("ppo/pi_info",),
        ),
        Check(
            "ppo/loss_pi/clipped_above_positive_adv",
            LAB,
            4,
            V,
            ["pi:above_pos:0.2"],
            "every ratio > 1+eps with A > 0: clipped, loss = -(1+eps) mean(A)",
            judge_loss_value("loss_pi_fn", extra=" (every ratio above 1+ε, every A > 0)"),
        ),
        Check(
            "ppo/loss_pi/clipped_above_negative_adv",
            LAB,
            3,
            H,
            ["pi:above_neg:0.2"],
            "every ratio > 1+eps with A < 0: not clipped",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo/loss_pi/clipped_below_positive_adv",
            LAB,
            3,
            H,
            ["pi:below_pos:0.2"],
            "every ratio < 1-eps with A > 0: not clipped",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo/loss_pi/clipped_below_negative_adv",
            LAB,
            4,
            V,
            ["pi:below_neg:0.2"],
            "every ratio < 1-eps with A < 0: clipped, loss = -(1-eps) mean(A)",
            judge_loss_value("loss_pi_fn", extra=" (every ratio below 1-ε, every A < 0)"),
        ),
        Check(
            "ppo/loss_pi/clip_ratio_0.1",
            LAB,
            3,
            H,
            ["pi:discrete:0.1"],
            "clip_ratio 0.1 (a hard-coded 0.2 fails)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo/loss_pi/clip_ratio_0.3",
            LAB,
            3,
            V,
            ["pi:box:0.3"],
            "clip_ratio 0.3 (a hard-coded 0.2 fails)",
            judge_loss_value("loss_pi_fn", extra=" with clip_ratio=0.3"),
        ),
        Check(
            "ppo/pi_info",
            LAB,
            5,
            V,
            ["pi:discrete:0.2", "pi:box:0.2", "pi:discrete:0.1"],
            "pi_info kl, ent and cf",
            judge_info(("kl", "ent", "cf")),
        ),
        *shared_checks(
            LAB,
            ["pi:discrete:0.2", "pi:box:0.2", "pi:above_neg:0.2", "pi:below_pos:0.2"],
            TASKS,
            LOGGED,
            dict(pi_grad=6, pi_graph=2, v=4, v_grad=2, v_graph=1, data=1, params=6, logged=4),
            update_extra=[
                Check(
                    "ppo/update/early_stop",
                    LAB,
                    3,
                    V,
                    list(UPDATE_SETTINGS),
                    "update_rule stops the policy loop at the reference iteration",
                    judge_stop_iter({t: s["train_pi_iters"] for t, s in UPDATE_SETTINGS.items()}),
                    # A no-op update can hit this outcome: it counts once the update is right.
                    requires=("ppo/update/parameters",),
                )
            ],
        ),
    ],
)
