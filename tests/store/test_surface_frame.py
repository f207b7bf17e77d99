"""The store keeps each measurement's surface frame (schema step "surface frame", v7): the
isotropic flag, how it was decided and the tangent azimuth, in the catalogue and its checksum;
stores written before the step load as before (isotropic) and migrate to what their formats
tell. The v6 store is made by writing through this brdfdb, then taking the step's columns
away, stamping each row with the checksum of the columns left (the v6 code's checksum) and
setting the version back.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from brdfdb.store import Store, schema
from brdfdb.store.store import DamagedStoreError
from tests.conftest import make_measurement


def _measurements() -> list:
    iso = make_measurement(80, name="lab", seed=1)
    aniso = make_measurement(80, name="brushed", seed=2)
    aniso.isotropic, aniso.isotropy_basis, aniso.tangent_phi = False, "values", 0.25
    rgl_aniso = make_measurement(80, name="rgl_aniso", seed=3)
    rgl_aniso.source.format, rgl_aniso.metadata["isotropic"] = "rgl", "False"
    rgl_aniso.isotropic, rgl_aniso.isotropy_basis = False, "format"
    merl = make_measurement(80, name="merl", seed=4)
    merl.source.format, merl.isotropy_basis = "merl", "format"
    return [iso, aniso, rgl_aniso, merl]


def test_the_frame_round_trips_and_is_plain_sql(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        for m in _measurements():
            s.ingest(m)
        back = s.load("brushed")
        assert (back.isotropic, back.isotropy_basis, back.tangent_phi) == (False, "values", 0.25)
        assert s.load("lab").isotropic and s.load("lab").isotropy_basis == "assumed"
        assert s.verify().problems == []
    conn = sqlite3.connect(path)
    rows = dict(conn.execute("SELECT name, isotropic FROM measurements").fetchall())
    assert rows == {"lab": 1, "brushed": 0, "rgl_aniso": 0, "merl": 1}


def test_a_changed_flag_is_damage(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(_measurements()[1])
    conn = sqlite3.connect(path)
    conn.execute("UPDATE measurements SET isotropic = 1")
    conn.commit()
    conn.close()
    with Store(path, read_only=True) as s, pytest.raises(DamagedStoreError, match="catalogue entry"):
        s.load("brushed")


def _v6(path: Path) -> None:
    with Store(path) as s:
        for m in _measurements():
            s.ingest(m)
    conn = sqlite3.connect(path)
    for column in schema.FRAME_COLUMNS:
        conn.execute(f"ALTER TABLE measurements DROP COLUMN {column}")
    conn.execute("ALTER TABLE fits DROP COLUMN options_hash")  # v7's column: a v6 store has none
    for (mid,) in conn.execute("SELECT id FROM measurements").fetchall():
        schema.stamp_row(conn, mid)
    conn.execute("PRAGMA user_version = 6")
    conn.commit()
    conn.close()


def test_a_v6_store_loads_as_before_then_migrates_to_what_its_formats_tell(tmp_path: Path) -> None:
    path = tmp_path / "v6.sqlite"
    _v6(path)
    before = path.read_bytes()
    with Store(path, read_only=True) as s:
        assert s.version == 6 and s.verify().problems == []
        for name in s.names():  # everything was read as isotropic then
            m, entry = s.load(name), s.summary(name)
            assert (m.isotropic, m.isotropy_basis, m.tangent_phi) == (True, "unrecorded", 0.0)
            assert (entry.isotropic, entry.isotropy_basis) == (True, "unrecorded")
    assert path.read_bytes() == before
    with Store(path) as s:
        assert s.version == schema.SCHEMA_VERSION == schema.SURFACE_FRAME_VERSION == 8
        assert s.verify().problems == []
        frames = {n: (s.load(n).isotropic, s.load(n).isotropy_basis) for n in s.names()}
    assert frames == {"lab": (True, "unrecorded"), "brushed": (True, "unrecorded"),
                      "rgl_aniso": (False, "format"), "merl": (True, "format")}
    np.testing.assert_array_equal(Store(path, read_only=True).load("lab").angles,
                                  _measurements()[0].angles)
