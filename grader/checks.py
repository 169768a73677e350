"""Every numbers check, with its points and visibility, declared in one place.

A *task* runs one student function once on one frozen case (in a worker); a
*check* reads one or more tasks' outputs, compares them with the reference's
(grader/data/expected.pt) and returns ``(passed, message)``. Visible checks
explain a failure in the student's terms; hidden ones say only pass or fail.

To add a check: add its task(s) to ``TASKS`` if new, write a ``check_…``
function, add a ``Check`` line to ``CHECKS``, keep each lab's points at
``NUMBERS_POINTS``, then run ``python -m grader.make_expected``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

NUMBERS_POINTS = 70  # per lab; the learning-curve checks will carry the other 30

UPDATE_SETTINGS = {
    # pi_lr is large so that PPO's KL early stop happens within the loop.
    "early_stop": dict(pi_lr=1e-2, vf_lr=1e-3, clip_ratio=0.2, train_pi_iters=40,
                       train_v_iters=20, target_kl=0.01),
    "full": dict(pi_lr=3e-4, vf_lr=1e-3, clip_ratio=0.3, train_pi_iters=15,
                 train_v_iters=15, target_kl=10.0),
}


def _tasks(lab: str) -> dict[str, dict]:
    tasks = {}
    clip_cases = [("discrete", 0.2), ("box", 0.2), ("ratio_one", 0.2), ("above_pos", 0.2),
                  ("above_neg", 0.2), ("below_pos", 0.2), ("below_neg", 0.2),
                  ("discrete", 0.1), ("box", 0.3)]
    for case, clip in clip_cases if lab == "ppo" else [("discrete", None), ("box", None),
                                                        ("ratio_one", None)]:
        tid = f"pi:{case}" + (f":{clip}" if clip is not None else "")
        tasks[tid] = {"kind": "loss_pi", "case": case, "clip_ratio": clip}
    for case in ("discrete", "box"):
        tasks[f"v:{case}"] = {"kind": "loss_v", "case": case}
        settings = "early_stop" if case == "discrete" else "full"
        tasks[f"update:{case}"] = {"kind": "update", "case": case,
                                   "settings": UPDATE_SETTINGS[settings]}
    for tid, task in tasks.items():
        task["id"] = tid
    return tasks


TASKS = {lab: _tasks(lab) for lab in ("ppo", "vpg")}

# -- comparing -----------------------------------------------------------------------------


def close(got, want, rtol=1e-4, atol=1e-5) -> bool:
    if got is None or want is None or isinstance(got, str):
        return False
    return bool(np.allclose(np.asarray(got, float), np.asarray(want, float), rtol=rtol,
                            atol=atol))


def fmt(x) -> str:
    return "nothing" if x is None else (x if isinstance(x, str) else f"{x:.6g}")


def value_hint(got, want, n) -> str:
    """A guess at the usual mistake behind a wrong loss value."""
    if not isinstance(got, float) or not math.isfinite(got):
        return ""
    if close(got, -want):
        return " The sign is flipped: the loss to minimise is minus the objective."
    if close(got, want * n):
        return " It looks like a sum where a mean belongs."
    if close(got, want / n):
        return " It looks like a mean divided by N once more."
    return ""


@dataclass
class Result:
    passed: bool
    message: str


@dataclass
class Check:
    name: str
    lab: str
    points: float
    visibility: str  # "visible" or "hidden"
    tasks: list[str]
    verifies: str
    judge: object = field(repr=False)  # (student outputs, expected outputs, check) -> Result


def _outputs(results, task_id):
    r = results.get(task_id, {"error": "not run"})
    return r.get("outputs"), r.get("error")


def per_task(fails_as: str, passed: str):
    """Make a judge that compares a check's tasks one by one, stopping at the first failure.

    The decorated ``compare(tid, out, want)`` gets one task's student outputs and
    expected outputs and returns a failure message, or None when they agree. A task
    that raised fails as ``fails_as`` (which may name ``{tid}``) followed by the error.
    """
    def wrap(compare):
        def judge(results, expected, check):
            for tid in check.tasks:
                out, err = _outputs(results, tid)
                if err:
                    return Result(False, f"{fails_as.format(tid=tid)}: {err}")
                failure = compare(tid, out, expected[tid])
                if failure:
                    return Result(False, failure)
            return Result(True, passed)
        return judge
    return wrap


def judge_loss_value(what, n=256, extra=""):
    @per_task(f"{what} on batch {{tid}}", "matches the reference")
    def judge(tid, out, want):
        got, want = out["loss"]["value"], want["loss"]["value"]
        if out["loss"]["shape"] != []:
            return (f"{what} returned a tensor of shape {out['loss']['shape']}; expected a "
                    "scalar (0-d) tensor: take the mean over the batch.")
        if not close(got, want):
            return (f"{what} returned {fmt(got)} on batch {tid}{extra}; "
                    f"expected {fmt(want)}.{value_hint(got, want, n)}")
        return None
    return judge


def judge_info(keys):
    @per_task("loss_pi_fn on batch {tid}", "matches the reference")
    def judge(tid, out, want):
        for k in keys:
            got, want_k = out["info"][k], want["info"][k]
            if not close(got, want_k):
                return f"pi_info['{k}'] is {fmt(got)} on batch {tid}; expected {fmt(want_k)}."
        return None
    return judge


def judge_gradients(fn):
    @per_task(f"{fn} on batch {{tid}}", "matches the reference")
    def judge(tid, out, want):
        got, want = out["loss"]["grad_own"], want["loss"]["grad_own"]
        if got is None:
            return f"the loss from {fn} carries no gradient."
        for g, w in zip(got, want):
            if (g is None) != (w is None) or (g is not None and not close(g, w, atol=1e-6)):
                return f"the gradients of {fn}'s loss differ from the reference on batch {tid}."
        return None
    return judge


def judge_graph(fn, own, other):
    @per_task(f"{fn} on batch {{tid}}", f"a scalar tensor with gradient to the {own} only")
    def judge(tid, out, want):
        loss = out["loss"]
        if loss["shape"] != []:
            return f"{fn} must return a scalar (0-d) tensor, not shape {loss['shape']}."
        if not loss["requires_grad"] or loss["grad_own"] is None or all(
                g is None for g in loss["grad_own"]):
            return (f"the loss from {fn} carries no gradient to the {own}: was something "
                    "detached, or turned into a number with .item()?")
        if loss["grad_other"]:
            return (f"the loss from {fn} also sends gradient to the {other}; it should depend "
                    f"on the {own} only.")
        return None
    return judge


def judge_data_unchanged(results, expected, check):
    for tid in check.tasks:
        out, err = _outputs(results, tid)
        if out is not None and not out["data_unchanged"]:
            return Result(False, f"your code changed the batch `data` in place (task {tid}); "
                                 "compute new tensors instead of writing into data[...].")
    ran = [tid for tid in check.tasks if _outputs(results, tid)[0] is not None]
    return Result(bool(ran), "data is left as it was" if ran else "none of your functions ran")


@per_task("update_rule", "parameters after the update match the reference")
def judge_params(tid, out, want):
    for name, want_p in want["params"].items():
        if not close(out["params"][name], want_p, rtol=1e-4, atol=1e-6):
            return f"after update_rule, parameter {name} differs from the reference (batch {tid})."
    return None


@per_task("update_rule", "stops at the reference iteration")
def judge_stop_iter(tid, out, want):
    got, want = out["logged"].get("StopIter"), want["logged"]["StopIter"]
    if got != want:
        return (f"update_rule stored StopIter={got} (batch {tid}); the reference stops the "
                f"policy loop at iteration {want[0]:g} (break once mpi_avg(kl) > "
                "1.5 * target_kl, before the step).")
    return None


def judge_logged(keys):
    @per_task("update_rule", "every logged value matches the reference")
    def judge(tid, out, want):
        for k in keys:
            got, want_k = out["logged"].get(k), want["logged"][k]
            if got is None:
                return f"update_rule did not store {k}: call logger.store({k}=...)."
            if len(got) != len(want_k) or not close(got, want_k, rtol=1e-3, atol=1e-5):
                return (f"update_rule stored {k}={got} (batch {tid}); "
                        f"expected {[round(w, 6) for w in want_k]}.")
        return None
    return judge


# -- the checks ----------------------------------------------------------------------------

PPO_LOGGED = ("LossPi", "LossV", "KL", "Entropy", "ClipFrac", "DeltaLossPi", "DeltaLossV")
VPG_LOGGED = ("LossPi", "LossV", "KL", "Entropy", "DeltaLossPi", "DeltaLossV")


V, H = "visible", "hidden"


def _shared_checks(lab, grad_tasks, logged, points, update_extra=()) -> list[Check]:
    """The checks both labs have, with each lab's own points; ``update_extra`` goes
    between the parameter check and the logging check."""
    updates = ["update:discrete", "update:box"]
    return [
        Check(f"{lab}/loss_pi/gradients", lab, points["pi_grad"], H, grad_tasks,
              "gradient of loss_pi with respect to every actor parameter",
              judge_gradients("loss_pi_fn")),
        Check(f"{lab}/loss_pi/graph", lab, points["pi_graph"], V, grad_tasks[:1],
              "loss_pi is a scalar tensor with gradient to the actor, none to the critic",
              judge_graph("loss_pi_fn", "actor", "critic")),
        Check(f"{lab}/loss_v", lab, points["v"], V, ["v:discrete", "v:box"],
              "loss_v value: MSE of ac.v(obs) against ret", judge_loss_value("loss_v_fn")),
        Check(f"{lab}/loss_v/gradients", lab, points["v_grad"], H, ["v:discrete", "v:box"],
              "gradient of loss_v with respect to every critic parameter",
              judge_gradients("loss_v_fn")),
        Check(f"{lab}/loss_v/graph", lab, points["v_graph"], V, ["v:discrete"],
              "loss_v is a scalar tensor with gradient to the critic, none to the actor",
              judge_graph("loss_v_fn", "critic", "actor")),
        Check(f"{lab}/data_unchanged", lab, points["data"], V, list(TASKS[lab]),
              "no student function modifies data in place", judge_data_unchanged),
        Check(f"{lab}/update/parameters", lab, points["params"], H, updates,
              "parameters after update_rule match the reference", judge_params),
        *update_extra,
        Check(f"{lab}/update/logged", lab, points["logged"], V, updates,
              "update_rule logs " + ", ".join(logged), judge_logged(logged)),
    ]


def _checks() -> list[Check]:
    return [
        # PPO: loss_pi_fn
        Check("ppo/loss_pi/discrete", "ppo", 5, V, ["pi:discrete:0.2"],
              "loss_pi value, Discrete actions, clip_ratio 0.2",
              judge_loss_value("loss_pi_fn")),
        Check("ppo/loss_pi/box", "ppo", 5, V, ["pi:box:0.2"],
              "loss_pi value, Box actions (2-d), clip_ratio 0.2",
              judge_loss_value("loss_pi_fn")),
        Check("ppo/loss_pi/ratio_one", "ppo", 4, V, ["pi:ratio_one:0.2"],
              "every ratio is exactly 1: loss = -mean(adv)",
              judge_loss_value("loss_pi_fn", extra=", where every ratio is 1 and the loss is "
                                                    "-mean(adv)")),
        Check("ppo/pi_info/ratio_one", "ppo", 2, V, ["pi:ratio_one:0.2"],
              "every ratio is 1: kl = 0 and cf = 0", judge_info(("kl", "cf"))),
        Check("ppo/loss_pi/clipped_above_positive_adv", "ppo", 4, V, ["pi:above_pos:0.2"],
              "every ratio > 1+eps with A > 0: clipped, loss = -(1+eps) mean(A)",
              judge_loss_value("loss_pi_fn", extra=" (every ratio above 1+ε, every A > 0)")),
        Check("ppo/loss_pi/clipped_above_negative_adv", "ppo", 3, H, ["pi:above_neg:0.2"],
              "every ratio > 1+eps with A < 0: not clipped", judge_loss_value("loss_pi_fn")),
        Check("ppo/loss_pi/clipped_below_positive_adv", "ppo", 3, H, ["pi:below_pos:0.2"],
              "every ratio < 1-eps with A > 0: not clipped", judge_loss_value("loss_pi_fn")),
        Check("ppo/loss_pi/clipped_below_negative_adv", "ppo", 4, V, ["pi:below_neg:0.2"],
              "every ratio < 1-eps with A < 0: clipped, loss = -(1-eps) mean(A)",
              judge_loss_value("loss_pi_fn", extra=" (every ratio below 1-ε, every A < 0)")),
        Check("ppo/loss_pi/clip_ratio_0.1", "ppo", 3, H, ["pi:discrete:0.1"],
              "clip_ratio 0.1 (a hard-coded 0.2 fails)", judge_loss_value("loss_pi_fn")),
        Check("ppo/loss_pi/clip_ratio_0.3", "ppo", 3, V, ["pi:box:0.3"],
              "clip_ratio 0.3 (a hard-coded 0.2 fails)",
              judge_loss_value("loss_pi_fn", extra=" with clip_ratio=0.3")),
        Check("ppo/pi_info", "ppo", 5, V, ["pi:discrete:0.2", "pi:box:0.2", "pi:discrete:0.1"],
              "pi_info kl, ent and cf", judge_info(("kl", "ent", "cf"))),
        *_shared_checks(
            "ppo", ["pi:discrete:0.2", "pi:box:0.2", "pi:above_neg:0.2", "pi:below_pos:0.2"],
            PPO_LOGGED, dict(pi_grad=6, pi_graph=2, v=4, v_grad=2, v_graph=1, data=1, params=6,
                             logged=4),
            update_extra=[Check("ppo/update/early_stop", "ppo", 3, V,
                                ["update:discrete", "update:box"],
                                "update_rule stops the policy loop at the reference iteration",
                                judge_stop_iter)]),
        # VPG
        Check("vpg/loss_pi/discrete", "vpg", 9, V, ["pi:discrete"],
              "loss_pi value, Discrete actions", judge_loss_value("loss_pi_fn")),
        Check("vpg/loss_pi/box", "vpg", 9, V, ["pi:box"],
              "loss_pi value, Box actions (2-d)", judge_loss_value("loss_pi_fn")),
        Check("vpg/loss_pi/ratio_one", "vpg", 4, H, ["pi:ratio_one"],
              "loss_pi value where logp_old is the current logp (kl = 0)",
              judge_loss_value("loss_pi_fn")),
        Check("vpg/pi_info", "vpg", 6, V, ["pi:discrete", "pi:box", "pi:ratio_one"],
              "pi_info kl and ent", judge_info(("kl", "ent"))),
        *_shared_checks(
            "vpg", ["pi:discrete", "pi:box"], VPG_LOGGED,
            dict(pi_grad=8, pi_graph=3, v=6, v_grad=3, v_graph=2, data=2, params=10, logged=8)),
    ]


CHECKS = _checks()

for _lab in ("ppo", "vpg"):
    _total = sum(c.points for c in CHECKS if c.lab == _lab)
    assert _total == NUMBERS_POINTS, f"{_lab} numbers checks sum to {_total}, not {NUMBERS_POINTS}"


def checks_table(checks=None) -> str:
    """The Markdown table of every check, as grader/README.md shows it."""
    rows = ["| check | points | visibility | verifies |", "|---|---|---|---|"]
    rows += [f"| `{c.name}` | {c.points:g} | {c.visibility} | {c.verifies} |"
             for c in checks or CHECKS]
    return "\n".join(rows)
