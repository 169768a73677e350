"""The TRPO lab's numbers checks: each of its six functions on its own, then the update."""

from __future__ import annotations

from ..checks import (
    Check,
    H,
    V,
    check_points,
    judge_both,
    judge_gradients,
    judge_info,
    judge_logged,
    judge_loss_value,
    judge_params,
    judge_vector,
    shared_checks,
    value_tasks,
)

LAB = "trpo"
LOSS_PI_ARGS = ("data", "ac")  # how the grader calls loss_pi_fn
INFO_KEYS = ("kl", "ent")  # what pi_info must hold
LOGGED = ("LossPi", "LossV", "KL", "Entropy", "DeltaLossPi", "DeltaLossV", "BacktrackIters")


# TRPO's step, s = √(2δ / xᵀFx) · x with x ≈ F⁻¹g, does not depend on the advantages' scale,
# but an ε that guards CG's denominators (the reference's and Spinning Up's 1e-8) does: on the
# normalised batches rᵀr falls near ε within ten iterations, and CG with and without it part
# by about the tolerance. With the advantages 1e4 times larger, rᵀr and pᵀAp stay far above ε
# until x has converged, and both score every point (the self-test's trpo_cg_unguarded).
ADV_SCALE = 1e4


def _update(case, **settings):
    defaults = dict(
        delta=0.01,
        cg_iters=10,
        damping=0.1,
        backtrack_coef=0.8,
        backtrack_iters=10,
        train_v_iters=10,
        vf_lr=1e-3,
    )
    return {
        "kind": "update",
        "case": case,
        "adv_scale": ADV_SCALE,
        "settings": {**defaults, **settings},
    }


# Fisher-vector products on three vectors each (seeds 0-2), at θ = θ_k (the ratio_one
# and box batches: the old policy is the network itself, so ∇²KL is the Fisher matrix)
# and away from it (kl_discrete). Conjugate gradient on two stored symmetric positive
# definite systems: 8×8 after 1, 3, 5 and 8 iterations, 20×20 after 4 and 10.
FVP = {
    f"fvp:{case}:{damping}:{seed}": {
        "kind": "fvp",
        "case": case,
        "damping": damping,
        "vector_seed": seed,
    }
    for case, damping in [
        ("ratio_one", 0.1),
        ("box", 0.1),
        ("ratio_one", 0.5),
        ("kl_discrete", 0.1),
    ]
    for seed in range(3)
}
CG = {
    f"cg:{system}:{iters}": {"kind": "cg", "case": system, "iters": iters}
    for system, iters in [
        ("spd8", 1),
        ("spd8", 3),
        ("spd8", 5),
        ("spd8", 8),
        ("spd20", 4),
        ("spd20", 10),
    ]
}

TASKS = value_tasks(
    {
        **{
            f"pi:{case}": {"kind": "loss_pi", "case": case}
            for case in ("discrete", "box", "ratio_one")
        },
        **{
            f"kl:{case}": {"kind": "kl", "case": case}
            for case in ("ratio_one", "kl_discrete", "kl_box")
        },
        **FVP,
        **CG,
        "update:discrete": _update("discrete"),
        "update:box": _update("box"),
        # Little damping makes the quadratic model trust the KL's curvature: on the box
        # batch the full step overshoots δ, and the line search shrinks it twice (KL̄/δ =
        # 2.35, 1.21, 0.64 at j = 0, 1, 2); on a policy surer of its actions, no try in ten
        # improves L. Damping 0.01, not less: at 1e-3, CG's x moves by 7% with the kernel
        # even in float64 (python -m grader.portability measures every margin).
        "update:backtrack": _update("box", delta=0.2, damping=0.01),
        "update:rejected": _update("confident", delta=20.0, damping=0.01),
    }
)


def _fvp(case, damping):
    return [f"fvp:{case}:{damping}:{seed}" for seed in range(3)]


