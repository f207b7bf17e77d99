"""Hostile names and header fields: stored exactly, shown escaped, never code, never a path.

Names and fields with HTML, JavaScript, quotes, newlines, terminal escape sequences, rich
markup and very long strings; SQL in names; material names that look like paths.
"""

from __future__ import annotations

import ast
import json
import os
import pty
import subprocess
from pathlib import Path

import pytest

from brdfdb.io import astm
from brdfdb.store import Store
from tests import procs
from tests.conftest import make_measurement

#: Terminal sequences that must never reach a terminal from data: clear screen, set the window
#: title (OSC), ask the terminal to type back (device status report), bell, C1 CSI.
PAYLOADS = ["\x1b[2J", "\x1b]0;pwned\x07", "\x1b[6n", "\x07", "\x9b31m"]

HOSTILE_NAMES = [
    "<script>alert('x')</script>",
    "x'); DROP TABLE measurements; --",
    'quote " and \' and `tick`',
    "line\nbreak\rand\ttab",
    "clear\x1b[2Jscreen",
    "title\x1b]0;pwned\x07",
    "dsr\x1b[6n",
    "c1\x9b31m",
    "../../etc/x",
    "/etc/passwd",
    "é ü 漢字 🙂",
    "L" * 5000,
]
MARKUP_NAMES = ["[/]", "[bold red]markup[/bold red]", "[link=file:///etc/passwd]x[/link]"]
LONG_FIELD = "<b>" + "v" * 100_000 + "</b>"


def _hostile_store(path: Path, names: list[str]) -> None:
    with Store(path) as s:
        for i, name in enumerate(names):
            m = make_measurement(n=30, name=name, seed=i + 1)
            m.description = f"desc of {name}"
            m.metadata = {"EVIL": f"{name} <img src=x onerror=alert(1)>", f"key {name[:40]}": LONG_FIELD}
            s.ingest(m)


def test_hostile_names_and_fields_are_stored_exactly(tmp_path):
    path = tmp_path / "h.sqlite"
    names = [*HOSTILE_NAMES, *MARKUP_NAMES, "nul\x00inside"]
    _hostile_store(path, names)
    with Store(path, read_only=True) as s:
        assert sorted(s.names()) == sorted(names)
        for name in names:
            m = s.load(name)
            assert m.name == name and m.description == f"desc of {name}"
            expected = {"EVIL": f"{name} <img src=x onerror=alert(1)>", f"key {name[:40]}": LONG_FIELD}
            assert m.metadata == expected
    assert {r[0] for r in procs.query(path, "SELECT name FROM sqlite_master WHERE type='table'")} >= {
        "measurements", "metadata", "sample_arrays", "fits", "fit_arrays"}


def test_hostile_header_fields_survive_ingest_exactly(tmp_path):
    header = {"SAMPLE_NAME": "<script>alert(1)</script> \"q\" 'q'", "LAB_COMMENTS": "\x1b[2J\x1b]0;pwned\x07",
              "NOTE": "[/] [red]x[/red]", "LONG": "w" * 50_000}
    rows = "\n".join(f"0.{k},0,0.{k},3.1,0.5" for k in range(1, 6))
    text = "".join(f"{k} {v}\n" for k, v in header.items())
    text += f"NUM_POINTS 5\nVARS theta_i,phi_i,theta_s,phi_s,550nm\n\n{rows}\n"
    file = tmp_path / "hostile.astm"
    file.write_bytes(text.encode())
    store = tmp_path / "s.sqlite"
    result = procs.run(["ingest", "--store", str(store), str(file)])
    assert result.returncode == 0, result.stderr
    expected = astm.read(file.read_bytes(), str(file))
    with Store(store, read_only=True) as s:
        got = s.load("hostile")
    assert got.metadata == expected.metadata
    for key, value in header.items():
        assert got.metadata[key] == value
    assert got.description == header["SAMPLE_NAME"]


# ---------------------------------------------------------------------------------------------
# The CLI in a real terminal (a pty): nothing from the data may drive the terminal


