"""What the RGL tests share: the shared-data files, uniform directions, Mitsuba 3's ``measured``
plugin as the independent reference (variant ``scalar_rgb``), and a tensor_file writer for
synthetic and broken files. Mitsuba's ``eval(ctx, si, wo)`` returns f * cos(theta_o) with
``si.wi`` the file's incidence direction, which is our ``wi``; we divide by wo.z.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from brdfdb.io import rgl

RGL_FILES = {
    "paper_white_rgb.bsdf": "White A4 paper (160 gsm)",
    "cc_ibiza_sunset_rgb.bsdf": "TeckWrap vinyl wrapping film (Ibiza Sunset RD02)",
    "vch_golden_yellow_rgb.bsdf": "TeckWrap vinyl wrapping film (Golden Yellow VCH508N)",
    "colodur_napoli_4f_rgb.bsdf": "Coop Colodur wall paint sample swatch (Napoli 4F)",
}
N_PAIRS = 1000
REL_TOL = 1e-3  # float32 (Mitsuba) against float64 (ours); measured worst is about 2e-4
VALUE_FLOOR = 1e-3  # sr^-1: below it relative error is float32 noise


def rgl_dir(shared_data: Path) -> Path:
    d = shared_data / "rgl_epfl"
    if not d.is_dir():
        pytest.skip(f"{d} is not present")
    return d


def hemisphere(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform directions on the upper hemisphere."""
    z = rng.uniform(0.0, 1.0, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def mitsuba_brdf(path: Path, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """f (sr^-1) from Mitsuba 3 ``measured``, pair by pair, as it returns them (negatives too)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    out = np.zeros((wi.shape[0], 3))
    for k in range(wi.shape[0]):
        si.wi = mi.Vector3f(*wi[k])
        out[k] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*wo[k]))) / wo[k, 2]
    return out


def worst_relative(ours: np.ndarray, ref: np.ndarray) -> tuple[float, int]:
    big = ref > VALUE_FLOOR
    rel = np.abs(ours[big] - ref[big]) / ref[big]
    return float(rel.max()), int(big.sum())


# --- tensor_file writer for synthetic and broken files ---------------------------------------

def write_tensor_file(fields: dict[str, np.ndarray] | list[tuple[str, np.ndarray]],
                       codes: dict[str, int] | None = None) -> bytes:
    """A tensor_file (v1.0) holding ``fields`` in order; ``codes`` overrides dtype codes."""
    items = list(fields.items()) if isinstance(fields, dict) else list(fields)
    code_of = {np.dtype(v): k for k, v in rgl.DTYPES.items()}
    codes = codes or {}
    header_size = 12 + 2 + 4 + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, a in items)
    header, blobs, offset = [], [], header_size
    for name, arr in items:
        arr = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))
        code = codes.get(name, code_of[arr.dtype.newbyteorder("<")])
        shape = struct.pack(f"<{arr.ndim}Q", *arr.shape)
        header.append(struct.pack("<H", len(name)) + name.encode()
                      + struct.pack("<HBQ", arr.ndim, code, offset) + shape)
        blobs.append(arr.tobytes())
        offset += len(blobs[-1])
    return rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", len(items)) + b"".join(header) + b"".join(blobs)


def fields_of(data: bytes) -> dict[str, np.ndarray]:
    return {k: v.array.copy() for k, v in rgl.parse_tensor_file(data, "x").fields.items()}


def header_entry_at(data: bytes, name: str) -> int:
    return rgl.parse_tensor_file(data, "x").fields[name].header_at
