"""The built site: pages, links, figures, linear renders, one viewer runtime, no network references."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

from brdfdb.reports import renders
from tests.reports.exr import read_exr


class _Refs(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for key, value in attrs:
            if key in ("href", "src") and value:
                self.refs.append(value)


def _refs(page: Path) -> list[str]:
    parser = _Refs()
    parser.feed(page.read_text(encoding="utf-8"))
    return parser.refs


def _pages(site: Path) -> list[Path]:
    return [site / "index.html", *sorted((site / "materials").glob("*.html"))]


def test_index_lists_every_material(built_site: Path) -> None:
    html = (built_site / "index.html").read_text(encoding="utf-8")
    assert "garnet_red" in html and "paper_white_rgb" in html
    assert len(list((built_site / "materials").glob("*.html"))) == 2


def test_every_link_and_image_resolves_locally(built_site: Path) -> None:
    for page in _pages(built_site):
        for ref in _refs(page):
            url = urlparse(ref)
            assert url.scheme in ("", "file"), f"{page.name}: network reference {ref}"
            if not url.path:  # "#anchor"
                continue
            target = (page.parent / unquote(url.path)).resolve()
            assert target.is_file(), f"{page.name}: {ref} does not resolve"


def test_viewer_runtime_is_written_once_not_per_page(built_site: Path) -> None:
    runtime = built_site / "assets" / "vtk-viewer.js"
    assert runtime.stat().st_size > 500_000
    for page in _pages(built_site):
        text = page.read_text(encoding="utf-8")
        assert "OfflineLocalView=" not in text and "vtkOpenGLRenderWindow" not in text
    # the runtime's favicon links to a web site are disabled
    js = runtime.read_text(encoding="utf-8")
    assert re.search(r'(\w+)=null;\1&&\[16,32,96,160,196\]', js)


def test_material_page_has_every_section(built_site: Path) -> None:
    html = (built_site / "materials" / "garnet_red.html").read_text(encoding="utf-8")
    for section in ("summary", "coverage", "lobes", "polar", "residual", "cost", "uncertainty", "stability",
                    "renders", "export"):
        assert f'id="{section}"' in html
    assert "sr⁻¹" in html and "θi" in html
    assert "unresolved" in html  # the exponent of the synthetic posterior is unresolved, said in words
    assert "not converged" in html  # the recorded warning, next to its fit
    assert "corner-" in html


def test_renders_are_linear_exr_matching_the_png(built_site: Path) -> None:
    folder = built_site / "materials" / "paper_white_rgb"
    exr = read_exr(folder / "render-measured.exr")
    assert exr.shape == (renders.SIZE, renders.SIZE, 3) and exr.dtype == np.float32
    assert np.all(np.isfinite(exr)) and exr.max() > 0
    assert (folder / "render-measured.png").stat().st_size > 1000
    diffs = sorted(folder.glob("diff-*.exr"))
    assert len(diffs) == 2  # one per fit


@pytest.fixture(scope="module")
def band_site(tmp_path_factory) -> Path:
    """garnet_red with a colour Lambert fit and a --bands 550 one, as a one-page site."""
    from brdfdb.fit import FitOptions, fit
    from brdfdb.io import read_measurement
    from brdfdb.jobs.report import build_report
    from brdfdb.store import Store
    from tests.conftest import SHARED_DATA

    path = SHARED_DATA / "cornell_astm" / "garnet_red.astm"
    if not path.is_file():
        pytest.skip(f"{path} is not present")
    folder = tmp_path_factory.mktemp("bands")
    m = read_measurement(path, "auto", None)
    with Store(folder / "s.sqlite") as store:
        store.ingest(m)
        for bands in (None, "550"):
            result = fit(m, "lambert1760:default", FitOptions(uncertainty=False, seed=1, bands=bands))
            store.save_fit(m.name, result.to_record(), result.arrays())
        build_report(store.path, [m.name], folder / "site", jobs=1)
    return folder / "site"


def test_a_band_fit_is_rendered_beside_the_measurement_on_its_band(band_site: Path) -> None:
    """A --bands 550 fit has no colour: the page shows the measurement on 550 nm too, in grey, says
    so, and the fit's difference image is taken against that render."""
    built_site = band_site
    html = (built_site / "materials" / "garnet_red.html").read_text(encoding="utf-8")
    assert "Measurement @550 nm in grey (one band has no colour)" in html
    assert "Lambert @550 nm (against the measurement @550 nm)" in html
    folder = built_site / "materials" / "garnet_red"
    grey = read_exr(folder / "render-measured-550.exr")
    lit = grey.max(axis=-1) > 0
    assert lit.any() and np.allclose(grey[lit][:, 0], grey[lit][:, 2])  # grey: R = G = B
    colour = read_exr(folder / "render-measured.exr")
    assert not np.allclose(colour[lit][:, 0], colour[lit][:, 2], rtol=0.05)  # garnet red is red


