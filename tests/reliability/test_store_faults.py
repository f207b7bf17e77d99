"""A full disk, a read-only store, a damaged file, a new store opened by many processes at once.

Each failing command prints one clear line and exits 1; the store is exactly as it was.
"""

from __future__ import annotations

import os
import resource
import shlex
import shutil
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.errors import StoreError
from brdfdb.store import Store
from tests import procs
from tests.conftest import make_measurement


@pytest.fixture
def store_path(tmp_path) -> Path:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=300, name="kept"))
    return path


def _page_count(path: Path) -> int:
    return int(procs.query(path, "PRAGMA page_count")[0][0])


def _one_clean_line(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 1, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("brdfdb: "), result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.slow
def test_ingest_into_a_full_store(store_path, shared_data):
    big = shared_data / "rgl_epfl" / "paper_white_rgb.bsdf"
    before = procs.state(store_path)
    limit = _page_count(store_path) + 8  # room for a few pages, not for 129,600 samples
    args = ["ingest", "--store", str(store_path), str(big)]
    _one_clean_line(procs.run(args, faults=("--max-page-count", str(limit))), "full", "nothing was changed")
    procs.check_store(store_path)
    assert procs.state(store_path) == before
    assert procs.run(args).returncode == 0  # room again: the same command succeeds


@pytest.mark.slow
def test_ingest_on_a_disk_that_refuses_writes(store_path, shared_data):
    """A file-size limit (RLIMIT_FSIZE): the write fails at the OS, as on a full disk."""
    before = procs.state(store_path)
    limit = store_path.stat().st_size + 64 * 1024

    def limit_file_size() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    args = ["ingest", "--store", str(store_path), str(shared_data / "rgl_epfl" / "paper_white_rgb.bsdf")]
    result = procs.run(args, preexec_fn=limit_file_size)
    _one_clean_line(result, "cannot write the store", "nothing was changed")
    procs.check_store(store_path)
    assert procs.state(store_path) == before


def test_fit_saved_into_a_full_store_leaves_no_trace(store_path):
    with Store(store_path) as s:
        before = procs.state(store_path)
        s._conn.execute(f"PRAGMA max_page_count = {_page_count(store_path) + 2}")
        big = {"chain": np.random.default_rng(1).normal(size=(200_000, 4))}
        record = {"model": "lambert1760:default", "metric": "l2", "params": {"kd": [0.5]}, "error": 0.1}
        with pytest.raises(StoreError, match="full"):
            s.save_fit("kept", record, big)
        assert s.fits("kept") == []
    assert procs.state(store_path) == before
    procs.check_store(store_path)


@pytest.mark.slow
@pytest.mark.parametrize("command", [["ingest", "{file}"], ["rm", "kept"],
                                     ["ingest", "--replace", "--name", "kept", "{file}"]])
def test_writes_to_a_read_only_store_fail_cleanly(store_path, shared_data, command):
    file = str(shared_data / "cornell_astm" / "cayman.astm")
    before = procs.state(store_path)
    args = [a.replace("{file}", file) for a in command] + ["--store", str(store_path)]
    _one_clean_line(procs.run(args, faults=("--read-only",)), "read-only", "nothing was changed")
    assert procs.state(store_path) == before


@pytest.mark.slow
def test_reading_a_read_only_store_works(store_path):
    result = procs.run(["ls", "--store", str(store_path)], faults=("--read-only",))
    assert result.returncode == 0 and "kept" in result.stdout


@pytest.mark.parametrize("damage", ["truncate", "overwrite"])
def test_a_damaged_store_file_is_one_clean_error(store_path, damage):
    data = bytearray(store_path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data[8192:16384] = b"\xff" * 8192  # pages of the tables, after the schema page
    store_path.write_bytes(bytes(data))
    for args in (["ls"], ["show", "kept"], ["rm", "kept"]):
        result = procs.run([*args, "--store", str(store_path)])
        _one_clean_line(result, str(store_path))


@pytest.mark.slow
def test_many_processes_creating_one_store_at_once(tmp_path):
    """Six processes open a store that does not exist yet, at the same moment, and each ingests."""
    path = tmp_path / "new.sqlite"
    go = tmp_path / "go"
    script = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from brdfdb.store import Store
        from tests.conftest import make_measurement
        while not Path({str(go)!r}).exists():
            time.sleep(0.001)
        with Store({str(path)!r}) as s:
            s.ingest(make_measurement(n=200, name="p" + sys.argv[1], seed=int(sys.argv[1]) + 1))
    """)
    children = [subprocess.Popen([sys.executable, "-c", script, str(i)], env=procs.env(),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(6)]
    go.touch()
    outcomes = [(c.wait(timeout=procs.RUN_TIMEOUT_S), c.stderr.read() if c.stderr else "") for c in children]
    assert all(rc == 0 for rc, _ in outcomes), outcomes
    names = sorted(r[0] for r in procs.query(path, "SELECT name FROM measurements"))
    assert names == [f"p{i}" for i in range(6)]
    procs.check_store(path)


def test_a_failed_commit_is_rolled_back_and_reported(store_path, monkeypatch):
    """COMMIT itself failing (e.g. I/O error at the last write): one StoreError, store unchanged."""
    before = procs.state(store_path)
    with Store(store_path) as s:
        real = s._conn

        class FailingCommit:
            def __getattr__(self, name):
                return getattr(real, name)

            def execute(self, sql, *args):
                if sql == "COMMIT":
                    raise sqlite3.OperationalError("disk I/O error")
                return real.execute(sql, *args)

        s._conn = FailingCommit()
        with pytest.raises(StoreError, match="nothing was changed"):
            s.ingest(make_measurement(n=50, name="lost", seed=5))
        assert not real.in_transaction
        s._conn = real
        assert s.names() == ["kept"]
    assert procs.state(store_path) == before


# --- another program's database, a newer store, a dropped table, a folder ---------------------


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _cli(capsys, args: list[str]) -> subprocess.CompletedProcess:
    """One CLI run in this process (the same entry point as the ``brdfdb`` script)."""
    code = main(args)
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out.out, out.err)


@pytest.mark.parametrize("kind", ["tables", "app-id", "user-version"])
def test_another_programs_database_is_refused_untouched(tmp_path, shared_data, capsys, kind):
    """Refused by every command, and the file (journal mode included) left byte for byte."""
    path = tmp_path / "other.db"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
    conn.execute("INSERT INTO notes (text) VALUES ('mine')")
    if kind == "app-id":
        conn.execute("PRAGMA application_id = 1234")
    if kind == "user-version":
        conn.execute("PRAGMA user_version = 2")
    conn.commit()
    conn.close()
    before = _files(tmp_path)
    for args in (["ls"], ["show", "notes"], ["rm", "notes"], ["check-store"],
                 ["ingest", str(shared_data / "cornell_astm" / "cayman.astm")]):
        _one_clean_line(_cli(capsys, [*args, "--store", str(path)]), "not a brdfdb store", "another program")
    assert _files(tmp_path) == before
    assert procs.query(path, "PRAGMA journal_mode") == [("delete",)]


def test_a_store_from_a_newer_brdfdb_is_refused_by_every_command(store_path, tmp_path, capsys):
    conn = sqlite3.connect(store_path)
    conn.execute("PRAGMA user_version = 99")
    conn.close()
    before = store_path.read_bytes()
    site = tmp_path / "site"
    for args in (["ls"], ["show", "kept"], ["report", "--all", "-o", str(site)], ["fit", "kept"],
                 ["export", "kept", "--to", "json", "-o", str(tmp_path / "k.json")], ["rm", "kept"]):
        result = _cli(capsys, [*args, "--store", str(store_path)])
        _one_clean_line(result, "newer brdfdb", "schema version 99")
    assert not site.exists() and not (tmp_path / "k.json").exists()
    assert store_path.read_bytes() == before


@pytest.mark.parametrize("table", ["fits", "sample_arrays", "sources", "metadata"])
def test_a_dropped_table_is_one_line_everywhere(store_path, tmp_path, capsys, table):
    conn = sqlite3.connect(store_path)
    conn.execute(f"DROP TABLE {table}")
    conn.commit()
    conn.close()
    for args in (["ls"], ["show", "kept"], ["convert", "kept", "--to", "csv", "-o", str(tmp_path / "k.csv")],
                 ["check-store"], ["rm", "kept"]):
        result = _cli(capsys, [*args, "--store", str(store_path)])
        _one_clean_line(result, "damaged", f"table {table} missing")


def test_store_option_naming_a_folder_is_one_line(tmp_path, capsys):
    for args in (["ls", "--store", str(tmp_path)], ["--store", str(tmp_path), "ls"],
                 ["ingest", "--store", str(tmp_path), "x.astm"]):
        _one_clean_line(_cli(capsys, args), "is a directory", "expected a store file")


# --- real media: a read-only file system, a full disk (private mount namespaces) ----------------


def _mounts_work() -> bool:
    """Private mount namespaces with tmpfs (root, util-linux unshare): real media, nothing shared."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=1m tmpfs /mnt"],
                           capture_output=True)
    return probe.returncode == 0


