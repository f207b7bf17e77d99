"""Only ``ingest`` creates a store; every other command names a missing store and creates nothing.

``--store`` works before the command too (``brdfdb --store X ls``); the command's own wins.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from brdfdb.cli.main import main
from tests.conftest import make_measurement


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


COMMANDS = [
    ["ls"], ["ls", "--json"], ["show", "x"], ["fits", "x"], ["rm", "x"],
    ["convert", "x", "--to", "csv", "-o", "{tmp}/x.csv"], ["fit", "x"], ["fit", "--all"],
    ["eval", "empirical", "--measurement", "x", "--theta-i", "0", "--theta-o", "0", "--phi-o", "0"],
    ["report", "--all", "-o", "{tmp}/site"], ["export", "x", "--to", "json", "-o", "{tmp}/x.json"],
]


@pytest.mark.parametrize("before", [False, True], ids=["--store after", "--store before"])
@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c[:2]))
def test_a_missing_store_is_named_and_not_created(tmp_path: Path, capsys, command, before) -> None:
    store = tmp_path / "nothing-here.sqlite"
    args = [a.replace("{tmp}", str(tmp_path)) for a in command]
    args = ["--store", str(store), *args] if before else [*args, "--store", str(store)]
    code, _, err = run(capsys, *args)
    assert code == 1 and err.startswith("brdfdb: ") and err.count("\n") == 1
    assert "no such store" in err and str(store) in err
    assert not store.exists() and not list(tmp_path.iterdir())  # nothing written, no empty store


def test_store_before_the_command(tmp_path: Path, capsys) -> None:
    from brdfdb.store import Store

    store = tmp_path / "s.sqlite"
    with Store(store) as s:
        s.ingest(make_measurement(name="first"))
    code, out, _ = run(capsys, "--store", str(store), "ls", "--json")
    assert code == 0 and [r["name"] for r in json.loads(out)] == ["first"]
    other = tmp_path / "other.sqlite"
    with Store(other) as s:
        s.ingest(make_measurement(name="second", seed=2))
    code, out, _ = run(capsys, "--store", str(store), "ls", "--json", "--store", str(other))
    assert code == 0 and [r["name"] for r in json.loads(out)] == ["second"]  # the command's own wins


def test_ingest_creates_the_store(tmp_path: Path, capsys, shared_data) -> None:
    store = tmp_path / "new.sqlite"
    path = shared_data / "cornell_astm" / "cayman.astm"
    assert run(capsys, "--store", str(store), "ingest", str(path))[0] == 0
    assert store.exists()
    rows = json.loads(run(capsys, "ls", "--json", "--store", str(store))[1])
    assert [r["name"] for r in rows] == ["cayman"]
