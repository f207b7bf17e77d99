"""Mutation fuzzing of the readers: seeds, mutators, and the contract every input must meet.

The contract (issue "Reliability and security"): a reader given any bytes returns a valid
Measurement or raises a BrdfdbError, never another exception, never hangs, and never allocates
more than the file's size (plus the fixed size of its output grid) can justify.

Used by ``test_fuzz_readers.py`` (2,000 inputs per reader, fixed seed, part of ``make test``)
and by ``fuzz_long.py`` (``make fuzz``). Seeds are the real files in ``../shared/data``, cut
short where the reader's cost grows with the file (ASTM, CSV) so that many inputs run per
second, and synthetic files for formats without a real sample (MERL).
"""

from __future__ import annotations

import re
import signal
import struct
import tracemalloc
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfdb import io as bio
from brdfdb.errors import BrdfdbError
from brdfdb.io import astm, gonio_csv, merl, rgl, utia
from brdfdb.measurement import Channels, Measurement, SourceInfo

#: Data rows kept from each real ASTM file: parsing cost grows with rows, the header and row
#: syntax (what mutations attack) are all there in the first rows.
SEED_ROWS = 40

#: A single input running longer than this is a hang (generous: the slowest seed takes ~0.2 s).
HANG_SECONDS = 20.0

#: Allocation allowed per input byte, on top of the reader's fixed output budget. Text readers
#: turn every field into Python strings and lists (~60 bytes each for a few bytes of text).
BYTES_PER_INPUT_BYTE = {"astm": 400, "csv": 400, "rgl": 16, "merl": 16, "utia": 16}

#: Fixed budget per reader: what its output grid needs whatever the file says (MERL: 1.46 M bins
#: x (4 angles + 3 values + weights) float64 + mask, with temporaries).
FIXED_BUDGET = {"astm": 32 << 20, "csv": 32 << 20, "rgl": 96 << 20, "merl": 640 << 20,
                "utia": 64 << 20}  # UTIA: 82,944 samples x (angles, values, weights) and the decoded planes

INTERESTING_INTS = [0, 1, 2, 3, 7, 8, 11, 12, 255, 256, 0x7FFF, 0xFFFF, 0x10000, 0x7FFFFFFF,
                    0xFFFFFFFF, 10**12, 2**62, 2**63 - 1, 2**64 - 1]
INTERESTING_FLOATS = [0.0, -0.0, -1.0, 1e-320, 1e-12, 1e6, 1e308, float("inf"), float("-inf"),
                      float("nan"), np.pi / 2, np.pi, 2 * np.pi, 90.0, 180.0, 360.0]
INTERESTING_TOKENS = ["nan", "-nan", "inf", "-inf", "Infinity", "1e309", "-1", "0", "-0", "1e-320",
                      "99999999999999999999", "1_0", "0x10", "", " ", ",", ",,", "1e", ".", "-", "+",
                      "9" * 400, "\x00", "\x1b[31m", "é", "\ufeff", "١٢٣", "'", '"', "#", ";", "\t",
                      "VARS", "NUM_POINTS 1000000000000", "NUM_POINTS -1", "theta_i", "R,G,B",
                      "# units: degrees", "# units: radians", "# values: brdf_cos", "deg", "rad"]


# ---------------------------------------------------------------------------------------------
# Seeds


def _cut_astm(data: bytes, rows: int) -> bytes:
    """An ASTM file cut to its header and first ``rows`` data rows (NUM_POINTS adjusted)."""
    lines = data.decode("latin-1").splitlines()
    head = next(i for i, line in enumerate(lines) if line[:1].isdigit())
    kept = lines[:head] + lines[head:head + rows]
    text = "\n".join(re.sub(r"^NUM_POINTS\s+\d+", f"NUM_POINTS {rows}", line) for line in kept)
    return (text + "\n").encode("latin-1")


def astm_seeds(shared_data: Path) -> list[bytes]:
    paths = sorted((shared_data / "cornell_astm").glob("*.astm"))
    return [_cut_astm(p.read_bytes(), SEED_ROWS) for p in paths]


