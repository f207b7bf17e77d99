"""The report's warnings: each with its code, its text, and the plain words looked up by code.

Reference: garnet_red's Blinn-Phong fit collapses to n of about 8,400, a lobe of half-width 1.5
degrees on a measurement sampled every 5.9 degrees near the mirror direction (issue 10); the
fixture adds a sentence in the form of an older record, which must read as such.
"""

from __future__ import annotations

import html as html_lib
import re
from pathlib import Path

from brdfdb.records.warnings import kind


def _stability(built_site: Path) -> str:
    page = (built_site / "materials" / "garnet_red.html").read_text(encoding="utf-8")
    section = page[page.index('id="stability"'):page.index('id="renders"')]
    return html_lib.unescape(section)


def test_degenerate_lobe_is_in_the_report_with_code_and_advice(built_site: Path) -> None:
    text = _stability(built_site)
    assert "<code>lobe-narrower-than-spacing</code>" in text
    assert "gaps between the measured directions" in text and "What to do:" in text
    assert not re.search(r"\{[a-z_]+(:[^}]*)?\}", text), "an unfilled explanation template"


def test_old_records_warning_reads_as_legacy(built_site: Path) -> None:
    text = _stability(built_site)
    assert "chain shorter than 50 autocorrelation times: not converged" in text
    assert kind("legacy").explain.split(":")[0] in text
    assert "{'code'" not in text  # a dict is never printed as such
