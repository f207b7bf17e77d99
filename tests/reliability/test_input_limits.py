"""Inputs that would exhaust memory or hang (issue 11): refused on their first bytes, in one line.

Classes tried, each broadly:

- special files (FIFO with no writer, /dev/zero, /dev/urandom, /dev/null, a directory, a socket,
  a link to a FIFO), each with every ``--format``: refused without blocking or reading;
- 2 GB sparse files under every reader's extension and format, and valid headers followed by a
  2 GB hole: refused from the first bytes (no 2 GB read);
- headers claiming sizes (hypothesis): RGL incidence grids, ASTM ``NUM_POINTS``, CSV rows x
  channels, against ``max_samples``; each refused before the arrays exist, or read;
- long names and columns (hypothesis): every error and status line stays short;
- memory of the text readers measured in a subprocess: at most 5 bytes per file byte.

Memory-hungry cases run under an address-space limit (``RLIMIT_AS``), in a subprocess or for the
length of one test, so that a regression fails with MemoryError instead of taking the machine.
The references are the limits themselves (``brdfdb.io.limits``) and the sizes the test wrote.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import socket
import struct
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb import io as bio
from brdfdb.cli.main import main
from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io import astm, gonio_csv, limits, merl, rgl
from brdfdb.sanitize import MAX_LINE, shorten
from tests.conftest import SHARED_DATA
from tests.reliability.budget import examples

REPO = Path(__file__).resolve().parents[2]

#: Address space a child (or a guarded test) may add: far below what any refused input claims.
EXTRA_ADDRESS_SPACE = 1 << 30

#: Longest ``brdfdb: ...`` line (the prefix plus a shortened message).
LONGEST_LINE = len("brdfdb: ") + MAX_LINE

#: Two gigabytes, the size of the issue's sparse file.
SPARSE_BYTES = 2 << 30

HYPOTHESIS = settings(max_examples=examples(40), deadline=None, derandomize=True,
                      suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _vm_size() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))


@contextlib.contextmanager
def address_space_limit(extra: int = EXTRA_ADDRESS_SPACE) -> Iterator[None]:
    """This process may grow by at most ``extra`` bytes of address space inside the block."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    want = _vm_size() + extra
    if hard != resource.RLIM_INFINITY:
        want = min(want, hard)
    resource.setrlimit(resource.RLIMIT_AS, (want, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _child_env() -> dict[str, str]:
    return dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONPATH=str(REPO))


def _limit_child() -> None:
    # runs in the child before exec: numpy and Python fit well inside 2 GB of address space
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, resource.RLIM_INFINITY))


def _run_python(code: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=timeout, env=_child_env(), cwd=REPO, preexec_fn=_limit_child)


def _run_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return _run_python("import sys; from brdfdb.cli.main import main; sys.exit(main(sys.argv[1:]))",
                       *args, timeout=timeout)


def _one_line_error(stderr: str, path: Path | str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"brdfdb: {path}"), lines[0]
    assert len(lines[0]) <= LONGEST_LINE
    return lines[0]


# --- special files ------------------------------------------------------------------------------

@pytest.fixture
def special_files(tmp_path: Path) -> dict[str, Path]:
    fifo = tmp_path / "no_writer.astm"
    os.mkfifo(fifo)
    link = tmp_path / "link_to_fifo.csv"
    link.symlink_to(fifo)
    directory = tmp_path / "folder.bsdf"
    directory.mkdir()
    sock_path = tmp_path / "s.binary"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    files = {"fifo": fifo, "link": link, "directory": directory, "socket": sock_path,
             "zero": Path("/dev/zero"), "urandom": Path("/dev/urandom"), "null": Path("/dev/null")}
    yield files
    sock.close()


_READ_EACH = textwrap.dedent("""
    import json, sys
    from brdfdb import io as bio
    from brdfdb.errors import BrdfdbError
    out = {}
    for path in sys.argv[1:]:
        for fmt in ("auto", *bio.FORMATS):
            try:
                bio.read_measurement(path, fmt)
                out[f"{path} {fmt}"] = "read"
            except BrdfdbError as exc:
                out[f"{path} {fmt}"] = str(exc)
    print(json.dumps(out))
""")


