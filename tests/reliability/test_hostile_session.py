"""What a 15-minute hostile session with every command found (issue 11, docs/reliability.md).

Store paths that are not files: a FIFO made ``ls --store fifo.db`` hang forever (SQLite opens
it and waits for a writer); ``--store /dev/null`` and ``/dev/zero`` gave "an empty file ...
``ingest --store /dev/zero`` makes one" and "cannot rollback". ``--name ''`` was taken as no
name; ``report -o FILE`` exited 2 with click's usage text. Each is now one line, exit 1.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from brdfdb.cli.main import main
from brdfdb.store import Store
from tests import procs
from tests.conftest import make_measurement
from tests.stores import add_material

COMMANDS = (["ls"], ["show", "m"], ["fits", "m"], ["check-store"], ["rm", "m"],
            ["report", "m", "-o", "{tmp}/site"], ["export", "m", "--to", "json", "-o", "{tmp}/m.json"],
            ["ingest", "{tmp}/m.csv"])


def _csv(tmp: Path) -> Path:
    path = tmp / "m.csv"
    path.write_text("theta_i,phi_i,theta_o,phi_o,R,G,B\n10,0,20,180,0.1,0.2,0.3\n10,0,30,180,0.1,0.2,0.3\n")
    return path


def _args(command: list[str], store: str, tmp: Path) -> list[str]:
    return [a.format(tmp=tmp) for a in command] + ["--store", store]


@pytest.mark.parametrize("kind", ["/dev/null", "/dev/zero", "socket", "link to a device"])
@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_a_store_that_is_not_a_file_is_one_line(tmp_path, capsys, kind: str, command: list[str]) -> None:
    _csv(tmp_path)
    if kind == "socket":
        store = tmp_path / "sock.db"
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(store))
    elif kind == "link to a device":
        store = tmp_path / "link.db"
        os.symlink("/dev/zero", store)
    else:
        store = Path(kind)
    before = sorted(os.listdir(tmp_path))
    assert main(_args(command, str(store), tmp_path)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a store file" in err, err
    assert sorted(os.listdir(tmp_path)) == before


@pytest.mark.slow
@pytest.mark.parametrize("command", [["ls"], ["check-store"], ["ingest", "{tmp}/m.csv"]], ids=lambda c: c[0])
def test_a_fifo_store_does_not_hang(tmp_path, command: list[str]) -> None:
    """In a child with a time bound (it hung forever before)."""
    _csv(tmp_path)
    fifo = tmp_path / "fifo.db"
    os.mkfifo(fifo)
    result = procs.run(_args(command, str(fifo), tmp_path))
    assert result.returncode == 1 and "is a FIFO, not a store file" in result.stderr, result.stderr
    assert result.stderr.count("\n") == 1


@pytest.mark.parametrize("name", ["", " ", "\t", "  \n "])
def test_a_blank_name_is_refused(tmp_path, capsys, name: str) -> None:
    assert main(["ingest", str(_csv(tmp_path)), "--name", name, "--store", str(tmp_path / "s.db")]) == 1
    assert "a name needs a character other than spaces" in capsys.readouterr().err
    assert not (tmp_path / "s.db").exists()


def test_report_into_a_file_is_one_line(tmp_path, capsys) -> None:
    store = tmp_path / "s.db"
    with Store(store) as s:
        add_material(s, "m", 100)
    target = tmp_path / "afile"
    target.write_bytes(b"mine")
    assert main(["report", "m", "-o", str(target), "--store", str(store)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file, not a folder" in err, err
    assert target.read_bytes() == b"mine"


@pytest.mark.parametrize("suffix", ["-wal", "-shm", "-journal"])
@pytest.mark.parametrize("target", ["victim", "dangling"])
@pytest.mark.parametrize("command", [["ls"], ["check-store"], ["ingest", "{tmp}/m.csv"], ["rm", "m"]],
                         ids=lambda c: c[0])
def test_a_linked_log_beside_a_store_is_refused(tmp_path, capsys, suffix: str, target: str,
                                                command: list[str]) -> None:
    """A link planted at the store's ``-wal``/``-shm``/``-journal``: SQLite would open (and a
    writer write) the file it points to. Before: "cannot be read here: its write-ahead log ...
    its folder cannot be written" (a wrong reason); now the link is named, nothing touched."""
    _csv(tmp_path)
    store = tmp_path / "s.db"
    with Store(store) as s:
        s.ingest(make_measurement(100, name="m"))
    victim = tmp_path / "victim.txt"
    if target == "victim":
        victim.write_bytes(b"victim")
    os.symlink(victim, tmp_path / f"s.db{suffix}")
    before = store.read_bytes()
    assert main(_args(command, str(store), tmp_path)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"s.db{suffix}: is a symbolic link" in err, err
    assert store.read_bytes() == before
    assert (victim.read_bytes() == b"victim") if target == "victim" else not victim.exists()
