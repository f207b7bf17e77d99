"""The global search finds the optimum: every model against an independent dense scan.

Reference: :func:`brdfdb.fit.scan.dense_scan`, an exhaustive scan that evaluates the projected
objective at every point of a regular grid over the shape parameters in the searched
coordinates (log10 for m and n, the search's own bounds), then two zoom levels around its best
point; the colour parameters are solved in closed form at each point, on the model's plain lobes
(no linear form, no reparameterised Fresnel). Its best point bounds the global optimum from
above, so the fitter (DIRECT, then BOBYQA from the best few points: a few hundred evaluations)
must reach it within ``TOL`` or do better. ``test_scan_matches_brute_force`` checks the scan's
channel batching against a plain loop over every combination.

Data: the demo samples (``samples/generate.py --if-missing`` makes rough_gold.binary) and the
shared Cornell ASTM and RGL files. To keep the run time modest, data sets above ``MAX_ROWS``
kept samples are subsampled (every k-th kept sample, weights unchanged) and the fit and the scan
see the same subsample; conductor grids (m x eta x kappa) are coarser than the others.
Coverage: every registered isotropic model on three data sets of different kinds (conductor
models, the slowest, on one), and the default models on every data set. The anisotropic models
with three searched dimensions (a tangent rotation and two roughnesses: Ward's, and heitz2014's
Schlick variants, whose F0 is solved in closed form) on the same three data sets; their scan goes
through the model's linear form (``use_form``: F0 exact, not on a grid; the scan's other
dimensions as above, the rotation over [0, pi] in 37 steps). The other anisotropic models (the
Fresnel parameters searched besides: 5-7 dimensions) are left out: a grid fine enough to bound
their optimum has millions of points per level; their search is checked against known truths
instead (Mitsuba 3 data, tests/fit/test_anisotropic_recovery.py).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from brdfdb.evaluation.data import FitData, prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.objective import Problem
from brdfdb.fit.scan import dense_scan
from brdfdb.io import read_measurement
from brdfdb.models import all_models, get_model

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared" / "data"
#: Kept samples above which a data set is subsampled (every k-th row) for fit and scan alike.
MAX_ROWS = 800
#: The fitter's error may exceed the scan's best by this relative amount (round-off of a flat
#: optimum), no more.
TOL = 2e-3
#: Grid sizes: level 0 over the whole search box; the zoom levels add 9 per parameter.
POINTS = {"n": 61, "m": 41, "F0": 21, "eta": 21, "alpha": 41, "sigma": 21, "Rs": 21, "psi": 25,
          "n1": 31, "n2": 31, "psi1": 17, "psi2": 17, "m1": 25, "m2": 25,
          "alpha_u": 41, "alpha_v": 41, "rotation": 37}
CONDUCTOR_POINTS = {"m": 25, "eta": 9, "kappa": 9}

DATA = {
    "blue_plastic": REPO / "samples" / "blue_plastic.astm",
    "matte_clay": REPO / "samples" / "matte_clay.astm",
    "red_lacquer": REPO / "samples" / "red_lacquer.csv",
    "satin_paint": REPO / "samples" / "satin_paint.bsdf",
    "rough_gold": REPO / "samples" / "rough_gold.binary",
    "acryl_blue": SHARED / "cornell_astm" / "acryl_blue.astm",
    "cayman": SHARED / "cornell_astm" / "cayman.astm",
    "garnet_red": SHARED / "cornell_astm" / "garnet_red.astm",
    "cc_ibiza_sunset": SHARED / "rgl_epfl" / "cc_ibiza_sunset_rgb.bsdf",
    "colodur_napoli_4f": SHARED / "rgl_epfl" / "colodur_napoli_4f_rgb.bsdf",
    "paper_white": SHARED / "rgl_epfl" / "paper_white_rgb.bsdf",
    "vch_golden_yellow": SHARED / "rgl_epfl" / "vch_golden_yellow_rgb.bsdf",
}
EVERY_MODEL_ON = ("blue_plastic", "acryl_blue", "paper_white")
#: Conductor models (7 searched dimensions, the slowest fits and scans) on these only.
CONDUCTORS_ON = ("acryl_blue",)
DEFAULT_MODELS = ("lambert", "phong", "blinn-phong", "cook-torrance")


def _conductor(key: str) -> bool:
    return "kappa" in {p.name for p in get_model(key).params}


#: Anisotropic models with three searched dimensions (scanned through their linear form).
ANISOTROPIC_SCANNED = ("ward1992:anisotropic", "heitz2014:ggx_schlick", "heitz2014:beckmann_schlick")

CASES = sorted({(d, m.key) for d in EVERY_MODEL_ON for m in all_models()
                if m.isotropic and (d in CONDUCTORS_ON or not _conductor(m.key))}
               | {(d, get_model(k).key) for d in DATA for k in DEFAULT_MODELS}
               | {(d, k) for d in EVERY_MODEL_ON for k in ANISOTROPIC_SCANNED})

_cache: dict[str, FitData] = {}


def _data(name: str) -> FitData:
    if name not in _cache:
        path = DATA[name]
        if not path.exists():
            pytest.skip(f"{path} not found (samples/generate.py --if-missing; shared data beside the repo)")
        d = prepare_data(read_measurement(path))
        step = -(-d.n // MAX_ROWS)  # ceil
        _cache[name] = d.take(np.arange(0, d.n, step)) if step > 1 else d
    return _cache[name]


def _points(key: str) -> dict[str, int]:
    return CONDUCTOR_POINTS if _conductor(key) else POINTS


#: Cases where the search is known to stop short of the scan: expected to fail until the search
#: is fixed; strict, so a fix shows up as an unexpected pass. (The two-lobe misses of 2026-12-16,
#: Lafortune on blue_plastic and Ngan's Beckmann pair on paper_white, were fixed by the second,
#: CRS2 global stage of two-lobe models.)
KNOWN_MISSES: dict[tuple[str, str], str] = {
    ("blue_plastic", "heitz2014:beckmann_schlick"): (
        "0.026421 against the scan's 0.025009 (2026-12-17): another basin of a lobe that data lit from "
        "one azimuth cannot pin down (alpha_u 3.8e-4, alpha_v 1 against 1, 0.032; flagged "
        "anisotropy-unsampled). DIRECT then CRS2, 6 local starts; DIRECT alone also missed acryl_blue "
        "by 7.6x"),
}
CASE_PARAMS = [pytest.param(d, k, id=f"{d}-{k}",
                            marks=[pytest.mark.xfail(strict=True, reason=KNOWN_MISSES[d, k])]
                            if (d, k) in KNOWN_MISSES else []) for d, k in CASES]


@pytest.mark.slow
@pytest.mark.parametrize(("data_name", "key"), CASE_PARAMS)
def test_fit_reaches_the_dense_scan_optimum(data_name: str, key: str) -> None:
    data = _data(data_name)
    r = fit(data, key, FitOptions(uncertainty=False))
    scan = dense_scan(key, data, points=_points(key), use_form=key in ANISOTROPIC_SCANNED)
    assert r.error <= scan.error * (1 + TOL), (
        f"{key} on {data_name}: fit {r.error:.6g} {r.params}, dense scan {scan.error:.6g} {scan.params()}")


@pytest.mark.parametrize("key", ["cook-torrance", "ggx", "walter2007:ggx_dielectric", "blinn-phong"])
def test_scan_matches_brute_force(key: str) -> None:
    """Channel batching and the per-channel minimum agree with a loop over every combination."""
    data = _data("red_lacquer")
    data = data.take(np.arange(0, data.n, 4))
    pts = {"m": 5, "F0": 4, "eta": 3, "kappa": 3, "n": 12}
    scan = dense_scan(key, data, points=pts, refine=0)
    p = Problem(get_model(key), data, get_metric("l2"), use_form=False)
    lay = p.layout
    axes = [np.linspace(*lay.entries[i].search_bounds, pts[lay.entries[i].param.name]) for i in p.searched]
    best = np.inf
    for combo in itertools.product(*axes):
        u = lay.to_search(p.x_template)
        u[p.searched] = combo
        best = min(best, p.projected(lay.from_search(u)[p.searched])[0])
    assert scan.error == pytest.approx(best, rel=1e-10)


def test_scan_through_the_linear_form_agrees() -> None:
    """use_form=True solves Schlick F0 exactly (no F0 grid): never worse than the plain scan, and
    within what the plain scan's F0 grid (steps 0.05, then 0.0125 and 0.003 after the zooms) loses."""
    data = _data("red_lacquer")
    plain = dense_scan("cook-torrance", data, points=POINTS)
    form = dense_scan("cook-torrance", data, points=POINTS, use_form=True)
    assert form.error <= plain.error * (1 + 1e-9)
    assert form.error >= plain.error * 0.95
