"""Known-wrong and known-right implementations, written out as submissions.

Each lab's self-test module (``grader/selftest/<lab>.py``) declares its ``MUTANTS``
(each must fail at least its ``MUST_CATCH`` checks) and ``ALTERNATIVES`` (each
must score every point) as edits of ``solutions/<lab>.py``: kept as edits, not
copies, so that they follow every change to the reference. ``materialise``
writes one out as a submission folder; the self-test (tests/test_grader.py)
and the calibration (``python -m grader.calibrate``) both use it.
"""

from __future__ import annotations

from pathlib import Path

from .selftest import ALTERNATIVES, MUTANTS
from .solution_markers import without_markers

ROOT = Path(__file__).resolve().parents[1]


def materialise(name: str, folder: Path) -> Path:
    """Write mutant or alternative ``name`` as ``folder/<lab>.py``; returns the folder."""
    lab, what, edits = {**MUTANTS, **ALTERNATIVES}[name]
    source = without_markers((ROOT / "solutions" / f"{lab}.py").read_text())
    for old, new in edits:
        if source.count(old) != 1:
            raise ValueError(
                f"{name}: the text to edit is no longer in solutions/{lab}.py: {old!r}"
            )
        source = source.replace(old, new)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{lab}.py").write_text(f'"""{what}"""\n' + source)
    return folder
