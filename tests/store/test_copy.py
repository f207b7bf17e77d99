"""brdfdb store copy: a whole store between SQLite and PostgreSQL, checked, all or nothing."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.errors import StoreError
from brdfdb.measurement import Channels
from brdfdb.store import open_store
from brdfdb.store.copy import copy_store, digests
from tests.conftest import make_measurement, store_state
from tests.store.backends import sql

RECORD = {"model": "lambert1760:default", "metric": "ngan2005", "error": 0.5, "params": {"kd": [0.1]}}


def _fill(location) -> None:
    """Two measurements (one spectral with its source file), an appended batch, fits with arrays."""
    with open_store(location) as s:
        data = b"the source file's bytes"
        s.ingest(make_measurement(name="a", data=data, channels=Channels.spectral([400, 410.5, 420])))
        s.ingest(make_measurement(name="b", seed=2))
        s.append_samples("b", make_measurement(name="b+", seed=3, n=40), {"plan": "test"})
        s.save_fit("a", RECORD, {"trace": np.arange(12.0).reshape(4, 3)})
        s.save_fit("b", dict(RECORD, error=0.25, model="phong1975:classic"), {})


def _copy(src, dst, overwrite=False):
    with open_store(src, read_only=True) as s, open_store(dst) as d:
        return copy_store(s, d, overwrite=overwrite)


def _digests(location):
    with open_store(location, read_only=True) as s:
        return digests(s._conn)


def test_sqlite_to_postgresql_and_back_is_exact(tmp_path, pg_url):
    src, back = tmp_path / "src.sqlite", tmp_path / "back.sqlite"
    _fill(src)
    outcome = _copy(src, pg_url)
    assert (outcome.measurements, outcome.fits, outcome.sources) == (2, 2, 1)
    _copy(pg_url, back)
    assert _digests(src) == _digests(pg_url) == _digests(back)
    assert store_state(back) == store_state(src)  # every row of every table, ids and times included
    with open_store(pg_url) as s:  # the server's id counters moved past the copied ids
        s.ingest(make_measurement(name="c", seed=9))
        assert s.summary("c").id == 3
        assert s.load("a").channels == Channels.spectral([400, 410.5, 420])


def test_postgresql_to_sqlite_and_back_is_exact(tmp_path, pg_server):
    from tests.store.backends import new_database

    src, again, mid = new_database(pg_server), new_database(pg_server), tmp_path / "mid.sqlite"
    _fill(src)  # written by the PostgreSQL backend itself
    _copy(src, mid)
    _copy(mid, again)
    assert _digests(src) == _digests(mid) == _digests(again)
    assert store_state(again) == store_state(src)


def test_non_empty_destination_is_refused_unless_overwrite(tmp_path, store_location):
    src = tmp_path / "src.sqlite"
    _fill(src)
    with open_store(store_location) as d:
        d.ingest(make_measurement(name="other", seed=7))
    before = store_state(store_location)
    with pytest.raises(StoreError, match="holds 1 measurements and 0 fits already"):
        _copy(src, store_location)
    assert store_state(store_location) == before
    _copy(src, store_location, overwrite=True)
    assert _digests(store_location) == _digests(src)


def test_damaged_source_is_not_copied(tmp_path, store_location):
    src = tmp_path / "src.sqlite"
    _fill(src)
    (data,) = sql(src, "SELECT data FROM sample_arrays WHERE name = 'values' AND measurement_id = 1")[0]
    sql_write(src, "UPDATE sample_arrays SET data = ? WHERE name = 'values' AND measurement_id = 1",
              (bytes([data[0] ^ 1]) + data[1:],))
    with open_store(store_location):
        pass
    before = store_state(store_location)
    with pytest.raises(StoreError, match="does not read back: measurement 'a': array 'values'"):
        _copy(src, store_location)
    assert store_state(store_location) == before


def sql_write(path, query, params):
    import sqlite3

    conn = sqlite3.connect(path)
    conn.execute(query, params)
    conn.commit()
    conn.close()


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_copy_and_its_one_line_errors(tmp_path, pg_url, capsys):
    src, dst = tmp_path / "src.sqlite", tmp_path / "dst.sqlite"
    _fill(src)
    code, out, err = run(capsys, "store", "copy", str(src), pg_url)
    assert code == 0, err
    assert out.split("\n")[0].startswith("copied 2 measurements and 2 fits (")
    code, out, err = run(capsys, "store", "copy", pg_url, str(dst))
    assert code == 0, err
    assert store_state(dst) == store_state(src)
    for args, expect in (((str(src), pg_url), "holds 2 measurements and 2 fits already"),
                         ((str(src), str(src)), "is the source store itself"),
                         ((str(tmp_path / "none.sqlite"), pg_url), "no such store"),
                         ((str(src), str(tmp_path / "no" / "x.sqlite")), "does not exist")):
        code, out, err = run(capsys, "store", "copy", *args)
        assert code == 1 and expect in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "no").exists()
