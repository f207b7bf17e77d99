"""brdfdb.fit.layout: where each parameter sits in the fitter's vectors, and its search coordinate.

References: the models' own parameter tables (names, per-channel flags, bounds, log scale), and
log10 itself for the search coordinate.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.fit.layout import LOG_FLOOR_DECADES, Layout
from brdfdb.models import get_model

RGB = ("R", "G", "B")


def test_per_channel_parameters_get_one_entry_per_channel() -> None:
    model = get_model("cook_torrance1982:beckmann_schlick")
    lay = Layout(model, RGB)
    expected = [f"{p.name}[{c}]" for p in model.params if p.per_channel for c in RGB]
    expected += [p.name for p in model.params if not p.per_channel]
    assert sorted(lay.labels) == sorted(expected)
    assert lay.size == len(expected)
    # the projection solves the per-channel linear ones; the search moves everything else
    assert set(lay.linear) == {p.name for p in model.params if p.linear and p.per_channel}
    assert {lay.entries[i].param.name for i in lay.searched}.isdisjoint(lay.linear)


def test_to_params_puts_each_value_back_under_its_name() -> None:
    model = get_model("blinn")
    lay = Layout(model, RGB)
    x = np.arange(lay.size, dtype=np.float64) + 1.0
    params = lay.to_params(x)
    for name, value in params.items():
        idx = lay.linear_index(name)
        if model.param(name).per_channel:
            np.testing.assert_array_equal(value, x[idx])
        else:
            assert value == x[idx[0]]


@pytest.mark.parametrize("key", ["blinn", "phong", "cook_torrance1982:beckmann", "ggx"])
def test_search_coordinates_round_trip_and_use_log10(key: str) -> None:
    lay = Layout(get_model(key), RGB)
    x = lay.defaults()
    u = lay.to_search(x)
    np.testing.assert_allclose(lay.from_search(u), x, rtol=1e-12)
    for i, e in enumerate(lay.entries):
        if e.log:
            assert u[i] == pytest.approx(np.log10(x[i]))
        else:
            assert u[i] == x[i]


def test_a_zero_lower_bound_in_log_space_is_floored() -> None:
    lay = Layout(get_model("blinn"), RGB)
    floored = [e for e in lay.entries if e.log and e.param.lower <= 0]
    assert [e.label for e in floored] == ["n"]  # Blinn-Phong's exponent: log scale, lower bound 0
    for e in floored:
        lo, hi = e.bounds
        assert lo == pytest.approx(hi * 10.0 ** -LOG_FLOOR_DECADES)
        assert e.search_bounds == pytest.approx((np.log10(lo), np.log10(hi)))
    lo, hi = lay.search_bounds()
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)


def test_defaults_lie_inside_the_bounds() -> None:
    for key in ("lambert", "blinn", "phong", "cook_torrance1982:beckmann", "ggx"):
        lay = Layout(get_model(key), RGB)
        d = lay.defaults()
        for v, e in zip(d, lay.entries, strict=True):
            lo, hi = e.bounds
            assert lo <= v <= hi, (key, e.label)


def test_channel_pairs_of_a_conductor() -> None:
    lay = Layout(get_model("ggx"), RGB)  # walter2007:ggx_conductor: eta and kappa per channel
    pairs = lay.channel_pairs("eta", "kappa")
    assert len(pairs) == 3
    assert [lay.entries[a].label for a, _ in pairs] == ["eta[R]", "eta[G]", "eta[B]"]
    assert [lay.entries[b].label for _, b in pairs] == ["kappa[R]", "kappa[G]", "kappa[B]"]
    assert Layout(get_model("blinn"), RGB).channel_pairs("eta", "kappa") == []
