"""The one in-memory type every reader produces and the store keeps (DESIGN.md, Data flow)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import angles_to_directions
from brdfdb.safemath import FloatArray

#: Value semantics recorded at ingest: values are always stored as BRDF (sr^-1).
BRDF = "brdf"
BRDF_COS_CONVERTED = "brdf_cos_converted"  # the source stored f*cos(theta_o); divided at ingest

#: Default RGB working space: linear sRGB / Rec.709 primaries, D65 white.
DEFAULT_RGB_SPACE = "sRGB"

#: Wavelengths a goniometric reflectance can be measured at, in nm. Below ~200 nm air absorbs
#: (the Schumann-Runge bands of O2; vacuum UV needs an evacuated instrument), so no goniometer in
#: air measures there; 15,000 nm (15 um) ends the 8-14 um thermal-infrared window where IR
#: scatterometers work (e.g. CO2-laser BRDF at 10.6 um, ASTM E2387). A value outside is a unit or
#: parsing mistake (0-2 nm read from a micrometre column, 100,000 nm from Angstroms).
MIN_WAVELENGTH_NM = 200.0
MAX_WAVELENGTH_NM = 15_000.0

#: How a measurement's ``isotropic`` flag was decided (stored with it, shown by ``brdfdb show``).
ISOTROPY_BASES: dict[str, str] = {
    "format": "the format says (MERL is isotropic; an RGL file by its phi_i grid; UTIA is anisotropic)",
    "values": "values at the same (theta_i, theta_o, phi_o - phi_i) from several phi_i were compared",
    "sampling": "from the sampling alone: one phi_i cannot show anisotropy; several with nothing to "
                "compare are kept 4D",
    "unrecorded": "stored before brdfdb recorded it; taken as isotropic, as it was then",
    "assumed": "set by the program that made the measurement",
}


def check_wavelengths(wavelengths_nm: tuple[float, ...]) -> None:
    """Raise the user's error unless the wavelengths are finite, in the plausible range and
    strictly increasing (so also unique): a measurement never holds another kind."""
    if not wavelengths_nm:
        raise BrdfdbError("a spectral measurement needs at least one wavelength")
    for w in wavelengths_nm:
        if not (MIN_WAVELENGTH_NM <= w <= MAX_WAVELENGTH_NM):  # also refuses NaN
            raise BrdfdbError(f"wavelength {_nm(w)} nm is outside {MIN_WAVELENGTH_NM:g}-"
                              f"{MAX_WAVELENGTH_NM:g} nm, where goniometric reflectance is measured "
                              "(check the file's wavelength unit: nm are expected)")
    for a, b in itertools.pairwise(wavelengths_nm):
        if not b > a:
            what = "appears twice" if a == b else f"comes after {_nm(a)} nm"
            raise BrdfdbError(f"wavelength {_nm(b)} nm {what}: wavelengths must be unique and increasing")


def band_name(wavelength_nm: float) -> str:
    """A spectral channel's name, e.g. ``550nm``: how Channels.spectral names its bands and how the
    writers head their value columns (their readers take the wavelength back from it, so the
    number is exact: ``:g`` where it reads back the same, else repr's shortest exact form; ``:g``
    alone made 1000.625 and 1000.621 one name, 1000.62nm)."""
    text = f"{wavelength_nm:g}"
    return f"{text if float(text) == wavelength_nm else repr(float(wavelength_nm))}nm"


def _nm(w: float) -> str:
    """A wavelength for a message, short even for a 400-digit one."""
    return f"{w:.6g}"


@dataclass(frozen=True)
class Channels:
    """What the value columns mean: wavelengths in nm, or channels of a linear RGB space."""

    names: tuple[str, ...]
    wavelengths_nm: tuple[float, ...] | None = None
    rgb_space: str | None = None  # colour-science RGB colourspace name, linear encoding

    def __post_init__(self) -> None:
        if self.wavelengths_nm is not None:
            object.__setattr__(self, "wavelengths_nm", tuple(float(w) for w in self.wavelengths_nm))
            check_wavelengths(self.wavelengths_nm)
            if len(self.names) != len(self.wavelengths_nm):
                raise BrdfdbError(f"{len(self.names)} channel names for "
                                  f"{len(self.wavelengths_nm)} wavelengths")

    @classmethod
    def rgb(cls, space: str = DEFAULT_RGB_SPACE) -> Channels:
        return cls(names=("R", "G", "B"), rgb_space=space)

    @classmethod
    def spectral(cls, wavelengths_nm: list[float] | tuple[float, ...]) -> Channels:
        wl = tuple(float(w) for w in wavelengths_nm)
        return cls(names=tuple(band_name(w) for w in wl), wavelengths_nm=wl)

    @property
    def kind(self) -> str:
        if self.wavelengths_nm is not None:
            return "spectral"
        return "rgb" if self.rgb_space is not None else "named"

    def __len__(self) -> int:
        return len(self.names)

    def describe(self) -> str:
        """One short human description, e.g. ``RGB (sRGB, linear)`` or ``31 bands 400-700 nm``."""
        return self.text(self.names, self.wavelengths_nm, self.rgb_space)

    @staticmethod
    def text(names: tuple[str, ...], wavelengths_nm: tuple[float, ...] | None, rgb_space: str | None) -> str:
        """The description of channels given by their parts, unchecked: the one form that the CLI,
        the reports, the exports and messages show (a catalogue entry describes its channels
        without building a Channels, so that a listing never refuses an old store's row)."""
        if wavelengths_nm:
            wl = wavelengths_nm
            return f"{len(wl)} bands {wl[0]:g}-{wl[-1]:g} nm" if len(wl) > 1 else f"{wl[0]:g} nm"
        if rgb_space is not None:
            return f"RGB ({rgb_space}, linear)"
        return ",".join(names)


@dataclass
class SourceInfo:
    """Where a measurement came from and how its file was interpreted."""

    file_name: str
    format: str
    sha256: str = ""
    angle_unit: str = "radians"  # as found in (or decided from) the file
    angle_unit_stated: bool = False  # True if the file said so, False if decided from values
    value_semantics: str = BRDF
    data: bytes | None = field(default=None, repr=False)  # the source bytes, kept by the store


@dataclass
class Measurement:
    """Goniometric samples: N direction pairs by C channels.

    ``angles`` is (N, 4) float64 [theta_i, phi_i, theta_o, phi_o] in radians (DESIGN.md frame);
    ``values`` is (N, C) BRDF in sr^-1; ``valid`` is (N, C) bool. Invalid entries (NaN, flagged
    by the source, negative where the format means "no data") hold 0 in ``values`` and are never
    used by a fit. Negative values that are data (RGL's out-of-gamut RGB) stay valid; the fit
    metrics decide whether they can use them (:mod:`brdfdb.evaluation.metrics`).
    ``grid`` is ``scattered`` for free samples, or the name of a regular grid (``merl``,
    ``native``) whose samples carry solid-angle ``weights``.

    The angles are always the full 4D pair. ``isotropic`` says that the values depend on
    phi_o - phi_i only (how that was decided: ``isotropy_basis``, one of
    :data:`ISOTROPY_BASES`), so that consumers may work in 3D (:meth:`isotropic_angles`).
    ``tangent_phi`` is the azimuth (radians, in these angles) of the surface's tangent, the
    principal (e.g. brushing) direction that anisotropic models measure phi from (DESIGN.md):
    0 when phi is measured from it, as the formats define or the file's author is taken to mean;
    a fit's tangent rotation absorbs the mounting error.
    """

    name: str
    angles: FloatArray
    values: FloatArray
    valid: np.ndarray
    channels: Channels
    source: SourceInfo
    metadata: dict[str, str] = field(default_factory=dict)
    description: str = ""
    grid: str = "scattered"
    weights: FloatArray | None = None
    isotropic: bool = True
    isotropy_basis: str = "assumed"
    tangent_phi: float = 0.0

    def __post_init__(self) -> None:
        self.angles = np.ascontiguousarray(self.angles, dtype=np.float64)
        self.values = np.ascontiguousarray(self.values, dtype=np.float64)
        self.valid = np.ascontiguousarray(self.valid, dtype=bool)
        n = self.angles.shape[0]
        if self.angles.ndim != 2 or self.angles.shape[1] != 4:
            raise BrdfdbError(f"{self.source.file_name}: angles must be (N, 4), got {self.angles.shape}")
        if self.values.shape != (n, len(self.channels)) or self.valid.shape != self.values.shape:
            raise BrdfdbError(
                f"{self.source.file_name}: values {self.values.shape} and mask {self.valid.shape} "
                f"do not match {n} samples x {len(self.channels)} channels"
            )
        if self.isotropy_basis not in ISOTROPY_BASES:
            raise BrdfdbError(f"{self.source.file_name}: unknown isotropy basis {self.isotropy_basis!r}")
        if not np.isfinite(self.tangent_phi):
            raise BrdfdbError(f"{self.source.file_name}: the tangent azimuth must be finite")
        self.isotropic = bool(self.isotropic)
        self.tangent_phi = float(self.tangent_phi)

    @property
    def n_samples(self) -> int:
        return int(self.angles.shape[0])

    @property
    def n_masked(self) -> int:
        """Number of (sample, channel) entries that are invalid (values, not samples)."""
        return int(self.valid.size - np.count_nonzero(self.valid))

    @property
    def n_masked_samples(self) -> int:
        """Samples invalid in every channel: direction pairs that carry no data at all."""
        return masked_sample_counts(self.valid)[0]

    @property
    def n_partly_masked(self) -> int:
        """Samples invalid in some channels but not all."""
        return masked_sample_counts(self.valid)[1]

    def directions(self) -> tuple[FloatArray, FloatArray]:
        """(wi, wo), each (N, 3) unit vectors."""
        return angles_to_directions(self.angles)

    def isotropic_angles(self) -> FloatArray:
        """(N, 3) [theta_i, theta_o, phi_o - phi_i] (radians, the azimuth difference in
        (-pi, pi]): the 3D coordinates that suffice for isotropic data."""
        a = self.angles
        dphi = np.angle(np.exp(1j * (a[:, 3] - a[:, 1])))
        return np.column_stack([a[:, 0], a[:, 2], dphi])

    def tangent_frame(self) -> FloatArray:
        """(3, 3) rows: tangent, bitangent, normal (+z) in the measurement's own frame."""
        c, s = np.cos(self.tangent_phi), np.sin(self.tangent_phi)
        return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])

    def theta_range_deg(self) -> tuple[float, float, float, float]:
        """(min theta_i, max theta_i, min theta_o, max theta_o) in degrees over valid samples."""
        rows = self.valid.any(axis=1)
        d = np.degrees(self.angles[rows] if rows.any() else self.angles)
        return (float(d[:, 0].min()), float(d[:, 0].max()), float(d[:, 2].min()), float(d[:, 2].max()))


def masked_sample_counts(valid: np.ndarray) -> tuple[int, int]:
    """(samples invalid in every channel, samples invalid in some but not all) of an (N, C) mask.

    A listing counts samples, not (sample, channel) values: three channels masked below the
    horizon are one masked direction pair, not three.
    """
    valid = np.asarray(valid, dtype=bool)
    if valid.ndim == 1:
        valid = valid[:, None]
    n_valid = np.count_nonzero(valid, axis=1)
    none = int(np.count_nonzero(n_valid == 0))
    return none, int(np.count_nonzero(n_valid < valid.shape[1])) - none


def mask_invalid(values: np.ndarray) -> tuple[FloatArray, np.ndarray]:
    """Split raw values into (clean values, valid mask): NaN, inf and negatives are invalid.

    Invalid entries become 0 in the clean array, so that nothing non-finite is stored.
    """
    values = np.asarray(values, dtype=np.float64)
    valid = np.isfinite(values) & (values >= 0.0)
    return np.where(valid, values, 0.0), valid
