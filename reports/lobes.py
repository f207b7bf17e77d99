"""3D lobes with pyvista: an interactive vtk.js scene per material and a static PNG for printing.

A lobe at incidence theta_i is the surface r(wo) * wo over the outgoing hemisphere, with r the
BRDF f (sr^-1) or f cos(theta_o), scaled so that the measured lobe's peak has radius 1 (the
page states the peak). The measured lobe (the empirical model) is an opaque surface; each fit is
a wireframe in its own colour or coloured by its value (log10 f). In residual mode the fits are
surfaces coloured by log2(f_fit / f_measured) and the measurement is a grey wireframe.

The interactive view is one vtk.js scene serialised from the pyvista plotter (trame-vtk's exporter)
holding every (incidence, radius mode, colouring, model) actor; the page's script shows one
combination at a time, so a single WebGL context serves a page. The vtk.js runtime is the one
trame-vtk ships for pyvista's ``export_html``, written once per site (:func:`runtime_js`).
"""

from __future__ import annotations

import base64
import io
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import mirror, spherical_to_vector
from brdfdb.reports.anisotropy import View, lobe_views, shows_anisotropy
from brdfdb.reports.data import Material, luminance
from brdfdb.safemath import FloatArray

#: Base outgoing grid of a lobe: polar and azimuthal steps (resolution against page size).
N_THETA, N_PHI = 20, 48
#: Highest polar angle of the grid, radians (just above the horizon, where every model is 0).
THETA_MAX = np.radians(89.0)
#: Peak search: zoom steps, points per side of each local grid, and the shrink factor per step.
PEAK_STEPS, PEAK_POINTS, PEAK_SHRINK = 20, 9, 3.0
#: Refinement around the peak: node offsets halve from the base spacing until a lobe's half width
#: holds REFINE_PER_HALF_WIDTH of them (at most REFINE_MAX halvings: 2^-16 of 4.7°, far below any
#: measured lobe).
REFINE_PER_HALF_WIDTH, REFINE_MAX = 3, 16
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
MODEL_COLOURS = ("#e6550d", "#3182bd", "#31a354", "#756bb1", "#d6616b", "#e7ba52", "#8c564b", "#e377c2",
                 "#bcbd22", "#17becf")
#: The measurement's colour wherever fits are drawn in their model colours (no model colour is a
#: grey, and a value colour map would share hues with them: viridis holds the green of a model).
MEASURED_GREY = (0.78, 0.78, 0.78)
#: The measurement's tangent, a line across the disc of anisotropic pages (darker than the light's
#: lines, #444444, and no model's colour).
TANGENT_COLOUR = "#000000"


@dataclass
class Lobe:
    """One lobe: surface points and per-point scalars, plus what it shows."""

    model: str  # "measured" or a fit id as text
    incidence: int  # index into the page's incidence list
    radius: str
    points: FloatArray  # (n_theta * n_phi, 3)
    value: FloatArray  # f or f cos, luminance, sr^-1
    residual: FloatArray | None = None  # log2(fit / measured)
    shape: tuple[int, int] = (N_THETA, N_PHI)  # (n_theta, n_phi) of its grid


@dataclass
class LobeSet:
    """Every lobe of a material, and the scales the page's colour bars need."""

    incidence_deg: list[float]  # theta_i of each view
    lobes: list[Lobe] = field(default_factory=list)
    peaks: dict[str, list[float]] = field(default_factory=dict)  # radius mode -> peak per incidence
    residual_range: dict[str, list[float]] = field(default_factory=dict)
    views: list[View] = field(default_factory=list)  # the light of each incidence index
    anisotropic: bool = False  # views at several azimuths from the tangent
    tangent_phi: float = 0.0  # the measurement's tangent, radians in its angles

    @property
    def labels(self) -> list[str]:
        """Each view's title (theta_i, and on anisotropic pages its azimuth from the tangent)."""
        return [v.label(self.anisotropic) for v in self.views]


