"""One budget for every property test of the reliability classes.

``make test`` runs each hypothesis test with the number of examples written at its use
(``examples(120)``); ``make fuzz`` sets ``BRDFDB_FUZZ_SCALE`` (e.g. 20) and every such test runs
that many times as many examples, so the long run tries each class, not only the readers.
"""
from __future__ import annotations

import os

#: The environment variable that scales every property test (1 in ``make test``).
SCALE_VARIABLE = "BRDFDB_FUZZ_SCALE"


def scale() -> float:
    """The factor from the environment; a missing, empty or unusable value is 1."""
    raw = os.environ.get(SCALE_VARIABLE, "").strip()
    try:
        value = float(raw) if raw else 1.0
    except ValueError:
        raise ValueError(f"{SCALE_VARIABLE}={raw!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise ValueError(f"{SCALE_VARIABLE}={raw!r} must be a finite number above 0")
    return value


def examples(n: int) -> int:
    """``n`` examples times the scale, at least 1."""
    return max(1, round(n * scale()))
