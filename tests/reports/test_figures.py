"""Every report figure, read back from its matplotlib objects: labels and units against the data it
shows, no text clipped or overlapping, no large empty band (tests/reports/figcheck.py).

References are the data themselves: the measurement's own sample and mask counts, its incidence
angles, the fit records' numbers and the chains' recorded percentiles.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from brdfdb.jobs.report import load_material
from brdfdb.models import get_model
from brdfdb.records import FitRecord
from brdfdb.reports import plots
from brdfdb.reports.data import FitView, Material
from brdfdb.store import Store
from tests.reports import figcheck


@pytest.fixture(scope="module")
def materials(report_store: Path) -> list[Material]:
    with Store(report_store, read_only=True) as store:
        return [load_material(store, name) for name in store.names()]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _assert_clean(fig, what: str) -> None:
    found = figcheck.problems(fig)
    assert not found, f"{what}: {found}"


def test_coverage_counts_samples_and_masked_samples(materials: list[Material]) -> None:
    for mat in materials:
        fig = plots.coverage_figure(mat)
        _assert_clean(fig, f"coverage of {mat.name}")
        hist = fig.axes[-1]
        n = mat.measurement.n_samples
        masked = int((~mat.measurement.valid.all(axis=1)).sum())  # a sample, not a channel value
        assert f"{n:,} samples" in hist.get_title() and f"{masked:,} masked" in hist.get_title()
        assert hist.get_xlabel() == "θi (degrees)"
        assert sum(p.get_height() for p in hist.patches) == n  # the histogram holds every sample


def test_polar_cuts_are_labelled_by_incidence_and_scaled_to_their_data(materials: list[Material]) -> None:
    for mat in materials:
        for log in (True, False):
            fig = plots.polar_figure(mat, log=log)
            _assert_clean(fig, f"polar cuts of {mat.name}")
            info = fig._brdfdb_polar
            for (row, col), ax in info["axes"].items():
                title = next(t.get_text() for t in ax.texts if t.get_text().startswith("θi"))
                assert title.startswith(f"θi = {mat.incidence_deg[row]:g}°,")
                peak = max(float(np.max(ln.get_ydata())) for ln in ax.get_lines() if len(ln.get_ydata()))
                ticks = ax.get_yticks()
                assert np.isclose(ticks.max(), peak, rtol=1e-6), (mat.name, row, col)  # top tick = data peak
                assert any(t.get_text() == "radius: f (sr⁻¹)" for t in ax.texts)


def test_residual_maps_show_log_values_and_ratios(materials: list[Material]) -> None:
    for mat in materials:
        fig = plots.residual_figure(mat, n=40)
        _assert_clean(fig, f"residual maps of {mat.name}")
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert "log10 f (f in sr⁻¹)" in labels
        assert labels.count("log2(fit / measured)") == len(mat.fits)
        measured = fig.axes[0].get_images()[0].get_array()
        assert np.nanmax(measured) <= np.log10(mat.measurement.values.max()) + 0.5  # log10 of sr^-1 values


def test_convergence_and_cost_plot_the_records(materials: list[Material]) -> None:
    for mat in materials:
        fig = plots.convergence_figure(mat.fits)
        _assert_clean(fig, f"convergence of {mat.name}")
        ax = fig.axes[0]
        assert ax.get_xlabel() == "elapsed wall time (s)" and "l2" in ax.get_ylabel()
        fig = plots.cost_figure(mat.fits, "l2")
        _assert_clean(fig, f"cost of {mat.name}")
        points = np.concatenate([c.get_offsets() for c in fig.axes[0].collections])
        expected = [(f.record.wall_time_s, f.record.errors["l2"]) for f in mat.fits]
        np.testing.assert_allclose(np.sort(points, axis=0), np.sort(np.array(expected), axis=0))


def _fit_with_chain(key: str, estimates: list[dict], columns: list[np.ndarray], bands=None) -> FitView:
    for e, col in zip(estimates, columns, strict=True):
        q = np.percentile(col, [2.5, 16, 50, 84, 97.5])
        e["percentiles"] = dict(zip(("2.5", "16", "50", "84", "97.5"), q.tolist(), strict=True))
    chain = np.stack([*columns, np.zeros_like(columns[0])], axis=-1).reshape(200, 10, -1)
    record = FitRecord.from_json({"model": key, "metric": "l2", "estimates": estimates, "params": {},
                                  "bands": bands})
    return FitView(id=1, record=record, model=get_model(key), chain=chain)


def _corner_checks(fit: FitView) -> None:
    fig = plots.corner_figure(fit)
    _assert_clean(fig, f"corner plot of {fit.short}")
    est = [e.to_dict() for e in fit.record.estimates]
    p = len(est)
    grid = np.array(fig.axes).reshape(p, p)
    for j, e in enumerate(est):
        ax = grid[j, j]
        label = grid[p - 1, j].get_xlabel()
        assert label.split(" (")[0] == e["label"], label  # plain values are labelled plain
        lo, hi = ax.get_xlim()
        assert lo <= e["percentiles"]["50"] <= hi  # the axis shows the parameter in its own units
        if e["unit"] not in ("1", ""):
            assert label.endswith(f"({e['unit'].replace('sr^-1', 'sr⁻¹')})")
        for t in grid[p - 1, j].get_xticklabels():
            assert not re.search(r"e[+-]?\d", t.get_text()) or abs(e["percentiles"]["50"]) < 1e-3


def test_corner_labels_are_plain_units_and_readable() -> None:
    rng = np.random.default_rng(4)
    n = 2000
    # a needle exponent (log-scale parameter stored plain), an F0 next to 1 (an offset text), and
    # colour terms with long tick labels
    est = [{"label": "kd[R]", "name": "kd", "unit": "1", "value": 0.3},
           {"label": "ks[R]", "name": "ks", "unit": "sr^-1", "value": 23.0},
           {"label": "n", "name": "n", "unit": "1", "value": 1.05e4}]
    cols = [0.3 + 0.2 * rng.random(n), 23 + 3 * rng.standard_normal(n), 1.05e4 + 1e3 * rng.standard_normal(n)]
    _corner_checks(_fit_with_chain("phong1975:classic", est, cols))
    est = [{"label": "kd[G]", "name": "kd", "unit": "1", "value": 0.2656},
           {"label": "ks[G]", "name": "ks", "unit": "1", "value": 0.1150},
           {"label": "m", "name": "m", "unit": "1", "value": 0.2254},
           {"label": "F0[G]", "name": "F0", "unit": "1", "value": 0.99999}]
    cols = [0.2656 + 3e-4 * rng.standard_normal(n), 0.11500 + 2e-5 * rng.standard_normal(n),
            0.22537 + 3e-5 * rng.standard_normal(n), 1 - np.abs(5e-6 * rng.standard_normal(n))]
    _corner_checks(_fit_with_chain("cook_torrance1982:beckmann_schlick", est, cols))


def test_one_parameter_corner_title_is_not_clipped() -> None:
    est = [{"label": "kd[550nm]", "name": "kd", "unit": "1", "value": 0.4}]
    fit = _fit_with_chain("lambert1760:default", est, [np.random.default_rng(2).random(2000)], bands=[550.0])
    fig = plots.corner_figure(fit)
    assert "Lambert @550 nm" in fig._suptitle.get_text()
    _assert_clean(fig, "one-parameter corner plot")


def test_polar_cut_shows_a_needle_lobe_at_its_peak() -> None:
    """Phong classic n = 1e5 peaks at the mirror direction at kd/pi + ks (analytic), in the plane
    of incidence; a 1° curve sampling misses it by orders of magnitude."""
    from tests.conftest import make_measurement

    m = make_measurement(n=600)
    rec = {"model": "phong1975:classic", "params": {"kd": [0.1] * 3, "ks": [50.0] * 3, "n": [1e5]},
           "estimates": [], "warnings": [], "error": 0.1, "errors": {"l2": 0.1}, "metric": "l2"}
    fit = FitView(id=3, record=FitRecord.from_json(rec), model=get_model("phong1975:classic"))
    mat = Material(name="x", summary={}, metadata={}, measurement=m, fits=[fit])
    fig = plots.polar_figure(mat)
    for row, ti in enumerate(mat.incidence_deg):
        ax = fig._brdfdb_polar["axes"][row, 0]
        line = next(ln for ln in ax.get_lines() if ln.get_label() == fit.short)
        assert np.isclose(np.max(line.get_ydata()), 0.1 / np.pi + 50.0, rtol=1e-3), ti


def test_convergence_without_any_trace_says_so() -> None:
    """No fit recorded a trace: the figure says so in words, not with empty log axes (which also
    made matplotlib warn "Data has no positive values" on the user's terminal)."""
    import warnings

    from brdfdb.reports.plots import convergence_figure

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = convergence_figure([])
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts == ["no convergence trace recorded"]
    assert fig.axes[0].get_yscale() == "linear"


# -- anisotropic pages -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def aniso_material(aniso_store: Path) -> Material:
    with Store(aniso_store, read_only=True) as store:
        return load_material(store, store.names()[0])


def _cut_probe(pairs_deg: list[tuple[float, float, float, float]]) -> Material:
    """An anisotropic measurement of the given (theta_i, phi_i, theta_o, phi_o) samples, valued by
    their row number (so a selected sample says which it was)."""
    from brdfdb.measurement import Channels, Measurement, SourceInfo

    n = len(pairs_deg)
    values = np.repeat(np.arange(1.0, n + 1)[:, None], 3, axis=1)
    m = Measurement(name="probe", angles=np.radians(pairs_deg), values=values, valid=np.ones((n, 3), bool),
                    channels=Channels.rgb(), source=SourceInfo(file_name="probe.csv", format="synthetic"),
                    isotropic=False, isotropy_basis="values")
    return Material(name="probe", summary={}, metadata={}, measurement=m)


def test_anisotropic_cut_takes_samples_by_their_absolute_azimuths() -> None:
    """The cut with the light at phi_i = 0 (along the tangent) takes the samples whose light is at
    phi_i = 0 and whose detector lies in that plane; a sample lit from phi_i = 90° with phi_o -
    phi_i = 180° is not on it, though the isotropic rule (phi_o - phi_i alone) takes it."""
    mat = _cut_probe([(30, 0, 30, 180),    # 1: along, mirror side (+30)
                      (30, 0, 20, 0),      # 2: along, behind the light (-20)
                      (30, 90, 40, 270),   # 3: light across the tangent, mirror side of its own plane
                      (30, 90, 50, 90),    # 4: light across, behind it
                      (30, 3, 60, 182),    # 5: within the 4° tolerance of both azimuths (+60)
                      (30, 0, 70, 90),     # 6: light along, detector across: on neither plane
                      (30, 0, 0.5, 123)])  # 7: detector at the normal: in every plane of its light
    signed, values = plots.cut_samples_absolute(mat, 30.0, 0.0)
    found = sorted(zip(values.round(6), signed.round(6), strict=True))
    assert found == [(1, 30), (2, -20), (5, 60), (7, -0.5)]
    across, values = plots.cut_samples_absolute(mat, 30.0, np.pi / 2)
    assert sorted(zip(values.round(6), across.round(6), strict=True)) == [(3, 40), (4, -50)]
    _, old_values = plots._cut_samples(mat, 30.0, perpendicular=False)  # the rule of isotropic pages
    assert {3.0, 4.0} <= set(old_values.round(6))  # it would put the across-lit samples on this cut


def test_anisotropic_cuts_are_along_and_across_the_tangent(aniso_material: Material) -> None:
    """Titles in words, the frame named under the panels with the fit's turned tangent in degrees,
    the light's arrow in both columns (both are planes of incidence), and each fit's curve is the
    model at the absolute directions of its plane."""
    mat = aniso_material
    fig = plots.polar_figure(mat, log=True)
    _assert_clean(fig, "anisotropic polar cuts")
    info = fig._brdfdb_polar
    aniso_fit = next(f for f in mat.fits if not f.model.isotropic)
    turn = np.mod(np.degrees(float(np.ravel(aniso_fit.record.params["rotation"])[0])), 180.0)
    frame = " ".join(t.get_text() for t in fig.texts)
    assert "Azimuths from the measurement's tangent (φ = 0° in its angles)" in frame
    assert f"{turn:.1f}°" in frame.replace("\n", " ")
    for (row, col), ax in info["axes"].items():
        title = next(t.get_text() for t in ax.texts if t.get_text().startswith("θi"))
        words = "along the tangent (φi = 0°)" if col == 0 else "across the tangent (φi = 90°)"
        assert title == f"θi = {mat.incidence_deg[row]:g}°, {words}"
        assert len(ax._light_arrows) == 1
        line = next(ln for ln in ax.get_lines() if ln.get_label() == aniso_fit.short)
        s = np.degrees(line.get_xdata())
        phi_i = col * np.pi / 2
        ti = np.radians(mat.incidence_deg[row])
        wi = np.broadcast_to(np.array([np.sin(ti) * np.cos(phi_i), np.sin(ti) * np.sin(phi_i), np.cos(ti)]),
                             (s.size, 3))
        phi_o = np.where(s >= 0, phi_i + np.pi, phi_i)  # + on the mirror side of the light
        to = np.radians(np.abs(s))
        wo = np.column_stack([np.sin(to) * np.cos(phi_o), np.sin(to) * np.sin(phi_o), np.cos(to)])
        from brdfdb.reports.data import luminance

        assert np.allclose(line.get_ydata(), luminance(aniso_fit.eval(wi, wo), None), rtol=1e-9)


def test_anisotropic_coverage_uses_the_direction_pair() -> None:
    """Samples lit only from phi_i = 0: a pair with the same half/difference angles lit from
    phi_i = 90° is not covered (the isotropic embedding would say it is); the same pairs of an
    isotropic measurement are covered."""
    from brdfdb.geometry import spherical_to_vector

    pairs = [(ti, 0.0, to, po) for ti in (20, 40, 60) for to in range(0, 81, 5) for po in range(0, 360, 15)]
    mat = _cut_probe(pairs)
    ti, to, dphi = np.radians(40.0), np.radians(42.0), np.radians(172.0)
    for phi_i, covered in ((0.0, True), (np.pi / 2, False)):
        wi = spherical_to_vector(ti, phi_i)[None]
        wo = spherical_to_vector(to, phi_i + dphi)[None]
        assert bool(plots.coverage_mask(mat, wi, wo)[0]) is covered, phi_i
        mat.measurement.isotropic = True
        assert bool(plots.coverage_mask(mat, wi, wo)[0])  # isotropic data: every azimuth alike
        mat.measurement.isotropic = False


def test_anisotropic_residual_maps_are_one_row_per_half_vector_azimuth(aniso_material: Material) -> None:
    """No map of anisotropic data averages over azimuth: each row is one phi_h from the tangent, and
    its titles say which."""
    from brdfdb.reports.anisotropy import AZIMUTHS_DEG

    mat = aniso_material
    fig = plots.residual_figure(mat, n=40)
    _assert_clean(fig, "anisotropic residual maps")
    images = [ax for ax in fig.axes if ax.images and ax.get_xlabel() == "θh (degrees)"]
    assert len(images) == len(AZIMUTHS_DEG) * (1 + len(mat.fits))
    for k, ax in enumerate(images):
        a = AZIMUTHS_DEG[k // (1 + len(mat.fits))]
        assert ax.get_title().endswith(f"φh = {a:g}° from the tangent"), ax.get_title()


def test_anisotropic_coverage_shows_the_light_azimuths(aniso_material: Material) -> None:
    """A third panel counts the samples at each light azimuth from the tangent: the data's four
    (tests/reports/aniso_data.py), over every sample lit off the normal."""
    from tests.reports.aniso_data import PHI_I_DEG

    mat = aniso_material
    fig = plots.coverage_figure(mat)
    _assert_clean(fig, "anisotropic coverage")
    hist = fig.axes[-1]
    assert hist.get_xlabel() == "φi from the tangent (degrees)"
    lit = int((mat.measurement.angles[:, 0] > np.radians(plots.AXIS_DEG)).sum())
    assert sum(p.get_height() for p in hist.patches) == lit and f"{lit:,} samples" in hist.get_title()
    filled = sorted(p.get_x() + p.get_width() / 2 for p in hist.patches if p.get_height() > 0)
    assert np.allclose(filled, PHI_I_DEG)