# -- anisotropic pages -------------------------------------------------------------------------

#: The notes an anisotropic page adds, one per section it changes.
ANISO_NOTES = ('id="lobes-aniso"', 'id="polar-aniso"', 'id="residual-aniso"', 'id="renders-aniso"')


def _stroke_share(png: np.ndarray, phi: float) -> float:
    """Share of the strokes drawn for ``phi`` whose middle and quarter points hold the stroke colour."""
    hits = []
    for (c0, r0), (c1, r1) in renders.tangent_strokes(phi, png.shape[0]):
        for s in (0.25, 0.5, 0.75):
            r, c = int(np.rint(r0 + s * (r1 - r0))), int(np.rint(c0 + s * (c1 - c0)))
            hits.append(bool(np.all(png[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2] == renders.STROKE_COLOUR,
                                    axis=-1).any()))
    return float(np.mean(hits))


def _png8(path: Path) -> np.ndarray:
    from matplotlib import image

    return (image.imread(str(path))[..., :3] * 255 + 0.5).astype(np.uint8)


def test_anisotropic_page_says_what_its_views_show(aniso_site: Path) -> None:
    html = (aniso_site / "materials" / "brushed.html").read_text(encoding="utf-8")
    for note in ANISO_NOTES:
        assert note in html
    assert "light: θi, and φi from the tangent" in html and "30°, φi 45°" in html
    assert "the measurement is anisotropic" in html
    assert "strokes: the measurement&#39;s tangent" in html


def test_fit_sphere_strokes_lie_along_the_fits_rotation(aniso_store: Path, aniso_site: Path) -> None:
    """The anisotropic fit's PNG carries the strokes of its u axis (its rotation, in the
    measurement's angles) and not those a quarter turn off; the measurement's PNG those of its
    tangent; the isotropic fit's none; the EXR holds the radiance alone."""
    from brdfdb.jobs.report import load_material
    from brdfdb.store import Store

    with Store(aniso_store, read_only=True) as store:
        mat = load_material(store, "brushed")
    folder = aniso_site / "materials" / "brushed"
    html = (aniso_site / "materials" / "brushed.html").read_text(encoding="utf-8")
    for f in mat.fits:
        png = _png8(folder / f"render-{f.id}.png")
        if f.model.isotropic:
            assert not np.all(png == renders.STROKE_COLOUR, axis=-1).any()
            continue
        rot = float(np.ravel(f.record.params["rotation"])[0])
        assert _stroke_share(png, rot) == 1.0
        assert _stroke_share(png, rot + np.pi / 2) < 0.5
        assert f"strokes: its u axis, {np.mod(np.degrees(rot), 180.0):.1f}° from the tangent" in html
        exr = read_exr(folder / f"render-{f.id}.exr")
        assert np.allclose(exr, renders.render(f.eval), rtol=1e-6, atol=1e-7)
    measured = _png8(folder / "render-measured.png")
    assert _stroke_share(measured, mat.measurement.tangent_phi) == 1.0


def test_isotropic_pages_have_no_anisotropic_views(built_site: Path) -> None:
    """The isotropic materials keep the page they had: no anisotropic note or control, the
    incidence control by theta_i alone, no view labels in the 3D viewer's data, no strokes."""
    for page in sorted((built_site / "materials").glob("*.html")):
        html = page.read_text(encoding="utf-8")
        assert not any(note in html for note in ANISO_NOTES), page.name
        assert "<legend>incidence θi</legend>" in html and "from the tangent" not in html
        assert '"labels"' not in re.search(r'id="lobe-info">(.*?)</script>', html, re.S)[1]
        for png in (built_site / "materials" / page.stem).glob("render-*.png"):
            assert not np.all(_png8(png) == renders.STROKE_COLOUR, axis=-1).any(), png.name