needs_mounts = pytest.mark.skipif(not _mounts_work(), reason="needs root and unshare -m to mount tmpfs")


def _in_mount(tmp_path: Path, size: str, setup: list[list[str]], read_only: bool, commands: list[list[str]]
              ) -> list[subprocess.CompletedProcess]:
    """Run brdfdb commands with a tmpfs of ``size`` at ``tmp_path/m`` (the store ``m/s.sqlite``),
    in a private mount namespace; after ``setup`` the tmpfs is remounted read-only if asked.
    Each command's exit status, stdout and stderr come back through files outside the mount."""
    mnt, out = tmp_path / "m", tmp_path / "out"
    mnt.mkdir()
    out.mkdir()
    cli = " ".join(shlex.quote(a) for a in procs.cli_args([]))
    lines = ["set -u", f"mount -t tmpfs -o size={size} tmpfs {shlex.quote(str(mnt))}"]
    lines += [f"{cli} {' '.join(shlex.quote(a) for a in c)} >/dev/null" for c in setup]
    if read_only:
        lines.append(f"mount -o remount,ro {shlex.quote(str(mnt))}")
    for k, c in enumerate(commands):
        o = shlex.quote(str(out / str(k)))
        lines.append(f"{cli} {' '.join(shlex.quote(a) for a in c)} >{o}.out 2>{o}.err; echo $? >{o}.rc")
    lines.append(f"ls -la {shlex.quote(str(mnt))} >{shlex.quote(str(out / 'ls'))}")
    subprocess.run(["unshare", "-m", "sh", "-c", "\n".join(lines)], env=procs.env(), check=True,
                   timeout=procs.RUN_TIMEOUT_S * len(commands) + 60)
    return [subprocess.CompletedProcess(c, int((out / f"{k}.rc").read_text()), (out / f"{k}.out").read_text(),
                                        (out / f"{k}.err").read_text()) for k, c in enumerate(commands)]