def test_special_files_are_refused_without_blocking_or_reading(special_files):
    """Every special file with every format, in a child that would hang or hit RLIMIT_AS."""
    proc = _run_python(_READ_EACH, *map(str, special_files.values()), timeout=120)
    assert proc.returncode == 0, proc.stderr
    results = json.loads(proc.stdout)
    assert len(results) == len(special_files) * (1 + len(bio.FORMATS))
    for key, msg in results.items():
        path = key.rsplit(" ", 1)[0]
        assert msg.startswith(f"{path}: ") and "\n" not in msg, (key, msg)
        kind = "is a directory" if path.endswith("folder.bsdf") else "not a regular file"
        assert kind in msg, (key, msg)
    assert "FIFO" in results[f"{special_files['fifo']} auto"]
    assert "character device" in results["/dev/zero auto"]
    assert "socket" in results[f"{special_files['socket']} auto"]


@pytest.mark.parametrize("which", ["fifo", "zero"])
def test_ingest_of_a_special_file_is_one_line_and_exit_1(special_files, tmp_path, which):
    path = special_files[which]
    proc = _run_cli("ingest", "--store", str(tmp_path / "s.sqlite"), str(path), timeout=120)
    assert proc.returncode == 1
    assert "not a regular file" in _one_line_error(proc.stderr, path)


# --- sparse files -------------------------------------------------------------------------------

def _sparse(path: Path, head: bytes = b"", size: int = SPARSE_BYTES) -> Path:
    with open(path, "wb") as f:
        f.write(head)
        f.truncate(size)
    if os.stat(path).st_blocks * 512 > 64 << 20:
        pytest.skip(f"{path.parent} does not keep files sparse")
    return path


def _astm_head() -> bytes:
    return b"SAMPLE_NAME s\nVARS theta_i,phi_i,theta_s,phi_s,550nm\n\n0.1,0,0.1,3.1,0.5\n"


def _csv_head() -> bytes:
    return b"theta_i,phi_i,theta_o,phi_o,R\n0.1,0,0.1,3.1,0.5\n"


def _merl_head() -> bytes:
    return struct.pack("<3i", 90, 90, 180)


def _rgl_head() -> bytes:
    return rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", 10)


def test_sparse_files_are_refused_on_their_first_bytes(tmp_path):
    """2 GB of zeros, and valid headers before a 2 GB hole, under each extension and format."""
    paths = [_sparse(tmp_path / f"zeros{ext}") for ext in (".astm", ".csv", ".bsdf", ".binary", ".dat")]
    long_head = _astm_head() + b"0.2,0,0.2,3.1,0.5\n" * 1000  # beyond the sniffed first 4 kB
    paths += [_sparse(tmp_path / "header.astm", _astm_head()), _sparse(tmp_path / "header.csv", _csv_head()),
              _sparse(tmp_path / "header.binary", _merl_head()),
              _sparse(tmp_path / "header.bsdf", _rgl_head()),
              # under the default size limit, so that the chunked scan for NUL bytes refuses it
              _sparse(tmp_path / "long_header.astm", long_head, 900 << 20)]
    proc = _run_python(_READ_EACH, *map(str, paths), timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]  # a 2 GB read would fail on RLIMIT_AS
    results = json.loads(proc.stdout)
    for key, msg in results.items():
        path = key.rsplit(" ", 1)[0]
        assert msg.startswith(f"{path}: ") and "\n" not in msg, (key, msg)
        assert len(msg) < MAX_LINE
    assert "binary data (NUL byte)" in results[f"{tmp_path / 'header.astm'} auto"]
    assert f"byte {len(_astm_head())}:" in results[f"{tmp_path / 'header.astm'} auto"]  # the hole
    assert f"byte {len(long_head)}:" in results[f"{tmp_path / 'long_header.astm'} auto"]
    assert "over the limit" in results[f"{tmp_path / 'header.bsdf'} auto"]
    assert "over the limit" in results[f"{tmp_path / 'header.astm'} csv"] or "NUL" in results[
        f"{tmp_path / 'header.astm'} csv"]
    assert "unexpected bytes" in results[f"{tmp_path / 'header.binary'} auto"]


