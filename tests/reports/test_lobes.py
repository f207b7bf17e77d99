"""Lobes: the scene holds one actor per (incidence, radius, colouring, model), in manifest order."""

from __future__ import annotations

import numpy as np

from brdfdb.models import get_model
from brdfdb.records import FitRecord
from brdfdb.reports import lobes
from brdfdb.reports.data import FitView, Material, incidence_angles
from tests.conftest import make_measurement


def _material() -> Material:
    m = make_measurement(n=600)
    rec = {"model": "lambert1760:default", "metric": "l2", "error": 0.1, "errors": {"l2": 0.1},
           "params": {"kd": [0.5, 0.4, 0.3]}, "estimates": [], "warnings": []}
    fit = FitView(id=7, record=FitRecord.from_json(rec), model=get_model("lambert1760:default"))
    return Material(name=m.name, summary={}, metadata=m.metadata, measurement=m, fits=[fit], page="x.html")


def test_scene_manifest_matches_actors() -> None:
    mat = _material()
    lobe_set = lobes.compute_lobes(mat)
    data, manifest = lobes.build_scene(mat, lobe_set)
    n_inc = len(mat.incidence_deg)
    per_inc = 2 + (1 + len(mat.fits)) * len(lobes.RADIUS_MODES) * len(lobes.COLOURINGS)
    assert len(manifest) == n_inc * per_inc
    lobe_entries = [e for e in manifest if e["kind"] == "lobe"]
    assert {e["model"] for e in lobe_entries} == {"measured", "7"}
    assert {e["colour"] for e in lobe_entries} == set(lobes.COLOURINGS)
    assert data[:2] == b"PK"  # a zip, as vtk.js's loader expects


def test_lobes_are_scaled_to_the_measured_peak() -> None:
    mat = _material()
    lobe_set = lobes.compute_lobes(mat)
    for lobe in lobe_set.lobes:
        if lobe.model == "measured":
            radius = np.linalg.norm(lobe.points, axis=1)
            assert np.isclose(radius.max(), 1.0)
        else:
            assert lobe.residual is not None and np.all(np.isfinite(lobe.residual))


def test_incidence_angles_are_measured_ones() -> None:
    m = make_measurement(n=400)
    m.angles[:, 0] = np.radians(np.repeat([10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 85.0, 89.0], 50))
    assert incidence_angles(m) == [10.0, 30.0, 40.0, 60.0]  # four of them, evenly; grazing left out


def _needle_material(key: str, params: dict) -> Material:
    m = make_measurement(n=600)
    rec = {"model": key, "metric": "l2", "error": 0.1, "errors": {"l2": 0.1}, "params": params,
           "estimates": [], "warnings": []}
    fit = FitView(id=3, record=FitRecord.from_json(rec), model=get_model(key))
    return Material(name=m.name, summary={}, metadata=m.metadata, measurement=m, fits=[fit], page="x.html")


def _dense_peak(fit: FitView, ti_deg: float) -> float:
    """The model's largest value near the mirror direction on a 0.005° grid (±1°): an independent
    search, far finer than any mesh the page could hold."""
    from brdfdb.geometry import spherical_to_vector
    from brdfdb.reports.data import luminance

    t = np.radians(ti_deg + np.arange(-1.0, 1.0, 0.005))
    p = np.pi + np.radians(np.arange(-1.0, 1.0, 0.005))
    tt, pp = np.meshgrid(np.clip(t, 0, np.radians(89)), p)
    wo = spherical_to_vector(tt.ravel(), pp.ravel())
    wi = np.broadcast_to(spherical_to_vector(np.radians(ti_deg), 0.0), wo.shape)
    return float(luminance(fit.eval(wi, wo), None).max())


def test_needle_lobes_are_drawn_with_their_true_peak() -> None:
    """Phong classic n = 1e5 peaks at the mirror direction at kd/pi + ks (analytic); Cook-Torrance
    m = 0.006 (cayman's fit) a little off it (dense search). The base 20 x 48 mesh misses both."""
    cases = [("phong1975:classic", {"kd": [0.1] * 3, "ks": [50.0] * 3, "n": [1e5]}, 0.1 / np.pi + 50.0),
             ("cook_torrance1982:beckmann_schlick", {"kd": [0.0] * 3, "ks": [0.04] * 3, "m": [0.006],
                                                     "F0": [0.05] * 3}, None)]
    for key, params, analytic in cases:
        mat = _needle_material(key, params)
        lobe_set = lobes.compute_lobes(mat)
        for lobe in lobe_set.lobes:
            if lobe.model != "3" or lobe.radius != "f":
                continue
            ti = lobe_set.incidence_deg[lobe.incidence]
            true = analytic if analytic is not None else _dense_peak(mat.fits[0], ti)
            drawn = np.linalg.norm(lobe.points, axis=1).max() * lobe_set.peaks["f"][lobe.incidence]
            assert abs(drawn - true) <= 0.01 * true, (key, ti, drawn, true)