@pytest.mark.slow
@needs_mounts
def test_a_wal_store_on_a_read_only_file_system_is_read(tmp_path, shared_data):
    store = str(tmp_path / "m" / "s.sqlite")
    cayman = str(shared_data / "cornell_astm" / "cayman.astm")
    setup = [["ingest", "--store", store, cayman],
             ["fit", "cayman", "--models", "lambert", "--no-uncertainty", "--store", store]]
    reads = [["ls", "--store", store], ["show", "cayman", "--store", store],
             ["fits", "cayman", "--store", store],
             ["convert", "cayman", "--to", "csv", "-o", str(tmp_path / "c.csv"), "--store", store],
             ["export", "cayman", "--to", "json", "-o", str(tmp_path / "c.json"), "--store", store],
             ["report", "--all", "-o", str(tmp_path / "site"), "--store", store],
             ["check-store", "--store", store]]
    writes = [["rm", "cayman", "--store", store], ["ingest", cayman, "--name", "again", "--store", store]]
    results = _in_mount(tmp_path, "20m", setup, True, reads + writes)
    for r in results[: len(reads)]:
        assert r.returncode == 0 and "Traceback" not in r.stderr, (r.args, r.stderr)
    assert "cayman" in results[0].stdout
    assert (tmp_path / "c.csv").exists() and (tmp_path / "c.json").exists()
    assert (tmp_path / "site" / "index.html").exists()
    for r in results[len(reads):]:
        _one_clean_line(r, "read-only", "nothing was changed")


