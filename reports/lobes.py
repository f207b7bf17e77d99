"""3D lobes with pyvista: an interactive vtk.js scene per material and a static PNG for printing.

A lobe at incidence theta_i is the surface r(wo) * wo over the outgoing hemisphere, with r the
BRDF f (sr^-1) or f cos(theta_o), scaled so that the measured lobe's peak has radius 1 (the
page states the peak). The measured lobe (the empirical model) is an opaque surface; each fit is
a wireframe in its own colour or coloured by its value (log10 f). In residual mode the fits are
surfaces coloured by log2(f_fit / f_measured) and the measurement is a grey wireframe.

The interactive view is one vtk.js scene serialised from the pyvista plotter (trame-vtk's exporter)
holding every (incidence, radius mode, colouring, model) actor; the page's script shows one
combination at a time, so a single WebGL context serves a page. The vtk.js runtime is the one
trame-vtk ships for pyvista's ``export_html``, written once per site (:func:`write_runtime`).
"""

from __future__ import annotations

import base64
import io
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import spherical_to_vector
from brdfdb.reports.data import Material, luminance
from brdfdb.safemath import FloatArray

#: Outgoing grid of a lobe: polar and azimuthal steps (resolution against page size).
N_THETA, N_PHI = 20, 48
#: Decades of value shown by the log10 colouring below the measured peak.
VALUE_DECADES = 3.0
#: Residual colouring: log2(fit / measured), both floored at this share of the measured peak (so
#: that zeros compare), over +-RESIDUAL_LOG2 (a factor 4), as the page's residual map.
RATIO_FLOOR_REL = 1e-3
RESIDUAL_LOG2 = 2.0
#: Radius modes and colourings the page can select.
RADIUS_MODES = ("f", "fcos")
#: "model": fits in their own colour (measured by value), "value": all by log10 f, "residual": fits by
#: f_fit - f_measured (measured grey).
COLOURINGS = ("model", "value", "residual")
#: Colours of the static PNG's model wireframes (the page uses the same order).
MODEL_COLOURS = ("#e6550d", "#3182bd", "#31a354", "#756bb1", "#d6616b", "#636363", "#8c564b", "#e377c2",
                 "#bcbd22", "#17becf")
MEASURED_GREY = (0.78, 0.78, 0.78)


@dataclass
class Lobe:
    """One lobe: surface points and per-point scalars, plus what it shows."""

    model: str  # "measured" or a fit id as text
    incidence: int  # index into the page's incidence list
    radius: str
    points: FloatArray  # (N_THETA * N_PHI, 3)
    value: FloatArray  # f or f cos, luminance, sr^-1
    residual: FloatArray | None = None  # log2(fit / measured)


@dataclass
class LobeSet:
    """Every lobe of a material, and the scales the page's colour bars need."""

    incidence_deg: list[float]
    lobes: list[Lobe] = field(default_factory=list)
    peaks: dict[str, list[float]] = field(default_factory=dict)  # radius mode -> peak per incidence
    residual_range: dict[str, list[float]] = field(default_factory=dict)


def _hemisphere() -> tuple[FloatArray, FloatArray]:
    """Outgoing directions (N_THETA, N_PHI, 3) and their theta, pole to just above the horizon."""
    theta = np.linspace(0.0, np.radians(89.0), N_THETA)
    phi = np.linspace(0.0, 2 * np.pi, N_PHI)
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    return spherical_to_vector(tt, pp), tt


def compute_lobes(mat: Material) -> LobeSet:
    """Measured and fitted lobes at the page's incidence angles, in both radius modes."""
    wo, theta_o = _hemisphere()
    wo = wo.reshape(-1, 3)
    cos_o = np.cos(theta_o).reshape(-1)
    out = LobeSet(incidence_deg=list(mat.incidence_deg))
    for mode in RADIUS_MODES:
        out.peaks[mode], out.residual_range[mode] = [], []
    for k, ti in enumerate(mat.incidence_deg):
        wi = np.broadcast_to(spherical_to_vector(np.radians(ti), 0.0), wo.shape)
        measured = {None: luminance(mat.measured(wi, wo), None)}
        fitted = {}
        for f in mat.fits:
            if f.bands not in measured:
                measured[f.bands] = luminance(mat.measured(wi, wo, f.bands), f.bands)
            fitted[f.id] = (luminance(f.eval(wi, wo), f.bands), measured[f.bands])
        for mode in RADIUS_MODES:
            w = cos_o if mode == "fcos" else 1.0
            ref = measured[None] * w
            peak = float(ref.max()) if ref.max() > 0 else 1.0
            out.peaks[mode].append(peak)
            out.lobes.append(Lobe("measured", k, mode, wo * (ref / peak)[:, None], ref))
            floor = RATIO_FLOOR_REL * peak
            for fid, (val, meas) in fitted.items():
                v = val * w
                r = np.log2((v + floor) / (meas * w + floor))
                out.lobes.append(Lobe(str(fid), k, mode, wo * (v / peak)[:, None], v, r))
            out.residual_range[mode].append(RESIDUAL_LOG2)
    return out


