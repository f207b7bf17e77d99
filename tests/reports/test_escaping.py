"""Hostile names and metadata appear escaped, and cannot choose where files are written."""

from __future__ import annotations

from pathlib import Path

from brdfdb.jobs.report import build_report
from brdfdb.store import Store
from tests.conftest import make_measurement

HOSTILE = "<script>alert('x')</script>\"../../evil"


def test_script_in_name_and_metadata_is_escaped(tmp_path: Path) -> None:
    m = make_measurement(n=400, name=HOSTILE)
    m.metadata = {"SAMPLE_NAME": "<script>alert(1)</script>", "NOTE": "quote \" and ' and <b>bold</b>"}
    m.description = "<img src=x onerror=alert(2)>"
    with Store(tmp_path / "s.sqlite") as store:
        store.ingest(m)
        out = tmp_path / "site"
        result = build_report(store.path, store.names(), out)
    for page in [result.index, *result.pages]:
        assert page.resolve().is_relative_to(out.resolve())
        html = page.read_text(encoding="utf-8")
        assert "<script>alert" not in html
        assert "<img src=x" not in html and "<b>bold</b>" not in html
        assert "&lt;script&gt;alert" in html
    assert not (tmp_path / "evil").exists() and not (tmp_path.parent / "evil").exists()
