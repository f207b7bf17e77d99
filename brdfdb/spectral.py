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


def require_colour(wavelengths_nm: tuple[float, ...]) -> None:
    """Raise the user's error when bands at these wavelengths are too few to make a colour."""
    if len(wavelengths_nm) < MIN_COLOUR_BANDS:
        bands = ", ".join(f"{w:g}" for w in wavelengths_nm)
        raise BrdfdbError(f"{len(wavelengths_nm)} spectral band(s) ({bands} nm) are too few to make a "
                          f"colour (at least {MIN_COLOUR_BANDS} are needed); fit the bands themselves "
                          "with --bands all")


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
            impulse = np.zeros(len(wavelengths_nm))
            impulse[k] = 1.0
            sd = colour.SpectralDistribution(dict(zip(wavelengths_nm, impulse, strict=True)))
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
