"""Every reader under fuzzing: any bytes give a valid Measurement or a clean BrdfdbError.

2,000 mutated real files per reader with a fixed seed (``fuzzing.py``), property-based inputs
from hypothesis, and hand-made headers that claim absurd sizes. A longer run: ``make fuzz``.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb import io as bio
from brdfdb.errors import BrdfdbError
from brdfdb.io import astm, gonio_csv, merl, rgl
from tests.conftest import SHARED_DATA
from tests.reliability import fuzzing
from tests.reliability.budget import examples

#: Mutated inputs per reader in ``make test`` (the issue asks for at least 2,000).
N_INPUTS = 2000
SEED = 20261213

#: Hand-made headers must be refused while allocating less than this.
SMALL_ALLOCATION = 8 << 20


@pytest.fixture(scope="module")
def targets():
    if not SHARED_DATA.is_dir():
        pytest.skip(f"{SHARED_DATA} is not present")
    return fuzzing.targets(SHARED_DATA)


def _report(tally: fuzzing.Tally) -> str:
    return "\n".join(tally.crashes[:5])


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["astm", "csv", "rgl", "merl", "utia"])
def test_mutated_real_files(targets, fmt, tmp_path):
    kept: list[str] = []

    def keep(data: bytes, crash: str) -> None:  # the first crashing inputs, for reproduction
        if len(kept) < 5:
            path = tmp_path / f"crash{len(kept)}{bio.reader(fmt).EXTENSIONS[0]}"
            path.write_bytes(data)
            kept.append(f"{path}: {crash}")

    with fuzzing.coarse_rgl_grid(), np.errstate(all="ignore"):
        tally = fuzzing.fuzz(targets[fmt], N_INPUTS, SEED, keep=keep)
    assert tally.crashes == [], "\n".join(kept)
    assert tally.inputs == N_INPUTS
    # The mutations must reach both outcomes, or the fuzzer is not exploring the reader.
    assert tally.valid >= N_INPUTS // 100 and tally.refused >= N_INPUTS // 10
    assert len(tally.errors) >= 5


def test_rgl_mutants_on_the_full_native_grid(targets):
    """A few table mutants through the real (dense) native grid, not the coarse fuzzing one."""
    target = targets["rgl"]
    rng = np.random.default_rng(SEED)
    tally = fuzzing.Tally("rgl")
    for _ in range(12):
        data = fuzzing.overwrite_float(target.seeds[int(rng.integers(0, len(target.seeds)))], rng, [])
        with np.errstate(all="ignore"):
            fuzzing.run_one(target, data, tally, trace_memory=False)
    assert tally.crashes == []


def test_any_reader_given_another_formats_mutants(targets):
    """Auto-detection then the detected reader, on mutants of every format (as the CLI does)."""
    rng = np.random.default_rng(SEED + 1)
    pool = [(t, s) for t in targets.values() for s in t.seeds]
    for i in range(600):
        target, _ = pool[int(rng.integers(0, len(pool)))]
        data = fuzzing.mutate(target, rng)
        source = f"input{i}{['.bsdf', '.astm', '.csv', '.binary', '.txt', '', '.bin', '.exr'][i % 8]}"
        try:
            with fuzzing.hang_guard(), fuzzing.coarse_rgl_grid(), np.errstate(all="ignore"):
                fmt = bio.detect_format(data, source)
                m = bio.reader(fmt).read(data, source)
            fuzzing.check_measurement(m)
        except BrdfdbError:
            pass


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.binary(max_size=3000), fmt=st.sampled_from(["astm", "csv", "rgl", "merl", "utia"]))
def test_arbitrary_bytes(data, fmt):
    tally = fuzzing.Tally(fmt)
    target = fuzzing.Target(fmt, [b""], [], None)
    fuzzing.run_one(target, data, tally)
    assert tally.crashes == []


# ---------------------------------------------------------------------------------------------
# Structured text files from hypothesis: well-formed ones must read, the others be refused


_names = st.sampled_from(["theta_i", "phi_i", "theta_s", "phi_s", "theta_o", "phi_o", "theta_r",
                          "550nm", "R", "G", "B", "x", "theta_i_deg", "phi_s [rad]", "", "450 nm"])
_numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                     st.floats(-2, 2), st.sampled_from([0.0, -1.0, 1e-320, 1e300]))
_text = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=40)


@st.composite
def text_tables(draw):
    names = draw(st.lists(_names, min_size=1, max_size=8))
    rows = draw(st.lists(st.lists(_numbers, min_size=len(names), max_size=len(names)), max_size=6))
    header = draw(st.lists(st.tuples(st.from_regex(r"[A-Z_]{1,12}", fullmatch=True), _text), max_size=4))
    return names, rows, header


def _as_astm(names, rows, header) -> bytes:
    lines = [f"{k} {v}" for k, v in header] + [f"NUM_POINTS {len(rows)}", f"VARS {','.join(names)}", ""]
    lines += [",".join(repr(x) for x in row) for row in rows]
    return "\n".join(lines).encode("utf-8", "surrogatepass")


def _as_csv(names, rows, header) -> bytes:
    lines = [f"# {k.lower()}: {v}" for k, v in header] + [",".join(names)]
    lines += [",".join(repr(x) for x in row) for row in rows]
    return "\n".join(lines).encode("utf-8", "surrogatepass")


@settings(max_examples=examples(200), deadline=None)
@given(table=text_tables(), as_csv=st.booleans())
def test_structured_text_tables(table, as_csv):
    data = (_as_csv if as_csv else _as_astm)(*table)
    reader = gonio_csv if as_csv else astm
    try:
        with fuzzing.hang_guard():
            m = reader.read(data, "table.csv" if as_csv else "table.astm")
    except BrdfdbError as exc:
        assert "\n" not in str(exc)
        return
    fuzzing.check_measurement(m)


@settings(max_examples=examples(100), deadline=None)
@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
       theta=st.floats(0, 90), phi=st.floats(-180, 180))
def test_well_formed_rows_read_back_with_invalid_values_masked(values, theta, phi):
    data = (f"theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B\n{theta!r},0,{theta!r},{phi!r},"
            + ",".join(repr(v) for v in values) + "\n").encode()
    m = gonio_csv.read(data, "row.csv")
    fuzzing.check_measurement(m)
    raw = np.array(values)
    ok = np.isfinite(raw) & (raw >= 0)
    np.testing.assert_array_equal(m.valid[0], ok)
    np.testing.assert_array_equal(m.values[0][ok], raw[ok])


# ---------------------------------------------------------------------------------------------
# Headers that claim absurd sizes are refused before anything is allocated


def _refused_small(read, data: bytes) -> str:
    tracemalloc.start()
    try:
        with pytest.raises(BrdfdbError) as info:
            read(data)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < SMALL_ALLOCATION, f"{peak:,} bytes allocated to refuse {len(data)} bytes"
    return str(info.value)


@pytest.mark.parametrize("dims", [(10**4, 10**4, 10**4), (2**31 - 1, 2**31 - 1, 2**31 - 1),
                                  (90, 90, 2**31 - 1), (-90, -90, 180), (0, 90, 180)])
def test_merl_dimensions_claiming_huge_sizes(dims):
    data = np.array(dims, dtype="<i4").tobytes() + b"\x00" * 4096
    msg = _refused_small(lambda d: merl.read(d, "huge.binary"), data)
    assert "huge.binary: byte" in msg


def _field_header(name: bytes, shape: tuple[int, ...], code: int = 10, offset: int = 64) -> bytes:
    import struct

    return (struct.pack("<H", len(name)) + name + struct.pack("<HBQ", len(shape), code, offset)
            + struct.pack(f"<{len(shape)}Q", *shape))


@pytest.mark.parametrize("shape", [(10**12,), (10**6, 10**6), (2**64 - 1, 2**64 - 1), (0, 2**63),
                                   (10**12, 0), tuple([2] * 60), (3, 2**62)])
def test_rgl_fields_claiming_huge_shapes(shape):
    import struct

    data = rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", 1) + _field_header(b"vndf", shape) + b"\x00" * 256
    msg = _refused_small(lambda d: rgl.read(d, "huge.bsdf"), data)
    assert "huge.bsdf: byte" in msg


def test_rgl_field_count_claiming_billions():
    import struct

    data = rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", 2**32 - 1) + _field_header(b"x", (1,), 1, 20)
    assert "many.bsdf: byte" in _refused_small(lambda d: rgl.read(d, "many.bsdf"), data + b"\x00" * 64)
    assert "truncated" in _refused_small(lambda d: rgl.read(d, "many.bsdf"), data)


def test_astm_num_points_claiming_a_trillion_rows():
    data = b"NUM_POINTS 1000000000000\nVARS theta_i,phi_i,theta_s,phi_s,550nm\n\n0.1,0,0.1,3.1,0.5\n"
    assert "NUM_POINTS says 1000000000000" in _refused_small(lambda d: astm.read(d, "big.astm"), data)


def test_text_readers_with_one_huge_field_stay_small():
    """One 1 MB field among many must not make every field 1 MB wide (numpy fixed-width strings)."""
    rows = "\n".join("0.1,0,0.2,3.0,0.5" for _ in range(200))
    data = f"theta_i,phi_i,theta_o,phi_o,R\n0.1,0,0.2,3.0,{'9' * 1_000_000}x\n{rows}\n".encode()
    tracemalloc.start()
    with pytest.raises(BrdfdbError, match="expected a number"):
        gonio_csv.read(data, "wide.csv")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 40 * len(data)


@pytest.mark.parametrize("line", ["# " + " " * 20_000 + "x", "# k: a" + " " * 20_000 + "b",
                                  "#" + ":" * 20_000, "# " + "\t " * 10_000 + ":"])
def test_csv_long_comment_lines_do_not_hang(line):
    """Nested regex quantifiers over such a line once took minutes (cubic backtracking)."""
    data = f"{line}\ntheta_i,phi_i,theta_o,phi_o,R\n0.1,0,0.2,3.0,0.5\n".encode()
    with fuzzing.hang_guard():
        fuzzing.check_measurement(gonio_csv.read(data, "comment.csv"))


@pytest.mark.parametrize("field", ["9" * 50_000 + "x", "1" * 50_000, "1." + "0" * 50_000 + "e",
                                   "." + "5" * 50_000 + "e+"])
def test_long_number_fields_do_not_hang(field):
    data = f"VARS theta_i,phi_i,theta_s,phi_s,550nm\n0.1,0,0.1,3.1,{field}\n".encode()
    with fuzzing.hang_guard():
        try:
            fuzzing.check_measurement(astm.read(data, "long.astm"))
        except BrdfdbError as exc:
            assert "expected a number" in str(exc)
