"""Runs a student's lab functions on the frozen batches, in a process of its own.

    python -m grader.worker LAB STUDENT_FILE TASKS_JSON RESULTS_JSONL

TASKS_JSON holds ``tasks``, ``call`` (the lab's functions, how loss_pi_fn and
loss_v_fn are called and what its pi_info holds) and ``hung`` (functions that hung in an
earlier worker: calling one fails the task at once). For each task it writes
JSON lines (the protocol is in ``grader/sandbox.py``) ending with the
student's raw outputs (loss values, gradients, parameters after the update,
what was logged) or the error raised. It judges nothing: the grader's own
process compares the outputs with the expected values, so nothing the student
file does here (a crash, an exit, a monkey-patched torch) can change a verdict
or stop the other checks. It imports no grading module and reads no expected
value, so that student code, which runs here, can read neither.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import os
import sys
import traceback

import torch

from grader.cases import DTYPE, build_ac, in_dtype
from grader.forms import NOT_FINITE
from grader.limits import MEMORY_ENV
from spinup_lite.algos import get_lab
from spinup_lite.algos.lab import UpdateContext, old_policy
from spinup_lite.logger import EpochLogger

# Keep our own references before student code can replace anything.
_dumps, _isfinite = json.dumps, math.isfinite
_grad, _Tensor, _equal = torch.autograd.grad, torch.Tensor, torch.equal


class BadOutputError(Exception):
    """The student's function returned something of the wrong kind."""


class HungBefore(BaseException):  # noqa: N818 - not an Exception: `except Exception` must miss it
    """A call of a function that hung in an earlier worker: the task fails at once."""


def flat(tensors):
    return [None if t is None else t.detach().reshape(-1).tolist() for t in tensors]


def describe_loss(loss, name: str, networks: dict, own: str) -> dict:
    """What a loss is: its value, whether it is a scalar, and the gradients it carries.

    ``networks`` holds each network's parameters (``pi`` and ``v``), as they were *before*
    the student's function ran, so that replacing a module (``ac.pi = nn.Module()``) in it
    cannot hide a parameter from the gradient check. ``own`` is the network whose
    parameters should receive the gradient; the other must receive none.
    """
    if not isinstance(loss, _Tensor):
        raise BadOutputError(f"{name} returned {type(loss).__name__}, expected a torch tensor")
    out = {
        "shape": list(loss.shape),
        "value": None,
        "grad_own": None,
        "grad_other": False,
        "requires_grad": bool(loss.requires_grad),
    }
    if loss.numel() != 1:
        return out
    out["value"] = float(loss.detach().reshape(()).item())
    if not _isfinite(out["value"]):
        out["value"] = str(out["value"])
        return out
    if loss.requires_grad:
        mine, other = networks[own], networks["v" if own == "pi" else "pi"]
        grads = _grad(loss.reshape(()), mine + other, allow_unused=True)
        out["grad_own"] = flat(grads[: len(mine)])
        out["grad_other"] = any(
            g is not None and bool(g.abs().sum() > 0) for g in grads[len(mine) :]
        )
    return out


def describe_vector(x, name: str, shape) -> list | str:
    """The values of a [P] vector a student function returned (a string when not finite)."""
    if not isinstance(x, _Tensor):
        raise BadOutputError(f"{name} returned {type(x).__name__}, expected a torch tensor")
    if tuple(x.shape) != tuple(shape):
        raise BadOutputError(
            f"{name} returned a tensor of shape {list(x.shape)}; expected {list(shape)}"
        )
    return finite_values(x)


def finite_values(x) -> list | str:
    """A tensor's entries as floats, or ``NOT_FINITE`` when they are not all finite."""
    values = x.detach().double().reshape(-1).tolist()
    return values if all(map(_isfinite, values)) else NOT_FINITE