def test_sparse_file_through_ingest(tmp_path):
    path = _sparse(tmp_path / "sparse.astm")
    proc = _run_cli("ingest", "--store", str(tmp_path / "s.sqlite"), str(path), timeout=120)
    assert proc.returncode == 1
    assert "NUL byte" in _one_line_error(proc.stderr, path)


# --- headers that claim sizes -------------------------------------------------------------------

def _rgl_file(n_phi: int, n_theta: int) -> bytes:
    """A minimal valid isotropic-or-not RGL file with an (n_phi, n_theta) incidence grid."""
    theta = np.linspace(0.0, np.pi / 2, n_theta + 1, dtype=np.float32)[:n_theta]
    phi = (np.linspace(0.0, 2 * np.pi, n_phi, dtype=np.float32) if n_phi > 1 else np.zeros(1, np.float32))
    ones2 = np.ones((2, 2), np.float32)
    table = np.full((n_phi, n_theta, 2, 2), 0.3, np.float32)
    return rgl.write_tensor_file({
        "description": np.frombuffer(b"claims", np.uint8), "theta_i": theta, "phi_i": phi,
        "ndf": ones2, "sigma": ones2, "vndf": np.ones_like(table), "luminance": table,
        "rgb": np.repeat(table[:, :, None], 3, axis=2), "jacobian": np.zeros(1, np.uint8)})


@HYPOTHESIS
@given(n_phi=st.sampled_from([1, 2, 3, 5]), n_theta=st.integers(1, 4000),
       max_samples=st.sampled_from([16_200, 50_000, 100_000, limits.DEFAULT_MAX_SAMPLES]))
def test_rgl_incidence_grids_against_the_sample_limit(n_phi, n_theta, max_samples):
    """Refused iff incidences x 16,200 outgoing directions exceed max_samples, before allocating."""
    data = _rgl_file(n_phi, n_theta)
    implied = n_phi * n_theta * rgl.native_outgoing_count()
    with address_space_limit():
        if implied > max_samples:
            with pytest.raises(FormatError) as info:
                rgl.read(data, "claims.bsdf", max_samples=max_samples)
            msg = str(info.value)
            assert msg.startswith("claims.bsdf: byte ") and f"{implied:,} samples" in msg
            assert f"limit of {max_samples:,}" in msg and "--max-samples" in msg
        elif implied <= 100_000:  # small enough to read here
            m = rgl.read(data, "claims.bsdf", max_samples=max_samples)
            assert m.n_samples == implied


def test_rgl_file_claiming_20000_incidences_is_refused_at_once():
    """The issue's case: 1.7 MB claiming 20,000 incidences (324 million samples, ~26 GB)."""
    data = _rgl_file(1, 20_000)
    with address_space_limit():
        with pytest.raises(FormatError, match=r"324,000,000 samples \(20,000 incidences"):
            rgl.read(data, "big.bsdf")
        with pytest.raises(FormatError,
                           match=r"1,458,000 samples \(the MERL grid\), over the limit of 1,000;"):
            rgl.read(data, "big.bsdf", grid="merl", max_samples=1000)


def _astm_text(claim: str, rows: int) -> bytes:
    body = "\n".join(f"0.{k % 9 + 1},0,0.2,3.1,0.5" for k in range(rows))
    return f"NUM_POINTS {claim}\nVARS theta_i,phi_i,theta_s,phi_s,550nm\n\n{body}\n".encode()


@HYPOTHESIS
@given(claim=st.one_of(st.integers(0, 60), st.integers(0, 10**40)), rows=st.integers(1, 40),
       max_samples=st.integers(1, 60))
