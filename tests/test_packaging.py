"""A normal (non-editable) install carries the whole package: cli, reports and its templates."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO


def test_normal_install_imports_and_runs(tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--target", str(target), str(REPO)], check=True, cwd=tmp_path, capture_output=True)
    assert not (target / "cli").exists() and not (target / "reports").exists()  # no generic top-level names
    templates = sorted(p.name for p in (target / "brdfdb" / "reports" / "templates").iterdir())
    assert templates and all(name.endswith((".html", ".css", ".js")) for name in templates)
    probe = ("import brdfdb, brdfdb.cli.main as m, brdfdb.reports;"
             f"assert brdfdb.__file__.startswith({str(target)!r}), brdfdb.__file__;"
             "raise SystemExit(m.main(['models', '--json']))")
    env = {"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "lambert1760:default" in run.stdout
