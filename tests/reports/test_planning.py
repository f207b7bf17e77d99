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
