"""MERL .binary reader/writer on generated files (no real MERL file is in shared/data).

References: the layout and the scale factors are those of MERL's BRDFRead.cpp (dims int32
90 90 180, float64 R, G, B blocks, BRDF = raw * (1, 1.15, 1.66) / 1500); the grid is
brdfdb.grids, tested on its own in tests/test_grids.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import above_horizon, directions_to_angles
from brdfdb.grids import MERL_SIZE, merl_directions, merl_index, merl_solid_angle_weights
from brdfdb.io import merl
from brdfdb.measurement import Channels, Measurement, SourceInfo

DIMS = np.array([90, 90, 180], dtype="<i4").tobytes()


def _file(raw: np.ndarray, dims: bytes = DIMS) -> bytes:
    """A MERL file from a (3, MERL_SIZE) raw array."""
    return dims + np.ascontiguousarray(raw, dtype="<f8").tobytes()


@pytest.fixture(scope="module")
def raw_file() -> tuple[np.ndarray, bytes]:
    """Arbitrary raw doubles over many decades, 5% negative (several negative values)."""
    gen = np.random.default_rng(7)
    raw = np.exp(gen.uniform(-20, 10, (3, MERL_SIZE)))
    neg = gen.random(raw.shape) < 0.05
    raw[neg] = -gen.choice([1.0, 0.5, 1e-3], size=int(neg.sum()))
    return raw, _file(raw)


@pytest.fixture(scope="module")
def read_raw(raw_file) -> Measurement:
    return merl.read(raw_file[1], "dir/gen.binary")


def test_read_values_masks_and_grid(raw_file, read_raw):
    raw, _ = raw_file
    m = read_raw
    assert m.name == "gen" and m.grid == "merl" and m.channels == Channels.rgb()
    assert m.n_samples == MERL_SIZE
    expect = raw.T * np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])  # BRDFRead.cpp
    ok = (raw.T >= 0) & above_horizon(*merl_directions())[:, None]  # bins below the horizon: no BRDF
    np.testing.assert_array_equal(m.valid, ok)
    np.testing.assert_array_equal(m.values, np.where(ok, expect, 0.0))
    assert m.metadata["brdfdb.masked_count"] == str(int((~ok).sum()))
    assert 0 < int(m.metadata["merl.bins_below_horizon"]) < MERL_SIZE
    np.testing.assert_array_equal(m.angles, directions_to_angles(*merl_directions()))
    np.testing.assert_array_equal(m.weights, merl_solid_angle_weights())
    # the angles of sample k are the centre of bin k
    np.testing.assert_array_equal(merl_index(*m.directions()), np.arange(MERL_SIZE))


def test_write_read_exact_and_file_bytes_reproduced(read_raw):
    """The exact round trips: write->read gives back values and masks bit for bit, and the file
    written from them reads and writes back byte for byte (negative entries included)."""
    m = read_raw
    written = merl.write(m)
    m2 = merl.read(written, "w.binary")
    np.testing.assert_array_equal(m2.values, m.values)
    np.testing.assert_array_equal(m2.valid, m.valid)
    assert merl.write(m2) == written


def test_foreign_raw_entries_within_one_ulp(raw_file, read_raw):
    """An arbitrary file's raw doubles cannot all come back (x * s is not one-to-one on float64):
    the rewrite keeps every valid raw value to one unit in the last place, and writes -1 for the
    invalid ones."""
    raw, _ = raw_file
    back = np.frombuffer(merl.write(read_raw), dtype="<f8", offset=12).reshape(3, MERL_SIZE)
    ok = (raw >= 0) & above_horizon(*merl_directions())
    ulps = np.abs(back[ok] - raw[ok]) / np.spacing(raw[ok])
    assert ulps.max() <= 1
    np.testing.assert_array_equal(back[~ok], -1.0)


def test_values_from_scratch_round_trip_to_one_ulp(rng):
    """Values that did not come from a MERL file: write->read within one ulp, masks exact."""
    values = rng.uniform(0, 50, (MERL_SIZE, 3))
    valid = rng.random((MERL_SIZE, 3)) > 0.1
    values[~valid] = 0
    m = Measurement("s", merl._grid_angles(), values, valid, Channels.rgb(),
                    SourceInfo("s.binary", "merl"), grid="merl")
    m2 = merl.read(merl.write(m), "s.binary")
    above = above_horizon(*merl_directions())[:, None]
    np.testing.assert_array_equal(m2.valid, valid & above)
    np.testing.assert_allclose(m2.values, np.where(above, values, 0.0), rtol=2.0**-52, atol=0)


def test_sniff():
    assert merl.sniff(DIMS + b"\0" * 100)
    assert not merl.sniff(np.array([90, 90, 360], dtype="<i4").tobytes())
    assert not merl.sniff(b"VARS theta_i")


def _msg(data: bytes) -> str:
    with pytest.raises(FormatError) as exc:
        merl.read(data, "bad.binary")
    return str(exc.value)


def test_truncated_file(raw_file):
    data = raw_file[1]
    msg = _msg(data[:-1])
    assert msg.startswith(f"bad.binary: byte {len(data) - 1}:") and "truncated" in msg and "B block" in msg
    msg = _msg(data[: 12 + 8 * 100])
    assert "truncated" in msg and "R block" in msg
    assert _msg(DIMS[:7]).startswith("bad.binary: byte 7:")


def test_gigabyte_claim_refused_before_allocating():
    dims = np.array([100000, 100000, 100000], dtype="<i4").tobytes()
    msg = _msg(dims + b"\0" * 64)
    assert msg.startswith("bad.binary: byte 76:") and "(100000, 100000, 100000) (byte 0) claim" in msg


@pytest.mark.parametrize("dims, where, what", [
    ((45, 90, 360), "byte 0", "only the MERL grid (90, 90, 180)"),  # the right size, wrong grid
    ((90, 90, -180), "byte 0", "must be positive"),
    ((0, 90, 180), "byte 0", "must be positive"),
])
def test_bad_dimensions(dims, where, what):
    n = max(1, dims[0] * dims[1] * dims[2])
    data = np.array(dims, dtype="<i4").tobytes() + b"\0" * (24 * n if n > 1 else 24)
    msg = _msg(data)
    assert msg.startswith(f"bad.binary: {where}:") and what in msg, msg


def test_trailing_bytes_refused():
    data = _file(np.zeros((3, MERL_SIZE))) + b"xx"
    assert _msg(data).startswith(f"bad.binary: byte {12 + 24 * MERL_SIZE}:")


def test_write_resamples_scattered_data():
    """Two samples in one bin are averaged, one sample fills its bin, every other bin is -1."""
    grid = merl._grid_angles()
    bins = [1000, 1000, 777_777]
    angles = grid[bins]
    values = np.array([[1.0, 2.0, 3.0], [3.0, 4.0, 5.0], [0.5, 0.25, 0.125]])
    valid = np.array([[True, True, False], [True, True, True], [True, True, True]])
    m = Measurement("sc", angles, values, valid, Channels.rgb(), SourceInfo("sc.csv", "csv"))
    back = merl.read(merl.write(m), "sc.binary")
    np.testing.assert_allclose(back.values[1000], [2.0, 3.0, 5.0], rtol=1e-15)
    np.testing.assert_allclose(back.values[777_777], [0.5, 0.25, 0.125], rtol=1e-15)
    assert back.valid[[1000, 777_777]].all()
    assert back.n_masked == 3 * (MERL_SIZE - 2)


def test_write_refuses_spectral():
    m = Measurement("sp", np.zeros((1, 4)), np.zeros((1, 2)), np.ones((1, 2), bool),
                    Channels.spectral([500, 600]), SourceInfo("sp.astm", "astm"))
    with pytest.raises(BrdfdbError, match="linear RGB"):
        merl.write(m)
