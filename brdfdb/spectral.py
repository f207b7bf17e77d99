"""Spectral to colour through colour-science (DESIGN.md, Channels).

Tristimulus values use the CIE 1931 2 degree observer and a stated illuminant (D65 by default)
with colour-science's ASTM E308 method (its default; bands outside the measured range are
extrapolated as constant, as E308 prescribes). The XYZ -> RGB step is to a stated linear working
space (sRGB / Rec.709 primaries by default) with CAT02 adaptation when the illuminant differs from
the space's white point. Both steps are linear in the spectrum, so the whole conversion is one
(bands x 3) matrix computed once per (wavelengths, illuminant, space).
"""

from __future__ import annotations

import warnings
from functools import lru_cache

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.measurement import Channels, Measurement
from brdfdb.safemath import FloatArray

OBSERVER = "CIE 1931 2 Degree Standard Observer"
DEFAULT_ILLUMINANT = "D65"
DEFAULT_SPACE = "sRGB"


def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour
    return colour


#: Fewest bands that a spectrum needs to be turned into a colour: colour-science interpolates
#: between bands, and one or two bands say nothing about the rest of the visible range.
MIN_COLOUR_BANDS = 3


#: Domain of the CIE 1931 colour-matching functions (nm): bands outside it carry no colour.
VISIBLE_NM = (360.0, 830.0)
#: Band spacings (nm) that ASTM E308's tables are for; other spacings are first interpolated
#: linearly to 1 nm, as E308 asks of data measured at other intervals.
E308_INTERVALS = (1.0, 5.0, 10.0, 20.0)


def require_colour(wavelengths_nm: tuple[float, ...]) -> None:
    """Raise the user's error when bands at these wavelengths are too few to make a colour."""
    lo, hi = VISIBLE_NM
    visible = [w for w in wavelengths_nm if lo <= w <= hi]
    if len(visible) < MIN_COLOUR_BANDS:
        shown = wavelengths_nm[:6]
        bands = ", ".join(f"{w:g}" for w in shown) + (", ..." if len(wavelengths_nm) > 6 else "")
        raise BrdfdbError(f"{len(visible)} spectral band(s) of {len(wavelengths_nm)} ({bands} nm) lie in "
                          f"the visible range {lo:g}-{hi:g} nm: too few to make a colour (at least "
                          f"{MIN_COLOUR_BANDS} are needed); fit the bands themselves with --bands all")


def _impulse(colour, wavelengths_nm: tuple[float, ...], k: int):
    """The spectral distribution that is 1 at band k and 0 at the others, on a spacing E308 has
    tables for (the bands' own, or 1 nm by linear interpolation)."""
    from colour.algebra import LinearInterpolator

    impulse = np.zeros(len(wavelengths_nm))
    impulse[k] = 1.0
    steps = set(np.round(np.diff(wavelengths_nm), 9))
    if len(steps) == 1 and steps.pop() in E308_INTERVALS:
        return colour.SpectralDistribution(dict(zip(wavelengths_nm, impulse, strict=True)))
    sd = colour.SpectralDistribution(dict(zip(wavelengths_nm, impulse, strict=True)),
                                     interpolator=LinearInterpolator)
    start, end = np.ceil(wavelengths_nm[0]), np.floor(wavelengths_nm[-1])
    if not end > start:
        raise BrdfdbError(f"bands {wavelengths_nm[0]:g}-{wavelengths_nm[-1]:g} nm span too little of the "
                          "spectrum to make a colour; fit the bands themselves with --bands all")
    return sd.interpolate(colour.SpectralShape(start, end, 1))


@lru_cache(maxsize=32)
def spectral_to_rgb_matrix(wavelengths_nm: tuple[float, ...], illuminant: str = DEFAULT_ILLUMINANT,
                           space: str = DEFAULT_SPACE) -> FloatArray:
    """(bands, 3) matrix M with rgb = values @ M, for BRDF-like spectra (sr^-1 in, sr^-1 out).

    A spectrally flat BRDF of value v maps to rgb = (v, v, v) when the illuminant is the
    space's white (the tristimulus normalisation k makes the illuminant's Y equal 1).
    """
    require_colour(wavelengths_nm)
    colour = _colour()
    if illuminant not in colour.SDS_ILLUMINANTS:
        raise BrdfdbError(f"unknown illuminant {illuminant!r}; e.g. D65, D50, A, E")
    if space not in colour.RGB_COLOURSPACES:
        raise BrdfdbError(f"unknown RGB working space {space!r}; e.g. sRGB, ITU-R BT.2020, ACEScg")
    cmfs = colour.MSDS_CMFS[OBSERVER]
    sd_illuminant = colour.SDS_ILLUMINANTS[illuminant]
    xyz_rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour warns about extrapolating outside the bands
        for k in range(len(wavelengths_nm)):
            sd = _impulse(colour, wavelengths_nm, k)
            xyz_rows.append(colour.sd_to_XYZ(sd, cmfs, sd_illuminant) / 100.0)
        xyz = np.array(xyz_rows)  # (bands, 3)
        white_xy = colour.CCS_ILLUMINANTS[OBSERVER][illuminant]
        rgb = colour.XYZ_to_RGB(xyz, colour.RGB_COLOURSPACES[space], illuminant=white_xy,
                                chromatic_adaptation_transform="CAT02", apply_cctf_encoding=False)
    return np.asarray(rgb, dtype=np.float64)


def to_rgb(m: Measurement, illuminant: str = DEFAULT_ILLUMINANT, space: str = DEFAULT_SPACE) -> Measurement:
    """An RGB copy of a spectral measurement (an RGB one is returned as it is).

    A sample is valid in RGB only if all its bands are valid; negative RGB (outside the
    working space's gamut) is kept, since it is a colour, not a bad sample.
    """
    if m.channels.kind == "rgb":
        return m
    if m.channels.wavelengths_nm is None:
        raise BrdfdbError(f"{m.name}: channels {m.channels.describe()} are neither RGB nor spectral")
    try:
        matrix = spectral_to_rgb_matrix(m.channels.wavelengths_nm, illuminant, space)
    except BrdfdbError as exc:
        raise BrdfdbError(f"{m.name}: {exc}") from None
    valid = np.repeat(m.valid.all(axis=1, keepdims=True), 3, axis=1)
    values = np.where(valid, m.values @ matrix, 0.0)
    meta = dict(m.metadata, **{"brdfdb.rgb_from_spectral": f"{OBSERVER}, illuminant {illuminant}, {space}"})
    return Measurement(name=m.name, angles=m.angles, values=values, valid=valid, channels=Channels.rgb(space),
                       source=m.source, metadata=meta, description=m.description, grid=m.grid,
                       weights=m.weights)