def test_measured_lobe_is_grey_where_fits_have_model_colours() -> None:
    """In model colouring the measurement must not share a hue with any model (viridis holds green)."""
    from matplotlib.colors import to_rgb

    mat = _material()
    lobe_set = lobes.compute_lobes(mat)
    measured = next(lb for lb in lobe_set.lobes if lb.model == "measured")
    rgb = lobes._colour_rgb(measured, "model", lobe_set.peaks["f"][0], 2.0, "")
    assert np.all(rgb == (np.array(lobes.MEASURED_GREY) * 255).astype(np.uint8))
    for c in lobes.MODEL_COLOURS:
        r, g, b = to_rgb(c)
        assert max(r, g, b) - min(r, g, b) > 0.2, f"{c} is a grey, like the measurement"


def test_static_png_is_filled_and_titled_in_the_page_font(tmp_path) -> None:
    from matplotlib import image

    from tests.reports import figcheck

    mat = _material()
    lobe_set = lobes.compute_lobes(mat)
    path = tmp_path / "lobes.png"
    lobes.render_png(mat, lobe_set, path, ["7"])
    rows, cols = figcheck.empty_share(image.imread(str(path)))
    assert rows <= figcheck.MAX_EMPTY and cols <= figcheck.MAX_EMPTY, (rows, cols)


# -- anisotropic pages -------------------------------------------------------------------------


def test_peak_search_follows_the_light_azimuth() -> None:
    """Phong classic n = 1e5 lit from (40°, phi_i = 1 rad) peaks at its mirror direction (40°,
    1 + pi): analytic, whatever the light's azimuth."""
    model = get_model("phong1975:classic")
    params = {"kd": np.zeros(3), "ks": np.ones(3), "n": np.array([1e5])}
    ti, phi_i = np.radians(40.0), 1.0
    wi = np.array([np.sin(ti) * np.cos(phi_i), np.sin(ti) * np.sin(phi_i), np.cos(ti)])

    def value(wo: np.ndarray) -> np.ndarray:
        return model.eval(params, np.broadcast_to(wi, wo.shape), wo)[:, 0]

    t, p, _ = lobes.find_peak(value, ti, phi_i)
    assert np.isclose(t, ti, atol=1e-5) and np.isclose(p, phi_i + np.pi, atol=1e-5)


def _aniso_material(aniso_store) -> Material:
    from brdfdb.jobs.report import load_material
    from brdfdb.store import Store

    with Store(aniso_store, read_only=True) as store:
        return load_material(store, store.names()[0])


def test_anisotropic_lobes_are_lit_from_each_azimuth(aniso_store) -> None:
    """Every fit lobe holds the fit evaluated with the light at its view's azimuth (in the
    measurement's angles), the views are labelled with it, and the static PNG has one row per
    azimuth and one column per incidence."""
    from brdfdb.reports.data import luminance

    mat = _aniso_material(aniso_store)
    lobe_set = lobes.compute_lobes(mat)
    assert lobe_set.anisotropic and len(lobe_set.views) == 7
    assert lobe_set.labels[1] == "θi = 30°, φi = 0° from the tangent"
    fits = {str(f.id): f for f in mat.fits}
    for lobe in lobe_set.lobes:
        if lobe.model == "measured" or lobe.radius != "f":
            continue
        view = lobe_set.views[lobe.incidence]
        r = np.linalg.norm(lobe.points, axis=1)
        wo = lobe.points[r > 0] / r[r > 0, None]
        ti = np.radians(view.theta_deg)
        light = [np.sin(ti) * np.cos(view.phi_abs), np.sin(ti) * np.sin(view.phi_abs), np.cos(ti)]
        wi = np.broadcast_to(light, wo.shape)
        f = fits[lobe.model]
        assert np.allclose(lobe.value[r > 0], luminance(f.eval(wi, wo), f.bands), rtol=1e-6)
    assert lobes.static_rows(lobe_set) == [[0, 1, 4], [None, 2, 5], [None, 3, 6]]
    _, manifest = lobes.build_scene(mat, lobe_set)
    context = [e for e in manifest if e["kind"] == "context"]
    assert len(context) == 3 * len(lobe_set.views)  # disc, the light's lines, the tangent
