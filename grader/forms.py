"""The form of the reference's outputs, and the check that a worker's outputs have it.

What a student's process hands back is hostile: student code runs in the worker,
so it can write any record to the worker's results file, or return anything from
its functions. Before any judge reads a task's outputs, :func:`conform` rebuilds
them to the *form* of the reference's outputs on that task (``grader/data/forms.json``,
from ``python -m grader.make_expected``; it holds no value, only structure):

- a dict keeps the reference's keys only; a key it lacks stays missing;
- a list of numbers has exactly the reference's length (never an empty list where
  the reference has numbers), each entry a number; a tensor's ``shape`` is exactly
  the reference's;
- a number is a number (or None, or the worker's marks for NaN and inf), a flag a bool.

A part that is not of that form is replaced by :class:`Bad`, which raises
:class:`MalformedError` (with a message naming what came back and what was
expected) as soon as a judge reads it, so that only the checks that read that
part fail, and each with that message. The invariant a reviewer can check:
*a forged record is worth no more than a function that returns those same values*.
"""

from __future__ import annotations

import math

NOT_FINITE = "not finite (NaN or inf)"  # grader/worker.py's mark for a tensor with NaN or inf
NON_FINITE_NUMBERS = ("nan", "inf", "-inf")  # a loss value that is not finite, as str(float)
MAX_TEXT = 2000  # characters of any message that comes from the student's process
MAX_SHAPE = 8  # dimensions of a shape worth describing


class MalformedError(Exception):
    """A judge read a part of the outputs that is not of the reference's form."""


class Bad:
    """A part of the outputs that is not of the reference's form: reading it in any way (an
    index, a length, a truth value, a number, an iteration) raises :class:`MalformedError`."""

    __slots__ = ("message",)

    def __init__(self, message: str):
        self.message = message

    def _raise(self, *args, **kwargs):
        raise MalformedError(self.message)

    __getitem__ = __iter__ = __len__ = __bool__ = __float__ = __int__ = _raise
    __contains__ = __eq__ = __ne__ = __lt__ = __le__ = __gt__ = __ge__ = _raise
    __array__ = __index__ = get = keys = items = values = _raise
    __hash__ = None

    def __repr__(self) -> str:
        return f"Bad({self.message!r})"


def clean_text(text, limit: int = MAX_TEXT) -> str:
    """``text`` as valid UTF-8 (a lone surrogate becomes "?"), at most ``limit`` characters."""
    if not isinstance(text, str):
        text = f"<{type(text).__name__}>"
    text = text[: limit + 1].encode("utf-8", "replace").decode("utf-8")
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def form_of(outputs, key=None):
    """The form of the reference's ``outputs`` (what the worker wrote for one task): the same
    nesting, with every list of numbers replaced by its length and every scalar by its kind.
    The ``*_also`` readings are the reference's alone, not part of an output."""
    if key == "shape":
        return {"shape": list(outputs)}
    if isinstance(outputs, dict):
        return {
            "dict": {k: form_of(v, k) for k, v in outputs.items() if not str(k).endswith("_also")}
        }
    if isinstance(outputs, list):
        if outputs and all(map(_is_number, outputs)):
            return {"numbers": len(outputs)}
        if not outputs:
            raise ValueError("the reference returned an empty list: nothing could be compared")
        return {"list": [form_of(v) for v in outputs]}
    if isinstance(outputs, bool):
        return "bool"
    if _is_number(outputs):
        return "number"
    raise ValueError(f"the reference returned {type(outputs).__name__}, which no judge reads")


def describe(x) -> str:
    """What came back, in a few words."""
    if x is None:
        return "nothing (None)"
    if isinstance(x, bool):
        return f"the flag {x}"
    if _is_number(x):
        return "a number"
    if isinstance(x, str):
        return f"the text {clean_text(x, 60)!r}"
    if isinstance(x, list):
        return f"a list of {len(x)} item(s)"
    if isinstance(x, dict):
        return f"a dict of {len(x)} key(s)"
    return f"a {type(x).__name__}"


def conform(got, form, where: str):
    """``got`` rebuilt to ``form`` (see the module's docstring); ``where`` names the part, for
    the messages."""
    if isinstance(form, str):
        return _scalar(got, form, where)
    ((kind, spec),) = form.items()
    if kind == "dict":
        if not isinstance(got, dict):
            return Bad(f"{where} is {describe(got)}; expected a dict with {_keys(spec)}")
        return {k: conform(got[k], f, f"{where}[{k!r}]") for k, f in spec.items() if k in got}
    if kind == "shape":
        if isinstance(got, list) and got == spec:
            return list(spec)
        shown = (
            got
            if isinstance(got, list) and len(got) <= MAX_SHAPE and all(map(_is_number, got))
            else describe(got)
        )
        scalar = " (a scalar, 0-d: take the mean over the batch?)" if spec == [] else ""
        return Bad(f"{where} is {shown}: a tensor of the wrong shape; expected {spec}{scalar}")
    if kind == "numbers":
        if got is None or got == NOT_FINITE:
            return got
        if isinstance(got, list) and len(got) == spec and all(map(_is_number, got)):
            return [_float(x) for x in got]
        what = (
            f"a list of {len(got)} number(s)"
            if isinstance(got, list) and all(map(_is_number, got))
            else describe(got)
        )
        return Bad(f"{where} is {what}; expected {spec} number(s)")
    if kind == "list":
        if got is None:
            return None
        if isinstance(got, list) and len(got) == len(spec):
            return [conform(g, f, f"{where}[{i}]") for i, (g, f) in enumerate(zip(got, spec))]
        return Bad(f"{where} is {describe(got)}; expected a list of {len(spec)} item(s)")
    raise ValueError(f"unknown form {form!r}")


def _scalar(got, kind: str, where: str):
    if kind == "bool":
        return got if isinstance(got, bool) else Bad(f"{where} is {describe(got)}; expected a flag")
    if got is None or got in NON_FINITE_NUMBERS:
        return got
    if _is_number(got):
        return _float(got)
    return Bad(f"{where} is {describe(got)}; expected a number")


def _float(x) -> float:
    """A number as a float; an integer too large for one (JSON allows 10**400) is inf."""
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def _keys(spec: dict) -> str:
    return ", ".join(repr(k) for k in spec) or "no keys"


def conform_results(results: dict, forms: dict) -> dict:
    """A worker's ``{task id: record}``, every record rebuilt: its outputs to the task's form,
    its error as bounded text; a record with neither, or with outputs of another kind, fails
    its task. Tasks without a form (none asked) are dropped."""
    out = {}
    for tid, form in forms.items():
        record = results.get(tid)
        if record is None:
            continue
        if not isinstance(record, dict):
            out[tid] = {"error": "the grader's worker returned no record for this task"}
        elif "error" in record:
            out[tid] = {"error": clean_text(record["error"])}
        elif "outputs" in record:
            try:
                outputs = conform(record["outputs"], form, f"task {tid}: the outputs")
            except Exception as exc:  # noqa: BLE001 - whatever it is, it is not the form
                outputs = Bad(f"task {tid}: the outputs could not be read ({type(exc).__name__})")
            if isinstance(outputs, Bad):
                out[tid] = {"error": outputs.message}
            else:
                out[tid] = {"outputs": outputs}
        else:
            out[tid] = {"error": "the grader's worker returned no outputs for this task"}
    return out
