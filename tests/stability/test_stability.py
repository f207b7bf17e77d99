"""Every registered model on the extreme-case sweep of brdfdb.stability (DESIGN.md, Models).

The sweep runs once per model (cached); each test asserts one aspect so a failure names it.
The last group checks that the framework itself catches each kind of bad model.
"""

from __future__ import annotations

from functools import cache, cached_property

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import mirror
from brdfdb.models import all_models, get_model
from brdfdb.models.base import Model
from brdfdb.models.cosine_lobe import LobeGeometry
from brdfdb.models.lambert1760 import Lambert
from brdfdb.models.phong1975 import PhongClassic
from brdfdb.stability import (
    REL_TOL,
    StabilityReport,
    check_model,
    direction_cases,
    param_values,
    product_param_sets,
    validate_params,
)

KEYS = [m.key for m in all_models()]


@cache
def report_for(key: str) -> StabilityReport:
    return check_model(get_model(key))


def _why(report: StabilityReport) -> str:
    return "\n".join(report.examples)


@pytest.mark.parametrize("key", KEYS)
def test_finite_nonnegative_and_no_exceptions(key: str) -> None:
    r = report_for(key)
    assert r.evaluations > 0
    assert (r.nonfinite, r.negative, r.raised) == (0, 0, 0), _why(r)


@pytest.mark.parametrize("key", KEYS)
def test_zero_below_horizon(key: str) -> None:
    r = report_for(key)
    assert r.nonzero_below_horizon == 0, _why(r)


@pytest.mark.parametrize("key", KEYS)
def test_accuracy_against_mpmath(key: str) -> None:
    r = report_for(key)
    if not r.has_reference:
        pytest.skip(f"{key} provides no reference_mp (see brdfdb.stability)")
    assert r.compared > 0
    assert r.inaccurate == 0 and r.worst_rel_err <= REL_TOL, _why(r)


@pytest.mark.parametrize("key", KEYS)
def test_zero_where_float64_underflows(key: str) -> None:
    """Where the exact value is below 1e-300 (pow/exp underflow, e.g. a sharp lobe far off its
    peak) float64 cannot carry it: the model must then return about 0, not NaN or a large value."""
    r = report_for(key)
    if not r.has_reference:
        pytest.skip(f"{key} provides no reference_mp")
    assert r.underflow_garbage == 0, _why(r)


@pytest.mark.parametrize("key", KEYS)
def test_parameter_gradients_finite(key: str) -> None:
    r = report_for(key)
    if not any(not p.linear for p in get_model(key).params):
        pytest.skip(f"{key} has no non-linear parameter")
    assert r.gradients > 0
    assert r.gradient_nonfinite == 0, _why(r)


def test_sharp_lobes_do_reach_underflow() -> None:
    """The underflow test above is not vacuous: n = 1e6 drives Phong's lobe below 1e-300."""
    assert report_for("phong1975:classic").underflowed > 0


# --- the inputs themselves --------------------------------------------------------------------


def test_directions_cover_the_degenerate_cases() -> None:
    d = direction_cases()
    assert np.any(np.all(d.wi + d.wo == 0.0, axis=1))  # zero half vector
    assert np.any(np.all(d.wi == d.wo, axis=1))
    assert np.any(d.wi[:, 2] == np.cos(np.pi / 2))  # exactly 90 degrees
    assert np.any(d.below) and np.any(~d.below)
    assert np.any(d.wi[:, 2] == 1.0)
    assert any("2pi" in lab for lab in d.labels) and any("-pi" in lab for lab in d.labels)


def test_param_values_hit_bounds_and_named_extremes() -> None:
    n = get_model("phong1975:classic").param("n")
    values = param_values(n)
    assert {0.0, 1e-8, 1.0, 1e6, n.default} <= set(values)
    assert all(n.lower <= v <= n.upper for v in values)
    kd = get_model("lambert1760").param("kd")
    assert {0.0, 1.0} <= set(param_values(kd)) and any(0.999 < v < 1.0 for v in param_values(kd))


