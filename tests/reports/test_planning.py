"""The page's "what to measure next" section on the report's test store (real measurements)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np

from brdfdb.jobs.report import load_material
from brdfdb.reports.planning import REPORT_BUDGET, next_measurements
from brdfdb.store import Store


def test_section_and_figure(report_store: Path, tmp_path: Path) -> None:
    with Store(report_store, read_only=True) as store:
        mats = [load_material(store, name) for name in store.names()]
    for mat in mats:
        ctx = next_measurements(mat, tmp_path, "x/")
        assert ctx is not None and not ctx["error"], ctx
        assert len(ctx["rows"]) == REPORT_BUDGET
        assert all(0.0 <= float(s["ratio"]) <= 1.0 for s in ctx["shrink"])
        img = mpimg.imread(tmp_path / "plan.png")
        assert img.shape[0] > 200 and np.ptp(img[..., :3]) > 0.5  # drawn, not blank


def test_page_has_the_section(built_site: Path) -> None:
    pages = list((built_site / "materials").glob("*.html"))
    assert pages
    for page in pages:
        text = page.read_text()
        assert 'id="next"' in text and "What to measure next" in text
        assert "plan.png" in text


def test_crowded_pairs_get_markers_and_labels_clear_of_each_other() -> None:
    # The crowding of a plan near normal incidence (blue_plastic's: theta_o 0 and 10 degrees at
    # several azimuths, and pairs that differ in theta_i only, on one viewing direction).
    from brdfdb.reports.planning import (
        FAN,
        LABEL_H,
        LABEL_W_PER_CHAR,
        MARKER_R,
        _disc_xy,
        _fanned,
        label_spots,
    )

    theta_o = np.array([0.0, 10.0, 10.0, 10.0, 20.0, 10.0, 10.0, 0.0, 0.0, 10.0])
    phi = np.array([0.0, 180.0, 180.0, 160.0, 180.0, 140.0, 180.0, 0.0, 0.0, 120.0])
    xy = _fanned(_disc_xy(phi, theta_o))
    gaps = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))[np.triu_indices(len(xy), 1)]
    assert gaps.min() >= 0.9 * FAN  # no marker hides another
    spots = label_spots(xy)
    half = [np.array([0.5 * LABEL_W_PER_CHAR * len(str(k + 1)), 0.5 * LABEL_H]) for k in range(len(xy))]
    for k, (c, h) in enumerate(zip(spots, half, strict=True)):
        near = np.clip(xy, c - h, c + h)
        assert np.hypot(*(near - xy).T).min() >= MARKER_R  # no label over a marker
        for j in range(k):
            assert np.any(np.abs(c - spots[j]) >= h + half[j])  # no label over another



def test_anisotropic_plan_map_is_not_mirrored(aniso_store: Path, tmp_path: Path) -> None:
    """An anisotropic BRDF at phi_i = 0 differs between phi_o - phi_i and its negative, so the map
    shows only the half the grid holds (0-180°) and its title says why (isotropic maps draw it
    twice). The chain is made as tests/reports/conftest.py does."""
    import matplotlib.pyplot as plt

    from brdfdb.reports import planning
    from tests.reports.conftest import _with_posterior

    with Store(aniso_store, read_only=True) as store:
        mat = load_material(store, "brushed")
    fit = next(f for f in mat.fits if not f.model.isotropic)
    arrays: dict = {}
    _with_posterior(fit.record, arrays, np.random.default_rng(3))
    fit.chain, mat.fits = arrays["chain"], [fit]
    ctx = next_measurements(mat, tmp_path, "x/")
    assert ctx is not None and not ctx["error"] and ctx["anisotropic"], ctx
    post = planning.posterior_for(mat.name, mat.measurement, {**fit.record.to_json(), "id": fit.id},
                                  {"chain": fit.chain}, 4)
    p = planning.plan(post, planning.hemisphere_grid(80.0, planning.GRID_PHI_STEP, 0.0, 10.0), 2)
    for mirrored in (True, False):
        fig = planning.plan_figure(p, mirrored)
        ax = fig.axes[0]
        angles = np.degrees(ax.collections[0].get_offsets()[:, 0]) % 360.0
        assert bool(angles.max() > 180.0) is mirrored
        assert ("(not mirrored: anisotropic)" in ax.get_title()) is not mirrored
        plt.close(fig)