def run_in_terminal(args: list[str], timeout: float = procs.RUN_TIMEOUT_S) -> tuple[int, str]:
    """Exit status and everything the command wrote to its terminal (stdout and stderr)."""
    master, slave = pty.openpty()
    env = dict(procs.killpoint_env(), TERM="xterm-256color", COLUMNS="250", LINES="50")
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen(procs.cli_args(args), stdin=slave, stdout=slave, stderr=slave, env=env,
                            start_new_session=True)
    os.close(slave)
    return procs.read_terminal(master, proc, timeout)


def _no_payload(output: str) -> None:
    for p in PAYLOADS:
        assert p not in output, f"{p!r} reached the terminal"
    assert "Traceback" not in output


@pytest.fixture(scope="module")
def hostile_store(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("hostile") / "h.sqlite"
    _hostile_store(path, HOSTILE_NAMES)
    return path


@pytest.mark.slow
@pytest.mark.parametrize("command", [["ls"], ["ls", "--json"], ["show", "title\x1b]0;pwned\x07"],
                                     ["show", "clear\x1b[2Jscreen"], ["show", "dsr\x1b[6n", "--json"],
                                     ["fits", "c1\x9b31m"]])
def test_cli_output_in_a_terminal_is_escaped(hostile_store, command):
    status, out = run_in_terminal([*command, "--store", str(hostile_store)])
    assert status == 0, out
    _no_payload(out)


@pytest.mark.slow
@pytest.mark.parametrize("name", MARKUP_NAMES)
def test_rich_markup_in_names_is_shown_literally(tmp_path, name):
    path = tmp_path / "m.sqlite"
    _hostile_store(path, [name])
    for command in (["ls"], ["show", name], ["rm", name]):
        status, out = run_in_terminal([*command, "--store", str(path)])
        assert status == 0 and "Traceback" not in out, out
        assert name in out.replace("\r\n", "\n") or command == ["ls"], out


@pytest.mark.slow
@pytest.mark.parametrize("payload", ["\x1b[2J", "\x1b]0;pwned\x07"])
def test_error_messages_in_a_terminal_are_escaped(tmp_path, payload):
    missing = tmp_path / f"{payload}.astm"
    status, out = run_in_terminal(["ingest", "--store", str(tmp_path / "s.sqlite"), str(missing)])
    assert status == 1 and "no such file" in out
    _no_payload(out)


def test_error_message_for_a_hostile_name_is_escaped(hostile_store):
    """A name that is not in the store is quoted with repr in the message: escapes become text."""
    status, out = run_in_terminal(["show", "missing\x1b[2J\x1b]0;pwned\x07", "--store", str(hostile_store)])
    assert status == 1 and "no measurement named" in out
    _no_payload(out)


# ---------------------------------------------------------------------------------------------
# SQL: every query parameterised; SQL in a name is just a name


SQL_NAMES = ["x'); DROP TABLE measurements; --", "' OR '1'='1", "a\"; DELETE FROM fits; --", "%", "_", "*"]


@pytest.mark.slow
def test_sql_in_names_is_just_a_name(tmp_path, shared_data):
    store = tmp_path / "s.sqlite"
    file = shared_data / "cornell_astm" / "garnet_red.astm"
    result = procs.run(["ingest", "--store", str(store), "--name", SQL_NAMES[0], str(file)])
    assert result.returncode == 0, result.stderr
    listed = json.loads(procs.run(["ls", "--json", "--store", str(store)]).stdout)
    assert [r["name"] for r in listed] == SQL_NAMES[:1]
    # Distinct bytes per name, through the API, then remove them one by one by name.
    with Store(store) as s:
        for i, name in enumerate(SQL_NAMES[1:]):
            s.ingest(make_measurement(n=20, name=name, seed=i + 10))
        assert sorted(s.names()) == sorted(SQL_NAMES)
    assert procs.run(["rm", "%", "_", "*", "' OR '1'='1", "--store", str(store)]).returncode == 0
    with Store(store, read_only=True) as s:
        assert sorted(s.names()) == sorted(["x'); DROP TABLE measurements; --", "a\"; DELETE FROM fits; --"])
    procs.check_store(store)


def _sql_calls(tree: ast.AST) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
            and n.func.attr in {"execute", "executemany", "executescript"} and n.args]