#: A lobe as a function: outgoing directions (N, 3) -> luminance (N,), sr^-1.
LobeValue = Callable[[FloatArray], FloatArray]
#: Spacing of the scan of the plane of incidence that seeds the peak search, radians: isotropic
#: lobes (specular, retro, off-specular) peak in that plane, and a needle lobe falls between the
#: base grid's nodes.
PLANE_SCAN_STEP = np.radians(0.2)


def _directions(theta: FloatArray, phi: FloatArray) -> FloatArray:
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    return spherical_to_vector(tt, pp).reshape(-1, 3)


def find_peak(value: LobeValue, theta_i: float, phi_i: float = 0.0) -> tuple[float, float, float]:
    """(theta, phi, value) of a lobe's maximum over the outgoing hemisphere (light at azimuth phi_i).

    Seeds: the base grid, a fine scan of the plane of incidence and the mirror direction; then
    PEAK_STEPS zooms of a small local grid around the best point, so a lobe narrower than the
    grid spacing is still found at its top.
    """
    scan = np.arange(0.0, THETA_MAX, PLANE_SCAN_STEP)
    seeds = [(t, p) for t in np.linspace(0.0, THETA_MAX, N_THETA) for p in np.linspace(0, 2 * np.pi, N_PHI)]
    seeds += [(t, p + phi_i) for t in scan for p in (0.0, np.pi)] + [(min(theta_i, THETA_MAX), np.pi + phi_i)]
    st, sp = np.array(seeds).T
    v = value(spherical_to_vector(st, sp))
    k = int(np.argmax(v))
    best_t, best_p, best_v = float(st[k]), float(sp[k]), float(v[k])
    dt, dp = THETA_MAX / (N_THETA - 1), 2 * np.pi / (N_PHI - 1)
    in_plane = any(abs(best_p - phi_i - p) < 1e-12 for p in (0.0, np.pi))  # on the plane scan: its spacing
    dt, dp = min(dt, 4 * PLANE_SCAN_STEP) if in_plane else dt, dp
    for _ in range(PEAK_STEPS):
        ts = np.clip(best_t + np.linspace(-dt, dt, PEAK_POINTS), 0.0, THETA_MAX)
        ps = best_p + np.linspace(-dp, dp, PEAK_POINTS)
        v = value(_directions(ts, ps))
        k = int(np.argmax(v))
        if v[k] > best_v:
            best_t, best_p, best_v = ts[k // PEAK_POINTS], ps[k % PEAK_POINTS], float(v[k])
        dt, dp = dt / PEAK_SHRINK * 2, dp / PEAK_SHRINK * 2  # keep the local grids overlapping
    return float(best_t), float(np.mod(best_p, 2 * np.pi)), best_v


def _half_width(value: LobeValue, t0: float, p0: float, peak: float, base: float) -> float:
    """Angle (radians) from the peak at which the lobe falls below half its height above the floor."""
    offsets = base * 2.0 ** -np.arange(REFINE_MAX + 1)
    dirs = np.concatenate([_directions(np.clip([t0 + o, t0 - o], 0, THETA_MAX), [p0]) for o in offsets])
    v = value(dirs).reshape(len(offsets), 2).min(axis=1)
    floor = float(v[0])
    inside = np.nonzero(v - floor >= 0.5 * (peak - floor))[0]
    return float(offsets[inside[0]]) if inside.size else float(offsets[-1])


def lobe_grid(value: LobeValue, theta_i: float, phi_i: float = 0.0) -> tuple[FloatArray, FloatArray]:
    """Polar and azimuthal nodes (radians) of a lobe's mesh: the base grid, plus nodes that close in
    geometrically on the lobe's peak until its half width holds several of them, so a lobe of any
    width is drawn through its true peak (the peak itself is a node)."""
    theta = np.linspace(0.0, THETA_MAX, N_THETA)
    phi = np.linspace(0.0, 2 * np.pi, N_PHI)
    t0, p0, peak = find_peak(value, theta_i, phi_i)
    base = THETA_MAX / (N_THETA - 1)
    width = _half_width(value, t0, p0, peak, base)
    # a lobe at least a base step wide is drawn well enough by the base grid and its peak node
    levels = 0 if width >= base else int(np.clip(np.ceil(np.log2(base * REFINE_PER_HALF_WIDTH / width)), 0,
                                                 REFINE_MAX))
    offsets = base * 2.0 ** -np.arange(1, levels + 1)  # the base spacing itself is in the grid
    theta = np.unique(np.clip(np.concatenate([theta, [t0], t0 + offsets, t0 - offsets]), 0.0, THETA_MAX))
    if t0 > 1e-6:  # at the pole the azimuth has no meaning
        # the same angular steps along the azimuth: d(angle) = sin(theta) d(phi)
        dphi = offsets / max(np.sin(t0), 1e-3)
        dphi = dphi[dphi < 2 * np.pi / (N_PHI - 1)]  # coarser ones add nothing to the base grid
        extra = np.mod(np.concatenate([[p0], p0 + dphi, p0 - dphi]), 2 * np.pi)
        phi = np.unique(np.concatenate([phi, extra]))
        if phi[-1] < 2 * np.pi:
            phi = np.append(phi, 2 * np.pi)  # closed in azimuth
    return theta, phi


def compute_lobes(mat: Material) -> LobeSet:
    """Measured and fitted lobes for the page's views (:func:`~brdfdb.reports.anisotropy.lobe_views`:
    each incidence angle, and on anisotropic pages each azimuth from the tangent), in both radius
    modes."""
    views = lobe_views(mat)
    out = LobeSet(incidence_deg=[v.theta_deg for v in views], views=views, anisotropic=shows_anisotropy(mat),
                  tangent_phi=mat.measurement.tangent_phi)
    for mode in RADIUS_MODES:
        out.peaks[mode], out.residual_range[mode] = [], []
    for k, view in enumerate(views):
        ti, phi_i = view.theta_deg, view.phi_abs
        wi0 = spherical_to_vector(np.radians(ti), phi_i)

        def at(wo: FloatArray, wi0: FloatArray = wi0) -> FloatArray:
            return np.broadcast_to(wi0, wo.shape)

        def measured(wo: FloatArray, bands=None) -> FloatArray:
            return luminance(mat.measured(at(wo), wo, bands), bands)

        # one grid per lobe, refined around the peak of f (f cos theta_o peaks there too, or is
        # broad enough for the base grid)
        grids = {f.id: lobe_grid(lambda wo, f=f: luminance(f.eval(at(wo), wo), f.bands), np.radians(ti),
                                 phi_i) for f in mat.fits}
        grids["measured"] = lobe_grid(measured, np.radians(ti), phi_i)
        for mode in RADIUS_MODES:
            w = (lambda wo: np.clip(wo[:, 2], 0, None)) if mode == "fcos" else (lambda wo: 1.0)
            grid = grids["measured"]
            wo = _directions(*grid)
            ref = measured(wo) * w(wo)
            peak = float(ref.max()) if ref.max() > 0 else 1.0
            out.peaks[mode].append(peak)
            shape = (len(grid[0]), len(grid[1]))
            out.lobes.append(Lobe("measured", k, mode, wo * (ref / peak)[:, None], ref, shape=shape))
            floor = RATIO_FLOOR_REL * peak
            for f in mat.fits:
                def fitted(wo: FloatArray, f=f, w=w) -> FloatArray:
                    return luminance(f.eval(at(wo), wo), f.bands) * w(wo)

                grid = grids[f.id]
                wo = _directions(*grid)
                v = fitted(wo)
                meas = measured(wo, f.bands) * w(wo)
                r = np.log2((v + floor) / (meas + floor))
                out.lobes.append(Lobe(str(f.id), k, mode, wo * (v / peak)[:, None], v, r,
                                      shape=(len(grid[0]), len(grid[1]))))
            out.residual_range[mode].append(RESIDUAL_LOG2)
    return out


def _colour_rgb(lobe: Lobe, colouring: str, peak: float, res_range: float, model_colour: str) -> np.ndarray:
    """uint8 (N, 3) colours: viridis of log10 value, RdBu of the residual, or the model's colour
    (the measurement grey)."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgb

    if colouring == "model" and lobe.model != "measured":
        rgba = np.tile([*to_rgb(model_colour), 1.0], (lobe.value.size, 1))
    elif colouring == "model":
        rgba = np.tile([*MEASURED_GREY, 1.0], (lobe.value.size, 1))
    elif colouring == "value":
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

    pts = lobe.points.reshape(*lobe.shape, 3).astype(np.float32)  # half the page weight of float64
    grid = pv.StructuredGrid(pts[..., 0], pts[..., 1], pts[..., 2])
    return grid.extract_surface(algorithm=None)


def _context_meshes(view: View):
    """The surface (a disc) and the incident and mirror directions (lines)."""
    import pyvista as pv

    wi = spherical_to_vector(np.radians(view.theta_deg), view.phi_abs)
    disc = pv.Disc(inner=0.0, outer=1.1, c_res=48)
    lines = pv.Line((0, 0, 0), tuple(1.3 * wi)) + pv.Line((0, 0, 0), tuple(1.3 * mirror(wi)))
    return disc, lines


def _tangent_line(tangent_phi: float):
    """The measurement's tangent as a line across the disc, just above it (so the disc does not hide it)."""
    import pyvista as pv

    t = 1.1 * np.array([np.cos(tangent_phi), np.sin(tangent_phi), 0.0])
    lift = np.array([0.0, 0.0, 0.004])
    return pv.Line(tuple(lift - t), tuple(lift + t))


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
    for k, view in enumerate(lobes.views):
        disc, lines = _context_meshes(view)
        a = plotter.add_mesh(disc, color="#d9d2c3", opacity=1.0, lighting=False)
        entries.append((a, {"kind": "context", "inc": k}))
        a = plotter.add_mesh(lines, color="#444444", line_width=3)
        entries.append((a, {"kind": "context", "inc": k}))
        if lobes.anisotropic:
            a = plotter.add_mesh(_tangent_line(lobes.tangent_phi), color=TANGENT_COLOUR, line_width=5)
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


#: Pixels of one incidence's view in the static PNG (before trimming its empty margins).
STATIC_VIEW = (480, 420)


#: Pixels above each row of the static PNG for its titles.
TITLE_PX = 32


def static_rows(lobes: LobeSet) -> list[list[int | None]]:
    """View indices of the static PNG, row by row: one row on isotropic pages; on anisotropic ones
    one row per azimuth from the tangent and one column per incidence (None: no view there, as
    normal incidence has one view only)."""
    if not lobes.anisotropic:
        return [list(range(len(lobes.views)))]
    thetas = list(dict.fromkeys(v.theta_deg for v in lobes.views))
    azimuths = sorted({v.phi_deg for v in lobes.views})
    at = {(v.phi_deg, v.theta_deg): k for k, v in enumerate(lobes.views)}
    return [[at.get((a, t)) for t in thetas] for a in azimuths]


def render_png(mat: Material, lobes: LobeSet, path: Path, fits: list[str]) -> None:
    """Static lobes (radius f) at every view: the measurement as a grey surface, ``fits`` as
    wireframes in their model colours; titled in the page's figure font."""
    import matplotlib.pyplot as plt

    rows = static_rows(lobes)
    images = {k: _static_view(mat, lobes, k, fits) for row in rows for k in row if k is not None}
    heights = [max(images[k].shape[0] for k in row if k is not None) for row in rows]
    # one width per column (the widest view in it), centred: the incidences stand in columns
    widths = [max(images[k].shape[1] for k in col if k is not None) for col in zip(*rows, strict=True)]
    # white above the shorter views: the surfaces of a row stand on one line and its titles share a row
    for row, height in zip(rows, heights, strict=True):
        for k, w in zip(row, widths, strict=True):
            if k is not None:
                left = (w - images[k].shape[1]) // 2
                pad = ((height - images[k].shape[0], 0), (left, w - images[k].shape[1] - left), (0, 0))
                images[k] = np.pad(images[k], pad, constant_values=255)
    width, total = sum(widths), sum(heights) + TITLE_PX * len(rows)
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, total / dpi), dpi=dpi)
    bottom = total
    for row, height in zip(rows, heights, strict=True):
        bottom -= height + TITLE_PX
        x = 0.0
        for k, w in zip(row, widths, strict=True):
            if k is not None:
                ax = fig.add_axes((x / width, bottom / total, w / width, height / total))
                ax.imshow(images[k], interpolation="none")
                ax.set_axis_off()
                ax.set_title(lobes.labels[k], fontsize=10, pad=3)
            x += w
    fig.savefig(path, format="png", dpi=dpi)
    plt.close(fig)


