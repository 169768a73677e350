"""How far the numbers checks are from depending on the CPU: spreads and margins, measured.

    python -m grader.portability            # writes results/portability.json and prints it

A grade must not depend on the machine. Two things could make it:

- **Rounding.** Kernels differ between CPUs (MKL and ATen dispatch on AVX2, AVX-512 or
  neither; another summation order gives other last bits). The *spread* is the
  largest relative difference between the reference's outputs on the graded tasks
  when the same code runs under each kernel setting this machine can force
  (``KERNELS``). It must stay ``MARGIN`` times below the judges' tolerance (rtol 1e-4).
- **Discrete outcomes.** A line search's accepted j, an early stop's iteration, β's
  branch and every ratio's side of the clip are thresholds: rounding that moves a
  value across one changes an output by far more than any tolerance. Each one's
  *margin* is its value's relative distance from its threshold, measured on the
  reference in the grader's own precision (``grader.cases.DTYPE``); it must be
  ``MARGIN`` times the spread.

``tests/test_portability.py`` checks both on every machine it runs on.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys

import torch

from spinup_lite.machine import cpu_flags, machine

from .cases import DTYPE, in_dtype
from .checks import what_checks_read
from .labs import CHECKS, TASKS
from .sandbox import ROOT, how_to_call, run_many

TOLERANCE = 1e-4  # the judges' rtol for values and parameters (grader/checks.py)
MARGIN = 100  # how far below a tolerance the spread must be, and a margin above the spread
OUT = ROOT / "results" / "portability.json"

# Environment settings that change which kernels torch and MKL run on this CPU. Each is
# applied to the worker processes only; "avx512" is tried only where the CPU has it.
KERNELS = {
    "native": {},
    "default": {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"},
    "avx2": {"ATEN_CPU_CAPABILITY": "avx2", "MKL_ENABLE_INSTRUCTIONS": "AVX2"},
    "avx512": {"ATEN_CPU_CAPABILITY": "avx512"},
    "2 threads": {"SPINUP_GRADER_THREADS": "2"},
}


def kernels() -> dict[str, dict]:
    """The settings of ``KERNELS`` that this CPU can run."""
    flags = cpu_flags()
    return {
        name: env
        for name, env in KERNELS.items()
        if (name != "avx512" or "avx512f" in flags) and (name != "avx2" or "avx2" in flags)
    }


@contextlib.contextmanager
def environment(env: dict):
    """``env`` in os.environ for the workers started inside (they inherit it)."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def reference_results(env: dict, labs=None) -> dict:
    """``{lab: {task id: result}}`` of solutions/ on every task (``run_many``'s results:
    ``{"outputs": ...}`` or ``{"error": ...}``), its workers under ``env``."""
    labs = list(labs or TASKS)
    jobs = [(lab, str(ROOT / "solutions" / f"{lab}.py"), list(TASKS[lab].values())) for lab in labs]
    with environment(env):
        return dict(zip(labs, run_many(jobs)))


def outputs_of(results: dict) -> dict:
    """``{lab: {task id: outputs}}`` (the error itself, for a task that failed)."""
    return {
        lab: {tid: r.get("outputs", r) for tid, r in res.items()} for lab, res in results.items()
    }


def _leaves(x, path=()):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(x, list) and x and isinstance(x[0], list | dict):
        for i, v in enumerate(x):
            yield from _leaves(v, (*path, i))
    else:
        yield path, x


