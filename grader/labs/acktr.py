"""The ACKTR lab's numbers checks: each K-FAC function on stored factors and gradients,
A2C's losses, then the update over several calls (the running averages and the refreshed
inverses only show from the second)."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_info,
    judge_loss_value,
    judge_params,
    judge_values,
    shared_checks,
    value_tasks,
)

LAB = "acktr"
LOSS_PI_ARGS = ("data", "ac", "ent_coef")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "DeltaLossPi", "DeltaLossV", "StepScale")


def _function(function, case, inputs, *numbers):
    return {
        "kind": "function",
        "function": function,
        "case": case,
        "inputs": list(inputs),
        "numbers": list(numbers),
    }


def _update(case, calls, **settings):
    defaults = dict(
        lr=0.25,
        ent_coef=0.01,
        vf_coef=0.5,
        stat_decay=0.99,
        damping=0.01,
        kl_clip=0.001,
        inverse_every=10,
    )
    return {"kind": "update", "case": case, "calls": calls, "settings": {**defaults, **settings}}


TASKS = value_tasks(
    {
        "factors:narrow": _function("kronecker_factors", "kfac_narrow", ["a", "g"]),
        "factors:wide": _function("kronecker_factors", "kfac_wide", ["a", "g"]),
        "average:first": _function("running_average", "kfac_narrow", [None, "A"], 0.99),
        "average:A": _function("running_average", "kfac_narrow", ["A_old", "A"], 0.9),
        "average:G": _function("running_average", "kfac_wide", ["G_old", "G"], 0.99),
        "inverses:narrow": _function("damped_inverses", "kfac_narrow", ["A", "G"], 0.01),
        "inverses:wide": _function("damped_inverses", "kfac_wide", ["A", "G"], 0.1),
        "precondition:narrow": _function("precondition", "kfac_narrow", ["grad", "A_old", "G_old"]),
        "precondition:wide": _function("precondition", "kfac_wide", ["grad", "A", "G"]),
        # ν well inside (0, 1): Σ⟨grad, nat⟩ is ~2000, so ν is ~0.003; and with a wide trust
        # region, 1.
        "scale:clipped": _function(
            "trust_region_scale", "kfac_narrow", ["grads", "nat_grads"], 0.25, 0.001
        ),
        "scale:other": _function(
            "trust_region_scale", "kfac_wide", ["grads", "nat_grads"], 0.5, 0.01
        ),
        "scale:inside": _function(
            "trust_region_scale", "kfac_narrow", ["grads", "nat_grads"], 0.25, 1000.0
        ),
        "pi:discrete": {"kind": "loss_pi", "case": "gae_discrete", "ent_coef": 0.01},
        "pi:box": {"kind": "loss_pi", "case": "gae_box", "ent_coef": 0.01},
        "pi:entropy": {"kind": "loss_pi", "case": "gae_discrete", "ent_coef": 0.5},
        # Two calls: the second folds its factors into the first's running averages. The
        # trust region is wide enough (kl_clip 0.1) that the entropy logged after the step
        # misses the one before it by several times the tolerance, and Discrete's entropy
        # bonus is large enough that adding it to the Fisher's loss shows in the parameters.
        "update:discrete": _update("gae_discrete", calls=2, kl_clip=0.1, ent_coef=0.5),
        "update:box": _update("gae_box", calls=2, kl_clip=0.1),
        # Three calls, each on a batch of its own, inverses every 2: the second reuses the
        # first's, the third refreshes them from factors averaged over all three batches.
        "update:refresh": {
            **_update("gae_discrete", calls=3, inverse_every=2, stat_decay=0.8),
            "later_cases": ["gae_discrete_2", "gae_discrete_3"],
        },
        # A wide trust region: ν = 1, the step is lr times the natural gradient.
        "update:inside": _update("gae_box", calls=1, kl_clip=100.0, lr=0.01),
    }
)

CHECKS = check_points(
    LAB,
    [
        Check(
            "acktr/factors",
            LAB,
            5,
            V,
            ["factors:narrow"],
            "kronecker_factors: A = mean ā āᵀ with the bias's column of ones, G = mean g gᵀ",
            judge_values("kronecker_factors", ("A", "G")),
        ),
        Check(
            "acktr/factors/shape",
            LAB,
            3,
            H,
            ["factors:wide"],
            "kronecker_factors on another layer shape and batch size",
            judge_values("kronecker_factors", ("A", "G")),
        ),
        Check(
            "acktr/average/first",
            LAB,
            2,
            V,
            ["average:first"],
            "running_average with no average yet is the new value",
            judge_values("running_average", ("the average",)),
        ),
        Check(
            "acktr/average",
            LAB,
            4,
            V,
            ["average:A"],
            "running_average with decay 0.9: decay · average + (1 − decay) · new",
            judge_values("running_average", ("the average",)),
        ),
        Check(
            "acktr/average/decay",
            LAB,
            2,
            H,
            ["average:G"],
            "running_average with the decay it is given (0.99)",
            judge_values("running_average", ("the average",)),
        ),
        Check(
            "acktr/inverses",
            LAB,
            6,
            V,
            ["inverses:narrow"],
            "damped_inverses: (A + π√λ I)⁻¹ and (G + √λ/π I)⁻¹, damping 0.01",
            judge_values("damped_inverses", ("A's inverse", "G's inverse")),
        ),
        Check(
            "acktr/inverses/damping",
            LAB,
            3,
            H,
            ["inverses:wide"],
            "damped_inverses with damping 0.1 on another layer shape",
            judge_values("damped_inverses", ("A's inverse", "G's inverse")),
        ),
        Check(
            "acktr/precondition",
            LAB,
            4,
            V,
            ["precondition:narrow"],
            "precondition: G⁻¹ ∇W A⁻¹ for a [3, 5] layer "
            "(the reference's agrees with the Kronecker product inverted directly)",
            judge_values("precondition", ("the natural gradient",)),
        ),
        Check(
            "acktr/precondition/shape",
            LAB,
            2,
            H,
            ["precondition:wide"],
            "precondition on a [2, 8] layer",
            judge_values("precondition", ("the natural gradient",)),
        ),
        Check(
            "acktr/scale",
            LAB,
            4,
            V,
            ["scale:clipped"],
            "trust_region_scale: ν = √(kl_clip / (lr² Σ⟨∇, F̂⁻¹∇⟩)) when below 1",
            judge_values("trust_region_scale", ("ν",)),
        ),
        Check(
            "acktr/scale/inside",
            LAB,
            2,
            V,
            ["scale:inside"],
            "trust_region_scale is 1 when the step is inside the trust region",
            judge_values("trust_region_scale", ("ν",)),
            # A special case a simpler formula gets right: it counts once the general case does.
            requires=("acktr/scale",),
        ),
        Check(
            "acktr/scale/settings",
            LAB,
            2,
            H,
            ["scale:other"],
            "trust_region_scale with the lr and kl_clip it is given",
            judge_values("trust_region_scale", ("ν",)),
        ),
        Check(
            "acktr/loss_pi/discrete",
            LAB,
            3,
            V,
            ["pi:discrete"],
            "loss_pi value, Discrete actions, ent_coef 0.01",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "acktr/loss_pi/box",
            LAB,
            3,
            V,
            ["pi:box"],
            "loss_pi value, Box actions (2-d), ent_coef 0.01",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "acktr/loss_pi/entropy",
            LAB,
            2,
            H,
            ["pi:entropy"],
            "loss_pi with ent_coef 0.5 (a hard-coded coefficient fails)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "acktr/pi_info",
            LAB,
            2,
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
            dict(pi_grad=2, pi_graph=1, v=2, v_grad=1, v_graph=1, data=1, params=5, logged=3),
            update_extra=[
                Check(
                    "acktr/update/refresh",
                    LAB,
                    3,
                    H,
                    ["update:refresh"],
                    "three updates, each on a new batch, with the inverses refreshed every 2 and "
                    "stat_decay 0.8: the second reuses the first's inverses, the third "
                    "recomputes them from the running factors",
                    judge_params,
                ),
                Check(
                    "acktr/update/inside",
                    LAB,
                    2,
                    V,
                    ["update:inside"],
                    "an update inside a wide trust region (ν = 1)",
                    judge_params,
                ),
            ],
        ),
    ],
)