#: Formatted SQL that is known to interpolate no data: (file, text in the f-string).
FORMATTED_SQL_ALLOWED = {
    ("brdfdb/store/store.py", "INSERT INTO {table} VALUES"),  # one of two constant table names
    ("brdfdb/store/store.py", "PRAGMA busy_timeout"),  # an int constant
    ("brdfdb/store/schema.py", "PRAGMA user_version"),  # an int
    ("brdfdb/store/schema.py", "statement"),  # statements of the constant migration scripts
    ("brdfdb/store/store.py", "sql"),  # the connection wrapper passing its caller's SQL through
    ("brdfdb/store/schema.py", "PRAGMA application_id"),  # an int constant
    ("brdfdb/store/schema.py", "FROM {table}"),  # v4 migration: one of two constant table names
    ("brdfdb/store/schema.py", "UPDATE {table} SET"),  # the same
    ("brdfdb/store/store.py", "PRAGMA journal_size_limit"),  # an int constant
    ("brdfdb/store/store.py", "PRAGMA integrity_check("),  # an int constant
    # the measurement row: column names are the constant keys of store._catalogue, values bound
    ("brdfdb/store/store.py", "INSERT INTO measurements ({"),
    # the catalogue checksum reads the constant column list schema.ROW_COLUMNS
    ("brdfdb/store/schema.py", "FROM measurements WHERE id = ?"),
    # the PostgreSQL connection wrapper passing its caller's SQL through (in psycopg's dialect)
    ("brdfdb/store/postgres.py", "sql"),
    ("brdfdb/store/postgres.py", "*args"),
    ("brdfdb/store/postgres.py", "_sql(sql)"),
    ("brdfdb/store/postgres.py", "ddl(statement)"),  # the constant migration scripts
    ("brdfdb/store/postgres.py", "FROM {table}"),  # id counters: one of two constant table names
    # store copy: the constant table list (copy.TABLES) and the schema's constant column names
    ("brdfdb/store/copy.py", "insert"),
    ("brdfdb/store/copy.py", "FROM {table}"),
    ("brdfdb/store/copy.py", "{select} "),
    ("brdfdb/store/pg_cluster.py", "CREATE DATABASE"),  # a test cluster's database, named by the tests
}


def test_all_sql_is_parameterised():
    """No query text is built from values: f-strings, % or + in SQL only where allow-listed."""
    offenders = []
    for root in ("brdfdb", "cli", "reports"):
        for file in sorted((procs.REPO / root).rglob("*.py")):
            rel = str(file.relative_to(procs.REPO))
            for call in _sql_calls(ast.parse(file.read_text(encoding="utf-8"))):
                sql = call.args[0]
                if isinstance(sql, ast.Constant):
                    continue
                text = ast.unparse(sql)
                if not any(rel == f and (snippet in text if " " in snippet else snippet == text)
                           for f, snippet in FORMATTED_SQL_ALLOWED):
                    offenders.append(f"{rel}:{call.lineno}: {text[:80]}")
    assert offenders == []


# ---------------------------------------------------------------------------------------------
# Report paths: hostile names write inside the output folder only


@pytest.mark.slow
def test_report_of_hostile_names_stays_inside_its_folder(tmp_path):
    from brdfdb.jobs.report import build_report

    names = ["../../escape", "/tmp/abs<script>alert(1)</script>"]
    path = tmp_path / "h.sqlite"
    _hostile_store(path, names)
    out = tmp_path / "site" / "out"
    with Store(path, read_only=True) as s:
        result = build_report(s.path, names, out, jobs=1)
    written = [p for p in tmp_path.rglob("*") if p.is_file() and not p.name.startswith("h.sqlite")]
    assert written and all(out.resolve() in p.resolve().parents for p in written)
    assert len({p.name.lower() for p in result.pages}) == len(names)
    for page in [result.index, *result.pages]:
        html = page.read_text(encoding="utf-8")
        assert "<script>alert(1)</script>" not in html
