"""brdfdb report on the command line: its errors and its output."""

from __future__ import annotations

import re
from pathlib import Path

from brdfdb.cli.main import main


def test_needs_names_or_all(tmp_path: Path, capsys) -> None:
    assert main(["report", "--store", str(tmp_path / "s.sqlite"), "-o", str(tmp_path / "r")]) == 1
    assert "NAMES or --all" in capsys.readouterr().err


def test_unknown_name_is_one_line_error(report_store: Path, tmp_path: Path, capsys) -> None:
    code = main(["report", "--store", str(report_store), "nosuch", "-o", str(tmp_path / "r")])
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("brdfdb: ") and "nosuch" in err
    assert not (tmp_path / "r").exists()


def test_report_writes_site_and_prints_its_path(report_store: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "r"
    assert main(["report", "--store", str(report_store), "garnet_red", "-o", str(out)]) == 0
    assert (out / "index.html").is_file() and (out / "materials" / "garnet_red.html").is_file()
    printed = capsys.readouterr().out
    assert "index.html" in printed
    assert "written 1/1: garnet_red" in printed  # materials done / total, not a bare spinner


def test_exports_are_written_and_linked(report_store: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert main(["report", "--store", str(report_store), "garnet_red", "--exports", "--jobs", "1",
                 "-o", str(out)]) == 0
    html = (out / "materials" / "garnet_red.html").read_text(encoding="utf-8")
    links = re.findall(r'href="(garnet_red/export/[^"]+)"', html)
    assert any(link.endswith(".xml") for link in links) and any(link.endswith(".json") for link in links)
    for link in links:
        assert (out / "materials" / link).is_file(), link
