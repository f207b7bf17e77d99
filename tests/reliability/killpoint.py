"""Run the brdfdb CLI with an injected fault: ``python killpoint.py [FAULTS] -- ARGS``.

Faults, applied to every store connection the command opens:

- ``--kill-at SQL_PREFIX N``: the process (its group if $KILLPOINT_GROUP is 1) is SIGKILLed
  just before the N-th SQL statement that starts with SQL_PREFIX (e.g. ``COMMIT 1``,
  ``"INSERT INTO sample_arrays" 2``): kill points that do not depend on timing;
- ``--max-page-count N``: the database may not grow beyond N pages (a full disk, as SQLite's
  own tests simulate it);
- ``--read-only``: the file is opened read-only, as SQLite opens a file it may not write.
"""

from __future__ import annotations

import argparse
import os
import signal
import sqlite3
import sys
from pathlib import Path


def install(kill_at: tuple[str, int] | None, max_page_count: int | None, read_only: bool) -> None:
    from brdfdb.store import store

    seen = [0]
    connect = store._connect

    def trace(statement: str) -> None:
        assert kill_at is not None
        if statement.lstrip().upper().startswith(kill_at[0].upper()):
            seen[0] += 1
            if seen[0] == kill_at[1]:
                # the whole group (worker processes too) when the test started us as its leader
                if os.environ.get("KILLPOINT_GROUP") == "1":
                    os.killpg(os.getpgrp(), signal.SIGKILL)
                os.kill(os.getpid(), signal.SIGKILL)

    def faulty_connect(path: Path, ro: bool) -> sqlite3.Connection:
        conn = connect(path, ro or read_only)  # the store's own read-only mode: SQLite's mode=ro
        if max_page_count is not None:
            conn.execute(f"PRAGMA max_page_count = {int(max_page_count)}")
        if kill_at is not None:
            conn.set_trace_callback(trace)
        return conn

    store._connect = faulty_connect


def main(argv: list[str]) -> int:
    sep = argv.index("--")
    parser = argparse.ArgumentParser()
    parser.add_argument("--kill-at", nargs=2, metavar=("SQL_PREFIX", "N"))
    parser.add_argument("--max-page-count", type=int)
    parser.add_argument("--read-only", action="store_true")
    opts = parser.parse_args(argv[:sep])
    kill_at = (opts.kill_at[0], int(opts.kill_at[1])) if opts.kill_at else None
    install(kill_at, opts.max_page_count, opts.read_only)
    from brdfdb.cli.main import main as brdfdb_main

    return brdfdb_main(argv[sep + 1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
