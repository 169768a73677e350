"""The minibatch PPO lab's numbers checks: the losses on GAE batches, and the minibatch update.

Its batches (grader/cases.py's ``gae_*``) hold raw advantages with a mean of 1 and
an sd of 3, so that code which forgets to normalise them, or normalises them
over the wrong set, gives other numbers; and values at collection time ``val``
that differ from the frozen critic's, so that the value clipping bites. The
update's minibatches come from the lab's ``minibatches()``, which the worker's
seeded torch RNG makes the same for every submission (spinup_lite/algos/ppo_mb.py).
"""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    judge_params,
    shared_checks,
    value_tasks,
)

LAB = "ppo_mb"
LOSS_PI_ARGS = ("data", "ac", "clip_ratio", "ent_coef")  # how the grader calls loss_pi_fn
LOSS_V_ARGS = ("data", "ac", "clip_ratio", "clip_vloss")  # ... and loss_v_fn
INFO_KEYS = ("kl", "ent", "cf")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "ClipFrac", "DeltaLossPi", "DeltaLossV")


def _pi(case, clip_ratio=0.2, ent_coef=0.0):
    return {
        "kind": "loss_pi",
        "case": f"gae_{case}",
        "clip_ratio": clip_ratio,
        "ent_coef": ent_coef,
    }


def _v(case, clip_ratio=0.2, clip_vloss=True):
    return {
        "kind": "loss_v",
        "case": f"gae_{case}",
        "clip_ratio": clip_ratio,
        "clip_vloss": clip_vloss,
    }


def _update(case, **settings):
    # A large lr so that a few minibatch steps move the parameters well past the tolerance.
    defaults = dict(
        lr=3e-3,
        update_epochs=2,
        num_minibatches=4,
        clip_ratio=0.2,
        ent_coef=0.01,
        vf_coef=0.5,
        max_grad_norm=0.5,
        clip_vloss=True,
    )
    return {"kind": "update", "case": f"gae_{case}", "settings": {**defaults, **settings}}


TASKS = value_tasks(
    {
        "pi:discrete": _pi("discrete"),
        "pi:box": _pi("box"),
        "pi:clip_0.1": _pi("discrete", clip_ratio=0.1),
        "pi:entropy": _pi("box", ent_coef=0.1),
        "v:discrete": _v("discrete"),
        "v:box": _v("box"),
        "v:unclipped": _v("box", clip_vloss=False),
        "v:clip_0.5": _v("discrete", clip_ratio=0.5),
        # One pass of one minibatch: one step on the whole batch, whatever the order.
        "update:one_step": _update("discrete", update_epochs=1, num_minibatches=1),
        "update:discrete": _update("discrete"),
        "update:box": _update("box", update_epochs=3, num_minibatches=2, clip_vloss=False),
        "update:unclipped": _update("discrete", max_grad_norm=100.0),
        "update:vf_coef": _update("box", vf_coef=2.0, max_grad_norm=100.0),
    },
    critic=False,  # its value tasks are above: they take the clipping settings
)

CHECKS = check_points(
    LAB,
    [
        Check(
            "ppo_mb/loss_pi/discrete",
            LAB,
            5,
            V,
            ["pi:discrete"],
            "loss_pi value, Discrete actions: advantages normalised over the batch, clip 0.2",
            judge_loss_value(
                "loss_pi_fn", extra=" (are the advantages normalised over this batch first?)"
            ),
        ),
        Check(
            "ppo_mb/loss_pi/box",
            LAB,
            5,
            V,
            ["pi:box"],
            "loss_pi value, Box actions (2-d)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo_mb/loss_pi/clip_ratio_0.1",
            LAB,
            3,
            H,
            ["pi:clip_0.1"],
            "clip_ratio 0.1 (a hard-coded 0.2 fails)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "ppo_mb/loss_pi/entropy",
            LAB,
            4,
            V,
            ["pi:entropy"],
            "loss_pi with ent_coef 0.1: the entropy bonus lowers the loss",
            judge_loss_value("loss_pi_fn", extra=" with ent_coef=0.1"),
        ),
        Check(
            "ppo_mb/pi_info",
            LAB,
            5,
            V,
            ["pi:discrete", "pi:box", "pi:entropy"],
            "pi_info kl, ent and cf",
            judge_info(INFO_KEYS),
        ),
        Check(
            "ppo_mb/loss_v/unclipped",
            LAB,
            5,
            V,
            ["v:unclipped"],
            "loss_v with clip_vloss False: ½ mean (V − ret)²",
            judge_loss_value("loss_v_fn", extra=" with clip_vloss=False"),
        ),
        Check(
            "ppo_mb/loss_v/clip_ratio_0.5",
            LAB,
            3,
            H,
            ["v:clip_0.5"],
            "loss_v clipped by the clip_ratio it is given (a hard-coded 0.2 fails)",
            judge_loss_value("loss_v_fn"),
        ),
        Check(
            "ppo_mb/update/one_step",
            LAB,
            7,
            V,
            ["update:one_step"],
            "one pass of one minibatch: one clipped step on loss_pi + vf_coef · loss_v",
            judge_params,
        ),
        *shared_checks(
            LAB,
            ["pi:discrete", "pi:box", "pi:entropy"],
            TASKS,
            LOGGED,
            dict(pi_grad=5, pi_graph=2, v=5, v_grad=2, v_graph=1, data=1, params=7, logged=4),
            v_what="½ mean (V − ret)², clipped around the old values (clip_vloss)",
            update_extra=[
                Check(
                    "ppo_mb/update/clip",
                    LAB,
                    3,
                    H,
                    ["update:unclipped"],
                    "update_rule clips the gradient norm to the max_grad_norm it is given",
                    judge_params,
                ),
                Check(
                    "ppo_mb/update/vf_coef",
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