def csv_seeds(shared_data: Path) -> list[bytes]:
    """Real Cornell data written as CSV (degrees, comments) plus hand-made dialects."""
    seeds = [gonio_csv.write(astm.read(s, "seed.astm")) for s in astm_seeds(shared_data)[:2]]
    seeds.append(
        b"# sample_name: red paint\n# units: degrees\n# values: brdf_cos\n"
        b"theta_i;phi_i;theta_o;phi_o;R;G;B\n30;0;30;180;0.51;0.42;0.33\n45;0;10;0;0.1;0.2;0.3\n"
        b"60;0;89.9;90;1e-3;nan;-1\n0;0;90;180;1;1;1\n")
    seeds.append(
        b"theta_i [rad]\tphi_i [rad]\ttheta_s [rad]\tphi_s [rad]\t550nm\t450 nm\n"
        b"0.1\t0\t0.2\t3.14159\t0.3\t0.2\n1.5\t0\t1.5\t0\t1e6\t1e-12\n")
    return seeds


def rgl_seeds(shared_data: Path) -> list[bytes]:
    return [p.read_bytes() for p in sorted((shared_data / "rgl_epfl").glob("*.bsdf"))]


def merl_small_seeds() -> list[bytes]:
    """MERL-like files whose dimensions agree with their size, on grids other than 90x90x180."""
    seeds = []
    for dims in [(1, 1, 1), (2, 3, 4), (90, 90, 1), (1, 90, 180)]:
        n = dims[0] * dims[1] * dims[2]
        seeds.append(np.array(dims, dtype="<i4").tobytes() + np.full(3 * n, 0.5).tobytes())
    return seeds


def merl_seeds(seed: int = 7) -> list[bytes]:
    """A synthetic MERL file (no real one is shared): random values with some invalid bins."""
    gen = np.random.default_rng(seed)
    n = merl.MERL_SIZE
    values = np.abs(gen.normal(0.2, 0.1, (n, 3)))
    valid = gen.random((n, 3)) > 0.01
    m = Measurement(name="seed", angles=merl._grid_angles(), values=np.where(valid, values, 0.0),
                    valid=valid, channels=Channels.rgb(),
                    source=SourceInfo(file_name="seed.binary", format="merl"), grid="merl")
    return [merl.write(m)]


def utia_seeds() -> list[bytes]:
    """UTIA EXR files (no real one is shared) of a smooth anisotropic-looking BRDF, in several
    pixel types and compressions: the header and chunk table are what mutations attack."""
    def brdf(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        lobe = 0.2 + 0.1 * wi[:, :1] * wo[:, :1] + 0.05 * np.abs(wi[:, 1:2])
        return lobe * np.array([1.0, 0.8, 0.6])

    import OpenEXR

    values = np.frombuffer(utia.tabulate(brdf, "raw"), "<f8").reshape(3, utia.SIDE, utia.SIDE)
    seeds = []
    for dtype, compression in ((np.float32, "ZIP_COMPRESSION"), (np.float16, "PIZ_COMPRESSION"),
                               (np.float32, "NO_COMPRESSION"), (np.float16, "RLE_COMPRESSION")):
        import io as _io

        buf = _io.BytesIO()
        chans = {c: np.ascontiguousarray(values[k], dtype=dtype) for k, c in enumerate("RGB")}
        header = {"compression": getattr(OpenEXR, compression), "type": OpenEXR.scanlineimage}
        with OpenEXR.File(header, chans) as f:
            f.write(buf)
        seeds.append(buf.getvalue())
    return seeds


# ---------------------------------------------------------------------------------------------
# Mutators: each takes (data, rng, seeds) and returns new bytes


Rng = np.random.Generator
Mutator = Callable[[bytes, Rng, list[bytes], "int | None"], bytes]


def _pos(data: bytes, rng: np.random.Generator, head: int | None = None) -> int:
    """A position, biased to the first ``head`` bytes (headers) half of the time."""
    n = max(len(data), 1)
    if head is not None and rng.random() < 0.5:
        return int(rng.integers(0, min(head, n)))
    return int(rng.integers(0, n))


def flip_bits(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 9))):
        if b:
            b[_pos(b, rng, head)] ^= 1 << int(rng.integers(0, 8))
    return bytes(b)