def spread(a: dict, b: dict) -> dict[str, float]:
    """Per lab, the largest relative difference between two runs' outputs, over every number
    a check reads (``inf`` where anything else differs: a flag, a shape, an error).
    Relative to max(|x|, 1e-3), as the judges' atol makes anything smaller count as equal."""
    out = {}
    for lab in a:
        worst = 0.0
        read = what_checks_read([c for c in CHECKS if c.lab == lab], a[lab], must_pass=False)
        for tid in a[lab]:
            la, lb = dict(_leaves(a[lab][tid])), dict(_leaves(b[lab][tid]))
            if la.keys() != lb.keys():
                worst = math.inf
                continue
            for path in _leaves(read.get(tid, {})):
                x, y = la[path[0]], lb[path[0]]
                if isinstance(x, bool) or not isinstance(x, int | float | list):
                    worst = worst if x == y else math.inf
                    continue
                xs, ys = (x, y) if isinstance(x, list) else ([x], [y])
                if len(xs) != len(ys):
                    worst = math.inf
                    continue
                for u, v in zip(xs, ys):
                    if isinstance(u, int) and isinstance(v, int):
                        worst = worst if u == v else math.inf
                    else:
                        worst = max(worst, abs(u - v) / max(abs(u), abs(v), 1e-3))
        out[lab] = worst
    return out


# -- margins: how far each discrete outcome is from flipping ---------------------------------


def _ratio_margin(data, ac, clip_ratio) -> float:
    """The smallest relative distance of a ratio π_θ/π_k from either edge of the clip."""
    with torch.no_grad():
        _, logp = ac.pi(data["obs"], data["act"])
        ratio = torch.exp(logp - data["logp"])
    edges = torch.stack([(ratio - (1 + clip_ratio)).abs(), (ratio - (1 - clip_ratio)).abs()])
    return float(edges.min() / clip_ratio)


def _probe(lab: str, module, task: dict, margins: list) -> None:
    """Wrap the reference's functions so that running ``task`` appends every thresholded
    quantity's relative margin to ``margins`` as ``(what, margin)``."""
    settings = task.get("settings", {})
    loss_pi, loss_v = module.loss_pi_fn, getattr(module, "loss_v_fn", None)
    kl_fn = getattr(module, "kl_fn", None)

    if lab in ("ppo", "ppo_mb"):
        clip = settings.get("clip_ratio", task.get("clip_ratio"))
        target = settings.get("target_kl")

        def probed_pi(data, ac, *args):
            margins.append(("ratio vs 1 ± ε", _ratio_margin(data, ac, clip)))
            out = loss_pi(data, ac, *args)
            if lab == "ppo" and target is not None and torch.is_grad_enabled():
                kl = out[1]["kl"]
                margins.append(("KL vs 1.5 target_kl", abs(kl - 1.5 * target) / (1.5 * target)))
            return out

        module.loss_pi_fn = probed_pi
    if lab == "ppo_mb":

        def probed_v(data, ac, clip_ratio, clip_vloss):
            if clip_vloss:
                with torch.no_grad():
                    moved = (ac.v(data["obs"]) - data["val"]).abs()
                margins.append(
                    ("|V − V_old| vs ε", float((moved - clip_ratio).abs().min() / clip_ratio))
                )
            return loss_v(data, ac, clip_ratio, clip_vloss)

        module.loss_v_fn = probed_v
    if lab == "acktr":
        scale = module.trust_region_scale

        def probed_scale(grads, nat_grads, lr, kl_clip):
            # ν = min(1, ·): the unclipped value's side of 1 decides which branch is taken.
            vg = sum(float((g * n).sum()) for g, n in zip(grads, nat_grads))
            margins.append(("ν unclipped vs 1", abs(math.sqrt(kl_clip / (lr**2 * vg)) - 1)))
            return scale(grads, nat_grads, lr, kl_clip)

        module.trust_region_scale = probed_scale
    if lab == "trpo" and task["kind"] == "update":
        delta, tries = settings["delta"], []

        def probed_kl(data, ac, old):
            kl = kl_fn(data, ac, old)
            if not torch.is_grad_enabled():  # the line search's measurement
                tries.append(["kl", float(kl)])
            return kl

        def probed_loss(data, ac):
            out = loss_pi(data, ac)
            if not torch.is_grad_enabled():
                tries[-1].append(float(out[0]))
            return out

        module.kl_fn, module.loss_pi_fn = probed_kl, probed_loss
        task["_tries"], task["_delta"] = tries, delta