def _colour_rgb(lobe: Lobe, colouring: str, peak: float, res_range: float, model_colour: str) -> np.ndarray:
    """uint8 (N, 3) colours: viridis of log10 value, RdBu of the residual, or the model's colour."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgb

    if colouring == "model" and lobe.model != "measured":
        rgba = np.tile([*to_rgb(model_colour), 1.0], (lobe.value.size, 1))
    elif colouring in ("value", "model"):
        lo = np.log10(peak) - VALUE_DECADES
        t = (np.log10(np.maximum(lobe.value, 1e-300)) - lo) / VALUE_DECADES
        rgba = colormaps["viridis"](np.clip(t, 0, 1))
    elif lobe.residual is None:
        rgba = np.tile([*MEASURED_GREY, 1.0], (lobe.value.size, 1))
    else:
        rgba = colormaps["RdBu_r"](np.clip(0.5 + 0.5 * lobe.residual / res_range, 0, 1))
    return (rgba[:, :3] * 255).astype(np.uint8)


def _mesh(lobe: Lobe):
    import pyvista as pv

    pts = lobe.points.reshape(N_THETA, N_PHI, 3)
    grid = pv.StructuredGrid(pts[..., 0], pts[..., 1], pts[..., 2])
    return grid.extract_surface(algorithm=None)


def _context_meshes(ti_deg: float):
    """The surface (a disc) and the incident and mirror directions (lines)."""
    import pyvista as pv

    wi = spherical_to_vector(np.radians(ti_deg), 0.0)
    mirror = wi * np.array([-1.0, -1.0, 1.0])
    disc = pv.Disc(inner=0.0, outer=1.1, c_res=48)
    lines = pv.Line((0, 0, 0), tuple(1.3 * wi)) + pv.Line((0, 0, 0), tuple(1.3 * mirror))
    return disc, lines


def _camera(plotter) -> None:
    plotter.camera_position = [(3.4, -4.4, 2.9), (0.0, 0.0, 0.3), (0.0, 0.0, 1.0)]


def _plotter(**kwargs):
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger

    # without a display VTK says "bad X server connection" and renders off-screen anyway
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    pv.OFF_SCREEN = True
    return pv.Plotter(off_screen=True, **kwargs)


def gradients() -> dict[str, str]:
    """CSS gradients of the value and residual colour maps, for the page's colour bars."""
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    def css(name: str) -> str:
        stops = ", ".join(to_hex(colormaps[name](t)) for t in np.linspace(0, 1, 11))
        return f"linear-gradient(to right, {stops})"

    return {"value": css("viridis"), "residual": css("RdBu_r")}


def model_colours(mat: Material) -> dict[str, str]:
    return {str(f.id): MODEL_COLOURS[k % len(MODEL_COLOURS)] for k, f in enumerate(mat.fits)}


def build_scene(mat: Material, lobes: LobeSet) -> tuple[bytes, list[dict]]:
    """The vtk.js scene (zip bytes) and its manifest: one entry per actor, in scene order."""
    colours = model_colours(mat)
    plotter = _plotter(window_size=(720, 520))
    plotter.set_background("white")
    entries: list[tuple[object, dict]] = []
    for k, ti in enumerate(lobes.incidence_deg):
        disc, lines = _context_meshes(ti)
        a = plotter.add_mesh(disc, color="#d9d2c3", opacity=1.0, lighting=False)
        entries.append((a, {"kind": "context", "inc": k}))
        a = plotter.add_mesh(lines, color="#444444", line_width=3)
        entries.append((a, {"kind": "context", "inc": k}))
    for lobe in lobes.lobes:
        peak = lobes.peaks[lobe.radius][lobe.incidence]
        rr = lobes.residual_range[lobe.radius][lobe.incidence]
        mesh = _mesh(lobe)
        for colouring in COLOURINGS:
            mesh.point_data["rgb"] = _colour_rgb(lobe, colouring, peak, rr, colours.get(lobe.model, ""))
            # the colour carries the message: in residual mode fits are surfaces, the measurement lines
            wire = (lobe.model == "measured") == (colouring == "residual")
            style = {"style": "wireframe", "line_width": 2} if wire else {}
            a = plotter.add_mesh(mesh.copy(), scalars="rgb", rgb=True, smooth_shading=True, **style)
            entries.append((a, {"kind": "lobe", "inc": lobe.incidence, "model": lobe.model,
                                "radius": lobe.radius, "colour": colouring}))
    _camera(plotter)
    data = _export_scene(plotter)
    plotter.close()
    return data, _manifest(data, entries)


