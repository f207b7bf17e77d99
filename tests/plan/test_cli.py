"""brdfdb plan and brdfdb ingest --into end to end, and every bad input of the issue: one line,
exit 1, the store unchanged."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.io import gonio_csv
from brdfdb.store import Store
from tests.conftest import make_measurement, store_state
from tests.plan.test_plan_csv import filled

SMALL = ["--theta-max", "60", "--phi-step", "45", "--theta-step", "15"]


@pytest.fixture
def store(fitted_store: Path, tmp_path: Path) -> Path:
    """A copy of the fitted store, for tests that write."""
    path = tmp_path / "s.sqlite"
    shutil.copy(fitted_store, path)
    return path


def test_plan_fill_ingest_refit_plan(store: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "next.csv"
    assert main(["plan", "paint", "--store", str(store), "--model", "cook-torrance", "--budget", "4",
                 "-o", str(out), *SMALL]) == 0
    text = capsys.readouterr().out
    assert "next 4 direction pairs" in text and "after / before" in text and "planning took" in text
    plan = gonio_csv.read(out.read_bytes(), str(out))
    with Store(store, read_only=True) as s:
        before = s.load("paint")
    # the lab "measures": here, the predicted values stand in for the instrument
    pred = np.array([[float(r.split(",")[k]) for k in (7, 10, 13)]
                     for r in out.read_text().splitlines() if r[:1].isdigit()])
    done = tmp_path / "measured.csv"
    done.write_text(filled(out.read_text(), pred))
    assert main(["ingest", "--store", str(store), str(done), "--into", "paint"]) == 0
    assert "4 samples appended" in capsys.readouterr().out
    with Store(store, read_only=True) as s:
        after = s.load("paint")
        batches = s.batches("paint")
        assert s.fits("paint") == []  # fits of the earlier data go with it
    assert after.n_samples == before.n_samples + 4
    assert np.array_equal(after.angles[:before.n_samples], before.angles)
    assert np.allclose(after.angles[before.n_samples:], plan.angles, atol=1e-12)
    assert [b["batch"] for b in batches] == [1] and batches[0]["first_sample"] == before.n_samples
    assert batches[0]["record"]["comments"]["plan_model"] == "cook_torrance1982:beckmann_schlick"
    assert main(["show", "paint", "--store", str(store)]) == 0
    assert "batch 1: 4 samples appended from measured.csv" in capsys.readouterr().out
    # convert writes what is stored now, not the first file
    conv = tmp_path / "all.csv"
    assert main(["convert", "paint", "--store", str(store), "--to", "csv", "-o", str(conv)]) == 0
    assert gonio_csv.read(conv.read_bytes(), "all.csv").n_samples == after.n_samples
    assert main(["fit", "--store", str(store), "paint", "--models", "lambert", "--mcmc-time", "1"]) == 0
    assert main(["plan", "paint", "--store", str(store), "--budget", "2", *SMALL]) == 0


def test_budget_zero_prints_the_map(fitted_store: Path, tmp_path: Path,
                                    capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "map.csv"
    assert main(["plan", "paint", "--store", str(fitted_store), "--budget", "0", "-o", str(out), *SMALL]) == 0
    text = capsys.readouterr().out
    assert "predicted sd of f" in text and "tells most" in text
    m = gonio_csv.read(out.read_bytes(), str(out))
    assert m.n_samples == 5 * (4 * 5 + 1)  # theta 0-60 every 15, phi 0-180 every 45, one pole


def reachable(tmp_path: Path, rows: str) -> Path:
    path = tmp_path / "reach.csv"
    path.write_text("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg\n" + rows)
    return path


@pytest.mark.parametrize(("args", "match"), [
    (["paint", "--budget", "3", "--reachable", "{reach2}"], "--budget 3 is more than the 2 candidate"),
    (["bare", "--budget", "2", *SMALL], "bare: the lambert1760:default fit has no posterior"),
    (["paint", "--budget", "1", "--reachable", "{empty}"], "reach.csv: no direction pairs after the header"),
    (["paint", "--budget", "1", "--reachable", "{below}"], r"reach.csv: line 2, column 1 \(theta_i_deg\)"),
    (["paint", "--budget", "-1"], "--budget -1"),
    (["paint", "--budget", "1", "--model", "ggx"], "paint: no walter2007:ggx_conductor fit"),
    (["nothing", "--budget", "1"], "no measurement named 'nothing'"),
])
def test_bad_plan_inputs(fitted_store: Path, tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str],
                         match: str) -> None:
    files = {"reach2": "10,0,10,180\n20,0,20,180\n", "empty": "", "below": "95,0,10,0\n"}
    args = [a.format(**{k: reachable(tmp_path, v) for k, v in files.items() if "{" + k + "}" == a})
            if a.startswith("{") else a for a in args]
    state = store_state(fitted_store)
    assert main(["plan", "--store", str(fitted_store), *args]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("brdfdb: ") and "\n" not in err and "Traceback" not in err
    assert __import__("re").search(match, err), err
    assert store_state(fitted_store) == state


def test_bad_ingest_into_leaves_the_store(store: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    unfilled = tmp_path / "next.csv"
    assert main(["plan", "paint", "--store", str(store), "--budget", "2", "-o", str(unfilled), *SMALL]) == 0
    other = tmp_path / "other.csv"
    other.write_bytes(gonio_csv.write(make_measurement(5, name="other")))
    capsys.readouterr()
    state = store_state(store)
    # line 10: the plan's 8 comment lines, its header, then the first row
    cases = [([str(unfilled), "--into", "paint"], "next.csv: line 10: no measured value"),
             ([str(other), "--into", "nothing"], "no measurement named 'nothing'"),
             ([str(unfilled), "--into", "paint", "--replace"], "--into appends"),
             ([str(tmp_path / "missing.csv"), "--into", "paint"], "missing.csv")]
    for args, match in cases:
        assert main(["ingest", "--store", str(store), *args]) == 1
        err = capsys.readouterr().err.strip()
        assert err.startswith("brdfdb: ") and "\n" not in err and match in err, err
        assert store_state(store) == state
    # the same filled bytes twice: the second is refused
    done = tmp_path / "done.csv"
    done.write_text(filled(unfilled.read_text(), np.full((2, 3), 0.1)))
    assert main(["ingest", "--store", str(store), str(done), "--into", "paint"]) == 0
    state = store_state(store)
    assert main(["ingest", "--store", str(store), str(done), "--into", "paint"]) == 1
    assert "appended to 'paint' already (batch 1" in capsys.readouterr().err
    assert store_state(store) == state


def test_error_objective_from_the_command_line(fitted_store: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "next.csv"
    assert main(["plan", "paint", "--store", str(fitted_store), "--model", "cook-torrance", "--budget", "3",
                 "--objective", "error", "-o", str(out), *SMALL]) == 0
    assert "objective error" in capsys.readouterr().out
    assert "# plan_objective: error" in out.read_text()
    assert gonio_csv.read(out.read_bytes(), str(out)).n_samples == 3
