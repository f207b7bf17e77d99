"""Lit spheres: the measurement and each fit under one directional light and a fixed camera.

An orthographic camera looks down -z at a unit sphere; a directional light of irradiance pi
(so that a white Lambertian surface facing it has radiance 1) comes from LIGHT_DIR. At each
pixel the light and view directions are expressed in the local frame of the sphere's normal
and the BRDF gives the radiance L = f(wi, wo) E cos(theta_i). Images are linear sRGB: written
as OpenEXR (float32, the numbers themselves) and shown tone-mapped as PNG with one exposure
per material, so measurement, fits and differences are comparable on the page.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path

import numpy as np

from brdfdb.geometry import normalize
from brdfdb.safemath import FloatArray

#: Pixels across a render.
SIZE = 160
#: Direction toward the light (world frame, camera along +z), upper left and in front.
LIGHT_DIR = normalize(np.array([-0.55, 0.55, 0.63]))
#: Irradiance of the light, normal to it (W m^-2 per unit radiance scale).
IRRADIANCE = np.pi
#: Exposure maps the 99th percentile of the brightest channel of the measurement's renders to 1 (a
#: channel, not luminance: a saturated blue has little luminance, and exposing for it blew a grey
#: fit out to white); the tone curve (Reinhard 2002, extended) reaches white at this
#: multiple of it, so highlights compress instead of clipping.
WHITE = 4.0
#: Grey of the PNG background (sRGB 8-bit).
BACKGROUND = 40
#: Colour of sphere pixels whose directions the measurement does not cover (sRGB 8-bit).
NO_DATA = (70, 70, 110)


def surface_frames(x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """World (t, b, n), each (M, 3), of the sphere's surface seen at screen points (x, y) inside the
    unit disc: the local frame every BRDF on the sphere is evaluated in (local +x is t)."""
    n = np.stack([x, y, np.sqrt(np.clip(1 - (x * x + y * y), 0.0, None))], axis=-1)
    # tangent frame: t = y x n, perpendicular to n and to the world y axis (the image's rows: at the
    # centre t is +x), so b = n x t runs up the sphere; degenerate only where n is parallel to y,
    # at the top and bottom of the rim, where cos theta_o = 0 anyway
    t = normalize(np.cross(np.array([0.0, 1.0, 0.0]), n))
    return t, np.cross(n, t), n


def sphere_geometry(size: int = SIZE) -> tuple[np.ndarray, FloatArray, FloatArray]:
    """Mask (size, size) of sphere pixels and local (wi, wo) (M, 3) at them."""
    c = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(c, -c)
    mask = x * x + y * y < 1.0
    t, b, n = surface_frames(x[mask], y[mask])
    view = np.array([0.0, 0.0, 1.0])

    def local(w: FloatArray) -> FloatArray:
        return normalize(np.stack([t @ w, b @ w, n @ w], axis=-1))

    return mask, local(LIGHT_DIR), local(view)


def render(brdf: Callable[[FloatArray, FloatArray], FloatArray], size: int = SIZE) -> FloatArray:
    """Linear RGB radiance (size, size, 3) float32; ``brdf(wi, wo)`` returns (M, 3) sr^-1."""
    mask, wi, wo = sphere_geometry(size)
    f = np.asarray(brdf(wi, wo), dtype=np.float64)
    radiance = f * (IRRADIANCE * np.clip(wi[:, 2], 0, None))[:, None]
    img = np.zeros((size, size, 3), dtype=np.float32)
    img[mask] = radiance
    return img


def exposure_for(*images: FloatArray) -> float:
    """One scale for all ``images`` (linear RGB, any shape (..., 3)) that brings the bright pixels of
    the brightest of them near the top of the tone curve, in every channel."""
    p99 = 0.0
    for img in images:
        top = np.asarray(img, dtype=np.float64).reshape(-1, 3).max(axis=1)
        lit = top[top > 0]
        if lit.size:
            p99 = max(p99, float(np.percentile(lit, 99)))
    return 1.0 / p99 if p99 > 0 else 1.0


def covered_pixels(covered: Callable[[FloatArray, FloatArray], np.ndarray], size: int = SIZE) -> np.ndarray:
    """(size, size) bool: sphere pixels whose (wi, wo) ``covered`` accepts (lit or not)."""
    mask, wi, wo = sphere_geometry(size)
    out = np.zeros((size, size), dtype=bool)
    out[mask] = covered(wi, wo) | (wi[:, 2] <= 0)  # unlit pixels are black whatever the data
    return out | ~mask


def tone_map(img: FloatArray, exposure: float, no_data: np.ndarray | None = None) -> np.ndarray:
    """uint8 sRGB: exposure, Reinhard's extended curve (white WHITE), sRGB encoding; background grey."""
    c = np.clip(np.asarray(img, np.float64) * exposure, 0, None)
    mapped = np.clip(c * (1 + c / WHITE**2) / (1 + c), 0, 1)
    srgb = np.where(mapped <= 0.0031308, 12.92 * mapped, 1.055 * np.power(mapped, 1 / 2.4) - 0.055)
    out = (np.clip(srgb, 0, 1) * 255 + 0.5).astype(np.uint8)
    _, sphere = sphere_mask(out.shape[0])
    out[~sphere] = BACKGROUND
    if no_data is not None:
        out[no_data] = NO_DATA
    return out