def test_astm_num_points_against_rows_and_limit(claim, rows, max_samples):
    data = _astm_text(str(claim), rows)
    with address_space_limit():
        if claim == rows and rows <= max_samples:
            assert astm.read(data, "n.astm", max_samples=max_samples).n_samples == rows
            return
        with pytest.raises(FormatError) as info:
            astm.read(data, "n.astm", max_samples=max_samples)
    msg = str(info.value)
    assert msg.startswith("n.astm: line ") and len(msg) < MAX_LINE
    if rows > max_samples:
        assert "limit" in msg and "--max-samples" in msg
    else:
        assert f"NUM_POINTS says {claim}" in msg


@HYPOTHESIS
@given(rows=st.integers(1, 40), channels=st.integers(1, 80), max_samples=st.integers(1, 50))
def test_csv_rows_and_values_against_the_limit(rows, channels, max_samples):
    """Accepted iff rows <= max_samples and rows x channels <= 32 x max_samples."""
    names = ",".join(f"c{j}" for j in range(channels))
    body = "\n".join("10,0,20,180" + ",0.5" * channels for _ in range(rows))
    data = f"# units: degrees\ntheta_i,phi_i,theta_o,phi_o,{names}\n{body}\n".encode()
    fits = rows <= max_samples and rows * channels <= limits.VALUES_PER_SAMPLE * max_samples
    if fits:
        m = gonio_csv.read(data, "t.csv", max_samples=max_samples)
        assert m.values.shape == (rows, channels)
        return
    with pytest.raises(FormatError, match="--max-samples") as info:
        gonio_csv.read(data, "t.csv", max_samples=max_samples)
    assert str(info.value).startswith("t.csv: line ")


@pytest.mark.parametrize("n_columns", [limits.MAX_CHANNELS + 1, 100_000, 1_000_000])
def test_csv_with_a_million_columns_is_refused_at_its_header(tmp_path, capsys, n_columns):
    """The issue's case took 120 s and printed a 7 MB "added" line."""
    names = ",".join(f"channel_{j}" for j in range(n_columns))
    path = tmp_path / "wide.csv"
    path.write_text(f"theta_i,phi_i,theta_o,phi_o,{names}\n10,0,20,180{',0.5' * n_columns}\n")
    assert main(["ingest", "--store", str(tmp_path / "s.sqlite"), str(path)]) == 1
    err = _one_line_error(capsys.readouterr().err, path)
    assert f"{n_columns:,} channel columns" in err


def test_max_samples_option_on_ingest(tmp_path, capsys):
    path = tmp_path / "rows.astm"
    path.write_bytes(_astm_text("30", 30))
    store = str(tmp_path / "s.sqlite")
    assert main(["ingest", "--store", store, "--max-samples", "29", str(path)]) == 1
    assert "more than 29 data rows" in _one_line_error(capsys.readouterr().err, path)
    assert main(["ingest", "--store", store, "--max-samples", "30", str(path)]) == 0
    assert "30 samples" in capsys.readouterr().out
    assert main(["ingest", "--help"]) == 0
    assert f"{limits.DEFAULT_MAX_SAMPLES}" in capsys.readouterr().out.replace(",", "")


# --- long names and columns: bounded lines ------------------------------------------------------

def _ingest_error(tmp_path: Path, name: str, data: bytes, capsys) -> str:
    path = tmp_path / name
    path.write_bytes(data)
    assert main(["ingest", "--store", str(tmp_path / "s.sqlite"), str(path)]) == 1
    return _one_line_error(capsys.readouterr().err, path)


def _field(name: bytes, shape: tuple[int, ...], code: int = 1, offset: int = 0) -> bytes:
    return (struct.pack("<H", len(name)) + name + struct.pack("<HBQ", len(shape), code, offset)
            + struct.pack(f"<{len(shape)}Q", *shape))


