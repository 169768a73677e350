"""Runs a student's lab functions on the frozen batches, in a process of its own.

    python -m grader.worker LAB STUDENT_FILE TASKS_JSON RESULTS_JSONL

For each task it writes one JSON line with the student's raw outputs (loss
values, gradients, parameters after the update, what was logged) or the error
raised. It judges nothing: the grader's own process compares the outputs with
the expected values, so nothing the student file does here (a crash, an exit, a
monkey-patched torch) can change a verdict or stop the other checks.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import sys
import traceback

import torch

from grader.cases import build_ac
from spinup_lite.logger import EpochLogger

# Keep our own references before student code can replace anything.
_dumps, _isfinite = json.dumps, math.isfinite
_grad, _Tensor = torch.autograd.grad, torch.Tensor


class BadOutputError(Exception):
    """The student's function returned something of the wrong kind."""


def flat(tensors):
    return [None if t is None else t.detach().reshape(-1).tolist() for t in tensors]


def describe_loss(loss, name: str, ac, own: str) -> dict:
    """What a loss is: its value, whether it is a scalar, and the gradients it carries.

    ``own`` is the network whose parameters should receive the gradient
    (``pi`` or ``v``); the other must receive none.
    """
    if not isinstance(loss, _Tensor):
        raise BadOutputError(f"{name} returned {type(loss).__name__}, expected a torch tensor")
    out = {"shape": list(loss.shape), "value": None, "grad_own": None, "grad_other": False,
           "requires_grad": bool(loss.requires_grad)}
    if loss.numel() != 1:
        return out
    out["value"] = float(loss.detach().reshape(()).item())
    if not _isfinite(out["value"]):
        out["value"] = str(out["value"])
        return out
    if loss.requires_grad:
        mine = list(getattr(ac, own).parameters())
        other = list(ac.v.parameters() if own == "pi" else ac.pi.parameters())
        grads = _grad(loss.reshape(()), mine + other, allow_unused=True)
        out["grad_own"] = flat(grads[: len(mine)])
        out["grad_other"] = any(g is not None and bool(g.abs().sum() > 0)
                                for g in grads[len(mine):])
    return out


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


def run_task(lab: str, module, task: dict, cases: dict) -> dict:
    case = cases[task["case"]]
    ac = build_ac(case)
    data = {k: v.clone() for k, v in case["data"].items()}
    outputs = {}
    if task["kind"] == "loss_pi":
        args = (data, ac, task["clip_ratio"]) if lab == "ppo" else (data, ac)
        result = module.loss_pi_fn(*args)
        if not (isinstance(result, tuple) and len(result) == 2):
            raise BadOutputError("loss_pi_fn must return (loss_pi, pi_info)")
        outputs["loss"] = describe_loss(result[0], "loss_pi_fn", ac, "pi")
        keys = ("kl", "ent", "cf") if lab == "ppo" else ("kl", "ent")
        outputs["info"] = info_floats(result[1], "loss_pi_fn", keys)
    elif task["kind"] == "loss_v":
        outputs["loss"] = describe_loss(module.loss_v_fn(data, ac), "loss_v_fn", ac, "v")
    elif task["kind"] == "update":
        s = task["settings"]
        pi_opt = torch.optim.Adam(ac.pi.parameters(), lr=s["pi_lr"])
        vf_opt = torch.optim.Adam(ac.v.parameters(), lr=s["vf_lr"])
        logger = EpochLogger(quiet=True)
        if lab == "ppo":
            module.update_rule(data, pi_opt, vf_opt, logger, ac, s["clip_ratio"],
                               s["train_pi_iters"], s["train_v_iters"], s["target_kl"])
        else:
            module.update_rule(data, pi_opt, vf_opt, logger, ac, s["train_v_iters"])
        outputs["params"] = {k: v.reshape(-1).tolist() for k, v in ac.state_dict().items()}
        outputs["logged"] = {k: [float(x) for x in v] for k, v in logger.epoch_dict.items()}
    outputs["data_unchanged"] = all(torch.equal(data[k], case["data"][k]) for k in data)
    return outputs


def student_error(exc: BaseException, path: str) -> str:
    """The error in the student's words: the exception and the student's own lines."""
    if isinstance(exc, NotImplementedError):
        return f"not written yet (NotImplementedError: {exc})"
    if isinstance(exc, SystemExit):
        return f"your code called sys.exit({exc.code}); it must return instead"
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if os.path.realpath(f.filename) == os.path.realpath(path)]
    where = f" (line {frames[-1].lineno}, in {frames[-1].name})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def import_student(lab: str, path: str):
    """The student's module, imported from its path (it may raise anything)."""
    spec = importlib.util.spec_from_file_location(f"student_{lab}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv) -> int:
    lab, path, tasks_file, results_file = argv
    torch.set_num_threads(1)
    with open(tasks_file) as f:
        tasks = json.load(f)
    cases = torch.load(os.path.join(os.path.dirname(__file__), "data", "cases.pt"),
                       weights_only=True)
    out = open(results_file, "a")  # noqa: SIM115 - one line per task, flushed as we go

    def emit(line):
        out.write(_dumps(line) + "\n")
        out.flush()

    try:
        module = import_student(lab, path)
    except BaseException as exc:  # noqa: BLE001 - anything at import fails every task
        emit({"import_error": student_error(exc, path)})
        return 0
    for task in tasks:
        torch.manual_seed(0)
        try:
            emit({"id": task["id"], "outputs": run_task(lab, module, task, cases)})
        except BadOutputError as exc:
            emit({"id": task["id"], "error": str(exc)})
        except BaseException as exc:  # noqa: BLE001 - student code may raise anything
            emit({"id": task["id"], "error": student_error(exc, path)})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