def set_bytes(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        if b:
            b[_pos(b, rng, head)] = int(rng.choice([0, 0xFF, 0x7F, 0x80, 0x0A, 0x2C, 0x20, 0x2E, 0x2D]))
    return bytes(b)


def truncate(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    return data[:_pos(data, rng, head)]


def extend(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    extra = rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
    return data + extra


def delete_chunk(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    i = _pos(data, rng, head)
    return data[:i] + data[i + int(rng.integers(1, 64)):]


def duplicate_chunk(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    i = _pos(data, rng, head)
    j = min(len(data), i + int(rng.integers(1, 256)))
    return data[:j] + data[i:j] + data[j:]


def splice(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    other = seeds[int(rng.integers(0, len(seeds)))]
    i, j = _pos(data, rng, head), _pos(other, rng, head)
    return data[:i] + other[j:]


def overwrite_int(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    """An interesting u8/u16/u32/u64 (little-endian) written over header bytes."""
    fmt = str(rng.choice(["<B", "<H", "<I", "<Q", "<i", "<q"]))
    value = int(rng.choice(INTERESTING_INTS))
    size = struct.calcsize(fmt)
    lo, hi = {"<B": (0, 255), "<H": (0, 0xFFFF), "<I": (0, 0xFFFFFFFF), "<Q": (0, 2**64 - 1),
              "<i": (-2**31, 2**31 - 1), "<q": (-2**63, 2**63 - 1)}[fmt]
    value = min(max(value if rng.random() < 0.8 else -value, lo), hi)
    i = _pos(data, rng, head)
    return data[:i] + struct.pack(fmt, value) + data[i + size:]


def overwrite_float(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    """An interesting float32/float64 over an aligned position (table values)."""
    fmt = str(rng.choice(["<f", "<d"]))
    size = struct.calcsize(fmt)
    i = (_pos(data, rng, None) // size) * size
    with np.errstate(over="ignore"):  # 1e308 as float32 is inf: one more interesting value
        value = np.array(rng.choice(INTERESTING_FLOATS), dtype="<f4" if fmt == "<f" else "<f8")
    return data[:i] + value.tobytes() + data[i + size:]


def replace_token(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    """A text field (between delimiters) replaced by an interesting token."""
    text = data.decode("latin-1")
    spans = [m.span() for m in re.finditer(r"[^,;\t\n ]+", text)]
    if not spans:
        return data
    if head is not None and rng.random() < 0.5:
        spans = [s for s in spans if s[0] < head] or spans
    a, b = spans[int(rng.integers(0, len(spans)))]
    token = str(rng.choice(INTERESTING_TOKENS))
    return (text[:a] + token + text[b:]).encode("utf-8", "surrogatepass")


def shuffle_lines(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    """Lines deleted, duplicated or swapped (header lines first, half of the time)."""
    lines = data.split(b"\n")
    if len(lines) < 2:
        return data
    limit = len(lines) if head is None or rng.random() < 0.5 else min(len(lines), 30)
    i, j = (int(x) for x in rng.integers(0, limit, 2))
    op = int(rng.integers(0, 3))
    if op == 0:
        del lines[i]
    elif op == 1:
        lines.insert(i, lines[j])
    else:
        lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines)


def long_field(data: bytes, rng: Rng, seeds: list[bytes], head: int | None = None) -> bytes:
    """A very long header value or row (long strings must not blow up anything)."""
    i = _pos(data, rng, head)
    filler = bytes([int(rng.choice(list(b"a9,.-\t ")))]) * int(rng.integers(1000, 100_000))
    return data[:i] + filler + data[i:]


TEXT_MUTATORS: list[Mutator] = [flip_bits, set_bytes, truncate, delete_chunk, duplicate_chunk, splice,
                                replace_token, replace_token, replace_token, shuffle_lines, shuffle_lines,
                                long_field, extend]
BINARY_MUTATORS: list[Mutator] = [flip_bits, set_bytes, truncate, extend, delete_chunk, duplicate_chunk,
                                  splice, overwrite_int, overwrite_int, overwrite_int, overwrite_float,
                                  overwrite_float]


@dataclass(frozen=True)
class Target:
    """One reader under fuzzing: its seeds, mutators and where its header ends."""

    fmt: str
    seeds: list[bytes]
    mutators: list[Mutator]
    head: int | None  # bytes considered header (mutations biased there)
    options: dict = field(default_factory=dict)
    fixup: Callable[[bytes], bytes] | None = None  # applied to half the inputs (see mutate)
    big_seed: bytes | None = None  # a large seed mutated in place only (values), now and then
    big_share: float = 0.0


def targets(shared_data: Path) -> dict[str, Target]:
    merl_full = merl_seeds()[0]
    rgl_head = rgl.parse_tensor_file(rgl_seeds(shared_data)[0], "seed").fields["version"].offset
    return {
        "astm": Target("astm", astm_seeds(shared_data), TEXT_MUTATORS, head=1400, fixup=fix_num_points),
        "csv": Target("csv", csv_seeds(shared_data), TEXT_MUTATORS, head=300),
        "rgl": Target("rgl", rgl_seeds(shared_data), BINARY_MUTATORS, head=rgl_head),
        # A full-size MERL input costs a full grid read (0.1 s) and each copy of its 14.6 MB
        # some 50 ms: most inputs attack dimensions and length on small files, a few the values.
        "merl": Target("merl", [*merl_small_seeds(), merl_full[:4096]], BINARY_MUTATORS,
                       head=merl.HEADER_BYTES, big_seed=merl_full, big_share=0.02),
        # The raw form is a fixed size of values: its mutants are mostly a wrong size or a NaN.
        "utia": Target("utia", utia_seeds(), BINARY_MUTATORS, head=400,
                       big_seed=utia.tabulate(lambda wi, wo: np.full((len(wi), 3), 0.3), "raw"),
                       big_share=0.05),
    }


@contextmanager
def coarse_rgl_grid(theta_step_deg: float = 10.0, phi_step_deg: float = 30.0) -> Iterator[None]:
    """RGL files are evaluated on a coarser native outgoing grid while fuzzing.

    The parsing and evaluation code is the same; only the number of outgoing directions per
    incidence drops (16,200 -> 108), which makes an input ~50 times cheaper.
    """
    saved = rgl.NATIVE_THETA_O_STEP_DEG, rgl.NATIVE_PHI_O_STEP_DEG
    rgl.NATIVE_THETA_O_STEP_DEG, rgl.NATIVE_PHI_O_STEP_DEG = theta_step_deg, phi_step_deg
    try:
        yield
    finally:
        rgl.NATIVE_THETA_O_STEP_DEG, rgl.NATIVE_PHI_O_STEP_DEG = saved


def mutate(target: Target, rng: np.random.Generator) -> bytes:
    """One input: a seed with 1 to 4 stacked mutations."""
    if target.big_seed is not None and rng.random() < target.big_share:
        return _mutate_values_in_place(target.big_seed, rng)
    data = target.seeds[int(rng.integers(0, len(target.seeds)))]
    for _ in range(int(rng.integers(1, 5))):
        mutator = target.mutators[int(rng.integers(0, len(target.mutators)))]
        data = mutator(data, rng, target.seeds, target.head)
    if target.fixup is not None and rng.random() < 0.5:
        data = target.fixup(data)
    return data


def fix_num_points(data: bytes) -> bytes:
    """NUM_POINTS set to the number of row-like lines, so that mutants get past that check."""
    text = data.decode("latin-1")
    rows = len(re.findall(r"^\s*[-+.\d]", text, re.MULTILINE))
    text = re.sub(r"^NUM_POINTS\s+\S+", f"NUM_POINTS {rows}", text, count=1, flags=re.MULTILINE)
    return text.encode("latin-1")


def _mutate_values_in_place(seed: bytes, rng: np.random.Generator) -> bytes:
    """Interesting float64 values (NaN, inf, huge, negative...) over a copy of a large seed."""
    b = bytearray(seed)
    for _ in range(int(rng.integers(1, 64))):
        i = 4 + 8 * int(rng.integers(1, (len(b) - 4) // 8))  # float64 slots after a 12-byte header
        b[i:i + 8] = struct.pack("<d", float(rng.choice(INTERESTING_FLOATS)))
    return bytes(b)


# ---------------------------------------------------------------------------------------------
# The contract


class HangError(Exception):
    """An input ran longer than HANG_SECONDS."""


@contextmanager
def hang_guard(seconds: float = HANG_SECONDS) -> Iterator[None]:
    def on_alarm(signum: int, frame: object) -> None:
        raise HangError(f"input ran longer than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def check_measurement(m: Measurement) -> None:
    """Everything a reader promises about a Measurement it returns.

    theta is at most 90 degrees for samples read from a file's own angles; a regular grid (MERL's
    half/difference bins) also has bins below the horizon, with polar angles up to 180 degrees.
    """
    assert isinstance(m, Measurement)
    n, c = m.values.shape
    assert n >= 1 and c >= 1 and len(m.channels) == c
    assert m.angles.shape == (n, 4) and m.valid.shape == (n, c) and m.valid.dtype == bool
    assert np.all(np.isfinite(m.angles)), "non-finite angle"
    theta_max = np.pi if m.grid == "merl" else np.pi / 2
    theta = m.angles[:, [0, 2]]
    assert np.all((theta >= 0) & (theta <= theta_max + 1e-9)), "theta out of range"
    assert np.all(np.isfinite(m.values)), "non-finite value stored"
    # RGL's RGB tables go below 0 out of gamut and are kept as the file has them (as Mitsuba
    # reads them); every other format's negatives are invalid entries.
    assert m.source.format == "rgl" or np.all(m.values >= 0), "negative value stored"
    assert not np.any(m.values[~m.valid]), "masked entry is not 0"
    if m.weights is not None:
        assert m.weights.shape == (n,) and np.all(np.isfinite(m.weights)) and np.all(m.weights >= 0)
    for k, v in m.metadata.items():
        assert isinstance(k, str) and isinstance(v, str)


def error_kind(exc: BaseException) -> str:
    """An error's message without its numbers and quoted text: distinct kinds, not instances."""
    text = str(exc).split(": ", 1)[-1]
    text = re.sub(r"'[^']*'|\"[^\"]*\"|b'[^']*'", "'…'", text)
    return f"{type(exc).__name__}: {re.sub(r'[-+]?[0-9][0-9.,e+-]*', '#', text)[:90]}"


@dataclass
class Tally:
    """Figures of one fuzz run of one reader."""

    fmt: str
    inputs: int = 0
    valid: int = 0
    errors: Counter = field(default_factory=Counter)
    crashes: list[str] = field(default_factory=list)
    peak_ratio: float = 0.0  # largest (traced peak bytes) / (allowed bytes)

    @property
    def refused(self) -> int:
        return sum(self.errors.values())


def run_one(target: Target, data: bytes, tally: Tally, trace_memory: bool = True) -> None:
    """Feed one input to a reader and record the outcome; a broken contract goes to crashes."""
    tally.inputs += 1
    source = f"fuzz{bio.reader(target.fmt).EXTENSIONS[0]}"
    allowed = FIXED_BUDGET[target.fmt] + BYTES_PER_INPUT_BYTE[target.fmt] * len(data)
    if trace_memory:
        tracemalloc.start()
    try:
        with hang_guard():
            m = bio.reader(target.fmt).read(data, source, **target.options)
        check_measurement(m)
        tally.valid += 1
    except BrdfdbError as exc:
        tally.errors[error_kind(exc)] += 1
        if "\n" in str(exc):
            tally.crashes.append(f"multi-line error message: {exc!r}"[:300])
    except Exception as exc:  # anything else breaks the contract
        tally.crashes.append(f"{type(exc).__name__}: {exc}"[:300])
    finally:
        if trace_memory:
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            tally.peak_ratio = max(tally.peak_ratio, peak / allowed)
            if peak > allowed:
                tally.crashes.append(f"allocated {peak:,} bytes for a {len(data):,}-byte input "
                                     f"(allowed {allowed:,})")


def fuzz(target: Target, n: int, seed: int, trace_memory: bool = True,
         keep: Callable[[bytes, str], None] | None = None) -> Tally:
    """Run ``n`` mutated inputs; ``keep(data, crash)`` is called for each crashing input."""
    rng = np.random.default_rng(seed)
    tally = Tally(target.fmt)
    for _ in range(n):
        data = mutate(target, rng)
        before = len(tally.crashes)
        run_one(target, data, tally, trace_memory)
        if keep is not None and len(tally.crashes) > before:
            keep(data, tally.crashes[-1])
    return tally
