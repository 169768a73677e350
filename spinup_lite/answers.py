"""Hashed answers, for notebook checks that give instant feedback without giving the answer.

The student version of a graded notebook checks an answer against a digest of
its rounded value (the idea of okpy's locked tests and CS188's hashed answers),
so the notebook holds no answer in plain text; the grader holds the values.

    digest("delta", -0.8)                  the digest tools/make_notebooks.py writes
    matches("delta", delta, "3a6f...")     True when delta rounds to the same value
"""

from __future__ import annotations

import hashlib
import itertools

import numpy as np

DECIMALS = 3
STEP = 10.0**-DECIMALS


def _text(name: str, value: np.ndarray) -> str:
    rounded = np.round(value.reshape(-1), DECIMALS) + 0.0  # + 0.0: no "-0.000"
    return f"{name}:{list(value.shape)}:" + ",".join(f"{x:.{DECIMALS}f}" for x in rounded)


def digest(name: str, value) -> str:
    """The digest of ``value`` (a number or a vector), rounded to ``DECIMALS``, salted by name."""
    text = _text(name, np.asarray(value, dtype=float))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def matches(name: str, value, expected_digest: str) -> bool:
    """``value`` has the shape of the answer and is within about ``STEP`` of it.

    Rounding puts two values 1e-4 apart on either side of a rounding boundary
    into different bins, so each component is also tried one step either way.
    """
    try:
        value = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    flat = value.reshape(-1)
    for shift in itertools.product((0.0, -STEP, STEP), repeat=flat.size):
        if digest(name, (flat + np.array(shift)).reshape(value.shape)) == expected_digest:
            return True
    return False
