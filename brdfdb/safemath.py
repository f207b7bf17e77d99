"""Robust elementwise maths shared by every model (pbrt-v4 ``util/math.h``, colour ``spow``).

Derived cosines never go straight into ``sqrt``/``arccos``; divisions by quantities that can
vanish at grazing or degenerate directions go through :func:`safe_div`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Smallest cosine treated as "above the horizon"; below it a direction is grazing/below and
#: every model returns 0 there (DESIGN.md: one shared mask).
COS_EPSILON = 1e-12


def safe_sqrt(x: ArrayLike) -> FloatArray:
    """sqrt(max(x, 0)): rounding can push a true 0 slightly negative."""
    return np.sqrt(np.maximum(x, 0.0))


def safe_acos(x: ArrayLike) -> FloatArray:
    """arccos of x clamped to [-1, 1]."""
    return np.arccos(np.clip(x, -1.0, 1.0))


def safe_asin(x: ArrayLike) -> FloatArray:
    """arcsin of x clamped to [-1, 1]."""
    return np.arcsin(np.clip(x, -1.0, 1.0))


def safe_div(num: ArrayLike, den: ArrayLike, fill: float = 0.0) -> FloatArray:
    """num / den, with ``fill`` wherever den is 0 or the quotient is not finite."""
    num = np.asarray(num, dtype=np.float64)
    den = np.asarray(den, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.divide(num, den)
    return np.where(np.isfinite(out) & (den != 0.0), out, fill)


def spow(x: ArrayLike, p: ArrayLike) -> FloatArray:
    """max(x, 0) ** p with 0 ** 0 = 1 and no overflow warnings (huge exponents underflow to 0)."""
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    with np.errstate(divide="ignore", over="ignore", under="ignore", invalid="ignore"):
        out = np.power(x, p)
    return np.nan_to_num(out, nan=0.0, posinf=np.finfo(np.float64).max)


def clamp01(x: ArrayLike) -> FloatArray:
    """x clipped to [0, 1]."""
    return np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
