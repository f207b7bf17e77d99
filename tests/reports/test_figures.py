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
