"""Run the brdfdb CLI and SIGKILL it at an exact point: ``python killpoint.py SQL_PREFIX N -- ARGS``.

The process kills itself just before it executes the N-th SQL statement that starts with
SQL_PREFIX (e.g. ``COMMIT`` 1, ``INSERT INTO sample_arrays`` 2), on any store connection: the
crash tests use it for kill points that do not depend on timing. ``-`` as SQL_PREFIX runs the
command unchanged.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import sys


def install(prefix: str, n: int) -> None:
    """Every store connection calls the trace hook before each statement it executes."""
    from brdfdb.store import store

    seen = [0]
    connect = store._connect

    def trace(statement: str) -> None:
        if statement.lstrip().upper().startswith(prefix.upper()):
            seen[0] += 1
            if seen[0] == n:
                os.kill(os.getpid(), signal.SIGKILL)

    def traced_connect(*args: object, **kwargs: object) -> sqlite3.Connection:
        conn = connect(*args, **kwargs)
        conn.set_trace_callback(trace)
        return conn

    store._connect = traced_connect


def main(argv: list[str]) -> int:
    prefix, n, sep, *args = argv
    assert sep == "--", "usage: killpoint.py SQL_PREFIX N -- ARGS"
    if prefix != "-":
        install(prefix, int(n))
    from brdfdb.cli.main import main as brdfdb_main

    return brdfdb_main(args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