def _trpo_margins(task: dict, loss_old: float) -> list:
    """Each line-search try decides pass or fail: its margin is that of the condition that
    decided it (the larger failing one, or the smaller of the two when both pass)."""
    out = []
    delta = task["_delta"]
    for _, kl, loss in task["_tries"]:
        conditions = [
            (kl <= delta, abs(kl - delta) / delta),
            (loss <= loss_old, abs(loss - loss_old) / max(abs(loss_old), 1e-12)),
        ]
        failing = [m for ok, m in conditions if not ok]
        out.append(
            (
                "line search: KL vs δ, L vs L_old",
                max(failing) if failing else min(m for _, m in conditions),
            )
        )
    return out


def _ppo_kl_margin(task: dict, outputs: dict) -> list:
    target = task["settings"]["target_kl"]
    return [
        (
            "d vs target_kl / 1.5 and × 1.5",
            min(abs(d - t) / t for t in (target / 1.5, target * 1.5)),
        )
        for d in outputs["logged"]["KL"]
    ]


def margins(labs=None) -> dict[str, dict]:
    """Per lab and task, the smallest margin of every discrete outcome of the reference,
    as ``{lab: {task id: [what, margin]}}`` (tasks with none are left out)."""
    from .worker import import_student, run_task

    cases = in_dtype(torch.load(ROOT / "grader" / "data" / "cases.pt", weights_only=True), DTYPE)
    out: dict = {}
    previous = torch.get_default_dtype()
    torch.set_default_dtype(DTYPE)
    try:
        for lab in labs or TASKS:
            call = how_to_call(lab)
            for tid, task in TASKS[lab].items():
                module = import_student(lab, str(ROOT / "solutions" / f"{lab}.py"))
                task = dict(task)
                found: list = []
                _probe(lab, module, task, found)
                torch.manual_seed(0)
                outputs = run_task(lab, module, task, cases, call)
                if lab == "trpo" and "_tries" in task:
                    found += _trpo_margins(task, outputs["logged"]["LossPi"][0])
                if lab == "ppo_kl" and task["kind"] == "update":
                    found += _ppo_kl_margin(task, outputs)
                if found:
                    what, m = min(found, key=lambda f: f[1])
                    out.setdefault(lab, {})[tid] = [what, m]
    finally:
        torch.set_default_dtype(previous)
    return out


def measure() -> dict:
    """Every kernel setting's spread against the native one, and every margin; and, under
    ``"results"`` (not written to results/), the reference's results under each setting."""
    results = {name: reference_results(env) for name, env in kernels().items()}
    native = outputs_of(results["native"])
    spreads = {
        name: spread(native, outputs_of(ran)) for name, ran in results.items() if name != "native"
    }
    return {
        "machine": machine(),
        "dtype": str(DTYPE).removeprefix("torch."),
        "kernels": {name: KERNELS[name] for name in spreads},
        "spread": spreads,
        "margins": margins(),
        "results": results,
    }


def report(measured: dict) -> str:
    worst = max(v for s in measured["spread"].values() for v in s.values())
    lines = [
        f"{measured['machine']['cpu']} ({', '.join(measured['machine']['vector'])}), "
        f"torch {measured['machine']['torch']}, checks in {measured['dtype']}",
        f"largest spread over {', '.join(measured['spread'])}: {worst:.2g} "
        f"(tolerance {TOLERANCE:g})",
        "smallest margin of a discrete outcome, per lab:",
    ]
    for lab, tasks in measured["margins"].items():
        tid, (what, m) = min(tasks.items(), key=lambda kv: kv[1][1])
        lines.append(f"  {lab:10s} {m:.3g}  ({what}, task {tid})")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse

    argparse.ArgumentParser(
        prog="python -m grader.portability", description=__doc__.splitlines()[0]
    ).parse_args(argv)
    measured = measure()
    del measured["results"]
    OUT.write_text(json.dumps(measured, indent=1, sort_keys=True) + "\n")
    print(report(measured))
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
