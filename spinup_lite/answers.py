"""What a student notebook's check cells say about an answer: its form, never its value.

A lecture notebook's answers are a few numbers each, and any check that says "right" or
"wrong" offline can be run backwards: a hash of an answer rounded to 3 decimals falls to a
brute force in seconds for a scalar and in minutes for a 2-vector. So the student version
of a graded notebook holds no answer in any form. Its check cells say whether an answer is
there and has the answer's shape, with finite numbers; whether it is *right* is graded by
the autograder, which alone holds the values (grader/data/<notebook>.json). The solution
version checks the values themselves (``close`` in the notebook's source).

    check_form("fisher", fisher, (2, 2))   prints "form ok: ..." or raises AssertionError
"""

from __future__ import annotations

import numpy as np


def check_form(name: str, value, shape: tuple) -> None:
    """Say whether ``value`` is an answer of ``shape`` (``()`` for a number), all finite."""
    what = "a number" if shape == () else f"an array of shape {shape}"
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(f"{name} must be {what}, not {type(value).__name__}") from None
    if array.shape != tuple(shape):
        raise AssertionError(f"{name} must be {what}; it has shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise AssertionError(f"{name} holds NaN or infinity")
    print(f"form ok: {name} is {what}; the autograder grades its value")
