"""``brdfdb export``: one material per target, a scene, and one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from brdfdb.cli.main import main


@pytest.mark.parametrize(("target", "ext"), [("mitsuba", ".xml"), ("json", ".json"), ("pbrt", ".pbrt")])
def test_export_one(store_path: Path, tmp_path: Path, target: str, ext: str,
                    capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / f"m{ext}"
    code = main(["export", "paper_white_rgb", "--to", target, "-o", str(out), "--store", str(store_path)])
    assert code == 0 and out.is_file()
    assert "error under l2" in capsys.readouterr().out


def test_export_scene(store_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    scene = tmp_path / "s.xml"
    scene.write_text('<scene version="3.0.0"><shape type="sphere"><ref id="brdfdb:paper_white_rgb"/>'
                     "</shape></scene>")
    code = main(["export", "--scene", str(scene), "-o", str(tmp_path / "out"), "--tolerance", "5%",
                 "--store", str(store_path)])
    assert code == 0 and (tmp_path / "out" / "s.xml").is_file()
    assert "paper_white_rgb: diffuse" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["export", "nosuch", "--to", "json", "-o", "x.json"],
    ["export", "paper_white_rgb", "--to", "json", "--model", "blinn1977", "-o", "x.json"],
    ["export", "paper_white_rgb", "-o", "x.json"],
])
def test_mistakes_are_one_line(store_path: Path, tmp_path: Path, argv: list[str],
                               capsys: pytest.CaptureFixture) -> None:
    argv = [a if a != "x.json" else str(tmp_path / a) for a in argv]
    assert main([*argv, "--store", str(store_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("brdfdb: ") and "\n" not in err


def test_spectral_fit_is_not_ranked_against_rgb(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A --bands 550 fit with a lower stored error and an RGB fit of the same model: export picks the
    RGB one (before: picked the 550 nm one, then refused it, even with --model)."""
    import json

    import numpy as np

    from brdfdb.store import Store
    from tests.export.conftest import record
    from tests.export.test_gate import GRAZING, MODEL, grazing_measurement

    path = tmp_path / "s.sqlite"
    with Store(path) as st:
        st.ingest(grazing_measurement())
        grey = {k: v[:1] if isinstance(v, list) else v for k, v in GRAZING.items()}
        spectral = record(MODEL, grey, 1e-6) | {"bands": [550.0], "channels": ["550 nm"]}
        st.save_fit("grazing_paint", spectral, {"trace": np.zeros((1, 3))})
        st.save_fit("grazing_paint", record(MODEL, GRAZING, 0.5), {"trace": np.zeros((1, 3))})
    for extra in ([], ["--model", MODEL]):
        out = tmp_path / "g.json"
        argv = ["export", "grazing_paint", "--to", "json", "-o", str(out), "--store", str(path), *extra]
        assert main(argv) == 0
        assert json.loads(out.read_text())["fit"]["channels"] == ["R", "G", "B"]
    assert "spectral" not in capsys.readouterr().err
