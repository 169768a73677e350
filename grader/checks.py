"""The machinery of the numbers checks: judges, and the checks every lab of this shape has.

A *task* runs one student function once on one frozen case (in a worker); a
*check* reads one or more tasks' outputs, compares them with the reference's
(grader/data/expected.json) and returns ``(passed, message)``. Visible checks
explain a failure in the student's terms; hidden ones say only pass or fail.

Each lab declares its own tasks and checks, with their points and visibility,
in ``grader/labs/<lab>.py``; the judges they use are here. To add a check: add
its task(s) to the lab's ``TASKS`` if new, write its judge here if none fits,
add a ``Check`` line to the lab's ``CHECKS`` (its points must still sum to
``NUMBERS_POINTS``), then run ``python -m grader.make_expected``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# The prefix of the sealed twins' names (grader/cases.py builds them): every case again, from
# other seeds. A visible check is judged on the handout's batch and on its sealed twin,
# whose expected values never leave the autograder: code that recognises the handout's
# batches and returns their values from a table gets nothing for it. (Here, not in cases.py,
# which needs torch: the grader's own process never imports it.)
SEALED = "sealed/"

NUMBERS_POINTS = 70  # per lab; the learning-curve checks carry the other 30

V, H = "visible", "hidden"


# -- comparing -----------------------------------------------------------------------------


def close(got, want, rtol=1e-4, atol=1e-5) -> bool:
    if got is None or want is None or isinstance(got, str):
        return False
    return bool(np.allclose(np.asarray(got, float), np.asarray(want, float), rtol=rtol, atol=atol))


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
    # The checks whose failure failed this one (its ``requires``): it passed on its own.
    blocked_by: tuple[str, ...] = ()
    # A curve check's PNG (grader/curve_picture.py), shown beside its message.
    picture: bytes | None = field(default=None, repr=False)


@dataclass
class Check:
    name: str
    lab: str
    points: float
    visibility: str  # "visible" or "hidden"
    tasks: list[str]
    verifies: str
    judge: object = field(repr=False)  # (student outputs, expected outputs, check) -> Result
    # Checks that must pass too for this one to earn its points: what it sees (a learning
    # curve, a batch left unchanged) is worth something only where the algorithm is there.
    requires: tuple[str, ...] = ()
    # Whether a visible check is judged on its tasks' sealed twins too (grader/cases.py,
    # ``SEALED``): not where what it reads is no value a table of the handout's could hold.
    twinned: bool = True

    def description(self) -> str:
        """What the check verifies, and the checks it counts only with (``requires``)."""
        if not self.requires:
            return self.verifies
        return f"{self.verifies} (counted once {' and '.join(self.requires)} passes)"

    def sealed_tasks(self) -> list[str]:
        """The task ids of this check's sealed twins: a visible check's, if ``twinned``."""
        if self.visibility != V or not self.twinned:
            return []
        return [SEALED + tid for tid in self.tasks]


def passes(check: Check, results: dict, expected: dict) -> bool:
    """Whether ``check`` passes ``results`` judged against ``expected``; False where it cannot
    read them (a mutant's outputs, or a student's, may lack what it reads)."""
    try:
        return check.judge(results, expected, check).passed
    except Exception:  # noqa: BLE001 - any output that cannot be read does not pass
        return False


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
            return (
                f"{what} returned a tensor of shape {out['loss']['shape']}; expected a "
                "scalar (0-d) tensor: take the mean over the batch."
            )
        if not close(got, want):
            return (
                f"{what} returned {fmt(got)} on batch {tid}{extra}; "
                f"expected {fmt(want)}.{value_hint(got, want, n)}"
            )
        return None

    return judge


def judge_info(keys):
    """Every pi_info value matches the reference's, or another reading that the lab's
    docstring accepts (``info_also``, from the lab's ``READINGS``)."""

    @per_task("loss_pi_fn on batch {tid}", "matches the reference")
    def judge(tid, out, want):
        for k in keys:
            got = out["info"][k]
            accepted = [want["info"][k], *want.get("info_also", {}).get(k, [])]
            if not any(close(got, a) for a in accepted):
                return (
                    f"pi_info['{k}'] is {fmt(got)} on batch {tid}; expected "
                    + " or ".join(fmt(a) for a in accepted)
                    + "."
                )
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


def judge_vector(fn, rtol=1e-3, atol=1e-5):
    """A [P] vector the student's ``fn`` returned (a Fisher-vector product, a CG solution)
    matches the reference's. The tolerance allows float32 sums taken in another order."""

    @per_task(f"{fn} on task {{tid}}", "matches the reference")
    def judge(tid, out, want):
        got, want = out["vector"], want["vector"]
        if isinstance(got, str):
            return f"{fn} returned a vector that is {got} (task {tid})."
        if not close(got, want, rtol=rtol, atol=atol):
            worst = float(np.max(np.abs(np.asarray(got) - np.asarray(want))))
            return (
                f"{fn} returned a vector that differs from the reference on task {tid} "
                f"(largest difference {worst:.3g}; its first entries {fmt_list(got)}, "
                f"expected {fmt_list(want)})."
            )
        return None

    return judge


def judge_values(fn, names, rtol=1e-6):
    """What ``fn`` returned (its outputs, called ``names``, in order: "A", "G") matches the
    reference's in shape and values. In float64 every correct way to compute these agrees
    to ~1e-12 relative; each output's absolute tolerance is ``rtol`` times its largest
    entry, so that a small factor (G's entries are ~1e-4) is held to its own scale."""

    @per_task(f"{fn} on task {{tid}}", "matches the reference")
    def judge(tid, out, want):
        got, want = out["values"], want["values"]
        if len(got) != len(want):
            return (
                f"{fn} returned {len(got)} value(s); it returns {len(want)} ({', '.join(names)})."
            )
        for name, g, w in zip(names, got, want):
            if g["shape"] != w["shape"]:
                return (
                    f"{fn} returned {name} of shape {g['shape']} on task {tid}; "
                    f"expected {w['shape']}."
                )
            if isinstance(g["values"], str):
                return f"{fn} returned {name} that is {g['values']} on task {tid}."
            scale = float(np.max(np.abs(w["values"]))) if w["values"] else 0.0
            if not close(g["values"], w["values"], rtol=rtol, atol=rtol * scale + 1e-300):
                worst = float(np.max(np.abs(np.asarray(g["values"]) - np.asarray(w["values"]))))
                return (
                    f"{fn} returned {name} that differs from the reference on task {tid} "
                    f"(largest difference {worst:.3g}, the largest entry being {scale:.3g}; "
                    f"its first entries {fmt_list(g['values'])}, expected {fmt_list(w['values'])})."
                )
        return None

    return judge


def fmt_list(values, n: int = 3) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values[:n]) + (", ...]" if len(values) > n else "]")


