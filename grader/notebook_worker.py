"""Executes a student's notebook and reads its named answers, in a process of its own.

    python -m grader.notebook_worker NOTEBOOK NAMES_JSON RESULT_JSON

Runs every cell with nbclient in an ipykernel kernel of this interpreter (a cell
that raises does not stop the rest), then one more cell that writes the value of
each answer variable to RESULT_JSON: ``{"answers": {name: value or None},
"cells": [{"source": its code, "ran": bool, "error": the exception or None}, ...],
"stopped": why the notebook stopped before its end, or None}``. It judges nothing.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

import nbformat
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

CELL_TIMEOUT_S = 60

DUMP = """
import json as _json
import numpy as _np
_answers = {{}}
for _name in {names!r}:
    _value = globals().get(_name)
    try:
        _answers[_name] = None if _value is None else _np.asarray(_value, dtype=float).tolist()
    except Exception:
        _answers[_name] = {{"unreadable": type(_value).__name__}}
with open({path!r}, "w") as _f:
    _json.dump(_answers, _f)
"""


def kernel_specs(folder: Path) -> KernelSpecManager:
    """A KernelSpecManager whose "python3" is ipykernel in this interpreter (grader/kernel.py)."""
    (folder / "python3").mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "grader.kernel", "-f", "{connection_file}"],
        "display_name": "Python 3 (grader)",
        "language": "python",
        "env": {"MPLBACKEND": "Agg", "GRADER_KERNEL_PARENT": str(os.getpid())},
    }
    (folder / "python3" / "kernel.json").write_text(json.dumps(spec))
    return KernelSpecManager(kernel_dirs=[str(folder)])


def main(argv) -> int:
    notebook, names_file, result_file = argv
    names = json.loads(Path(names_file).read_text())
    answers_file = Path(result_file).with_suffix(".answers.json")
    nb = nbformat.read(notebook, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(DUMP.format(names=names, path=str(answers_file))))
    with tempfile.TemporaryDirectory(prefix="grader_kernel_") as tmp:
        km = KernelManager(kernel_name="python3", kernel_spec_manager=kernel_specs(Path(tmp)))
        client = NotebookClient(
            nb,
            km=km,
            timeout=CELL_TIMEOUT_S,
            allow_errors=True,
            resources={"metadata": {"path": str(Path(notebook).parent)}},
        )
        try:
            client.execute()
        except Exception as exc:  # noqa: BLE001 - a dead kernel or a cell timeout
            crash = f"the notebook stopped running: {type(exc).__name__}: {exc}".splitlines()[0]
        else:
            crash = None
    cells = [
        {
            "source": cell.source,
            "ran": cell.get("execution_count") is not None,
            "error": next(
                (
                    f"{out.get('ename')}: {out.get('evalue')}"
                    for out in cell.get("outputs", [])
                    if out.get("output_type") == "error"
                ),
                None,
            ),
        }
        for cell in nb.cells[:-1]
        if cell.cell_type == "code"
    ]
    answers = json.loads(answers_file.read_text()) if answers_file.is_file() else {}
    Path(result_file).write_text(json.dumps({"answers": answers, "cells": cells, "stopped": crash}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