def test_product_includes_mixed_channels() -> None:
    sets = dict(product_param_sets(get_model("phong1975:normalized")))
    assert any(np.size(p["kd"]) == 3 for p in sets.values())


# --- the framework catches bad models -------------------------------------------------------


class _NaiveDivision(Lambert):
    """kd / (pi cos_i cos_o) * cos_i cos_o: NaN where a cosine is 0 (exactly 90 degrees)."""

    variant = "naive-division"

    def lobes(self, params, geom):
        c = geom.cos_i * geom.cos_o
        with np.errstate(all="ignore"):
            return {"kd": (c / (np.pi * c))[:, None]}

    def eval_prepared(self, params, geom):  # no mask: the division reaches the user
        return self.lobes(params, geom)["kd"] * np.asarray(params["kd"])


class _NoMask(Lambert):
    variant = "no-mask"

    def eval_prepared(self, params, geom):
        return np.full((geom.n, 1), 1 / np.pi) * np.asarray(params["kd"])


class _Negative(Lambert):
    variant = "negative"
    eval_prepared = Model.eval_prepared  # the generic sum over lobes

    def lobes(self, params, geom):
        return {"kd": np.where(geom.mask, (geom.cos_i - 0.5) / np.pi, 0.0)[:, None]}


class _NaiveMirrorGeometry(LobeGeometry):
    @cached_property
    def cos_r(self):
        return np.einsum("ij,ij->i", mirror(self.wi), self.wo)


class _NaiveMirror(PhongClassic):
    """Phong with the plain dot product for R.V: loses every digit near R.V = 0."""

    variant = "naive-mirror"

    def prepare(self, wi, wo):
        return _NaiveMirrorGeometry(wi, wo)


class _FlooredLobe(PhongClassic):
    """A lobe with a 1e-250 floor: wrong where the true value underflows."""

    variant = "floored"
    eval_prepared = Model.eval_prepared

    def lobes(self, params, geom):
        lobes = super().lobes(params, geom)
        with np.errstate(under="ignore"):
            floored = np.maximum(np.maximum(geom.cos_r, 0.0) ** float(params["n"]), 1e-250)
        lobes["ks"] = np.where(geom.mask, floored, 0.0)[:, None]
        return lobes


@pytest.mark.parametrize(
    ("model", "counter"),
    [(_NaiveDivision(), "nonfinite"), (_NoMask(), "nonzero_below_horizon"), (_Negative(), "negative"),
     (_NaiveMirror(), "inaccurate"), (_FlooredLobe(), "underflow_garbage")],
    ids=lambda x: x if isinstance(x, str) else type(x).__name__,
)
def test_framework_catches(model, counter: str) -> None:
    r = check_model(model, gradients=False)
    assert getattr(r, counter) > 0 and not r.ok


# --- parameter validation (used by the CLI) -------------------------------------------------


def test_validate_params_fills_defaults_and_broadcasts() -> None:
    m = get_model("phong1975:classic")
    out = validate_params(m, {"kd": [0.1, 0.2, 0.3]})
    assert out["kd"].tolist() == [0.1, 0.2, 0.3]
    assert out["ks"].tolist() == [m.param("ks").default] and out["n"].tolist() == [m.param("n").default]


@pytest.mark.parametrize(
    ("values", "message"),
    [({"q": 1.0}, "no parameter 'q'; its parameters: kd, ks, n"),
     ({"kd": 1.5}, "kd=1.5 is outside its bounds [0, 1]"),
     ({"kd": float("nan")}, "outside its bounds"),
     ({"n": [1.0, 2.0]}, "shared across channels"),
     ({"kd": [0.1, 0.2], "ks": [1, 2, 3]}, "disagree on the channel count")],
)
def test_validate_params_rejects(values, message: str) -> None:
    with pytest.raises(BrdfdbError, match=message.replace("[", r"\[").replace("]", r"\]")):
        validate_params(get_model("phong1975:classic"), values)
