"""Loading a lab implementation (labs/, solutions/ or any folder) and explaining its errors."""

from __future__ import annotations

import importlib.util
import os
import traceback
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]

REQUIRED = {
    "ppo": ("loss_pi_fn", "loss_v_fn", "update_rule"),
    "vpg": ("loss_pi_fn", "loss_v_fn", "update_rule"),
}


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
    if algo not in REQUIRED:
        raise ImplError(f"unknown algorithm {algo!r}; choose one of {', '.join(REQUIRED)}")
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
    missing = [f for f in REQUIRED[algo] if not callable(getattr(module, f, None))]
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
        return (
            f"{name} in {where} is not written yet: it still raises NotImplementedError.\n"
            f"Replace the TODO in {name} with your code (its docstring says what to "
            f"compute), then run again. To watch the reference instead, add --impl solutions."
        )
    lines = "".join(traceback.format_list(frames)).rstrip()
    return f"Your code in {where} raised {type(exc).__name__} in {name}: {exc}\n{lines}"