@HYPOTHESIS
@given(length=st.integers(1, 65_535), byte=st.integers(0x80, 0xFF), duplicate=st.booleans())
def test_long_rgl_field_names_give_short_errors(tmp_path, capsys, length, byte, duplicate):
    name = (b"a" if duplicate else bytes([byte])) * length
    fields = [_field(name, (1,))] * (2 if duplicate else 1)
    data = rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", len(fields)) + b"".join(fields) + b"\x00" * 8
    err = _ingest_error(tmp_path, "names.bsdf", data, capsys)
    assert ("duplicate field" if duplicate else "is not UTF-8") in err


def test_rgl_field_count_of_2_32_minus_1_gives_a_short_error(tmp_path, capsys):
    """The issue's 87 KB error line."""
    data = rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", 2**32 - 1) + _field(b"x" * 60_000, (1,)) * 20
    assert "4,294,967,295 fields" in _ingest_error(tmp_path, "count.bsdf", data, capsys)


def _no_delimiters(text: str) -> str:
    """``text`` as one CSV/ASTM header token: no whitespace, delimiters, quotes or '#'."""
    return "".join("_" if ch.isspace() or ch in ",;\t\"'#:" else ch for ch in text) + "x"


@HYPOTHESIS
@given(text=st.text(min_size=1, max_size=3_000).filter(lambda t: "\x00" not in t),
       where=st.sampled_from(["num_points", "repeated_column", "comment_unit"]))