def judge_both(*judges):
    """A judge that passes when every one of ``judges`` does; the first failure otherwise."""

    def judge(results, expected, check):
        result = None
        for one in judges:
            result = one(results, expected, check)
            if not result.passed:
                return result
        return result

    return judge


def judge_graph(fn, own, other):
    @per_task(f"{fn} on batch {{tid}}", f"a scalar tensor with gradient to the {own} only")
    def judge(tid, out, want):
        loss = out["loss"]
        if loss["shape"] != []:
            return f"{fn} must return a scalar (0-d) tensor, not shape {loss['shape']}."
        if (
            not loss["requires_grad"]
            or loss["grad_own"] is None
            or all(g is None for g in loss["grad_own"])
        ):
            return (
                f"the loss from {fn} carries no gradient to the {own}: was something "
                "detached, or turned into a number with .item()?"
            )
        if loss["grad_other"]:
            return (
                f"the loss from {fn} also sends gradient to the {other}; it should depend "
                f"on the {own} only."
            )
        return None

    return judge


def judge_data_unchanged(results, expected, check):
    from .labs import TASKS  # here: grader/labs imports this module

    for tid in check.tasks:
        out, err = _outputs(results, tid)
        if out is not None and not out["data_unchanged"]:
            task = TASKS[check.lab][tid]
            if task["kind"] == "function":  # named as the function's docstring names them
                given = " or ".join(name for name in task["inputs"] if name)
                return Result(
                    False,
                    f"your {task['function']} changed its argument {given} in place (task "
                    f"{tid}); compute new tensors instead of writing into the ones it is given.",
                )
            return Result(
                False,
                f"your code changed the batch `data` in place (task {tid}); "
                "compute new tensors instead of writing into data[...].",
            )
    ran = [tid for tid in check.tasks if _outputs(results, tid)[0] is not None]
    return Result(bool(ran), "data is left as it was" if ran else "none of your functions ran")


@per_task("update_rule", "parameters after the update match the reference")
def judge_params(tid, out, want):
    for name, want_p in want["params"].items():
        if not close(out["params"][name], want_p, rtol=1e-4, atol=1e-6):
            return f"after update_rule, parameter {name} differs from the reference (batch {tid})."
    return None


