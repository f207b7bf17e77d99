"""``brdfdb report --executor dask``: the pages are built on a real LocalCluster that the command
starts (2 worker processes) and make the same site as the local pool; the dashboard address is
printed; no staging folder is left behind."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from brdfdb.safeio import STAGE_PREFIX
from brdfdb.store import Store
from tests import procs
from tests.stores import add_material

pytest.importorskip("distributed")

MATERIALS = ("glossy", "matte", "satin")


def _site_files(site: Path) -> set[str]:
    return {str(p.relative_to(site)) for p in site.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_report_on_dask_makes_the_local_site(tmp_path: Path) -> None:
    store = tmp_path / "s.sqlite"
    with Store(store) as s:
        for i, name in enumerate(MATERIALS):
            add_material(s, name, 200 + 50 * i, seed=i + 1)
    on_dask, local = tmp_path / "dask", tmp_path / "local"
    ran = procs.run(["report", "--all", "--executor", "dask", "--jobs", "2", "-o", str(on_dask),
                     "--store", str(store)])
    assert ran.returncode == 0, ran.stderr
    assert re.search(r"dashboard.*http://", ran.stdout + ran.stderr, re.IGNORECASE), ran.stdout
    ran = procs.run(["report", "--all", "--jobs", "1", "-o", str(local), "--store", str(store)])
    assert ran.returncode == 0, ran.stderr
    assert _site_files(on_dask) == _site_files(local)
    index = (on_dask / "index.html").read_text()
    for name in MATERIALS:  # each material's page was built by a worker, not left "not built"
        page = next(p for p in on_dask.rglob("*.html") if p.name != "index.html" and name in p.name)
        assert page.name in index
        assert "lambert1760" in page.read_text()
    assert "not built" not in index
    assert not list(on_dask.rglob(f"{STAGE_PREFIX}*"))
