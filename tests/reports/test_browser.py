"""The report in headless Chromium: no console errors or stray output, the 3D viewer draws, toggling a
model changes it; the page reads before the viewer's runtime loads, and without WebGL it keeps its
static view and says why."""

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
#: Flags from TOOLCHAIN.md. Software WebGL (SwiftShader) is opted in to only where a test draws the
#: 3D view (SWIFTSHADER); the other tests see what a browser without that opt-in gives the page.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
         "--virtual-time-budget=15000", "--enable-logging=stderr", "--v=0"]
SWIFTSHADER = "--enable-unsafe-swiftshader"
#: Chromium's own console notice when it falls back to software WebGL unasked (not the page's output).
CHROMIUM_NOTICE = "Automatic fallback to software WebGL has been deprecated"

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium is not installed")


def _chromium(url: str, *args: str) -> tuple[str, str]:
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args, url],
                              capture_output=True, text=True, timeout=240, check=False)
    return proc.stdout, proc.stderr


def _console_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln and CHROMIUM_NOTICE not in ln]


def _console_errors(stderr: str) -> list[str]:
    return [ln for ln in _console_lines(stderr)
            if re.search(r"Uncaught|Error|ERROR:CONSOLE|Failed to load|net::", ln)]


def _screenshot(url: str, out: Path) -> np.ndarray:
    from matplotlib import image

    _, err = _chromium(url, SWIFTSHADER, f"--window-size={WINDOW[0]},{WINDOW[1]}", f"--screenshot={out}")
    assert out.is_file(), err[-2000:]
    assert not _console_errors(err), _console_errors(err)
    x0, y0, x1, y1 = VIEWER_BOX
    return image.imread(str(out))[y0:y1, x0:x1, :3]


def test_console_output_is_seen(tmp_path: Path) -> None:
    """The probe the console tests stand on: a page's console.log reaches Chromium's log."""
    page = tmp_path / "probe.html"
    page.write_text('<!doctype html><script>console.log("brdfdb-probe")</script>', encoding="utf-8")
    _, err = _chromium(page.as_uri(), "--dump-dom")
    assert any("brdfdb-probe" in ln for ln in _console_lines(err))


@pytest.mark.parametrize("webgl", ["opted-in", "default"])
def test_pages_load_without_console_output(built_site: Path, webgl: str) -> None:
    """No errors and no stray logging, with software WebGL opted in and without (no deprecated fallback)."""
    extra = [SWIFTSHADER] if webgl == "opted-in" else []
    for page in [built_site / "index.html", *sorted((built_site / "materials").glob("*.html"))]:
        dom, err = _chromium(page.as_uri(), *extra, "--dump-dom")
        assert "</html>" in dom
        assert not _console_lines(err), (page.name, _console_lines(err))
        if page.parent.name == "materials":  # the viewer runs, or the page says why it does not
            state = re.search(r'<body[^>]*data-viewer="(\w+)"', dom)
            assert state and state[1] in ("ready", "static"), (page.name, state)
            if state[1] == "static":
                assert '<p id="lobe-status" class="note">The interactive 3D view is not shown: ' in dom


def test_without_webgl_the_page_shows_the_static_view_and_why(built_site: Path) -> None:
    page = built_site / "materials" / "garnet_red.html"
    dom, err = _chromium(page.as_uri(), "--disable-3d-apis", "--dump-dom")
    assert not _console_lines(err), _console_lines(err)
    assert re.search(r'<body[^>]*data-viewer="static"', dom)
    status = re.search(r'<p id="lobe-status" class="note">(.*?)</p>', dom, re.S)
    assert status and "no WebGL" in status[1]
    assert re.search(r'<div class="viewer-wrap" hidden', dom)
    assert 'src="garnet_red/lobes.png"' in dom and "vtk-viewer.js" not in dom.split("</main>")[-1]


def test_viewer_runtime_loads_after_the_page_is_read(built_site: Path) -> None:
    """No script tag of the 1 MB runtime in the page (it would hold up DOMContentLoaded); the page's
    script adds it once the document has been parsed."""
    page = built_site / "materials" / "garnet_red.html"
    html = page.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*vtk-viewer\.js", html)
    dom, _ = _chromium(page.as_uri(), SWIFTSHADER, "--dump-dom")
    tail = dom.split("</footer>")[-1]
    runtime = r'<script src="\.\./assets/vtk-viewer\.js" async=""></script>'
    assert re.search(r'<script src="\.\./assets/report\.js"></script>\s*' + runtime, tail), tail[:300]