def judge_stop_iter(train_pi_iters: dict[str, int]):
    """StopIter is the number of policy steps taken: the iteration at which the KL check
    stopped the loop, or ``train_pi_iters`` (of task ``tid``) when it never did. Spinning
    Up's loop logs its last index, ``train_pi_iters - 1``, when it never stops; that is
    accepted too."""

    @per_task("update_rule", "stops at the reference iteration")
    def judge(tid, out, want):
        got, want = out["logged"].get("StopIter"), want["logged"]["StopIter"]
        n = train_pi_iters[tid]
        accepted = [[want[0]]] + ([[n - 1]] if want == [n] else [])
        if got not in accepted:
            return (
                f"update_rule stored StopIter={got} (batch {tid}); the reference takes "
                f"{want[0]:g} policy steps (break once mpi_avg(kl) > 1.5 * target_kl, "
                "before the step), and StopIter is that number of steps."
            )
        return None

    return judge


def judge_state(key: str, symbol: str, logged: str):
    """What update_rule hands on to the next epoch (``ctx.state[key]``, e.g. β) matches the
    reference's, and so does the sequence it logged under ``logged`` over the task's calls."""

    @per_task("update_rule", f"the {symbol} for the next epoch matches the reference")
    def judge(tid, out, want):
        got, want_v = out.get("state", {}).get(key), want["state"][key]
        kl = want["logged"].get("KL")
        if got is None or not close(got, want_v):
            why = (
                f" (the reference's KL after its policy steps: {', '.join(f'{d:.4g}' for d in kl)})"
                if kl
                else ""
            )
            return (
                f"update_rule returned {symbol}={fmt(got)} on task {tid}; the reference "
                f"returns {fmt(want_v)}{why}."
            )
        seq, want_seq = out["logged"].get(logged), want["logged"][logged]
        if seq is None or len(seq) != len(want_seq) or not close(seq, want_seq):
            return (
                f"over {len(want_seq)} call(s) of update_rule on task {tid}, {logged} was "
                f"logged as {seq}; expected {want_seq}: each call uses the {symbol} that "
                "the call before returned."
            )
        return None

    return judge


def judge_logged(keys):
    """Every logged value matches the reference's, or another reading that the lab's
    docstring accepts (``logged_also``, from the lab's ``READINGS``)."""

    @per_task("update_rule", "every logged value matches the reference")
    def judge(tid, out, want):
        for k in keys:
            got = out["logged"].get(k)
            accepted = [want["logged"][k], *want.get("logged_also", {}).get(k, [])]
            if got is None:
                return f"update_rule did not store {k}: call logger.store({k}=...)."
            if not any(
                len(got) == len(a) and close(got, a, rtol=1e-3, atol=1e-5) for a in accepted
            ):
                # Only where the docstring accepts readings at other times is "when" the
                # question; a value that is simply wrong is not sent to read about timing.
                when = " (see the docstring for when each is measured)" if accepted[1:] else ""
                return (
                    f"update_rule stored {k}={got} (batch {tid}); expected "
                    + " or ".join(str([round(w, 6) for w in a]) for a in accepted)
                    + f"{when}."
                )
        return None

    return judge


# -- checks every lab of this shape has ------------------------------------------------------