def _export_scene(plotter) -> bytes:
    """The vtk.js standalone scene (zip of index.json), as trame-vtk's exporter writes it.

    This is the body of trame-vtk's ``viewport.geometry.view.get.export`` called directly:
    ``plotter.trame.export_vtksz`` does the same through a trame server, which is several
    times slower here and tries to download a WebAssembly viewer at start-up.
    """
    import json

    from trame_vtk.modules.vtk.serializers import (
        SynchronizationContext,
        extract_array_hash,
        initialize_serializers,
        reference_id,
        serialize,
    )

    initialize_serializers()
    plotter.render()
    window = plotter.render_window
    camera = plotter.renderer.GetActiveCamera()
    context = SynchronizationContext()
    context.set_ignore_last_dependencies(True)
    view = serialize(None, window, 1, context, 1)
    view["extra"] = {"vtkRefId": reference_id(window), "centerOfRotation": camera.GetFocalPoint(),
                     "camera": reference_id(camera)}
    hashes = {e["hash"]: dict(**e, content=context.get_cached_data_array(e["hash"], False))
              for e in extract_array_hash(view)}
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("index.json", json.dumps({"hashes": hashes, "scene": view}))
    return buffer.getvalue()


def _manifest(data: bytes, entries: list[tuple[object, dict]]) -> list[dict]:
    """Manifest ordered as the scene's actors (vtk.js adds them in this order)."""
    import json

    by_id = {_vtk_id(actor): info for actor, info in entries}
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        scene = json.loads(z.read("index.json"))
    deps = scene["scene"]["dependencies"][0]["dependencies"]
    actors = [d["id"] for d in deps if d["type"].endswith("Actor")]
    if sorted(actors) != sorted(by_id):
        raise BrdfdbError("the exported 3D scene does not hold the actors that were added (pyvista/vtk.js "
                          "export changed?)")
    return [by_id[a] for a in actors]


def _vtk_id(actor: object) -> str:
    """The id vtk.js serialisation gives an object: its address, 16 hex digits."""
    m = re.match(r"_([0-9a-f]+)_p_", actor.__this__)
    return m.group(1).rjust(16, "0") if m else ""


def scene_base64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def render_png(mat: Material, lobes: LobeSet, path: Path, fits: list[str]) -> None:
    """Static lobes (radius f, coloured by value) at every incidence, measured and ``fits``."""
    n = len(lobes.incidence_deg)
    colours = model_colours(mat)
    plotter = _plotter(shape=(1, n), window_size=(300 * n, 320), border=False)
    for k, ti in enumerate(lobes.incidence_deg):
        plotter.subplot(0, k)
        plotter.set_background("white")
        disc, lines = _context_meshes(ti)
        plotter.add_mesh(disc, color="#d9d2c3", lighting=False)
        plotter.add_mesh(lines, color="#444444", line_width=3)
        for lobe in lobes.lobes:
            wanted = lobe.model == "measured" or lobe.model in fits
            if lobe.incidence != k or lobe.radius != "f" or not wanted:
                continue
            mesh = _mesh(lobe)
            if lobe.model == "measured":
                peak = lobes.peaks["f"][k]
                mesh.point_data["rgb"] = _colour_rgb(lobe, "value", peak, 1.0, "")
                plotter.add_mesh(mesh, scalars="rgb", rgb=True, smooth_shading=True)
            else:
                plotter.add_mesh(mesh, color=colours[lobe.model], style="wireframe", line_width=2)
        plotter.add_text(f"theta_i = {ti:g} deg", position="upper_edge", font_size=11, color="black")
        _camera(plotter)
    plotter.screenshot(str(path))
    plotter.close()


# -- the vtk.js runtime, once per site ---------------------------------------------------------

_FAVICON = re.compile(r'(\w+)=document\.querySelector\("head"\);\1&&\[16,32,96,160,196\]')
#: The viewer logs the keys of every scene it loads ("hashes,scene"): a debugging leftover.
_STRAY_LOG = re.compile(r'console\.log\(Object\.keys\((\w+)\)\),')


def runtime_js() -> str:
    """trame-vtk's vtk.js viewer as a classic script that loads nothing from the network.

    The viewer page is a module script; modules do not load from ``file://``, so it is wrapped
    in an async function (same strictness, no globals leaked). Its favicon links (to a web
    site) and its stray ``console.log`` of each scene's keys are removed.
    """
    from trame_vtk.tools.vtksz2html import HTML_VIEWER_PATH

    html = Path(HTML_VIEWER_PATH).read_text(encoding="utf-8")
    start = html.find('<script type="module">')
    end = html.find("</script>", start)
    if start < 0 or end < 0:
        raise BrdfdbError(f"{HTML_VIEWER_PATH}: no vtk.js module script found (trame-vtk changed?)")
    module = html[start + len('<script type="module">'):end]
    body, count = _FAVICON.subn(r"\1=null;\1&&[16,32,96,160,196]", module)
    if count != 1:
        raise BrdfdbError(f"{HTML_VIEWER_PATH}: could not disable the viewer's favicon links "
                          "(trame-vtk changed?)")
    body, count = _STRAY_LOG.subn("", body)
    if count != 1:
        raise BrdfdbError(f"{HTML_VIEWER_PATH}: could not remove the viewer's console.log of scene keys "
                          "(trame-vtk changed?)")
    return ("window.global = window.global || {};\n(async function () {\n\"use strict\";\n" + body
            + "\n})();\n")


def write_runtime(folder: Path) -> Path:
    path = folder / "vtk-viewer.js"
    path.write_text(runtime_js(), encoding="utf-8")
    return path
