"""Loading a lab implementation (labs/, solutions/ or any folder) and explaining its errors."""

from __future__ import annotations

import ast
import importlib.util
import os
import traceback
from pathlib import Path
from types import ModuleType

from .algos import UnknownLabError, get_lab

ROOT = Path(__file__).resolve().parents[1]


class ImplError(Exception):
    """The implementation can't be loaded or used; the message says why and what to do."""


def impl_path(algo: str, impl: str = "labs") -> Path:
    """The file holding ``algo``: ``labs`` and ``solutions`` are the repo's folders;
    anything else is a folder (containing ``<algo>.py``) or a ``.py`` file."""
    if impl in ("labs", "solutions"):
        return ROOT / impl / f"{algo}.py"
    path = Path(impl)
    return path if path.suffix == ".py" else path / f"{algo}.py"


def load_impl(algo: str, impl: str = "labs") -> ModuleType:
    """Import the module that implements ``algo``'s lab and check it has every function."""
    try:
        lab = get_lab(algo)
    except UnknownLabError as exc:
        raise ImplError(str(exc)) from None
    path = impl_path(algo, impl)
    if not path.is_file():
        raise ImplError(f"no implementation of {algo} at {path}")
    spec = importlib.util.spec_from_file_location(
        f"spinup_lite_impl.{path.parent.name}.{algo}", path
    )
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        raise ImplError(
            f"{display_path(path)} failed to import:\n"
            + "".join(traceback.format_exception(exc, limit=-3))
        ) from exc
    missing = [f for f in lab.functions if not callable(getattr(module, f, None))]
    if missing:
        raise ImplError(f"{display_path(path)} does not define {', '.join(missing)}")
    return module


def display_path(path) -> str:
    """``path`` relative to the current folder when it is inside it."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def unfinished(lab, module: ModuleType) -> list[str]:
    """The functions of ``lab`` (a :class:`~spinup_lite.algos.lab.Lab`, or its name) whose
    body in ``module`` still raises ``NotImplementedError`` (the TODO that
    tools/make_labs.py leaves), read from its source without running it."""
    try:
        tree = ast.parse(Path(module.__file__).read_text())
    except (OSError, SyntaxError, TypeError):
        return []
    functions = (get_lab(lab) if isinstance(lab, str) else lab).functions
    todo = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name in functions:
            for stmt in node.body:
                exc = getattr(stmt, "exc", None)
                call = exc.func if isinstance(exc, ast.Call) else exc
                if isinstance(stmt, ast.Raise) and getattr(call, "id", "") == "NotImplementedError":
                    todo.add(node.name)
    return [f for f in functions if f in todo]


def unfinished_message(module: ModuleType, functions: list[str], algo: str | None = None) -> str:
    """Two lines naming every function still to write, and what to do; with ``algo``, the
    hint to watch the reference, where solutions/ has it."""
    where = display_path(module.__file__)
    names = (
        functions[0]
        if len(functions) == 1
        else (", ".join(functions[:-1]) + " and " + functions[-1])
    )
    verb, each = ("is", "it") if len(functions) == 1 else ("are", "each")
    reference = (
        " To watch the reference instead, add --impl solutions."
        if algo is not None and (ROOT / "solutions" / f"{algo}.py").is_file()
        else ""
    )
    return (
        f"{where} is not finished: {names} {verb} still TODO ({each} raises NotImplementedError).\n"
        f"Replace each TODO with your code (its docstring says what to compute), then run "
        f"again.{reference}"
    )


def explain_error(exc: BaseException, module: ModuleType) -> str | None:
    """A short message for an error raised inside the student's file, or None if it wasn't.

    An unfinished TODO gets two lines saying which function to write; any other
    error gets the traceback cut to the student's own frames.
    """
    path = os.path.realpath(module.__file__)
    frames = [
        f for f in traceback.extract_tb(exc.__traceback__) if os.path.realpath(f.filename) == path
    ]
    if not frames:
        return None
    where = display_path(path)
    name = frames[-1].name
    if isinstance(exc, NotImplementedError):
        return unfinished_message(module, [name])
    lines = "".join(traceback.format_list(frames)).rstrip()
    return f"Your code in {where} raised {type(exc).__name__} in {name}: {exc}\n{lines}"