def test_long_text_in_text_headers_gives_short_lines(tmp_path, capsys, text, where):
    """Any text, however long (100 kB here), quoted from a header: every printed line is short."""
    token = _no_delimiters(text * (100_000 // len(text) + 1))
    body = "0.1,0,0.2,3.1,0.5\n"
    name, data = {
        "num_points": ("n.astm", f"NUM_POINTS {token}\nVARS theta_i,phi_i,theta_s,phi_s,550nm\n\n{body}"),
        "repeated_column": ("r.csv", f"theta_i,phi_i,theta_o,phi_o,{token},{token}\n{body}"[:-1] + ",0.5\n"),
        "comment_unit": ("u.csv", f"# units: {token}\ntheta_i,phi_i,theta_o,phi_o,R\n{body}"),
    }[where]
    path = tmp_path / name
    path.write_bytes(data.encode("utf-8"))
    status = main(["ingest", "--store", str(tmp_path / "s.sqlite"), "--name", "x", "--replace", str(path)])
    captured = capsys.readouterr()
    assert all(len(line) <= LONGEST_LINE for line in (captured.err + captured.out).splitlines())
    if status == 1:
        _one_line_error(captured.err, path)
        # the readers' own messages are short too, not only what the CLI prints
        with pytest.raises(BrdfdbError) as info:
            bio.read_measurement(path)
        assert len(str(info.value)) <= MAX_LINE + len(str(path))


@HYPOTHESIS
@given(length=st.integers(1, 100_000), case=st.sampled_from(["two_theta_i", "values_comment"]))
def test_long_column_names_and_comments_give_short_reader_messages(length, case):
    if case == "two_theta_i":  # the angle-name pattern allows any run of underscores before a unit
        data = f"theta_i,phi_i,theta_o,phi_o,theta_i{'_' * length}deg,R\n0.1,0,0.2,3.1,0.1,0.5\n"
    else:
        data = f"# values: brdf{'x' * length}\ntheta_i,phi_i,theta_o,phi_o,R\n0.1,0,0.2,3.1,0.5\n"
    with pytest.raises(FormatError) as info:
        gonio_csv.read(data.encode(), "long.csv")
    assert len(str(info.value)) <= MAX_LINE


def test_status_line_of_many_long_channel_names_is_short(tmp_path, capsys):
    names = ",".join(f"{'band' * 50}{j}" for j in range(300))
    path = tmp_path / "named.csv"
    path.write_text(f"# units: degrees\ntheta_i,phi_i,theta_o,phi_o,{names}\n10,0,20,180{',0.5' * 300}\n")
    assert main(["ingest", "--store", str(tmp_path / "s.sqlite"), str(path)]) == 0
    out = " ".join(capsys.readouterr().out.split())  # rich wraps at the console width
    assert out.startswith("added 'named': 1 samples, band")
    assert len(out) <= LONGEST_LINE and "characters" in out and "left out" in out


# --- memory of the text readers -----------------------------------------------------------------

#: Peak growth of the resident set over the file size (the issue's target).
TEXT_TARGET = 5.0

_PEAK = textwrap.dedent("""
    import json, sys
    import brdfdb.io as bio

    def status(key):
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key))

    for fmt in bio.FORMATS:
        bio.reader(fmt)
    out = {}
    for path in sys.argv[1:]:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")  # resets VmHWM to the current resident set
        base = status("VmRSS:")
        m = bio.read_measurement(path)
        out[path] = [status("VmHWM:") - base, m.n_samples]
        del m
    print(json.dumps(out))
""")


def _cornell_shaped(path: Path, megabytes: int) -> None:
    seed = SHARED_DATA / "cornell_astm" / "cayman.astm"
    if not seed.is_file():
        pytest.skip(f"{seed} is not present")
    lines = seed.read_text().splitlines()
    first = next(k for k, line in enumerate(lines) if line[:1].isdigit())
    rows = lines[first:] * (megabytes * (1 << 20) // seed.stat().st_size + 1)
    head = [f"NUM_POINTS {len(rows)}" if line.startswith("NUM_POINTS") else line for line in lines[:first]]
    path.write_text("\n".join(head + rows) + "\n")


def test_text_readers_peak_memory_is_at_most_5x_the_file(tmp_path):
    """Measured in a child under RLIMIT_AS: a regression fails here instead of swapping."""
    if not Path("/proc/self/clear_refs").exists():
        pytest.skip("needs Linux /proc/self/clear_refs to reset the peak resident set")
    files = {"astm": tmp_path / "cornell.astm", "csv": tmp_path / "cornell.csv",
             "short": tmp_path / "short_rows.csv"}
    _cornell_shaped(files["astm"], 8)
    files["csv"].write_bytes(gonio_csv.write(bio.read_measurement(files["astm"])))
    # the worst case, 24 bytes per row; 16 MB, as a fixed few MB of the reader count for less
    rows = "10,0,20,180,0.5,0.4,0.3\n" * ((16 << 20) // 24)
    files["short"].write_text("# units: degrees\ntheta_i,phi_i,theta_o,phi_o,R,G,B\n" + rows)
    proc = _run_python(_PEAK, *map(str, files.values()), timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    peaks = json.loads(proc.stdout)
    for path in files.values():
        growth, n = peaks[str(path)]
        assert n > 10_000
        assert growth <= TEXT_TARGET * path.stat().st_size, (path.name, growth / path.stat().st_size)


def test_merl_header_is_checked_before_the_file_is_read(tmp_path):
    """A MERL file whose dimensions disagree with its size is refused from its 12 first bytes."""
    path = _sparse(tmp_path / "claims.binary", struct.pack("<3i", 90, 90, 180), 1 << 30)
    with address_space_limit(256 << 20), pytest.raises(BrdfdbError, match="unexpected bytes"):
        bio.read_measurement(path, max_samples=limits.DEFAULT_MAX_SAMPLES * 2)
    assert merl.HEADER_BYTES == 12


@HYPOTHESIS
@given(text=st.text(max_size=3_000), limit=st.integers(60, 1_000))
def test_shorten_bounds_any_text_and_says_what_it_left_out(text, limit):
    """The shared helper: at most ``limit`` characters, the start kept, the count of what went."""
    out = shorten(text, limit)
    assert len(out) <= limit
    if len(text) <= limit:
        assert out == text
        return
    head = out.split(" … [", 1)[0]
    assert text.startswith(head) and len(head) > 0
    left_out = int(out.split(" left out] … ", 1)[0].rsplit(", ", 1)[1].replace(",", ""))
    tail = out.split(" left out] … ", 1)[1]
    assert len(head) + left_out + len(tail) == len(text) and text.endswith(tail)
    assert f"[{len(text):,} characters" in out
