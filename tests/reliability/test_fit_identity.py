"""A fit belongs to the data it was made from: never saved onto a measurement replaced meanwhile.

The race is made deterministic by running the real fitter through a wrapper that changes the
store between the load and the save (the wrapper calls the real ``fit`` first, then the store
or the CLI, as another process would). The reference for "the right data" is the measurement
itself: a fit is kept exactly when the name still holds the arrays it was fitted to.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import brdfdb.jobs.fit_batch as batch
from brdfdb.cli.main import main
from brdfdb.errors import StoreError
from brdfdb.fit.fitter import FitOptions
from brdfdb.measurement import Measurement
from brdfdb.records import FitRecord
from brdfdb.store import Store
from tests import procs
from tests.conftest import make_measurement
from tests.reliability.budget import examples

OPTIONS = FitOptions(uncertainty=False)
MODEL = "lambert1760:default"
ASTM = sorted(Path("/work/shared/data/cornell_astm").glob("*.astm"))


def _state(path: Path, name: str) -> tuple | None:
    """What a name holds: its sample arrays, bytewise (None if the name is gone)."""
    with Store(path, read_only=True) as s:
        if name not in s.names():
            return None
        m = s.load(name)
        return tuple(np.ascontiguousarray(a).tobytes() for a in (m.angles, m.values, m.valid))


def _during_fit(monkeypatch: pytest.MonkeyPatch, action: Callable[[], None]) -> None:
    """Run ``action`` once, after the real fit of the first job and before its save."""
    real, done = batch.fit, []

    def fit_then_act(*args, **kwargs):
        result = real(*args, **kwargs)
        if not done:
            done.append(True)
            action()
        return result

    monkeypatch.setattr(batch, "fit", fit_then_act)


# Each change another process may make to "x" while it is fitted (x is make_measurement seed 1,
# read from the bytes X_FILE).
X_FILE = b"the file x was read from"


def _x() -> Measurement:
    return make_measurement(n=200, name="x", seed=1, data=X_FILE)


def _replace_other(s: Store) -> None:
    s.ingest(make_measurement(n=260, name="x", seed=2), replace=True)


def _replace_same_count(s: Store) -> None:  # same sample count, other values and bytes
    s.ingest(make_measurement(n=200, name="x", seed=3), replace=True)


def _replace_same_bytes(s: Store) -> None:  # identical: nothing changes, the fit is right
    assert s.ingest(_x(), replace=True).status == "unchanged"


def _replace_same_bytes_read_otherwise(s: Store) -> None:  # same sha256, other arrays (new reader)
    m = _x()
    assert s.ingest(replace(m, values=m.values * 2), replace=True).status == "replaced"


def _remove(s: Store) -> None:
    s.remove("x")


def _remove_and_add_other(s: Store) -> None:  # SQLite hands the freed id out again
    s.remove("x")
    s.ingest(make_measurement(n=200, name="x", seed=4))


def _remove_and_add_same(s: Store) -> None:
    s.remove("x")
    s.ingest(_x())


#: Where the fit is kept: the name still holds the same stored measurement. Removed and added
#: again with the same bytes, it is the same data, and it may get the same id in the same second
#: of ingest time (kept then), or not (refused): either is right.
KEPT = {"_replace_same_bytes": True, "_remove_and_add_same": None}
ACTIONS = [_replace_other, _replace_same_count, _replace_same_bytes, _replace_same_bytes_read_otherwise,
           _remove, _remove_and_add_other, _remove_and_add_same]


@pytest.fixture
def store_path(tmp_path: Path) -> Path:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=150, name="y", seed=9))
        s.ingest(_x())  # the last id: SQLite may reuse it
    return path


@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.parametrize("action", ACTIONS, ids=lambda a: a.__name__.strip("_"))
def test_fit_is_saved_only_onto_the_data_it_was_made_from(store_path: Path, monkeypatch, action,
                                                          jobs: int) -> None:
    before = _state(store_path, "x")

    def act() -> None:
        with Store(store_path) as s:
            action(s)

    _during_fit(monkeypatch, act)  # forked workers (--jobs 2) inherit the wrapper
    report = batch.run_batch(store_path, ["x"], [MODEL], OPTIONS, jobs=jobs)
    after = _state(store_path, "x")
    saved = bool(after is not None and _fits(store_path, "x"))
    if saved:  # the property: never onto other data
        assert after == before, action.__name__
    expected = KEPT.get(action.__name__, False)
    assert saved == expected or expected is None, (action.__name__, report.failures)
    if not saved:
        assert len(report.failures) == 1 and report.failures[0][0] == "x"
        reason = "removed" if after is None else "replaced"
        assert report.failures[0][1].startswith(f"x was {reason} while it was being fitted; fit not saved")
    else:
        assert not report.failures and len(report.rows) == 1


def _fits(path: Path, name: str) -> list[FitRecord]:
    with Store(path, read_only=True) as s:
        return s.fits(name)


def test_select_resave_is_refused_too(store_path: Path, monkeypatch) -> None:
    """Under --select every fit is saved a second time with the choice: refused after a replace."""
    _during_fit(monkeypatch, lambda: _with_store(store_path, _replace_other))
    report = batch.run_batch(store_path, ["x"], [MODEL, "blinn1977:classic"], OPTIONS, select=True)
    assert [m for m, _ in report.failures] == ["x"] and "replaced while" in report.failures[0][1]
    assert _fits(store_path, "x") == []


def _with_store(path: Path, action: Callable[[Store], None]) -> None:
    with Store(path) as s:
        action(s)


@pytest.mark.skipif(len(ASTM) < 2, reason="needs two ASTM files in /work/shared/data")
def test_cli_replace_during_cli_fit(tmp_path: Path, monkeypatch, capsys) -> None:
    """The case found: `ingest --replace --name x other.astm` (a real process) while `fit x` runs;
    the fit of the old file is not saved onto the new one, and the user is told to rerun."""
    store = tmp_path / "s.db"
    assert main(["ingest", "--name", "x", str(ASTM[0]), "--store", str(store)]) == 0
    capsys.readouterr()

    def replace_by_cli() -> None:
        r = subprocess.run([sys.executable, "-m", "brdfdb.cli.main", "ingest", "--replace", "--name", "x",
                            str(ASTM[1]), "--store", str(store)], capture_output=True, text=True,
                           env=procs.env(), timeout=procs.RUN_TIMEOUT_S)
        assert r.returncode == 0 and "replaced 'x'" in r.stdout, r.stderr

    _during_fit(monkeypatch, replace_by_cli)
    code = main(["fit", "x", "--models", "lambert", "--no-uncertainty", "--store", str(store)])
    out, err = capsys.readouterr()
    assert code == 1 and "1 fit(s) of 1 material(s) failed (x)" in err, err
    assert "x: failed: x was replaced while it was being fitted; fit not saved; rerun" in out, out
    assert _fits(store, "x") == []
    # and the rerun fits the new data
    monkeypatch.undo()
    assert main(["fit", "x", "--models", "lambert", "--no-uncertainty", "--store", str(store)]) == 0
    with Store(store, read_only=True) as s:
        (rec,) = s.fits("x")
        assert rec.n_samples <= s.summary("x").n_samples


# -- ingest --replace and the fits of the measurement it replaces -------------------------------

@pytest.mark.parametrize("n_fits", [0, 1, 2])
def test_replace_with_same_bytes_keeps_the_fits_and_says_so(tmp_path: Path, capsys, n_fits: int) -> None:
    store = tmp_path / "s.db"
    m = make_measurement(n=120, name="x", seed=1)
    with Store(store) as s:
        s.ingest(m)
        for i in range(n_fits):
            s.save_fit("x", {"model": f"m{i}", "metric": "l2", "error": 0.1}, {"a": np.arange(3.0)})
        state = s.identity("x"), s.fits("x")
        outcome = s.ingest(m, replace=True)
        assert (outcome.status, outcome.fits) == ("unchanged", n_fits)
        assert (s.identity("x"), s.fits("x")) == state


@pytest.mark.skipif(not ASTM, reason="needs an ASTM file in /work/shared/data")
def test_cli_replace_messages(tmp_path: Path, capsys) -> None:
    store = tmp_path / "s.db"
    base = ["--store", str(store)]
    assert main(["ingest", "--name", "x", str(ASTM[0]), *base]) == 0
    assert main(["fit", "x", "--models", "lambert,phong", "--no-uncertainty", *base]) == 0
    capsys.readouterr()
    assert main(["ingest", "--replace", "--name", "x", str(ASTM[0]), *base]) == 0
    out = capsys.readouterr().out
    assert "has the bytes stored already and reads the same; nothing replaced, its 2 fits kept" in out
    assert len(_fits(store, "x")) == 2
    if len(ASTM) > 1:
        assert main(["ingest", "--replace", "--name", "x", str(ASTM[1]), *base]) == 0
        out = capsys.readouterr().out
        assert "replaced 'x'" in out and "its 2 fits of the replaced data deleted" in out, out
        assert _fits(store, "x") == []


def test_replace_never_reuses_the_id(tmp_path: Path) -> None:
    """x is the last row: a delete-then-insert would give the new data the old id."""
    with Store(tmp_path / "s.db") as s:
        s.ingest(make_measurement(n=50, name="a", seed=5))
        s.ingest(make_measurement(n=50, name="x", seed=1))
        old = s.identity("x")
        s.ingest(make_measurement(n=50, name="x", seed=2), replace=True)
        assert s.identity("x").id != old.id
        assert s.names() == ["a", "x"] and s.integrity_check() == "ok"


# -- any sequence of store changes between load and save (hypothesis) ---------------------------

#: What another process may do meanwhile: (operation, seed). x starts as seed 1; y is another name.
_OPS = st.lists(st.tuples(st.sampled_from(["replace_x", "replace_x_scaled", "rm_x", "add_x", "add_y",
                                           "rm_y"]), st.integers(1, 3)), max_size=4)


@settings(max_examples=examples(60), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops=_OPS)
def test_save_after_any_changes_lands_only_on_the_loaded_data(tmp_path_factory, ops) -> None:
    path = tmp_path_factory.mktemp("ops") / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=40, name="x", seed=1))
        m, fitted = s.load_identified("x")
        same = True  # whether x has only ever held what was loaded, in the same row
        for op, seed in ops:
            same &= _apply(s, op, seed)
        try:
            s.save_fit("x", {"model": "m", "metric": "l2", "error": 0.0}, {"a": np.zeros(2)}, fitted=fitted)
            saved = True
        except StoreError as exc:
            assert str(exc).startswith(("x was replaced while it was being fitted; fit not saved",
                                        "x was removed while it was being fitted; fit not saved"))
            saved = False
        if saved:
            now = s.load("x")
            assert all(np.array_equal(getattr(now, k), getattr(m, k)) for k in ("angles", "values", "valid"))
        if same:
            assert saved
        assert s.integrity_check() == "ok"


def _apply(s: Store, op: str, seed: int) -> bool:
    """Do one change; False if it made x another row (or removed it)."""
    names = s.names()
    if op in ("replace_x", "replace_x_scaled"):
        m = make_measurement(n=40, name="x", seed=seed)
        if op == "replace_x_scaled":
            m = replace(m, values=m.values * 2)
        outcome = s.ingest(m, replace=True)
        return outcome.status in ("unchanged", "duplicate") if "x" in names else False
    if op == "rm_x":
        if "x" in names:
            s.remove("x")
        return False
    if op == "add_x":
        if "x" not in names:
            s.ingest(make_measurement(n=40, name="x", seed=seed))
            return False
        return True
    if op == "add_y" and "y" not in names:
        s.ingest(make_measurement(n=30, name="y", seed=seed + 10))
    if op == "rm_y" and "y" in names:
        s.remove("y")
    return True