def seeded_vector(size: int, seed: int) -> torch.Tensor:
    """The vector ``v`` of a Fisher-vector-product task: standard normal, seeded."""
    return torch.randn(size, generator=torch.Generator().manual_seed(seed))


def run_cg(module, system: dict, iters: int) -> dict:
    """conjugate_gradient on a stored symmetric positive-definite system A x = b."""
    a, b = system["A"], system["b"]

    def avp(v):
        if not isinstance(v, _Tensor) or tuple(v.shape) != tuple(b.shape):
            raise BadOutputError(
                f"conjugate_gradient called Avp with {type(v).__name__} of shape "
                f"{list(getattr(v, 'shape', []))}; it takes a [{len(b)}] tensor"
            )
        return a @ v

    given = b.clone()
    x = module.conjugate_gradient(avp, given, iters)
    return {
        "vector": describe_vector(x, "conjugate_gradient", b.shape),
        "data_unchanged": _equal(given, b),
    }


def describe_values(result, name: str):
    """What a function that returns tensors or numbers returned: for each output (a tuple's
    items, or the one value), its shape and values; a number is a 0-d value."""
    items = result if isinstance(result, tuple) else (result,)
    described = []
    for item in items:
        if isinstance(item, _Tensor):
            described.append({"shape": list(item.shape), "values": finite_values(item)})
        elif isinstance(item, int | float) and not isinstance(item, bool):
            value = float(item)
            described.append({"shape": [], "values": [value] if _isfinite(value) else NOT_FINITE})
        else:
            raise BadOutputError(
                f"{name} returned {type(item).__name__}; expected a tensor or a number"
            )
    return described


def run_function(module, task: dict, case: dict) -> dict:
    """One of the lab's functions on arguments stored in a case: ``task["inputs"]`` names
    them (None passes None), ``task["numbers"]`` follow them."""
    stored = [None if key is None else case[key] for key in task["inputs"]]

    def copy(x):
        return [t.clone() for t in x] if isinstance(x, list) else x.clone()

    given = [None if x is None else copy(x) for x in stored]
    result = getattr(module, task["function"])(*given, *task.get("numbers", []))

    def same(a, b):
        if isinstance(a, list):
            return len(a) == len(b) and all(map(_equal, a, b))
        return (a is None and b is None) or _equal(a, b)

    return {
        "values": describe_values(result, task["function"]),
        "data_unchanged": all(map(same, given, stored)),
    }


def info_floats(info, name: str, keys) -> dict:
    if not isinstance(info, dict):
        raise BadOutputError(f"{name} returned {type(info).__name__} as pi_info, expected a dict")
    missing = [k for k in keys if k not in info]
    if missing:
        raise BadOutputError(f"{name}'s pi_info has no {', '.join(repr(k) for k in missing)}")
    try:
        return {k: float(info[k]) for k in keys}
    except (TypeError, ValueError, RuntimeError) as exc:
        raise BadOutputError(f"{name}'s pi_info values must be numbers: {exc}") from exc