def test_viewer_loads_every_actor(built_site: Path) -> None:
    page = built_site / "materials" / "garnet_red.html"
    dom, _ = _chromium(page.as_uri(), SWIFTSHADER, "--dump-dom")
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


def _measure(page: Path, expression: str, width: int) -> object:
    """Evaluate a JavaScript expression over ``d``, the document of ``page`` laid out in a frame
    ``width`` CSS pixels wide (headless windows are at least 500 px wide); returns its JSON value.

    The frame page sits beside ``page`` and file access between them is allowed for this run.
    """
    probe = page.with_name(f"probe-{page.name}")
    probe.write_text(
        f'<!doctype html><title>-</title><iframe id="f" src="{page.name}" width="{width}" height="900">'
        "</iframe>"
        '<script>f.addEventListener("load", () => { const d = f.contentDocument; '
        f"document.title = JSON.stringify({expression}); }});</script>", encoding="utf-8")
    try:
        dom, _ = _chromium(probe.as_uri(), "--allow-file-access-from-files", "--window-size=1600,1000",
                           "--dump-dom")
    finally:
        probe.unlink()
    title = re.search(r"<title>(.*?)</title>", dom, re.S)[1]
    return json.loads(title.replace("&quot;", '"').replace("&amp;", "&"))


def test_index_has_no_page_wide_horizontal_scroll_at_420_px(built_site: Path) -> None:
    client, scroll = _measure(built_site / "index.html",
                              "[d.documentElement.clientWidth, d.documentElement.scrollWidth]", 420)
    assert scroll <= client, f"the index is {scroll} px wide in a {client} px wide page"


def test_fit_table_fits_a_1400_px_page(built_site: Path) -> None:
    page = built_site / "materials" / "garnet_red.html"
    table = "d.querySelector('table.fits')"
    sizes = _measure(page, "[d.documentElement.clientWidth, d.documentElement.scrollWidth, "
                           f"{table}.scrollWidth, {table}.clientWidth]", 1400)
    page_client, page_scroll, table_scroll, table_client = sizes
    assert page_scroll <= page_client and table_scroll <= table_client, sizes


def test_anisotropic_page_shows_its_views_in_the_browser(aniso_site: Path, tmp_path: Path) -> None:
    """The anisotropic page loads with no console output; its light control lists each incidence
    at 0, 45 and 90 degrees from the tangent (normal incidence once); picking a view from the
    control (``&inc=K``, as a click) shows that view's actors, names the light's azimuth under
    the viewer and changes the picture; the along/across cuts and their note are on the page."""
    page = aniso_site / "materials" / "brushed.html"
    _, err = _chromium(page.as_uri(), SWIFTSHADER, "--dump-dom")
    assert not _console_lines(err), _console_lines(err)
    # in "#only-lobes" mode SwiftShader logs its own "GPU stall due to ReadPixels" notices (as on the
    # isotropic pages): not the page's output, so only errors are checked there
    dom, err = _chromium(f"{page.as_uri()}#only-lobes&inc=5", SWIFTSHADER, "--dump-dom")
    assert not _console_errors(err), _console_errors(err)
    assert re.search(r'<body[^>]*data-viewer="ready"', dom)
    labels = re.findall(r'<input type="radio" name="inc" value="\d+"[^>]*> ([^<]*)</label>', dom)
    assert [s.strip() for s in labels] == ["0°", "30°, φi 0°", "30°, φi 45°", "30°, φi 90°", "60°, φi 0°",
                                           "60°, φi 45°", "60°, φi 90°"]
    viewer = re.search(r'<div id="lobe-viewer"[^>]*>', dom)[0]
    assert 'data-state="inc=5 ' in viewer
    peak = re.search(r'<p id="lobe-peak"[^>]*>(.*?)</p>', dom, re.S)[1]
    assert peak.startswith("Measured peak at θi = 60°, φi = 45° from the tangent:"), peak
    assert "along the tangent" in dom and "across the tangent" in dom
    first = _screenshot(f"{page.as_uri()}#only-lobes&inc=4", tmp_path / "a.png")
    turned = _screenshot(f"{page.as_uri()}#only-lobes&inc=6", tmp_path / "b.png")
    assert first.std() > 0.02, "the 3D viewer is blank"
    assert np.abs(first - turned).mean() > 1e-3, "the light's azimuth did not change the picture"
