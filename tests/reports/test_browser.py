"""The report in headless Chromium: no console errors, the 3D viewer draws, toggling a model changes it."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: Window of the screenshots, and the part of it the viewer fills in "#only-lobes" mode (x0, y0, x1, y1).
WINDOW = (1280, 760)
VIEWER_BOX = (40, 180, 860, 660)
#: Flags from TOOLCHAIN.md, plus opting in to SwiftShader WebGL without a deprecation message.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
         "--enable-unsafe-swiftshader", "--virtual-time-budget=15000", "--enable-logging=stderr", "--v=0"]

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")


def _chromium(url: str, *args: str) -> tuple[str, str]:
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args, url],
                              capture_output=True, text=True, timeout=240, check=False)
    return proc.stdout, proc.stderr


def _console_errors(stderr: str) -> list[str]:
    lines = [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]
    return [ln for ln in lines if re.search(r"Uncaught|Error|ERROR:CONSOLE|Failed to load|net::", ln)]


def _screenshot(url: str, out: Path) -> np.ndarray:
    from matplotlib import image

    _, err = _chromium(url, f"--window-size={WINDOW[0]},{WINDOW[1]}", f"--screenshot={out}")
    assert out.is_file(), err[-2000:]
    assert not _console_errors(err), _console_errors(err)
    x0, y0, x1, y1 = VIEWER_BOX
    return image.imread(str(out))[y0:y1, x0:x1, :3]


def test_pages_load_without_console_errors(built_site: Path) -> None:
    for page in [built_site / "index.html", *sorted((built_site / "materials").glob("*.html"))]:
        dom, err = _chromium(page.as_uri(), "--dump-dom")
        assert "</html>" in dom
        assert not _console_errors(err), (page.name, _console_errors(err))
        if page.parent.name == "materials":  # the viewer logs one line: proof that console output is seen
            assert ":CONSOLE" in err


def test_viewer_loads_every_actor(built_site: Path) -> None:
    page = built_site / "materials" / "garnet_red.html"
    dom, _ = _chromium(page.as_uri(), "--dump-dom")
    info = json.loads(re.search(r'id="lobe-info">(.*?)</script>', dom, re.S)[1])
    viewer = re.search(r'<div id="lobe-viewer"[^>]*>', dom)[0]
    assert f'data-actors="{len(info["manifest"])}"' in viewer
    assert "data-state=" in viewer
    assert "<canvas" in dom


def test_canvas_is_drawn_and_toggling_a_model_changes_it(built_site: Path, tmp_path: Path) -> None:
    page = built_site / "materials" / "paper_white_rgb.html"
    html = page.read_text(encoding="utf-8")
    info = json.loads(re.search(r'id="lobe-info">(.*?)</script>', html, re.S)[1])
    shown = [m for m in info["default_models"] if m != "measured"]
    base = _screenshot(f"{page.as_uri()}#only-lobes", tmp_path / "a.png")
    assert base.std() > 0.02, "the 3D viewer is blank"
    toggled = _screenshot(f"{page.as_uri()}#only-lobes&toggle={shown[0]}", tmp_path / "b.png")
    assert np.abs(base - toggled).mean() > 1e-3, "hiding a model did not change the picture"