def sphere_mask(size: int) -> tuple[int, np.ndarray]:
    c = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(c, -c)
    return size, x * x + y * y < 1.0


def difference(a: FloatArray, b: FloatArray) -> FloatArray:
    """|a - b| per channel, linear."""
    return np.abs(np.asarray(a, np.float32) - np.asarray(b, np.float32))


#: Tangent strokes on the PNG of an anisotropic sphere: spacing of their centres (pixels), half
#: length of a stroke lying in the image plane (pixels; a stroke leaning away is foreshortened as
#: the surface is), and the colours of its core and its dark edge (visible on a highlight and on black).
STROKE_SPACING, STROKE_HALF = 20, 6.0
STROKE_COLOUR, STROKE_EDGE = (0, 229, 255), (10, 10, 10)
#: No strokes centred beyond this radius (the sphere's is 1): the frame turns fast near the rim.
STROKE_RIM = 0.9


def tangent_on_screen(phi: float, x: FloatArray, y: FloatArray) -> FloatArray:
    """(M, 2) screen projection (x right, y up) of the surface direction at azimuth ``phi`` in the
    local frame the BRDF is evaluated in (:func:`surface_frames`), cos(phi) t + sin(phi) b, at
    screen points (x, y) of the unit sphere: its length is the foreshortening."""
    t, b, _ = surface_frames(np.asarray(x, np.float64), np.asarray(y, np.float64))
    return (np.cos(phi) * t + np.sin(phi) * b)[:, :2]


def tangent_strokes(phi: float, size: int = SIZE) -> FloatArray:
    """(K, 2, 2) stroke endpoints (column, row) in pixels, centred on a grid over the sphere, along
    :func:`tangent_on_screen`."""
    centres = np.arange(STROKE_SPACING / 2, size, STROKE_SPACING)
    cols, rows = (a.ravel() for a in np.meshgrid(centres, centres))
    x, y = (cols + 0.5) / size * 2 - 1, -((rows + 0.5) / size * 2 - 1)  # pixel centres, as sphere_geometry
    keep = x * x + y * y < STROKE_RIM**2
    d = tangent_on_screen(phi, x[keep], y[keep])
    step = STROKE_HALF * np.column_stack([d[:, 0], -d[:, 1]])  # screen y is up, rows go down
    centre = np.column_stack([cols[keep], rows[keep]])
    return np.stack([centre - step, centre + step], axis=1)


def draw_strokes(rgb8: np.ndarray, strokes: FloatArray) -> np.ndarray:
    """A copy of the image with the strokes drawn: a dark edge, then the core, one pixel wide."""
    out = rgb8.copy()
    h, w = out.shape[:2]
    pts = []
    for (c0, r0), (c1, r1) in strokes:
        n = int(np.ceil(2 * max(abs(c1 - c0), abs(r1 - r0)))) + 1
        s = np.linspace(0.0, 1.0, n)
        pts.append(np.column_stack([np.rint(r0 + s * (r1 - r0)), np.rint(c0 + s * (c1 - c0))]).astype(int))
    if not pts:
        return out
    core = np.concatenate(pts)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r, c = np.clip(core[:, 0] + dr, 0, h - 1), np.clip(core[:, 1] + dc, 0, w - 1)
            out[r, c] = STROKE_EDGE
    out[core[:, 0], core[:, 1]] = STROKE_COLOUR
    return out


def write_exr(path: Path, img: FloatArray) -> None:
    """Linear float32 RGB OpenEXR (ZIP compression)."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    rgb = np.ascontiguousarray(img, dtype=np.float32)
    buf = io.BytesIO()  # OpenEXR takes only str paths: a folder named in non-UTF-8 bytes fails
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(buf)
    Path(path).write_bytes(buf.getvalue())


def write_png(path: Path, rgb8: np.ndarray) -> None:
    from matplotlib import image

    image.imsave(str(path), rgb8)
