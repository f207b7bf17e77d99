"""The whole command flow against a PostgreSQL store: ingest, fit, ls, show, export, report."""

from __future__ import annotations

import json

from brdfdb.cli.main import main
from tests.conftest import REPO
from tests.store.backends import sql


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_ingest_fit_ls_show_export_report(pg_url, tmp_path, capsys):
    sample = REPO / "samples" / "red_lacquer.csv"
    code, out, err = run(capsys, "ingest", "--store", pg_url, str(sample))
    assert code == 0, err
    code, out, err = run(capsys, "fit", "--store", pg_url, "--all", "--models", "lambert,phong",
                         "--no-uncertainty")
    assert code == 0, err
    code, out, _ = run(capsys, "ls", "--store", pg_url, "--json")
    (row,) = json.loads(out)
    assert row["name"] == "red_lacquer" and row["n_samples"] == 1672 and row["n_fits"] == 2
    code, out, _ = run(capsys, "show", "red_lacquer", "--store", pg_url, "--json")
    shown = json.loads(out)
    assert sorted(f["model"] for f in shown["fits"]) == ["lambert1760:default", "phong1975:classic"]
    code, out, err = run(capsys, "export", "red_lacquer", "--store", pg_url, "--to", "json",
                         "-o", str(tmp_path / "red.json"))
    assert code == 0, err
    assert json.loads((tmp_path / "red.json").read_text())
    code, out, err = run(capsys, "report", "--store", pg_url, "--all", "--jobs", "1",
                         "-o", str(tmp_path / "site"))
    assert code == 0, err
    assert "red_lacquer" in (tmp_path / "site" / "index.html").read_text()
    assert sql(pg_url, "SELECT COUNT(*) FROM fits")[0][0] == 2  # the report wrote nothing back


def test_unreachable_server_and_missing_database_are_one_line(pg_cluster, pg_url, capsys):
    for url, reason in ((pg_url.replace("?host=", "?host=/nonexistent"), "No such file or directory"),
                        (pg_url.replace("brdfdb_test_", "missing_"), "does not exist")):
        code, out, err = run(capsys, "ls", "--store", url)
        assert code == 1 and out == ""
        assert err.startswith("brdfdb: cannot connect to postgresql://") and reason in err
        assert len(err.strip().splitlines()) == 1


def test_password_is_never_printed(pg_url, capsys):
    # the tests' server trusts local connections: the password is taken and ignored
    url = pg_url.replace("postgresql://", "postgresql://nobody:hunter2@").replace("brdfdb_test_", "gone_")
    code, _, err = run(capsys, "ls", "--store", url)
    assert code == 1 and "hunter2" not in err and "nobody@" in err


def test_a_refused_first_file_leaves_the_empty_database_as_it_was(pg_url, tmp_path, capsys):
    """As for a new SQLite file (no file left behind): the database still has no table at all."""
    bad = tmp_path / "bad.csv"
    bad.write_text("theta_i,phi_i,theta_o,phi_o,value\n30,0,thirty,180,0.1\n")
    code, _, err = run(capsys, "ingest", "--store", pg_url, str(bad))
    assert code == 1 and str(bad) in err and len(err.strip().splitlines()) == 1
    assert sql(pg_url, "SELECT table_name FROM information_schema.tables"
                       " WHERE table_schema = current_schema()") == []
    code, _, err = run(capsys, "ingest", "--store", pg_url, str(REPO / "samples" / "red_lacquer.csv"))
    assert code == 0, err  # the store is made by the first file that is read