CHECKS = check_points(
    LAB,
    [
        Check(
            "trpo/loss_pi/discrete",
            LAB,
            5,
            V,
            ["pi:discrete"],
            "surrogate loss -mean(r A), Discrete actions",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "trpo/loss_pi/box",
            LAB,
            5,
            V,
            ["pi:box"],
            "surrogate loss -mean(r A), Box actions (2-d)",
            judge_loss_value("loss_pi_fn"),
        ),
        Check(
            "trpo/loss_pi/ratio_one",
            LAB,
            3,
            H,
            ["pi:ratio_one"],
            "every ratio is 1: loss = -mean(adv)",
            judge_loss_value("loss_pi_fn"),
            # A special case a simpler formula gets right: it counts once the general case does.
            requires=("trpo/loss_pi/discrete",),
        ),
        Check(
            "trpo/pi_info",
            LAB,
            3,
            V,
            ["pi:discrete", "pi:box", "pi:ratio_one"],
            "pi_info kl and ent",
            judge_info(INFO_KEYS),
        ),
        Check(
            "trpo/kl/same_policy",
            LAB,
            3,
            V,
            ["kl:ratio_one"],
            "kl_fn is 0 when the old policy is the current one",
            judge_loss_value("kl_fn", extra=", where π_θ = π_k, so the KL is 0"),
            # A special case a simpler formula gets right: it counts once the general case does.
            requires=("trpo/kl/discrete",),
        ),
        Check(
            "trpo/kl/discrete",
            LAB,
            4,
            V,
            ["kl:kl_discrete"],
            "kl_fn: the mean exact KL[π_k ‖ π_θ] on a perturbed network, Discrete actions",
            judge_loss_value("kl_fn"),
        ),
        Check(
            "trpo/kl/box",
            LAB,
            3,
            V,
            ["kl:kl_box"],
            "kl_fn on a perturbed network, Box actions (the dimensions' KLs add up)",
            judge_loss_value("kl_fn"),
        ),
        Check(
            "trpo/kl/gradients",
            LAB,
            3,
            H,
            ["kl:kl_discrete", "kl:kl_box"],
            "gradient of kl_fn with respect to every actor parameter",
            judge_gradients("kl_fn"),
        ),
        Check(
            "trpo/fvp/fisher",
            LAB,
            6,
            V,
            [*_fvp("ratio_one", 0.1), *_fvp("box", 0.1), *_fvp("ratio_one", 0.5)],
            "fisher_vector_product at θ = θ_k, 3 vectors, dampings 0.1 and 0.5 "
            "(the reference's agrees with F formed in full with autograd)",
            judge_vector("fisher_vector_product"),
        ),
        Check(
            "trpo/fvp/away",
            LAB,
            3,
            H,
            _fvp("kl_discrete", 0.1),
            "fisher_vector_product away from θ_k: (∇²KL + damping·I) v",
            judge_vector("fisher_vector_product"),
        ),
        Check(
            "trpo/cg/iterations",
            LAB,
            5,
            V,
            ["cg:spd8:1", "cg:spd8:3", "cg:spd8:5"],
            "conjugate_gradient after exactly 1, 3 and 5 iterations on an 8×8 system",
            judge_vector("conjugate_gradient"),
        ),
        Check(
            "trpo/cg/exact",
            LAB,
            3,
            V,
            ["cg:spd8:8"],
            "conjugate_gradient with as many iterations as dimensions solves A x = b",
            judge_vector("conjugate_gradient"),
        ),
        Check(
            "trpo/cg/iters_given",
            LAB,
            2,
            H,
            ["cg:spd20:4", "cg:spd20:10"],
            "conjugate_gradient runs the iterations it is given (a hard-coded count fails)",
            judge_vector("conjugate_gradient"),
        ),
        *shared_checks(
            LAB,
            ["pi:discrete", "pi:box"],
            TASKS,
            LOGGED,
            dict(pi_grad=2, pi_graph=1, v=2, v_grad=1, v_graph=1, data=1, params=5, logged=3),
            update_extra=[
                Check(
                    "trpo/update/backtracks",
                    LAB,
                    3,
                    V,
                    ["update:backtrack"],
                    "the full step breaks the trust region: the line search shrinks it as many "
                    "times as the reference's does",
                    # Only the count: with so little damping, x = F⁻¹g is ill-conditioned,
                    # and correct FVPs that round differently move the accepted θ a little.
                    judge_logged(("BacktrackIters",)),
                    # A no-op update can hit this outcome: it counts once the update is right.
                    requires=("trpo/update/parameters",),
                ),
                Check(
                    "trpo/update/rejected",
                    LAB,
                    3,
                    V,
                    ["update:rejected"],
                    "no step passes the line search in 10 tries: the parameters stay θ_k",
                    judge_both(judge_params, judge_logged(("BacktrackIters", "KL", "DeltaLossPi"))),
                    # A no-op update can hit this outcome: it counts once the update is right.
                    requires=("trpo/update/parameters",),
                ),
            ],
        ),
    ],
)
