"""Helpers of the process-level tests: run the CLI as a subprocess, wait on a condition, find
its children in /proc, kill it and leave nothing behind, inspect a store file.

Every wait is on a condition (a store's rows, processes in /proc, folders on disk), bounded only
by HANG_S (or RUN_TIMEOUT_S for one run), which a working run never comes near: no step is
assumed to take less than some time.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
KILLPOINT = REPO / "tests" / "reliability" / "killpoint.py"

#: Upper bound on one CLI run in these tests; reaching it is a hang, and fails the test.
RUN_TIMEOUT_S = 300
#: Reaching this bound on any wait is a hang, and fails the test; it is no speed requirement.
HANG_S = 900

#: Volatile fields of a fit record: they differ between two runs of the same fit (and so does
#: any field ending in ``_s``, a duration in seconds).
VOLATILE = {"ns_per_sample", "created_at", "versions", "id"}


def env(**extra: str) -> dict[str, str]:
    """A child's environment: the repository importable, no colour codes, no inherited store."""
    e = dict(os.environ, PYTHONPATH=str(REPO), NO_COLOR="1", TERM="dumb", **extra)
    e.pop("BRDFDB_STORE", None)
    return e


def killpoint_env() -> dict[str, str]:
    """:func:`env` for killpoint.py, whose kill takes the child's whole process group."""
    return env(KILLPOINT_GROUP="1")


def cli_args(args: list[str], kill_at: tuple[str, int] | None = None, faults: tuple[str, ...] = ()
             ) -> list[str]:
    """The command line of ``brdfdb ARGS`` with faults injected (see killpoint.py)."""
    injected = [*faults, *(["--kill-at", kill_at[0], str(kill_at[1])] if kill_at else [])]
    return [sys.executable, str(KILLPOINT), *injected, "--", *args]


def run(args: list[str], kill_at: tuple[str, int] | None = None, faults: tuple[str, ...] = (),
        **kwargs: object) -> subprocess.CompletedProcess:
    """One CLI run (in its own session, so that a kill takes its worker processes too)."""
    return subprocess.run(cli_args(args, kill_at, faults), capture_output=True, text=True,
                          env=killpoint_env(), timeout=RUN_TIMEOUT_S, start_new_session=True, **kwargs)


def start(args: list[str], **kwargs: object) -> subprocess.Popen:
    return subprocess.Popen(cli_args(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=killpoint_env(), start_new_session=True, **kwargs)


def kill_when(proc: subprocess.Popen, condition: Callable[[], bool], poll_s: float = 0.005) -> bool:
    """SIGKILL the process group as soon as ``condition()`` holds; False if it ended first."""
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while proc.poll() is None and time.monotonic() < deadline:
        if condition():
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return True
        time.sleep(poll_s)
    if proc.poll() is None:  # a hang: do not leave it behind
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    return False


def wait_until(condition: Callable[[], object], proc: subprocess.Popen | None = None) -> bool:
    """Poll ``condition()`` until it holds (True), ``proc`` ends or HANG_S pass (False)."""
    deadline = time.monotonic() + HANG_S
    while not condition():
        if (proc is not None and proc.poll() is not None) or time.monotonic() > deadline:
            return bool(condition())
        time.sleep(0.02)
    return True


def children(pid: int, workers_only: bool = False) -> set[int]:
    """Live processes whose parent is ``pid`` (Linux /proc); ``workers_only``: the spawned
    multiprocessing workers, not its resource tracker."""
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd = (stat.parent / "cmdline").read_bytes() if workers_only else b""
        except OSError:  # ended meanwhile
            continue
        worker = not workers_only or (b"spawn_main" in cmd and b"resource_tracker" not in cmd)
        if int(fields[1]) == pid and fields[0] != "Z" and worker:
            out.add(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    """Running, not a zombie (an orphan's zombie waits for an init that may not reap it)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def end(proc: subprocess.Popen) -> None:
    """Whatever the test found, nothing of the run is left behind (its whole session)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)


def query(path: Path, sql: str, args: tuple = ()) -> list[tuple]:
    """Rows of one query on a store, through a fresh read-only connection."""
    conn = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=60)
    try:
        return conn.execute(sql, args).fetchall()
    finally:
        conn.close()


def count(path: Path, table: str) -> int:
    """Rows of a table (0 while the store does not exist yet or is being created)."""
    try:
        return int(query(path, f"SELECT COUNT(*) FROM {table}")[0][0])
    except sqlite3.Error:
        return 0


def state(path: Path) -> dict[str, list[tuple]]:
    """Every row of every table: the whole observable content of a store."""
    tables = [r[0] for r in query(path, "SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
    return {t: sorted(query(path, f"SELECT * FROM {t}"), key=repr) for t in tables}


def check_store(path: Path) -> None:
    """Integrity, foreign keys, and nothing orphaned (no half-written measurement or fit)."""
    assert query(path, "PRAGMA integrity_check") == [("ok",)]
    assert query(path, "PRAGMA foreign_key_check") == []
    orphans = {  # table -> (owner column, owner query)
        "sample_arrays": ("measurement_id", "SELECT id FROM measurements"),
        "metadata": ("measurement_id", "SELECT id FROM measurements"),
        "fit_arrays": ("fit_id", "SELECT id FROM fits"),
        "sources": ("sha256", "SELECT sha256 FROM measurements"),
    }
    for table, (column, owners) in orphans.items():
        sql = f"SELECT COUNT(*) FROM {table} WHERE {column} NOT IN ({owners})"
        assert query(path, sql) == [(0,)], f"orphan rows in {table}"
    # Every measurement is whole: its three sample arrays are there.
    incomplete = query(path, "SELECT name FROM measurements m WHERE (SELECT COUNT(*) FROM sample_arrays a"
                       " WHERE a.measurement_id = m.id AND a.name IN ('angles', 'values', 'valid')) < 3")
    assert incomplete == [], f"measurements without their arrays: {incomplete}"


def fit_records(path: Path) -> dict[tuple[str, str], dict]:
    """(material, model) -> fit record without its volatile fields."""
    import json

    rows = query(path, "SELECT m.name, f.model, f.record FROM fits f"
                       " JOIN measurements m ON m.id = f.measurement_id")
    out = {}
    for name, model, record in rows:
        rec = json.loads(record)
        out[(name, model)] = {k: v for k, v in rec.items() if k not in VOLATILE and not k.endswith("_s")}
    return out


def read_terminal(master: int, proc: subprocess.Popen, timeout: float) -> tuple[int, str]:
    """Everything ``proc`` writes to the pty whose master end is ``master``, until it closes the
    terminal or ``timeout`` seconds pass; (exit status, text). Closes ``master``."""
    chunks, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 1.0)
        if not ready:
            if proc.poll() is not None:
                break
            continue
        try:
            data = os.read(master, 1 << 16)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=10), b"".join(chunks).decode("utf-8", "replace")
