"""The one-way data flow, checked on the imports (docs/architecture.md).

fit/ is pure computation: it never imports the store, the jobs layer, pools or the report and
export layers above it; evaluation/ sits below fit, export and reports; only jobs/ opens stores
for the layers above the store (the CLI opens them through jobs.stores.open_store).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import brdfdb

ROOT = Path(brdfdb.__file__).parent
REPO = ROOT.parent


def _imports(folder: Path) -> list[tuple[str, str]]:
    """(file, imported module) for every import in ``folder``'s Python files."""
    out = []
    for path in sorted(folder.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                out.append((path.name, node.module))
            elif isinstance(node, ast.Import):
                out += [(path.name, a.name) for a in node.names]
    return out


FORBIDDEN = {
    "fit": ("brdfdb.store", "brdfdb.jobs", "brdfdb.export", "brdfdb.reports", "brdfdb.cli", "brdfdb.workers",
            "brdfdb.io", "brdfdb.plan", "multiprocessing", "concurrent.futures", "sqlite3", "dask"),
    "evaluation": ("brdfdb.fit", "brdfdb.store", "brdfdb.jobs", "brdfdb.export", "brdfdb.reports",
                   "brdfdb.cli", "brdfdb.plan", "multiprocessing", "concurrent.futures", "sqlite3"),
}


FORBIDDEN["../reports"] = ("brdfdb.store", "brdfdb.jobs", "brdfdb.cli", "brdfdb.workers", "multiprocessing",
                           "concurrent.futures", "sqlite3", "dask")


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_nothing_above_it(layer: str) -> None:
    """fit and evaluation as the docstring says; the reports write pages from values: no store,
    no pool, no process management (the jobs layer runs their workers)."""
    found = _imports(ROOT / layer)
    assert found, layer  # the walk saw the layer's imports
    bad = [(f, m) for f, m in found if m.startswith(FORBIDDEN[layer])]
    assert bad == [], bad


def test_fit_opens_no_files() -> None:
    """No open(), Path.open/read/write or tempfile in fit/: its inputs are values."""
    calls = {"open", "read_text", "read_bytes", "write_text", "write_bytes", "mkstemp", "NamedTemporaryFile"}
    # threads.py reads /proc/self/maps to find the BLAS libraries this process has loaded: the
    # process's own state, not a file of data
    allowed = {("threads.py", "read_bytes")}
    for path in sorted((ROOT / "fit").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "attr", None) or getattr(node.func, "id", None)
                assert name not in calls or (path.name, name) in allowed, (path.name, name)


@pytest.mark.parametrize("folder", ["cli", "reports", "brdfdb/export", "brdfdb/fit", "brdfdb/evaluation",
                                    "brdfdb/plan"])
def test_only_jobs_opens_stores(folder: str) -> None:
    """Store(...) is called only in the store package and in jobs.stores.open_store."""
    for path in sorted((REPO / folder).glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
                assert name != "Store", path