@needs_mounts
def test_a_log_left_on_a_read_only_file_system_is_named(tmp_path):
    """A -wal with changes in it cannot be read without writing: say so, never read around it."""
    store = tmp_path / "m" / "s.sqlite"
    script = textwrap.dedent(f"""
        import os, sqlite3
        from brdfdb.store import Store
        from tests.conftest import make_measurement
        with Store({str(store)!r}) as s:
            s.ingest(make_measurement(n=50, name="kept"))
            s._conn.execute("PRAGMA wal_autocheckpoint = 0")
            s.ingest(make_measurement(n=50, name="in-log", seed=2))
            os._exit(0)  # no checkpoint at close: the log keeps 'in-log'
    """)
    setup_py = tmp_path / "setup.py"
    setup_py.write_text(script)
    mnt, out = tmp_path / "m", tmp_path / "out"
    mnt.mkdir()
    out.mkdir()
    cli = " ".join(shlex.quote(a) for a in procs.cli_args(["ls", "--store", str(store)]))
    lines = [f"mount -t tmpfs -o size=8m tmpfs {mnt}", f"{sys.executable} {setup_py}",
             f"rm -f {store}-shm", f"mount -o remount,ro {mnt}",
             f"{cli} >{out}/o 2>{out}/e; echo $? >{out}/rc"]
    subprocess.run(["unshare", "-m", "sh", "-c", "\n".join(lines)], env=procs.env(), check=True, timeout=300)
    result = subprocess.CompletedProcess([], int((out / "rc").read_text()), (out / "o").read_text(),
                                         (out / "e").read_text())
    _one_clean_line(result, "write-ahead log", "copy the store together with s.sqlite-wal")


@pytest.mark.slow
@needs_mounts
def test_a_change_too_big_for_the_disk_is_refused_and_rm_still_works(tmp_path, shared_data):
    """Measured here: on 5-7 MB disks the 129,600-sample RGL ingest used to commit into the log,
    the checkpoint then failed for lack of room, and every later write (rm too) failed."""
    store = str(tmp_path / "m" / "s.sqlite")
    setup = [["ingest", "--store", store, str(shared_data / "cornell_astm" / "cayman.astm")]]
    commands = [["ingest", "--store", store, str(shared_data / "rgl_epfl" / "paper_white_rgb.bsdf")],
                ["rm", "cayman", "--store", store], ["ls", "--json", "--store", store]]
    for size in ("5m", "7m"):
        sub = tmp_path / size
        sub.mkdir()
        big, rm, ls = _in_mount(sub, size, [[a.replace(str(tmp_path), str(sub)) for a in c] for c in setup],
                                False, [[a.replace(str(tmp_path), str(sub)) for a in c] for c in commands])
        _one_clean_line(big, "nearly full", "nothing was changed")
        assert rm.returncode == 0, rm.stderr
        assert ls.returncode == 0 and ls.stdout.strip() == "[]", ls.stderr
        rows = [line.split() for line in (sub / "out" / "ls").read_text().splitlines()[1:]]
        listing = {row[-1]: int(row[4]) for row in rows}
        assert listing.get("s.sqlite-wal", 0) == 0  # the log gave its room back (ls leaves it empty)