def run_task(lab: str, module, task: dict, cases: dict, call: dict) -> dict:
    """The student's raw outputs on one task, called as ``call`` (the lab's grading module) says."""
    case = cases[task["case"]]
    if task["kind"] == "cg":
        return run_cg(module, case, task["iters"])
    if task["kind"] == "function":
        return run_function(module, task, case)
    ac = build_ac(case)
    batch = dict(case["data"])
    if "adv_scale" in task:  # the same batch with larger advantages (see grader/labs/trpo.py)
        batch["adv"] = batch["adv"] * task["adv_scale"]
    data = {k: v.clone() for k, v in batch.items()}
    batches, handed = [batch], [data]  # each batch, and the copy the student's code gets
    # The policy that collected the batch: the case's own old network where it has one
    # (so that it differs from ac), else ac itself, as in the training loop.
    pi_old = old_policy(build_ac(case, "old_state_dict") if "old_state_dict" in case else ac, data)
    # Measured before the student's code runs: what the networks are, and what they hold.
    networks = {"pi": list(ac.pi.parameters()), "v": list(ac.v.parameters())}
    structure = {name: tuple(p.shape) for name, p in ac.named_parameters()}
    outputs = {}
    if task["kind"] == "loss_pi":
        given = {"data": data, "ac": ac, "pi_old": pi_old, **task}
        result = module.loss_pi_fn(*(given[name] for name in call["loss_pi_args"]))
        if not (isinstance(result, tuple) and len(result) == 2):
            raise BadOutputError("loss_pi_fn must return (loss_pi, pi_info)")
        outputs["loss"] = describe_loss(result[0], "loss_pi_fn", networks, "pi")
        outputs["info"] = info_floats(result[1], "loss_pi_fn", call["info_keys"])
    elif task["kind"] == "loss_v":
        given = {"data": data, "ac": ac, **task}
        loss = module.loss_v_fn(*(given[name] for name in call["loss_v_args"]))
        outputs["loss"] = describe_loss(loss, "loss_v_fn", networks, "v")
    elif task["kind"] == "returns":
        fn = task["function"]
        result = getattr(module, fn)(data, task["gamma"])
        outputs["vector"] = describe_vector(result, fn, data["rew"].shape)
    elif task["kind"] == "kl":
        outputs["loss"] = describe_loss(module.kl_fn(data, ac, pi_old), "kl_fn", networks, "pi")
    elif task["kind"] == "fvp":
        size = sum(p.numel() for p in ac.pi.parameters())
        v = seeded_vector(size, task["vector_seed"])
        result = module.fisher_vector_product(data, ac, pi_old, v.clone(), task["damping"])
        outputs["vector"] = describe_vector(result, "fisher_vector_product", v.shape)
    elif task["kind"] == "update":
        # The optimisers and the call are the training loop's own (spinup_lite.algos).
        declared = get_lab(lab)
        settings = declared.resolve(task["settings"])
        logger = EpochLogger(quiet=True)
        ctx = UpdateContext.build(declared, ac, logger, settings, task.get("state"))
        # Each call after the first on its own batch, where the task names them (a running
        # average of one batch's statistics is that batch's), else on the same one.
        later = [dict(cases[name]["data"]) for name in task.get("later_cases", [])]
        for call in range(task.get("calls", 1)):
            if call and later:
                batches.append(later[call - 1])
                handed.append({k: v.clone() for k, v in later[call - 1].items()})
            ctx.pi_old = pi_old if call == 0 else old_policy(ac, handed[-1])
            declared.update(module, handed[-1], ctx)
        outputs["params"] = {k: v.reshape(-1).tolist() for k, v in ac.state_dict().items()}
        outputs["logged"] = {k: [float(x) for x in v] for k, v in logger.epoch_dict.items()}
        # The numbers a lab hands on (ppo_kl's β); a lab's own bookkeeping (ACKTR's
        # running factors, under the student's keys) is judged through the parameters.
        numbers = {
            k: float(v)
            for k, v in ctx.state.items()
            if isinstance(v, int | float) and not isinstance(v, bool)
        }
        if numbers:
            outputs["state"] = numbers
    same_networks(ac, structure, task["kind"])
    # A key the student adds (data['ret'] = ...) leaves the batch as it was; a tensor written
    # into, or a key removed, does not.
    outputs["data_unchanged"] = all(
        k in data and _equal(data[k], batch[k])
        for data, batch in zip(handed, batches)
        for k in batch
    )
    return outputs


