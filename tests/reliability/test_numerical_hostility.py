"""Data a fit can hardly use: ``brdfdb fit`` fits with honest warnings or refuses clearly.

All zero, all masked, one sample, one incidence angle, only grazing samples, values over 18
decades. Whatever happens, a NaN or infinite number is never stored, and a refusal is one
clear line (not a Python exception's text).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.records import FitRecord
from brdfdb.store import Store
from tests import procs

MODELS = "lambert,phong,blinn-phong,cook-torrance"
N = 300

#: A Python exception's name in a message means an internal error leaked to the user.
EXCEPTION_TEXT = re.compile(r"\b[A-Z][a-zA-Z]*(Error|Exception|Warning)\b")


def _measurement(name: str, angles: np.ndarray, values: np.ndarray) -> Measurement:
    valid = np.isfinite(values) & (values >= 0)
    return Measurement(name=name, angles=angles, values=np.where(valid, values, 0.0), valid=valid,
                       channels=Channels.rgb(), source=SourceInfo(file_name=f"{name}.csv", format="csv",
                                                                  data=f"{name}.csv".encode()))


def _cases() -> dict[str, Measurement]:
    g = np.random.default_rng(20261213)

    def angles(theta_i=None, theta_o=None):
        return np.column_stack([g.uniform(0, 1.3, N) if theta_i is None else theta_i, np.zeros(N),
                                g.uniform(0, 1.3, N) if theta_o is None else theta_o,
                                g.uniform(-np.pi, np.pi, N)])

    grazing = np.radians(g.uniform(85, 89.9, (2, N)))
    return {
        "all_zero": _measurement("all_zero", angles(), np.zeros((N, 3))),
        "all_masked": _measurement("all_masked", angles(), np.where(g.random((N, 3)) < 0.5, np.nan, -1.0)),
        "one_sample": _measurement("one_sample", angles()[:1], np.full((1, 3), 0.3)),
        "one_incidence": _measurement("one_incidence", angles(theta_i=np.full(N, 0.5)),
                                      g.uniform(0.1, 1, (N, 3))),
        "only_grazing": _measurement("only_grazing", angles(*grazing), g.uniform(0.1, 1, (N, 3))),
        "decades": _measurement("decades", angles(), 10 ** g.uniform(-12, 6, (N, 3))),
    }


CASES = _cases()
#: Cases with no usable sample at all: refused.
REFUSED = {"all_masked", "only_grazing"}


@pytest.fixture(scope="module")
def hostile_store(tmp_path_factory):
    path = tmp_path_factory.mktemp("numeric") / "n.sqlite"
    with Store(path) as s:
        for m in CASES.values():
            s.ingest(m)
    return path


def _fit(path, name: str, capsys, *extra: str) -> tuple[int, str, str]:
    status = main(["fit", name, "--store", str(path), "--models", MODELS, "--refit", *extra])
    out = capsys.readouterr()
    return status, out.out, out.err


def _stored_numbers_are_finite(path, name: str) -> list[FitRecord]:
    with Store(path, read_only=True) as s:
        records = s.fits(name)
        for rec in records:
            json.dumps(rec.to_json(), allow_nan=False)  # raises on NaN or inf anywhere in the record
            for a in s.fit_arrays(rec.id).values():
                if a.dtype.kind == "f":
                    assert np.all(np.isfinite(a)), f"non-finite array stored for {rec.model}"
    return records


@pytest.mark.parametrize("name", sorted(CASES))
def test_fit_warns_or_refuses_clearly(hostile_store, name, capsys):
    status, out, err = _fit(hostile_store, name, capsys, "--no-uncertainty")
    records = _stored_numbers_are_finite(hostile_store, name)
    if name in REFUSED:
        assert status == 1 and records == []
        assert err.strip().count("\n") == 0 and err.startswith("brdfdb: ")
        failures = [line for line in out.splitlines() if "failed" in line]
        assert len(failures) == len(MODELS.split(","))
        for line in failures:
            assert name in line and "no valid samples" in line
            assert not EXCEPTION_TEXT.search(line), line
        return
    assert status == 0, err
    assert len(records) == len(MODELS.split(","))
    for rec in records:
        assert all(np.all(np.isfinite(v)) for v in rec.params.values())
        assert np.isfinite(rec.error)
        if name == "all_zero":
            assert rec.warnings, f"{rec.model}: no warning for all-zero data"


def test_fit_to_fewer_values_than_parameters_says_so(hostile_store, capsys):
    status, _, err = _fit(hostile_store, "one_sample", capsys, "--no-uncertainty")
    assert status == 0, err
    for rec in _stored_numbers_are_finite(hostile_store, "one_sample"):
        n_params = len(rec.estimates)
        if n_params > 3:
            said = any("determined" in w.text or "samples" in w.text for w in rec.warnings)
            assert said, (rec.model, rec.warnings)


@pytest.mark.slow
def test_uncertainty_on_all_zero_data_keeps_the_fit(hostile_store, capsys):
    with np.errstate(all="ignore"):
        status = main(["fit", "all_zero", "--store", str(hostile_store), "--models", "phong", "--refit"])
    out = capsys.readouterr()
    assert status == 0 and not EXCEPTION_TEXT.search(out.out + out.err), out
    assert len(_stored_numbers_are_finite(hostile_store, "all_zero")) >= 1


def test_a_nan_or_infinite_number_is_never_stored(hostile_store):
    with Store(hostile_store) as s:
        before = procs.count(hostile_store, "fits")
        for bad in (float("nan"), float("inf"), -float("inf")):
            record = {"model": "lambert1760:default", "metric": "l2", "params": {"kd": [bad, 0.5, 0.5]},
                      "error": 0.1}
            with pytest.raises(ValueError):
                s.save_fit("decades", record, {})
    assert procs.count(hostile_store, "fits") == before
