"""brdfdb.safemath: each guard against its plain numpy counterpart, special values, no warnings.

References: the definitions in the module docstrings (pbrt-v4 ``SafeSqrt``/``SafeACos``,
colour's ``sdiv``); expected values hand-derived in each test.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

from brdfdb.safemath import COS_EPSILON, clamp01, safe_acos, safe_asin, safe_div, safe_sqrt

SPECIAL = np.array([-np.inf, -1.0, -1e-300, -0.0, 0.0, 1e-300, 1.0, 2.0, np.inf, np.nan])


def test_safe_sqrt_clamps_rounding_below_zero() -> None:
    np.testing.assert_array_equal(safe_sqrt([-1e-17, -4.0, 0.0, 4.0, 2.25]), [0.0, 0.0, 0.0, 2.0, 1.5])


def test_safe_acos_and_asin_clamp_their_argument() -> None:
    x = np.array([-1.0 - 1e-15, -1.0, 0.0, 0.5, 1.0, 1.0 + 1e-15])
    np.testing.assert_array_equal(safe_acos(x), np.arccos(np.clip(x, -1, 1)))
    assert safe_acos(1.0 + 1e-15) == 0.0 and safe_acos(-2.0) == np.pi
    np.testing.assert_array_equal(safe_asin(x), np.arcsin(np.clip(x, -1, 1)))
    assert safe_asin(1.0 + 1e-15) == np.pi / 2


def test_safe_div_fills_where_the_quotient_is_not_finite() -> None:
    num = np.array([1.0, 1.0, 0.0, 1.0, np.inf, 1e300, 6.0])
    den = np.array([0.0, -0.0, 0.0, np.inf, 1.0, 1e-300, 3.0])
    np.testing.assert_array_equal(safe_div(num, den), [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0])
    np.testing.assert_array_equal(safe_div(num, den, fill=-1.0), [-1.0, -1.0, -1.0, 0.0, -1.0, -1.0, 2.0])
    assert safe_div(np.nan, 1.0) == 0.0


def test_clamp01() -> None:
    np.testing.assert_array_equal(clamp01([-np.inf, -0.5, 0.0, 0.3, 1.0, 7.0, np.inf]),
                                  [0.0, 0.0, 0.0, 0.3, 1.0, 1.0, 1.0])


@pytest.mark.parametrize("shape", [(), (3,), (6, 3), (2, 3, 3)])
def test_shapes_are_kept(shape: tuple[int, ...]) -> None:
    x = np.full(shape, 0.25)
    for out in (safe_sqrt(x), safe_acos(x), safe_asin(x), safe_div(x, x), clamp01(x)):
        assert np.shape(out) == shape


def test_special_values_never_warn_and_the_results_are_what_each_guard_promises() -> None:
    """Every pair of [-inf, -1, ±0, tiny, 1, 2, inf, nan]: no warning, no exception; safe_div is
    finite everywhere, sqrt/acos/asin are NaN only for a NaN input."""
    a, b = (np.array(v) for v in zip(*itertools.product(SPECIAL, SPECIAL), strict=True))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.all(np.isfinite(safe_div(a, b)))
        for f in (safe_sqrt, safe_acos, safe_asin):
            out = f(a)
            assert np.array_equal(np.isnan(out), np.isnan(a))
        assert np.array_equal(np.isnan(clamp01(a)), np.isnan(a))


def test_horizon_threshold_is_tiny_and_positive() -> None:
    """The shared mask's threshold: above rounding noise of a unit vector's z, below any measured angle."""
    assert 0.0 < COS_EPSILON <= 1e-9
