"""Fits of the three Cornell ASTM measurements against an independent global fit.

Reference: errors of an independent global fit (550 nm band, Ngan et al. 2005 cosine-weighted
L2, unit weights, theta_i and theta_o <= 80 degrees), Lambert / classic Blinn-Phong /
Cook-Torrance 1982 (Beckmann D, V-groove G, Schlick F; kd, ks per channel, shape shared).
Ours must be within 1% of these or lower.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from brdfdb.fit import FitOptions, fit
from brdfdb.io import read_measurement

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "cornell_astm"

REFERENCE = {
    "cayman": (2.8993, 2.8415, 0.16750),
    "garnet_red": (0.16253, 0.15813, 0.014332),
    "acryl_blue": (0.2223, 0.09756, 0.06694),
}
MODELS = ("lambert1760:default", "blinn1977:classic", "cook_torrance1982:beckmann_schlick")


@pytest.fixture(scope="module", params=sorted(REFERENCE))
def material(request: pytest.FixtureRequest):
    path = DATA / f"{request.param}.astm"
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    return request.param, read_measurement(path, fmt="astm")


@pytest.mark.parametrize("k", range(3), ids=["lambert", "blinn-phong", "cook-torrance"])
def test_error_within_one_percent_of_reference(material, k: int) -> None:
    name, m = material
    r = fit(m, MODELS[k], FitOptions(bands="550", metric="l2", uncertainty=False, seed=0))
    assert r.error <= REFERENCE[name][k] * 1.01
    assert r.n_samples == 1439 and r.n_angle_cut == 0  # the 79.99998-degree rows are kept
    assert set(r.errors) == {"l2", "log", "cbrt", "rel"}


def test_cook_torrance_cuts_glossy_paint_error_tenfold() -> None:
    """What the table teaches: classic Blinn-Phong barely beats Lambert on glossy paint."""
    path = DATA / "cayman.astm"
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    m = read_measurement(path, fmt="astm")
    errs = [fit(m, key, FitOptions(bands="550", uncertainty=False)).error for key in MODELS]
    assert errs[1] > 0.95 * errs[0]
    assert errs[2] < errs[0] / 10
