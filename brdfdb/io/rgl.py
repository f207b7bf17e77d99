"""Reader of the RGL material database ``.bsdf`` files (EPFL Realistic Graphics Lab).

This module reads the file (the container, the fields and their checks) and resamples it onto a
grid; the evaluation of its tables is :mod:`brdfdb.tabulated.rgl`.

The files hold the adaptive parameterisation of Dupuy & Jakob, "An Adaptive Parameterization
for Efficient Material Acquisition and Rendering", ACM TOG 37(6) (SIGGRAPH Asia 2018), evaluated
as RGL's ``brdf-loader`` and Mitsuba 3's ``measured`` plugin do (:mod:`brdfdb.tabulated.rgl`).
Negative values are kept as the file has them: the RGB tables go below 0 where a measured
spectrum leaves the sRGB gamut (e.g. 3% of cc_ibiza_sunset's table entries, 4.5% of
vch_golden_yellow's), and Mitsuba's ``measured`` returns them unclamped; the fit metrics decide
what they can use (:mod:`brdfdb.evaluation.metrics`). ``powitacq_rgb`` clamps at 0; this reader follows
Mitsuba, the renderer the exports target.

Colour: the RGB files hold linear Rec.709/sRGB primaries, the working space of Mitsuba 3's RGB
variants that render them.

File container ("tensor_file", version 1.0, little-endian): 12-byte magic ``tensor_file\\0``,
2 version bytes, u32 field count, then per field u16 name length, name, u16 ndim, u8 dtype
code, u64 byte offset, ndim u64 extents. Every offset and extent is checked against the file
size before any array is made; arrays are zero-copy ``np.frombuffer`` views.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import above_horizon, directions_to_angles, reflect, spherical_to_vector
from brdfdb.grids import GRIDS, MERL_SIZE, merl_directions, merl_solid_angle_weights
from brdfdb.io.common import QUOTE_CHARS, check_options
from brdfdb.io.limits import check_max_samples, check_samples
from brdfdb.measurement import BRDF_COS_CONVERTED, Channels, Measurement, SourceInfo
from brdfdb.safemath import FloatArray
from brdfdb.sanitize import shorten
from brdfdb.tabulated.rgl import RGLTable

FORMAT = "rgl"
EXTENSIONS = (".bsdf",)
MAGIC = b"tensor_file\x00"
SUPPORTED_VERSION = (1, 0)

#: dtype codes of the tensor_file format (``Tensor::Type`` in brdf-loader); all little-endian.
DTYPES: dict[int, np.dtype] = {
    1: np.dtype("<u1"), 2: np.dtype("<i1"), 3: np.dtype("<u2"), 4: np.dtype("<i2"),
    5: np.dtype("<u4"), 6: np.dtype("<i4"), 7: np.dtype("<u8"), 8: np.dtype("<i8"),
    9: np.dtype("<f2"), 10: np.dtype("<f4"), 11: np.dtype("<f8"),
}

#: Outgoing directions of the ``native`` grid: theta_o at the centres of 1-degree bands
#: (0.5..89.5 deg), phi_o every 2 deg (0..358 deg). 16,200 outgoing directions per incidence,
#: so 129,600 samples for the 8 incidence angles of an isotropic database file.
NATIVE_THETA_O_STEP_DEG = 1.0
NATIVE_PHI_O_STEP_DEG = 2.0

#: Most dimensions a field may claim (the format needs 5; numpy allows 64).
MAX_NDIM = 16

#: Longest list of field names quoted in a message.
FIELD_LIST_CHARS = 200

#: Most fields a file may declare (the database files have 10; each costs a Python object).
MAX_FIELDS = 256

#: Smallest header entry of a field: u16 name length, empty name, u16 ndim, u8 dtype, u64 offset.
MIN_FIELD_HEADER_BYTES = 13

#: Slack on theta_i beyond 90 degrees: the files store pi/2 in float32 (89.9999957 deg).
THETA_I_TOL_RAD = 1e-5


# ---------------------------------------------------------------------------------------------
# tensor_file container
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TensorField:
    """One named array of a tensor file; ``header_at`` is where its header entry starts."""

    name: str
    dtype_code: int
    offset: int
    shape: tuple[int, ...]
    header_at: int
    array: np.ndarray = field(repr=False)

    def describe(self) -> str:
        return f"{DTYPES[self.dtype_code].name}[{'x'.join(str(s) for s in self.shape)}]"


@dataclass(frozen=True)
class TensorFile:
    """A parsed tensor file: format version and fields by name (in file order)."""

    version: tuple[int, int]
    fields: dict[str, TensorField]


class _Cursor:
    """Sequential little-endian reads that refuse to run past the end of the data."""

    def __init__(self, data: bytes, source: str) -> None:
        self.data, self.source, self.pos = data, source, 0

    def take(self, fmt: str, what: str) -> tuple:
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.data):
            raise FormatError(self.source, f"byte {self.pos}",
                              f"file truncated while reading {what} ({size} bytes needed, "
                              f"{len(self.data) - self.pos} left)")
        out = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return out

    def take_bytes(self, n: int, what: str) -> bytes:
        if self.pos + n > len(self.data):
            raise FormatError(self.source, f"byte {self.pos}",
                              f"file truncated while reading {what} ({n} bytes needed, "
                              f"{len(self.data) - self.pos} left)")
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out


def sniff(head: bytes) -> bool:
    """Does the file start with the tensor_file magic?"""
    return head[:len(MAGIC)] == MAGIC


def _preamble(cur: _Cursor, size: int, source: str) -> tuple[tuple[int, int], int]:
    """(version, field count) from the first 18 bytes of a file of ``size`` bytes."""
    magic = cur.take_bytes(len(MAGIC), "the magic")
    if magic != MAGIC:
        raise FormatError(source, "byte 0", f"not an RGL tensor file (magic {magic!r}, "
                          f"expected {MAGIC!r})")
    version = cur.take("<BB", "the version")
    if version != SUPPORTED_VERSION:
        raise FormatError(source, "byte 12", f"unsupported tensor_file version "
                          f"{version[0]}.{version[1]} (expected 1.0)")
    (n_fields,) = cur.take("<I", "the field count")
    if n_fields > MAX_FIELDS:
        room = max(0, size - cur.pos) // MIN_FIELD_HEADER_BYTES
        fits = "" if n_fields <= room else (f", and a {size:,}-byte file has room for at most "
                                            f"{room:,} (truncated or corrupt)")
        raise FormatError(source, "byte 14", f"the header claims {n_fields:,} fields; at most "
                          f"{MAX_FIELDS:,} are supported (the format's files have about 10){fits}")
    return version, n_fields


def check_head(head: bytes, size: int, source: str) -> None:
    """Refuse a file that is not a tensor_file v1.0 from its first bytes (before reading it)."""
    _preamble(_Cursor(head, source), size, source)


def parse_tensor_file(data: bytes, source: str) -> TensorFile:
    """Parse the tensor_file container, checking every field against the file size first."""
    cur = _Cursor(data, source)
    version, n_fields = _preamble(cur, len(data), source)
    fields: dict[str, TensorField] = {}
    for _ in range(n_fields):
        f = _parse_field(cur, data, source)
        if f.name in fields:
            raise FormatError(source, f"byte {f.header_at}",
                              f"duplicate field {shorten(repr(f.name), QUOTE_CHARS)}")
        fields[f.name] = f
    return TensorFile(version=version, fields=fields)


def _parse_field(cur: _Cursor, data: bytes, source: str) -> TensorField:
    at = cur.pos
    (name_len,) = cur.take("<H", "a field name length")
    raw_name = cur.take_bytes(name_len, "a field name")
    try:
        name = raw_name.decode("utf-8")
    except UnicodeDecodeError:
        raise FormatError(source, f"byte {at + 2}", f"field name {shorten(repr(raw_name), QUOTE_CHARS)} "
                          "is not UTF-8") from None
    shown = shorten(repr(name), QUOTE_CHARS)  # a name can be 65,535 bytes long
    ndim, code, offset = cur.take("<HBQ", f"the header of field {shown}")
    if code not in DTYPES:
        raise FormatError(source, f"byte {at + 4 + name_len}",
                          f"field {shown} has unknown dtype code {code} (known: 1-11)")
    if ndim > MAX_NDIM:
        raise FormatError(source, f"byte {at + 2 + name_len}",
                          f"field {shown} claims {ndim} dimensions (at most {MAX_NDIM})")
    shape = cur.take(f"<{ndim}Q", f"the shape of field {shown}") if ndim else ()
    if any(s > len(data) for s in shape):  # also keeps a zero-size field's other extents sane
        raise FormatError(source, f"byte {at}", f"field {shown} claims shape {shape}, an extent "
                          f"past the end of the {len(data)}-byte file (truncated or corrupt)")
    # Python ints: the product cannot overflow, so a huge claimed shape is refused, not wrapped.
    n_items = math.prod(int(s) for s in shape)
    n_bytes = n_items * DTYPES[code].itemsize
    if offset > len(data) or n_bytes > len(data) - offset:
        raise FormatError(source, f"byte {at}",
                          f"field {shown} claims {n_bytes} bytes at byte offset {offset}, "
                          f"past the end of the {len(data)}-byte file (truncated or corrupt)")
    array = np.frombuffer(data, dtype=DTYPES[code], count=n_items, offset=offset).reshape(shape)
    return TensorField(name, code, int(offset), tuple(int(s) for s in shape), at, array)


#: (ndim, dtype code) every field must have; shapes are cross-checked in RGLMaterial.
_REQUIRED = {"description": (1, 1), "theta_i": (1, 10), "phi_i": (1, 10), "ndf": (2, 10),
             "sigma": (2, 10), "vndf": (4, 10), "luminance": (4, 10), "rgb": (5, 10),
             "jacobian": (1, 1)}


class RGLMaterial(RGLTable):
    """An RGL database material read from its file: the checked tables (:class:`RGLTable`,
    which evaluates them) and what the file says about itself.

    Attributes: ``description`` (the file's text), ``version``, ``fields`` (the parsed
    :class:`TensorField` s), ``valid_bits`` (the file's packed ``valid`` mask unpacked to
    (phi_i, theta_i, H, W) over the rgb table, big-endian bit order, or None; neither
    brdf-loader nor Mitsuba uses it in evaluation, so neither does :meth:`eval`), and the
    table's ``theta_i`` / ``phi_i`` (radians), ``is_isotropic``, ``jacobian``, ``reduction``.
    """

    def __init__(self, tf: TensorFile, source: str) -> None:
        self.source = source
        self.version = tf.version
        self.fields = tf.fields
        f = self._check_fields(tf, source)
        self.description = bytes(f["description"].array).decode("utf-8", "replace").rstrip("\x00")
        phi_i = f["phi_i"].array.astype(np.float64)
        super().__init__(theta_i=f["theta_i"].array.astype(np.float64), phi_i=phi_i,
                         ndf=f["ndf"].array, sigma=f["sigma"].array, vndf=f["vndf"].array,
                         rgb=f["rgb"].array, jacobian=bool(f["jacobian"].array[0]),
                         reduction=self._reduction(phi_i, f["phi_i"], source))
        self.valid_bits = self._unpack_valid(tf, f["rgb"].shape)

    @staticmethod
    def _reduction(phi_i: FloatArray, field: TensorField, source: str) -> int:
        """The azimuthal symmetry of an anisotropic table: 360 / (its phi_i span) degrees."""
        if phi_i.size <= 2:  # isotropic (RGLTable.is_isotropic)
            return 1
        span = phi_i[-1] - phi_i[0]
        reduction = int(np.rint(2 * np.pi / span)) if span > 0 else 0
        if reduction not in (1, 2, 4):
            raise FormatError(source, f"byte {field.header_at}",
                              f"phi_i spans {np.degrees(span):.3g} deg; expected 360, 180 or 90")
        return reduction

    @staticmethod
    def _check_fields(tf: TensorFile, source: str) -> dict[str, TensorField]:
        """Field presence, types and the shape relations that brdf-loader requires."""
        f = tf.fields
        for name, (ndim, code) in _REQUIRED.items():
            if name not in f:
                raise FormatError(source, None, f"field {name!r} is missing (fields: "
                                  f"{shorten(', '.join(map(repr, f)), FIELD_LIST_CHARS)})")
            if len(f[name].shape) != ndim or f[name].dtype_code != code:
                raise FormatError(source, f"byte {f[name].header_at}",
                                  f"field {name!r} is {f[name].describe()}, expected {ndim}-D "
                                  f"{DTYPES[code].name}")
        n_phi, n_theta = f["phi_i"].shape[0], f["theta_i"].shape[0]
        lum, rgb = f["luminance"].shape, f["rgb"].shape
        checks = [
            ("vndf", f["vndf"].shape[:2] == (n_phi, n_theta), "(phi_i, theta_i, H, W)"),
            ("luminance", lum[:2] == (n_phi, n_theta), "(phi_i, theta_i, H, W)"),
            ("rgb", rgb[:3] == (n_phi, n_theta, 3) and rgb[3:] == lum[2:], "(phi_i, theta_i, 3, H, W)"),
            ("jacobian", f["jacobian"].shape == (1,), "one byte"),
        ]
        for name in ("ndf", "sigma", "vndf", "rgb"):
            checks.append((name, min(f[name].shape[-2:]) >= 2, "at least 2x2 nodes per table"))
        checks.append(("theta_i", n_theta >= 1 and n_phi >= 1, "at least one incidence angle"))
        for name, ok, expected in checks:
            if not ok:
                raise FormatError(source, f"byte {f[name].header_at}",
                                  f"field {name!r} has shape {f[name].shape}, expected {expected}")
        for name in ("theta_i", "phi_i"):
            v = f[name].array
            if not (np.all(np.isfinite(v)) and np.all(np.diff(v) > 0)):
                raise FormatError(source, f"byte {f[name].offset}",
                                  f"{name} must be finite and strictly increasing")
        theta = f["theta_i"].array
        if theta[0] < -THETA_I_TOL_RAD or theta[-1] > np.pi / 2 + THETA_I_TOL_RAD:
            raise FormatError(source, f"byte {f['theta_i'].offset}",
                              f"theta_i spans {np.degrees(theta[0]):.6g} to {np.degrees(theta[-1]):.6g} deg; "
                              "expected 0 to 90 deg")
        for name in ("ndf", "sigma", "vndf"):  # the warp tables: a NaN would become an index
            if not np.all(np.isfinite(f[name].array)):
                raise FormatError(source, f"byte {f[name].offset}", f"field {name!r} holds non-finite values")
        return f

    @staticmethod
    def _unpack_valid(tf: TensorFile, rgb_shape: tuple[int, ...]) -> np.ndarray | None:
        v = tf.fields.get("valid")
        shape = (rgb_shape[0], rgb_shape[1], rgb_shape[3], rgb_shape[4])
        if v is None or v.dtype_code != 1 or v.array.size * 8 != int(np.prod(shape)):
            return None
        return np.unpackbits(v.array, bitorder="big").astype(bool).reshape(shape)

    @classmethod
    def from_bytes(cls, data: bytes, source: str) -> RGLMaterial:
        """Parse a whole ``.bsdf`` file (``source`` names it in error messages)."""
        return cls(parse_tensor_file(data, source), source)

    def field_summary(self) -> str:
        """``name:dtype[shape]`` of every field, comma separated, for metadata."""
        return ", ".join(f"{k}:{v.describe()}" for k, v in self.fields.items())


# ---------------------------------------------------------------------------------------------
# Reader contract
# ---------------------------------------------------------------------------------------------

def native_directions(material: RGLMaterial) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(wi, wo, weights) of the native grid: file incidences x dense outgoing hemisphere.

    Outgoing theta_o at 1-degree band centres, phi_o every 2 degrees; weights are the relative
    solid angles of the outgoing cells (cos t0 - cos t1) dphi, scaled to mean 1 like
    :func:`brdfdb.grids.merl_solid_angle_weights`.
    """
    t_step, p_step = np.radians(NATIVE_THETA_O_STEP_DEG), np.radians(NATIVE_PHI_O_STEP_DEG)
    edges = np.arange(0.0, np.pi / 2 + 1e-12, t_step)
    theta_o = 0.5 * (edges[:-1] + edges[1:])
    phi_o = np.arange(0.0, 2 * np.pi - 1e-12, p_step)
    ti, pi_, to, po = np.meshgrid(material.theta_i, material.phi_i, theta_o, phi_o, indexing="ij")
    cell = (np.cos(edges[:-1]) - np.cos(edges[1:]))[None, None, :, None] * np.ones(ti.shape)
    wi = spherical_to_vector(ti.reshape(-1), pi_.reshape(-1))
    wo = spherical_to_vector(to.reshape(-1), po.reshape(-1))
    w = cell.reshape(-1)
    return wi, wo, w / w.mean()