def _static_view(mat: Material, lobes: LobeSet, k: int, fits: list[str]) -> np.ndarray:
    """One incidence: the scene seen from the page's camera direction, fitted to its bounds and
    trimmed of empty margins (so no lobe runs off an edge and no third of the image is empty)."""
    colours = model_colours(mat)
    plotter = _plotter(window_size=STATIC_VIEW)
    plotter.set_background("white")
    disc, lines = _context_meshes(lobes.views[k])
    plotter.add_mesh(disc, color="#d9d2c3", lighting=False)
    plotter.add_mesh(lines, color="#444444", line_width=3)
    if lobes.anisotropic:
        plotter.add_mesh(_tangent_line(lobes.tangent_phi), color=TANGENT_COLOUR, line_width=5)
    framed = [disc, lines]
    for lobe in lobes.lobes:
        if lobe.incidence != k or lobe.radius != "f" or not (lobe.model == "measured" or lobe.model in fits):
            continue
        mesh = _mesh(lobe)
        if lobe.model == "measured":
            plotter.add_mesh(mesh, color=MEASURED_GREY, smooth_shading=True)
            framed.append(mesh)
        else:
            plotter.add_mesh(mesh, color=colours[lobe.model], style="wireframe", line_width=2)
    _camera(plotter)
    # framed on the measurement and the surface (keeping the direction of view): a fit's needle
    # lobe may be many times taller than the data, and would shrink them to nothing. The page's
    # caption gives how far each fit's peak reaches (peak_ratios).
    b = np.array([m.bounds for m in framed])
    plotter.reset_camera(bounds=(b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max(), b[:, 4].min(),
                                 b[:, 5].max()))
    plotter.camera.zoom(1.08)
    img = np.asarray(plotter.screenshot(return_img=True))[..., :3]
    plotter.close()
    return _trim(img, pad=6)


def peak_ratios(lobes: LobeSet, model: str) -> list[float]:
    """A fit's peak over the measured peak (radius f), per incidence."""
    out = [0.0] * len(lobes.incidence_deg)
    for lobe in lobes.lobes:
        if lobe.model == model and lobe.radius == "f":
            out[lobe.incidence] = float(np.linalg.norm(lobe.points, axis=1).max())
    return out


def _trim(img: np.ndarray, pad: int) -> np.ndarray:
    """The image cut to its non-white content plus ``pad`` pixels."""
    content = np.any(img < 250, axis=-1)
    rows, cols = np.nonzero(content.any(axis=1))[0], np.nonzero(content.any(axis=0))[0]
    if rows.size == 0:
        return img
    r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, img.shape[0])
    c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, img.shape[1])
    return img[r0:r1, c0:c1]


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

