"""Build the static report site: an index of materials and one page per material.

Layout of the output folder::

    index.html
    assets/        report.css, report.js, vtk-viewer.js (the 3D runtime, once per site)
    materials/<m>.html
    materials/<m>/ figures (PNG), renders (PNG shown, linear OpenEXR linked)

The pages are built by :mod:`brdfdb.jobs.report`, which loads each material and runs the
workers; this module only writes files from values. Every page opens from ``file://`` with no
network: figures are files beside the page, the 3D
scene is embedded in its page, and the scripts are the site's own. File names come from
:func:`brdfdb.sanitize.safe_filename`, so no material name can write outside the folder.

Every file is written through :class:`brdfdb.safeio.OutputRoot` (fresh temporary file, renamed
into place; a link anywhere in the site refused). Figures are drawn into a private staging
folder and moved into place. Each ``materials/<m>/`` keeps a manifest of the files brdfdb wrote
there; a rebuild removes only those, so a user's own files in it survive.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from jinja2 import Environment, PackageLoader

from brdfdb import __version__
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.select import RANK_METRIC
from brdfdb.export.targets import all_targets
from brdfdb.reports import anisotropy, lobes, planning, plots, renders
from brdfdb.reports.data import Material, to_display_rgb
from brdfdb.reports.words import explain, param_rows
from brdfdb.safeio import Manifest, OutputRoot, remove_stale_stages
from brdfdb.sanitize import page_text, safe_filename, safe_join

#: Static files copied from the templates folder into assets/.
_ASSETS = ("report.css", "report.js")
#: Export targets linked from a page (with --exports), and the file suffix of each.
EXPORT_SUFFIX = {t.name: t.suffixes[0] for t in all_targets()}
#: Metrics shown as table columns, in this order, when present.
METRIC_ORDER = ("l2", "log", "cbrt", "rel")


@dataclass
class SiteResult:
    index: Path | None  # None: no page was built, so no index was written
    pages: list[Path]
    failed: list[tuple[str, str]] = field(default_factory=list)  # (material, reason): no page


def environment() -> Environment:
    """Jinja2 with autoescaping on for every template (names and metadata come from files), and
    bidirectional controls in every value shown as escapes (a name cannot reorder the page)."""
    env = Environment(loader=PackageLoader("brdfdb.reports", "templates"), autoescape=True,
                      trim_blocks=True, lstrip_blocks=True, finalize=page_text)
    env.filters["num"] = _num
    return env


def _num(value: Any, digits: int = 4) -> str:
    """Numbers for tables: 4 significant digits, blanks for missing values."""
    if value is None:
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not np.isfinite(v):
        return "—"
    return f"{v:.{digits}g}"


@dataclass
class SiteBuild:
    """A site being built: its output root, the page file of each material, whether it is new."""

    out: Path
    names: list[str]
    pages: list[str]
    new_site: bool


def start_site(names: list[str], out: Path, what: str) -> SiteBuild:
    """Prepare ``out`` for the pages of ``names`` (created; links refused; the assets written).

    ``what`` names the source in the error for no names (the store's location)."""
    if not names:
        raise BrdfdbError(f"{what}: no measurements to report")
    new_site = not os.path.lexists(out)
    root = OutputRoot(out)
    root.refuse_links(out / "index.html", out / "assets", out / "materials")  # before any work
    if os.path.isdir(out / "materials"):
        remove_stale_stages(root, out / "materials")  # left by a run that was killed
    _write_assets(root, out / "assets")
    root.mkdir(out / "materials")
    taken: set[str] = set()
    pages = [safe_filename(name, taken, ".html") for name in names]
    return SiteBuild(out, list(names), pages, new_site)


def finish_site(site: SiteBuild, results: list[dict[str, Any] | str]) -> SiteResult:
    """The index over the pages built (each result an index row, or why the page failed)."""
    out = site.out
    # one material that cannot be shown (bad stored data, a bug) costs its page, not the site
    rows = [r for r in results if isinstance(r, dict)]
    failed = [(name, r) for name, r in zip(site.names, results, strict=True) if isinstance(r, str)]
    if not rows:  # no page: an earlier index stays, and a site this run created goes
        if site.new_site:
            _remove_new_site(out)
        return SiteResult(index=None, pages=[], failed=failed)
    root = OutputRoot(out, create=False)
    index = root.write_text(safe_join(out, "index.html"), environment().get_template("index.html").render(
        rows=rows, version=__version__, rank_metric=RANK_METRIC))
    built = [p for p, r in zip(site.pages, results, strict=True) if isinstance(r, dict)]
    return SiteResult(index=index, pages=[safe_join(out / "materials", p) for p in built], failed=failed)


def _remove_new_site(out: Path) -> None:
    """Remove the site folder this run created and left without a page: its regular files and
    folders, never a link or what one points to (nothing else can be in a folder this new)."""
    for folder, dirs, files in os.walk(out, topdown=False, followlinks=False):
        for name in files:
            path = os.path.join(folder, name)
            if stat.S_ISREG(os.lstat(path).st_mode):
                os.unlink(path)
        for name in dirs:
            with contextlib.suppress(OSError):  # a link, or not empty: left
                if not os.path.islink(os.path.join(folder, name)):
                    os.rmdir(os.path.join(folder, name))
    with contextlib.suppress(OSError):
        os.rmdir(out)


#: ``exporter(mat, folder, stem) -> [(target, paths or None, error)]``: a material's exports.
Exporter = Callable[[Material, Path, str], list[tuple[str, list[Path], str]]]


def build_page(mat: Material, page: str, out: str | Path, exporter: Exporter | None = None) -> dict[str, Any]:
    """One material page (in a worker process or in this one); returns its index row.

    ``exporter`` writes the material's renderer exports (the jobs layer's, which has the store);
    the page links them."""
    root = OutputRoot(out, create=False)
    folder = root.mkdir(safe_join(root.path / "materials", Path(page).stem))
    manifest = Manifest(root, folder)
    mat.page = page
    links = _write_exports(exporter, mat, root, manifest) if exporter is not None and mat.fits else None
    build_material(environment(), mat, root.path, links, manifest)
    manifest.finish()  # files of an earlier run that this one did not write; nothing else
    return _index_row(mat)


def _write_exports(exporter: Exporter, mat: Material, root: OutputRoot,
                   manifest: Manifest) -> list[dict[str, Any]]:
    """Every export target of the material's default fit, under materials/<m>/export/."""
    stem = Path(mat.page).stem
    folder = root.mkdir(safe_join(root.path / "materials", f"{stem}/export"))
    links = []
    for target, paths, error in exporter(mat, folder, stem):
        if error:  # a target that cannot express this fit says why on the page
            links.append({"target": target, "error": error, "files": []})
            continue
        manifest.add(paths)
        files = [f"{stem}/export/{p.relative_to(folder).as_posix()}" for p in paths]
        links.append({"target": target, "error": "", "files": files})
    return links


def _write_assets(root: OutputRoot, folder: Path) -> None:
    root.mkdir(folder)
    templates = resources.files("brdfdb.reports") / "templates"
    for name in _ASSETS:
        root.write_text(folder / name, (templates / name).read_text(encoding="utf-8"))
    root.write_text(folder / "vtk-viewer.js", lobes.runtime_js())


def _index_row(mat: Material) -> dict[str, Any]:
    best = mat.best
    kept, why = mat.kept
    s = mat.summary
    return {"name": mat.name, "page": f"materials/{mat.page}",
            "thumb": f"materials/{Path(mat.page).stem}/render-measured.png",
            "format": s.format, "channels": s.describe_channels(), "samples": s.n_samples,
            "best": best.short if best else "", "best_error": best.error if best else None,
            "kept": kept.short if kept else "", "kept_why": why,
            "kept_error": kept.error if kept else None,
            "fit_time": sum(float(f.record.wall_time_s or 0) for f in mat.fits) or None,
            "n_fits": len(mat.fits)}


def build_material(env: Environment, mat: Material, out: Path,
                   export_links: list[dict[str, str]] | None = None,
                   manifest: Manifest | None = None) -> Path:
    """Figures, renders and the page of one material; returns the page's path.

    ``manifest`` records the files written in ``materials/<m>/`` (the caller finishes it, which
    removes the files of an earlier run that are not written again); without one, a manifest is
    kept here."""
    root = OutputRoot(out, create=False)
    stem = Path(mat.page).stem
    folder = root.mkdir(safe_join(root.path / "materials", stem))
    own = manifest is None
    manifest = Manifest(root, folder) if own else manifest
    rel = f"{stem}/"
    with root.stage_folder(folder) as stage:  # figure libraries write by name: a private folder
        context = _page_context(mat, stage, rel)
        for tmp in sorted(stage.iterdir()):
            manifest.add([root.install(tmp, folder / tmp.name)])
    context["export_links"] = export_links
    context["export_targets"] = list(EXPORT_SUFFIX)
    page = root.write_text(safe_join(root.path / "materials", mat.page),
                           env.get_template("material.html").render(**context))
    if own:
        manifest.finish()
    return page


def _page_context(mat: Material, folder: Path, rel: str) -> dict[str, Any]:
    fits = mat.fits
    models = [{"id": str(f.id), "title": f.title, "short": f.short, "key": f.key, "colour": plots.colour(k)}
              for k, f in enumerate(fits)]
    shown = [str(f.id) for f in _static_fits(mat)]
    lobe_set, scene, manifest = _write_figures(mat, folder, shown)
    has_fits = bool(fits)
    best, (kept, why) = mat.best, mat.kept
    return {
        "mat": mat, "s": mat.summary, "channels": mat.summary.describe_channels(), "rel": rel,
        "masked_samples": plots.masked_samples(mat),
        "metadata": list(mat.metadata.items()), "models": models, "has_fits": has_fits,
        "scene_b64": lobes.scene_base64(scene),
        "lobe_info": {"manifest": manifest, "incidence": lobe_set.incidence_deg, "peaks": lobe_set.peaks,
                      "residual": lobe_set.residual_range, "models": models,
                      "default_models": ["measured", *shown], "decades": lobes.VALUE_DECADES,
                      "gradients": lobes.gradients(),
                      **({"labels": lobe_set.labels} if lobe_set.anisotropic else {})},
        "static_models": [dict(m, reach=_reach(lobe_set, m["id"])) for m in models if m["id"] in shown],
        "metrics": _metric_columns(fits),
        "fit_rows": [_fit_row(f, k, best, kept) for k, f in enumerate(fits)],
        "uncertainty": [_uncertainty(f, k, folder, rel) for k, f in enumerate(fits)],
        "renders": _renders(mat, folder, rel), "next": planning.next_measurements(mat, folder, rel),
        "kept": kept, "kept_why": why, "best": best,
        "rank_metric": RANK_METRIC, "version": __version__,
        "aniso": _anisotropy(mat, lobe_set),
    }


def _anisotropy(mat: Material, lobe_set: lobes.LobeSet) -> dict[str, Any] | None:
    """What the page says about its anisotropic views; None on an isotropic page."""
    if not lobe_set.anisotropic:
        return None
    return {"views": lobe_set.views, "why": anisotropy.reason(mat), "frame": anisotropy.frame_text(mat),
            "azimuths": ", ".join(f"{a:g}°" for a in anisotropy.AZIMUTHS_DEG),
            "normal_deg": anisotropy.NORMAL_DEG}


def _write_figures(mat: Material, folder: Path, shown: list[str]) -> tuple[lobes.LobeSet, bytes, list[dict]]:
    """Every figure file of a page; returns the lobes and the 3D scene the page embeds."""
    lobe_set = lobes.compute_lobes(mat)
    scene, manifest = lobes.build_scene(mat, lobe_set)
    lobes.render_png(mat, lobe_set, folder / "lobes.png", shown)
    plots.coverage(mat, folder / "coverage.png")
    plots.polar_cuts(mat, folder / "polar-log.png", folder / "polar-lin.png")
    plots.residual_maps(mat, folder / "residual.png")
    if mat.fits:
        plots.convergence(mat.fits, folder / "convergence.png")
        plots.error_vs_cost(mat.fits, folder / "cost.png", RANK_METRIC)
    return lobe_set, scene, manifest


#: A fit lobe taller than this multiple of the measured peak runs out of the static view's frame.
REACH_NOTE = 1.5


def _reach(lobe_set: lobes.LobeSet, model: str) -> str:
    """'' or which incidences the fit's lobe runs out of the static frame at, and how far."""
    ratios = lobes.peak_ratios(lobe_set, model)
    if lobe_set.anisotropic:  # each view named in full: theta_i and its azimuth from the tangent
        parts = [f"{lobe_set.labels[k]}: {r:.3g}×" for k, r in enumerate(ratios) if r > REACH_NOTE]
        return "" if not parts else "peak over the measured peak, beyond the frame at " + "; ".join(parts)
    parts = [f"{lobe_set.incidence_deg[k]:g}°: {r:.3g}×" for k, r in enumerate(ratios) if r > REACH_NOTE]
    return "" if not parts else "peak over the measured peak, beyond the frame at θi = " + ", ".join(parts)


def _static_fits(mat: Material) -> list:
    """Fits drawn by default (3D and PNG): the best and the kept one."""
    out = []
    for f in (mat.best, mat.kept[0]):
        if f is not None and f not in out:
            out.append(f)
    return out


def _metric_columns(fits: list) -> list[str]:
    seen = {m for f in fits for m in f.record.errors}
    return [m for m in METRIC_ORDER if m in seen] + sorted(seen - set(METRIC_ORDER))


def _fit_row(f, k: int, best, kept) -> dict[str, Any]:
    r = f.record
    return {"id": f.id, "title": f.title, "short": f.short, "key": f.key, "colour": plots.colour(k),
            "metric": r.metric, "errors": r.errors, "wall_time_s": r.wall_time_s,
            "ns_per_sample": r.ns_per_sample, "n_evals": r.n_evals,
            "optimizer": r.optimizer, "seed": r.seed, "n_params": f.n_params,
            "is_best": best is not None and f.id == best.id, "is_kept": kept is not None and f.id == kept.id,
            "warnings": [(w, explain(w)) for w in r.warnings],
            "export_json": _export_json(f)}


def _export_json(f) -> str:
    r = f.record
    snippet = {"model": r.model, "metric": r.metric, "error": r.error, "params": r.params,
               "units": {p.name: p.unit for p in f.model.params}, "channels": list(r.channels),
               "bands_nm": None if r.bands is None else list(r.bands)}
    return json.dumps(snippet, indent=2)


def _uncertainty(f, k: int, folder: Path, rel: str) -> dict[str, Any]:
    log_params = {p.name for p in f.model.params if p.log_scale}
    corner = plots.corner(f, folder / f"corner-{f.id}.png")
    mc = _mcmc_text(f.record.mcmc or {})
    return {"id": f.id, "title": f.title, "colour": plots.colour(k), "rows": param_rows(f.record, log_params),
            "corner": f"{rel}corner-{f.id}.png" if corner else None, "mcmc": mc,
            "warnings": [(w, explain(w)) for w in f.record.warnings]}


#: MCMC summary fields shown, with their labels.
_MCMC_FIELDS = (("walkers", "walkers"), ("kept_steps", "kept steps"), ("burn_in", "burn-in"),
                ("acceptance", "acceptance"), ("tau_max", "max τ (steps)"), ("ess_min", "min ESS"),
                ("time_s", "time (s)"))


def _mcmc_text(mc: dict[str, Any]) -> str:
    """One line: the chain's size and health, and whether it converged."""
    parts = [f"{label} {_num(mc[key], 3)}" for key, label in _MCMC_FIELDS if mc.get(key) is not None]
    if "converged" in mc:
        parts.append("converged" if mc["converged"] else "NOT converged: intervals are rough")
    return "; ".join(parts)


def _renders(mat: Material, folder: Path, rel: str) -> list[dict[str, Any]]:
    """Lit spheres of the measurement and each fit, with differences; PNG shown, EXR linked.

    A fit on a few spectral bands has no colour (it is drawn grey, the mean of its bands), so the
    measurement is also rendered on those bands, in grey, and the fit is compared with that.
    """
    all_bands = mat.measurement.channels.wavelengths_nm
    no_data = ~renders.covered_pixels(lambda wi, wo: plots.coverage_mask(mat, wi, wo))
    measured = {None: renders.render(lambda wi, wo: mat.measured(wi, wo))}
    for f in mat.fits:
        if f.bands is not None and f.bands not in measured:
            measured[f.bands] = renders.render(
                lambda wi, wo, b=f.bands: to_display_rgb(mat.measured(wi, wo, b), b, all_bands))
    for img in measured.values():
        img[no_data] = 0.0
    fitted = {f.id: renders.render(lambda wi, wo, f=f: to_display_rgb(f.eval(wi, wo), f.bands, all_bands))
              for f in mat.fits}
    exposure = renders.exposure_for(*measured.values())  # a fit far off the data shows as such
    tp = mat.measurement.tangent_phi
    tangent = None if mat.measurement.isotropic else (tp, "strokes: the measurement's tangent", "")
    out = [_write_render(folder, rel, "measured", "Measurement (interpolated)", measured[None], exposure,
                         None, no_data, tangent)]
    for bands, img in measured.items():
        if bands is not None:
            tag = "measured-" + "-".join(f"{b:g}" for b in bands)
            out.append(_write_render(folder, rel, tag, f"Measurement {_bands_text(bands, all_bands)}", img,
                                     exposure, None, no_data, tangent))
    for f in mat.fits:
        diff = renders.difference(fitted[f.id], measured[f.bands])
        diff[no_data] = 0.0
        title = f.short if f.bands is None else f"{f.short} (against the measurement {_bands_text(f.bands)})"
        out.append(_write_render(folder, rel, str(f.id), title, fitted[f.id], exposure, diff, no_data,
                                 _fit_strokes(f, tp)))
    return out


def _fit_strokes(f, tangent_phi: float) -> tuple[float, str, str] | None:
    """An anisotropic fit's u axis (azimuth in the measurement's angles) and its caption's two
    lines; None for a fit with no tangent frame."""
    u = anisotropy.fit_u_phi(f)
    if u is None:
        return None
    turn = anisotropy.wrap_deg(np.degrees(u - tangent_phi))
    return u, f"strokes: its u axis, {turn:.1f}° from the tangent", anisotropy.axis_values(f)


def _bands_text(bands: tuple[float, ...], all_bands: tuple[float, ...] | None = None) -> str:
    """'@550 nm', with why it is grey when ``all_bands`` is given and the bands are too few for colour."""
    text = f"@{bands[0]:g} nm" if len(bands) == 1 else f"@{len(bands)} bands"
    if all_bands is None or tuple(bands) == tuple(all_bands):
        return text
    return text + (" in grey (one band has no colour)" if len(bands) == 1
                   else " in grey (the mean of its bands: too few for a colour)")


def _write_render(folder: Path, rel: str, tag: str, title: str, img, exposure: float, diff,
                  no_data, strokes: tuple[float, str, str] | None = None) -> dict[str, Any]:
    """A render's EXR (the numbers only) and PNG, and its difference's; ``strokes`` (an azimuth in
    the measurement's angles and its caption's two lines) are drawn on the PNG of the render."""
    renders.write_exr(folder / f"render-{tag}.exr", img)
    png = renders.tone_map(img, exposure, no_data if tag.startswith("measured") else None)
    if strokes is not None:
        png = renders.draw_strokes(png, renders.tangent_strokes(strokes[0], png.shape[0]))
    renders.write_png(folder / f"render-{tag}.png", png)
    item = {"title": title, "png": f"{rel}render-{tag}.png", "exr": f"{rel}render-{tag}.exr",
            "diff_png": None, "diff_exr": None, "tangent": strokes[1:] if strokes else ()}
    if diff is not None:
        renders.write_exr(folder / f"diff-{tag}.exr", diff)
        renders.write_png(folder / f"diff-{tag}.png", renders.tone_map(diff, exposure, no_data))
        item.update(diff_png=f"{rel}diff-{tag}.png", diff_exr=f"{rel}diff-{tag}.exr")
    return item