def _grid_directions(material: RGLMaterial, grid: str, source: str
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    if grid == "native":
        return native_directions(material)
    if grid == "merl":
        wi, wo = merl_directions()
        return wi, wo, merl_solid_angle_weights()
    raise BrdfdbError(f"{source}: unknown grid {grid!r} for RGL files; choose one of {', '.join(GRIDS)}")


def native_outgoing_count() -> int:
    """Outgoing directions per incidence on the native grid (16,200)."""
    return (round(90 / NATIVE_THETA_O_STEP_DEG)) * round(360 / NATIVE_PHI_O_STEP_DEG)


def _check_grid_size(tf: TensorFile, grid: str, max_samples: int, source: str) -> None:
    """Refuse a file whose incidence grid would give more samples than allowed, before any table."""
    if grid != "native":
        check_samples(MERL_SIZE, 3, max_samples, source, None, "the MERL grid")
        return
    dims = [tf.fields[k].shape for k in ("phi_i", "theta_i") if k in tf.fields]
    if len(dims) < 2 or any(len(d) != 1 for d in dims):
        return  # RGLMaterial names the missing or misshapen field
    (n_phi,), (n_theta,) = dims
    n_out = native_outgoing_count()
    check_samples(n_phi * n_theta * n_out, 3, max_samples, source, f"byte {tf.fields['theta_i'].header_at}",
                  f"{n_phi * n_theta:,} incidences ({n_phi:,} phi_i x {n_theta:,} theta_i) x {n_out:,} "
                  "outgoing directions on the native grid")


def table(data: bytes, source: str) -> RGLMaterial:
    """The file's own BRDF (its tables, evaluable at any direction pair): :func:`brdfdb.io.source_table`."""
    return RGLMaterial.from_bytes(data, source)


def read(data: bytes, source: str, grid: str = "native", max_samples: int | None = None,
         **options: object) -> Measurement:
    """Read an RGL ``.bsdf`` file and resample it on ``grid`` (``native`` or ``merl``).

    Values are BRDF in sr^-1, linear sRGB/Rec.709, negative ones (out-of-gamut colour) kept as
    they are and valid; pairs below the horizon (e.g. the files' grazing 90-degree incidence)
    and non-finite values are marked invalid.
    """
    check_options(options, {"grid", "max_samples"}, source)
    if grid not in GRIDS:
        raise BrdfdbError(f"{source}: unknown grid {grid!r} for RGL files; choose one of {', '.join(GRIDS)}")
    max_samples = check_max_samples(max_samples, source)
    tf = parse_tensor_file(data, source)
    _check_grid_size(tf, grid, max_samples, source)
    material = RGLMaterial(tf, source)
    wi, wo, weights = _grid_directions(material, grid, source)
    values = material.eval(wi, wo)
    valid = np.isfinite(values) & above_horizon(wi, wo)[:, None]
    values[~valid] = 0.0
    name = Path(source).stem
    metadata = {
        "description": material.description,
        "tensor_file_version": f"{material.version[0]}.{material.version[1]}",
        "fields": material.field_summary(),
        "isotropic": str(material.is_isotropic),
        "jacobian": str(material.jacobian),
        "theta_i_deg": ", ".join(f"{t:.4g}" for t in np.degrees(material.theta_i)),
        "phi_i_deg": ", ".join(f"{p:.4g}" for p in np.degrees(material.phi_i)),
        "rgb_space": "linear sRGB/Rec.709 (Mitsuba 3 RGB variants)",
        "grid": grid,
    }
    if grid == "native":
        metadata["native_outgoing_grid"] = (f"theta_o {NATIVE_THETA_O_STEP_DEG:g} deg band centres, "
                                            f"phi_o every {NATIVE_PHI_O_STEP_DEG:g} deg")
    return Measurement(
        name=name,
        angles=directions_to_angles(wi, wo),
        values=values,
        valid=valid,
        channels=Channels.rgb(),
        source=SourceInfo(file_name=Path(source).name, format=FORMAT, angle_unit="radians",
                          angle_unit_stated=True,
                          value_semantics=BRDF_COS_CONVERTED),  # the file holds f cos(theta_o)
        metadata=metadata,
        description=material.description,
        grid=grid,
        weights=weights,
        isotropic=material.is_isotropic,  # the file's phi_i grid says (Mitsuba's m_isotropic)
        isotropy_basis="format",
    )


# ---------------------------------------------------------------------------------------------
# Writing (used to generate sample files from known BRDFs)
# ---------------------------------------------------------------------------------------------

#: Nodes per axis of the rgb table written by :func:`tabulate` (the database files use 32).
TABULATE_NODES = 32


def write_tensor_file(fields: dict[str, np.ndarray]) -> bytes:
    """A tensor_file v1.0 holding ``fields`` in order (little-endian, dtype codes of DTYPES)."""
    code_of = {v: k for k, v in DTYPES.items()}
    arrays = {n: np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")) for n, a in fields.items()}
    offset = len(MAGIC) + 2 + 4 + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, a in arrays.items())
    header, blobs = [], []
    for name, arr in arrays.items():
        header.append(struct.pack("<H", len(name)) + name.encode()
                      + struct.pack("<HBQ", arr.ndim, code_of[arr.dtype], offset)
                      + struct.pack(f"<{arr.ndim}Q", *arr.shape))
        blobs.append(arr.tobytes())
        offset += len(blobs[-1])
    head = MAGIC + bytes(SUPPORTED_VERSION) + struct.pack("<I", len(arrays))
    return head + b"".join(header) + b"".join(blobs)


#: The azimuthal symmetries an anisotropic file may declare (Mitsuba's ``m_reduction``): its
#: phi_i grid spans 360 / reduction degrees from -180 (where the plugin folds incidences to).
REDUCTIONS = (1, 2, 4)


def tabulate(brdf: Callable[[FloatArray, FloatArray], ArrayLike], theta_i_deg: ArrayLike, description: str,
             nodes: int = TABULATE_NODES, phi_i_deg: ArrayLike | None = None) -> bytes:
    """An RGB ``.bsdf`` file tabulating ``brdf(wi, wo) -> (N, 3)`` in sr^-1.

    Isotropic unless ``phi_i_deg`` is given: then an anisotropic file with those incidence
    azimuths (at least 3, increasing from -180 over 360, 180 or 90 degrees: symmetry 1, 2 or 4,
    which ``brdf`` must have: Mitsuba folds incidences by mirroring x and y).

    The VNDF table is uniform, which makes the Dupuy & Jakob (2018) warp the identity, and the
    Jacobian flag is off: rgb node (k, j) of incidence (theta_i, phi_i) then holds
    f cos(theta_o) at the half vector with unit coordinates u_theta = j / (nodes - 1)
    (theta_m = u^2 pi / 2) and u_phi = k / (nodes - 1) (phi_m = 2 pi u - pi, relative to phi_i
    in an isotropic file and absolute in an anisotropic one, as ``measured.cpp`` reads it), which
    is exactly what :meth:`RGLMaterial.eval` and Mitsuba's ``measured`` plugin interpolate. Such
    a file evaluates like a measured one but is a poor importance sampler (the VNDF is not the
    material's).
    """
    theta_i = np.radians(np.asarray(theta_i_deg, dtype=np.float64)).astype(np.float32)
    phi_i = _tabulated_phi_i(phi_i_deg)
    u = np.linspace(0.0, 1.0, nodes)
    u_theta, u_phi = np.meshgrid(u, u, indexing="xy")  # rows: u_phi (H), columns: u_theta (W)
    # phi_m is relative to phi_i = 0 in an isotropic file, absolute in an anisotropic one: the same
    wm = spherical_to_vector(u_theta ** 2 * (np.pi / 2), 2 * np.pi * u_phi - np.pi).reshape(-1, 3)
    rgb = np.zeros((phi_i.size, theta_i.size, 3, nodes, nodes), dtype=np.float32)
    for p, phi in enumerate(phi_i.astype(np.float64)):
        for t, theta in enumerate(theta_i.astype(np.float64)):
            wi = np.broadcast_to(spherical_to_vector(theta, phi), wm.shape)
            wo = reflect(wi, wm)
            f_cos = np.asarray(brdf(wi, wo), dtype=np.float64) * np.maximum(wo[:, 2:3], 0.0)
            rgb[p, t] = np.where(above_horizon(wi, wo)[:, None], f_cos, 0.0).T.reshape(3, nodes, nodes)
    luminance = np.tensordot(np.array([0.2126, 0.7152, 0.0722], np.float32), rgb, axes=([0], [2]))
    ones2 = np.ones((2, 2), dtype=np.float32)
    return write_tensor_file({
        "description": np.frombuffer(description.encode(), dtype=np.uint8),
        "theta_i": theta_i, "phi_i": phi_i,
        "ndf": ones2, "sigma": ones2, "vndf": np.ones((phi_i.size, theta_i.size, 2, 2), np.float32),
        "luminance": luminance.astype(np.float32), "rgb": rgb, "jacobian": np.zeros(1, np.uint8),
    })


def _tabulated_phi_i(phi_i_deg: ArrayLike | None) -> np.ndarray:
    """The phi_i field (float32 radians) of :func:`tabulate`: one 0 for an isotropic file."""
    if phi_i_deg is None:
        return np.zeros(1, np.float32)
    deg = np.asarray(phi_i_deg, dtype=np.float64)
    span = deg[-1] - deg[0] if deg.size else 0.0
    if deg.ndim != 1 or deg.size < 3 or deg[0] != -180.0 or not np.all(np.diff(deg) > 0) \
            or not any(np.isclose(span, 360.0 / r) for r in REDUCTIONS):
        raise BrdfdbError(f"phi_i must be at least 3 increasing azimuths from -180 spanning 360, 180 or "
                          f"90 deg, not {deg.tolist()}")
    return np.radians(deg).astype(np.float32)