def shared_checks(
    lab,
    grad_tasks,
    all_tasks,
    logged,
    points,
    update_extra=(),
    critic=True,
    v_what="MSE of ac.v(obs) against ret",
) -> list[Check]:
    """The checks of a loss_pi_fn / loss_v_fn / update_rule lab, with the lab's own points
    (a lab without a critic has no loss_v_fn, and no ``v*`` points); ``v_what`` is what
    its value loss is.

    ``update_extra`` goes between the parameter check and the logging check.
    """
    updates = ["update:discrete", "update:box"]
    points = {"v": 0, "v_grad": 0, "v_graph": 0, **points}
    checks = [
        Check(
            f"{lab}/loss_pi/gradients",
            lab,
            points["pi_grad"],
            H,
            grad_tasks,
            "gradient of loss_pi with respect to every actor parameter",
            judge_gradients("loss_pi_fn"),
        ),
        Check(
            f"{lab}/loss_pi/graph",
            lab,
            points["pi_graph"],
            V,
            grad_tasks[:1],
            "loss_pi is a scalar tensor with gradient to the actor, none to the critic",
            judge_graph("loss_pi_fn", "actor", "critic"),
            # A graph alone is no work: ``0 * sum(params)`` has one.
            requires=(f"{lab}/loss_pi/discrete",),
        ),
        Check(
            f"{lab}/loss_v",
            lab,
            points["v"],
            V,
            ["v:discrete", "v:box"],
            f"loss_v value: {v_what}",
            judge_loss_value("loss_v_fn"),
        ),
        Check(
            f"{lab}/loss_v/gradients",
            lab,
            points["v_grad"],
            H,
            ["v:discrete", "v:box"],
            "gradient of loss_v with respect to every critic parameter",
            judge_gradients("loss_v_fn"),
        ),
        Check(
            f"{lab}/loss_v/graph",
            lab,
            points["v_graph"],
            V,
            ["v:discrete"],
            "loss_v is a scalar tensor with gradient to the critic, none to the actor",
            judge_graph("loss_v_fn", "critic", "actor"),
            requires=(f"{lab}/loss_v",),
        ),
        Check(
            f"{lab}/data_unchanged",
            lab,
            points["data"],
            V,
            list(all_tasks),
            "no student function modifies data in place",
            judge_data_unchanged,
            requires=(f"{lab}/update/parameters",),
            twinned=False,  # measured in the worker, whatever the task's batch
        ),
        Check(
            f"{lab}/update/parameters",
            lab,
            points["params"],
            H,
            updates,
            "parameters after update_rule match the reference",
            judge_params,
        ),
        *update_extra,
        Check(
            f"{lab}/update/logged",
            lab,
            points["logged"],
            V,
            updates,
            "update_rule logs " + ", ".join(logged),
            judge_logged(logged),
        ),
    ]
    return [c for c in checks if critic or not c.name.startswith(f"{lab}/loss_v")]


class _Reads(dict):
    """A dict that notes every key read from it, and from the dicts inside it."""

    def __init__(self, data: dict, path: tuple, log: set):
        super().__init__(data)
        self._path, self._log = path, log

    def __getitem__(self, key):
        self._log.add((*self._path, key))
        value = super().__getitem__(key)
        return _Reads(value, (*self._path, key), self._log) if isinstance(value, dict) else value

    def get(self, key, default=None):
        return self[key] if key in self else default


def what_checks_read(checks, expected: dict, must_pass: bool = True) -> dict:
    """The part of one lab's ``expected`` (``{task id: outputs}``) that ``checks`` read.

    Each check is judged with the expected outputs as the student's, so that it
    passes and reads all it ever reads; only those values are kept. The student
    handout's expected values and the mistakes' outputs are cut down this way to
    what the visible checks need, so that they hold no hidden check's value. A
    check that fails even so (a mutant's graph check, say) is an error when
    ``must_pass``, and otherwise left out: its outputs could never be matched.
    """
    log: set = set()
    as_student = {tid: {"outputs": outputs} for tid, outputs in expected.items()}
    for check in checks:
        reads: set = set()
        passed = check.judge(as_student, _Reads(expected, (), reads), check).passed
        assert passed or not must_pass, f"{check.name} fails on the outputs it expects"
        log |= reads if passed else set()
    leaves = [p for p in log if not any(q[: len(p)] == p and q != p for q in log)]
    out: dict = {}
    for path in leaves:
        value, node = expected, out
        for key in path[:-1]:
            value, node = value[key], node.setdefault(key, {})
        node[path[-1]] = value[path[-1]]
    return out


def value_tasks(tasks: dict, critic: bool = True) -> dict:
    """``tasks`` plus the two value-loss tasks of every lab with a critic; each task gets
    its ``id``."""
    value = {
        "v:discrete": {"kind": "loss_v", "case": "discrete"},
        "v:box": {"kind": "loss_v", "case": "box"},
    }
    tasks = {**tasks, **(value if critic else {})}
    for tid, task in tasks.items():
        task["id"] = tid
    return tasks


def check_points(lab: str, checks: list[Check]) -> list[Check]:
    """``checks``, after making sure they carry the lab's ``NUMBERS_POINTS`` exactly."""
    total = sum(c.points for c in checks)
    assert total == NUMBERS_POINTS, f"{lab} numbers checks sum to {total}, not {NUMBERS_POINTS}"
    return checks


def checks_table(checks) -> str:
    """The Markdown table of ``checks``, as grader/README.md shows it."""
    rows = ["| check | points | visibility | verifies |", "|---|---|---|---|"]
    rows += [f"| `{c.name}` | {c.points:g} | {c.visibility} | {c.description()} |" for c in checks]
    return "\n".join(rows)
