"""Which pages get the anisotropic views, the light directions they show, and the frame they name.

References: DESIGN.md (phi from the tangent; a fit's rotation turns its frame about +z) and the
data's own flags (``Measurement.isotropic``, ``tangent_phi``); the models' ``isotropic`` facts.
"""

from __future__ import annotations

import numpy as np

from brdfdb.models import get_model
from brdfdb.records import FitRecord
from brdfdb.reports import anisotropy
from brdfdb.reports.data import FitView, Material
from tests.conftest import make_measurement
from tests.reports.aniso_data import KEY, TRUTH, anisotropic_measurement


def _fit(key: str, params: dict, fid: int = 1) -> FitView:
    rec = {"model": key, "metric": "l2", "error": 0.1, "errors": {"l2": 0.1}, "params": params,
           "estimates": [], "warnings": []}
    return FitView(id=fid, record=FitRecord.from_json(rec), model=get_model(key))


def _material(m, fits=()) -> Material:
    return Material(name=m.name, summary={}, metadata={}, measurement=m, fits=list(fits), page="x.html")


LAMBERT = ("lambert1760:default", {"kd": [0.5, 0.4, 0.3]})


def test_isotropic_pages_keep_one_view_per_incidence_at_phi_0() -> None:
    mat = _material(make_measurement(n=600), [_fit(*LAMBERT)])
    assert not anisotropy.shows_anisotropy(mat)
    views = anisotropy.lobe_views(mat)
    assert [v.theta_deg for v in views] == mat.incidence_deg
    assert all(v.phi_abs == 0.0 and v.label(False) == f"θi = {v.theta_deg:g}°" for v in views)


def test_an_anisotropic_measurement_or_fit_makes_the_page_anisotropic() -> None:
    assert anisotropy.shows_anisotropy(_material(anisotropic_measurement()))
    iso_data_aniso_fit = _material(make_measurement(n=600), [_fit(KEY, TRUTH)])
    assert anisotropy.shows_anisotropy(iso_data_aniso_fit)
    assert "isotropic but these fits are not" in anisotropy.reason(iso_data_aniso_fit)


def test_anisotropic_views_turn_the_light_from_the_tangent() -> None:
    """Each incidence at 0, 45, 90 degrees from the tangent, in the measurement's angles: the tangent's
    azimuth plus the view's; normal incidence once (its azimuth means nothing)."""
    m = anisotropic_measurement()
    m.tangent_phi = 0.4
    views = anisotropy.lobe_views(_material(m))
    assert [(v.theta_deg, v.phi_deg) for v in views] == [(0.0, 0.0), (30.0, 0.0), (30.0, 45.0), (30.0, 90.0),
                                                         (60.0, 0.0), (60.0, 45.0), (60.0, 90.0)]
    assert np.allclose([v.phi_abs for v in views], 0.4 + np.radians([v.phi_deg for v in views]))
    assert views[0].label(True) == "θi = 0°"
    assert views[2].label(True) == "θi = 30°, φi = 45° from the tangent"


def test_frame_text_names_each_fits_turned_tangent_in_degrees() -> None:
    """The fit's u axis is its rotation in the measurement's angles (fits are made on those angles);
    the text gives its angle from the measurement's tangent, as a line (mod 180 degrees)."""
    m = anisotropic_measurement()
    m.tangent_phi = np.radians(10.0)
    turned = dict(TRUTH, rotation=np.radians(40.0))
    text = anisotropy.frame_text(_material(m, [_fit(KEY, turned), _fit(*LAMBERT, fid=2)]))
    assert text.startswith("Azimuths from the measurement's tangent (φ = 10° in its angles)")
    assert text.endswith("turned from it by: Anisotropic microfacet ggx schlick 30.0°.")
    assert anisotropy.fit_u_phi(_fit(*LAMBERT)) is None
    along = dict(TRUTH, rotation=np.radians(190.0))  # the tangent itself, half a turn on
    assert anisotropy.frame_text(_material(m, [_fit(KEY, along)])).endswith("in its angles).")


def test_axis_values_name_the_roughness_along_and_across_the_u_axis() -> None:
    assert anisotropy.axis_values(_fit(KEY, TRUTH)) == "α_u 0.08 along it, α_v 0.3 across"
    assert anisotropy.axis_values(_fit(*LAMBERT)) == ""