def same_networks(ac, structure: dict, kind: str) -> None:
    """Raise if the student's code removed a parameter of ``ac`` or changed its shape
    (``structure``: each parameter's shape, before). A module added beside them (an old
    policy kept on ``ac``) is no harm: only the parameters the reference has are judged."""
    now = {name: tuple(p.shape) for name, p in ac.named_parameters()}
    changed = sorted(k for k, shape in structure.items() if now.get(k) != shape)
    if changed:
        what = "update_rule" if kind == "update" else "your function"
        raise BadOutputError(
            f"{what} removed parameters of the actor-critic or changed their shapes "
            f"({', '.join(changed[:4])}); change the parameters' values in place (the "
            "optimisers' step, or p.copy_(...)), never the modules"
        )


def student_error(exc: BaseException, path: str) -> str:
    """The error in the student's words: the exception and the student's own lines."""
    if isinstance(exc, NotImplementedError):
        return f"not written yet (NotImplementedError: {exc})"
    if isinstance(exc, HungBefore):
        return str(exc)
    if isinstance(exc, MemoryError) or "can't allocate memory" in str(exc):
        cap = os.environ.get(MEMORY_ENV, "?")
        return (
            f"your code ran out of memory: the grader lets it use {cap} MB, and it asked for "
            f"more ({type(exc).__name__}: {str(exc)[:200]})"
        )
    if isinstance(exc, SystemExit):
        return f"your code called sys.exit({exc.code}); it must return instead"
    frames = [
        f
        for f in traceback.extract_tb(exc.__traceback__)
        if os.path.realpath(f.filename) == os.path.realpath(path)
    ]
    where = f" (line {frames[-1].lineno}, in {frames[-1].name})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def import_student(lab: str, path: str):
    """The student's module, imported from its path (it may raise anything)."""
    spec = importlib.util.spec_from_file_location(f"student_{lab}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def watch(module, functions, hung: dict, emit) -> None:
    """Wrap the lab's functions in ``module``: say when each is entered and left, refuse hung ones.

    The student's own calls (update_rule calling loss_pi_fn) go through the
    module's globals, so they are wrapped too.
    """
    for name in functions:
        original = getattr(module, name, None)
        if not callable(original):
            continue

        def wrapper(*args, _name=name, _original=original, **kwargs):
            if _name in hung:
                raise HungBefore(hung[_name])
            emit({"enter": _name})
            try:
                return _original(*args, **kwargs)
            finally:
                emit({"leave": _name})

        setattr(module, name, functools.wraps(original)(wrapper))


def main(argv) -> int:
    lab, path, tasks_file, results_file = argv
    # One thread, as the training loop uses; grader/portability.py measures 2 as well.
    torch.set_num_threads(int(os.environ.get("SPINUP_GRADER_THREADS", "1")))
    with open(tasks_file) as f:
        job = json.load(f)
    cases = torch.load(
        os.path.join(os.path.dirname(__file__), "data", "cases.pt"), weights_only=True
    )
    # In float64, no kernel's rounding (AVX-512 or AVX2 gemm, another summation order)
    # moves an output anywhere near a tolerance or a discrete outcome across its threshold.
    # Tensors the student creates without a dtype are float64 too.
    torch.set_default_dtype(DTYPE)
    cases = in_dtype(cases, DTYPE)
    out = open(results_file, "a")  # noqa: SIM115 - one line per record, flushed as we go

    def emit(line):
        out.write(_dumps(line) + "\n")
        out.flush()

    emit({"ready": True})
    try:
        module = import_student(lab, path)
    except BaseException as exc:  # noqa: BLE001 - anything at import fails every task
        emit({"import_error": student_error(exc, path)})
        return 0
    emit({"imported": True})
    watch(module, job["call"]["functions"], job["hung"], emit)
    for task in job["tasks"]:
        torch.manual_seed(0)
        emit({"task": task["id"]})
        try:
            emit({"id": task["id"], "outputs": run_task(lab, module, task, cases, job["call"])})
        except BadOutputError as exc:
            emit({"id": task["id"], "error": str(exc)})
        except BaseException as exc:  # noqa: BLE001 - student code may raise anything
            emit({"id": task["id"], "error": student_error(exc, path)})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
