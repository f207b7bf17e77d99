"""Typed records: fit records read from every stored version, written back, and their inverses."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.result import FitResult
from brdfdb.records import RECORD_VERSION, CatalogueEntry, FitRecord, FitWarning, ParamEstimate, Selection
from brdfdb.records.fit import VERSION_KEY
from brdfdb.store import Store
from tests.conftest import make_measurement

#: Records as the store held them before records were typed (tests/store/fixtures/README.md).
V1 = Path(__file__).resolve().parents[1] / "store" / "fixtures" / "fit_records_v1.json"


def _v1_texts() -> list[str]:
    return json.loads(V1.read_text())


def test_version_1_records_load_whole() -> None:
    """Every field of a record written before records were typed reads into FitRecord, and
    writing it back gives the same JSON (plus the version)."""
    for text in _v1_texts():
        stored = json.loads(text)
        rec = FitRecord.from_json(stored, fit_id=7)
        assert rec.version == 1 and rec.id == 7 and rec.extra == {}
        assert rec.model == stored["model"] and rec.error == stored["error"]
        assert rec.channels == tuple(stored["channels"]) and rec.n_params == len(stored["estimates"])
        assert all(isinstance(e, ParamEstimate) for e in rec.estimates)
        assert all(isinstance(w, FitWarning) and w.code != "legacy" for w in rec.warnings)
        assert rec.to_json() == {**stored, VERSION_KEY: RECORD_VERSION}
        assert list(rec.to_json())[:-1] == list(stored)  # the same key order


def test_version_1_selection_and_options() -> None:
    recs = [FitRecord.from_json(json.loads(t)) for t in _v1_texts()]
    selected = [r for r in recs if r.selected]
    assert [r.model for r in selected] == ["blinn1977:classic"]
    sel = selected[0].selection
    assert isinstance(sel, Selection) and sel.chosen == "blinn1977:classic" and sel.tolerance == 0.05
    assert set(sel.bic) == {r.model for r in recs if r.selection is not None}
    band = [r for r in recs if r.bands]
    assert len(band) == 1 and band[0].bands == (550.0,) and band[0].bands_option == "550"
    assert band[0].selection is None and band[0].mcmc is None
    assert all(r.noise_option == "auto" for r in recs)


def test_version_1_records_are_read_by_the_store(tmp_path) -> None:
    """A store holding today's records in its fits table (as written before) reads them as FitRecords."""
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(name="blue_plastic"))
        ids = [s.save_fit("blue_plastic", {"model": f"m{i}", "metric": "l2"}, {}) for i in range(4)]
    import sqlite3

    conn = sqlite3.connect(path)
    for fit_id, text in zip(ids, _v1_texts(), strict=True):
        conn.execute("UPDATE fits SET record = ? WHERE id = ?", (text, fit_id))
    conn.commit()
    conn.close()
    with Store(path, read_only=True) as s:
        recs = s.fits("blue_plastic")
        assert [r.id for r in recs] == ids and all(r.version == 1 for r in recs)
        want = [{**json.loads(t), VERSION_KEY: RECORD_VERSION} for t in _v1_texts()]
        assert [r.to_json() for r in recs] == want
        assert not s.verify().problems


def test_older_records_fill_their_defaults() -> None:
    """Fields added after a record was written take their defaults; sentences are read to codes."""
    rec = FitRecord.from_json({"model": "lambert1760:default", "metric": "l2", "error": 0.1,
                               "warnings": ["channel R has no valid samples: its colour parameters are not "
                                            "determined"], "old_key": [1, 2]})
    assert rec.n_negative == 0 and rec.prepare_s == 0.0 and rec.noise_option is None and rec.bands is None
    assert [w.code for w in rec.warnings] == ["empty-channel"]
    assert rec.extra == {"old_key": [1, 2]} and rec.to_json()["old_key"] == [1, 2]  # kept, not dropped


def test_a_newer_or_broken_record_is_refused() -> None:
    with pytest.raises(BrdfdbError, match="newer brdfdb"):
        FitRecord.from_json({"model": "m", "metric": "l2", VERSION_KEY: RECORD_VERSION + 1})
    with pytest.raises(BrdfdbError, match="model and a metric"):
        FitRecord.from_json({"metric": "l2"})


def test_key_order_names_every_field() -> None:
    from brdfdb.records.fit import _KEY_ORDER

    assert set(_KEY_ORDER) == {f.name for f in fields(FitRecord)} - {"extra", "id", "version"}


def test_fit_result_and_record_are_inverses() -> None:
    """FitResult.from_record undoes to_record (arrays included), and a record survives JSON."""
    m = make_measurement(n=300, name="x", seed=3)
    r = fit(m, "blinn1977:classic", FitOptions(uncertainty=False, seed=1))
    rec = r.to_record()
    back = FitResult.from_record(rec, r.arrays())
    assert back.to_record() == rec
    np.testing.assert_array_equal(back.trace, r.trace)
    assert back.params == r.params and back.error == r.error and back.warnings == r.warnings
    assert FitRecord.from_json(json.loads(json.dumps(rec.to_json()))) == rec
    assert rec.bands_option is None and rec.noise_option == FitOptions().noise


def test_non_finite_values_are_null_in_the_record_and_refused_raw(tmp_path) -> None:
    m = make_measurement(n=300, name="x", seed=3)
    r = fit(m, "lambert", FitOptions(uncertainty=False))
    r.ns_per_sample = float("nan")
    assert r.to_record().ns_per_sample is None
    with Store(tmp_path / "s.sqlite") as s:
        s.ingest(m)
        with pytest.raises(ValueError):
            s.save_fit("x", FitRecord(model="lambert1760:default", metric="l2", error=float("nan")), {})
        assert s.fits("x") == []


def test_selection_round_trip() -> None:
    from brdfdb.evaluation.select import Candidate, select

    sel = select([Candidate("a:x", 1.0, 1, 100), Candidate("b:y", 1.0, 3, 100)])
    assert sel.for_model("a:x").selected and not sel.for_model("b:y").selected
    assert Selection.from_json(sel.to_json()) == sel
    assert [w.code for w in sel.warnings["b:y"]] == ["no-better-than-simpler"]


def test_catalogue_entries(tmp_path) -> None:
    with Store(tmp_path / "s.sqlite") as s:
        s.ingest(make_measurement(name="b"))
        s.save_fit("b", {"model": "m", "metric": "l2"}, {})
        (entry,) = s.summaries()
    assert isinstance(entry, CatalogueEntry) and entry.name == "b" and entry.n_fits == 1
    assert entry.channel_names == ("R", "G", "B") and entry.wavelengths_nm is None
    out = entry.to_json()
    assert "id" not in out and out["channel_names"] == ["R", "G", "B"] and list(out)[-1] == "n_fits"
