"""The grader's self-test, per lab: ``grader/selftest/<lab>.py`` for every registered lab.

A lab's self-test module declares, as edits of ``solutions/<lab>.py``
(``[(old, new), ...]``, applied by ``grader/implementations.py``):

- ``MUTANTS``: known-wrong code, each with ``MUST_CATCH``, the checks it must fail;
- ``ALTERNATIVES``: known-right code written differently, each scoring every point;
- ``READINGS``: other readings of the logged values that the lab's docstring
  accepts; each is a correct alternative, and make_expected records its logged
  values as accepted too.

These hold pieces of the reference solution, so neither the autograder nor the
student handout carries this package (``python -m grader.package``).
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType

from spinup_lite.algos import LABS, get_lab


def selftest(lab: str) -> ModuleType:
    """The self-test module of ``lab``."""
    return import_module(f"{__name__}.{get_lab(lab).name}")


# name -> (lab, what it is, [(old, new), ...]), over every lab
MUTANTS = {name: (lab, *m) for lab in LABS for name, m in selftest(lab).MUTANTS.items()}
MUST_CATCH = {name: checks for lab in LABS for name, checks in selftest(lab).MUST_CATCH.items()}
# name -> (lab, what it is, [(old, new), ...], the logged keys whose values it adds)
READINGS = {name: (lab, *r) for lab in LABS for name, r in selftest(lab).READINGS.items()}


def _with_per_dimension_entropy(readings: dict) -> dict:
    """For a lab that accepts the per-dimension entropy (``<lab>_entropy_per_dimension``),
    that entropy at every other time its docstring accepts Entropy at: the readings
    combine, so a student may take both."""
    combined = {}
    for name, (lab, what, edits, keys) in readings.items():
        per_dim = readings.get(f"{lab}_entropy_per_dimension")
        if per_dim is None or name == f"{lab}_entropy_per_dimension" or "Entropy" not in keys:
            continue
        combined[f"{name}_per_dimension"] = (
            lab,
            f"{what} With the entropy as pi.entropy().mean().",
            [*per_dim[2], *edits],
            ("Entropy",),
        )
    return combined


READINGS |= _with_per_dimension_entropy(READINGS)
ALTERNATIVES = {
    **{name: (lab, *a) for lab in LABS for name, a in selftest(lab).ALTERNATIVES.items()},
    **{name: (lab, what, edits) for name, (lab, what, edits, _) in READINGS.items()},
}
