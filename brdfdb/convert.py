"""Writing stored measurements in other formats (``brdfdb convert``)."""

from __future__ import annotations

from brdfdb.errors import BrdfdbError
from brdfdb.measurement import Measurement
from brdfdb.spectral import to_rgb


def convert_measurement(m: Measurement, target: str, *, illuminant: str = "D65", space: str = "sRGB",
                        original: bytes | None = None) -> tuple[bytes, str]:
    """(file bytes, a note on what the conversion did) for target ``merl`` or ``csv``.

    A measurement written to the format it was read from is its ``original`` source bytes, when
    the store has them: exact, where re-encoding could not be (MERL's channel scale factors are
    not invertible in float64).
    """
    if original is not None and target == m.source.format:
        return original, "the original file, unchanged"
    if target == "merl":
        from brdfdb.io import merl

        notes = []
        if m.channels.kind == "spectral":
            m = to_rgb(m, illuminant, space)
            notes.append(f"spectral converted to linear {space} under {illuminant}")
        elif m.channels.kind != "rgb":
            raise BrdfdbError(f"{m.name}: MERL holds RGB; channels {m.channels.describe()} cannot be written")
        if m.grid != "merl":
            notes.append("resampled onto the MERL grid")
        return merl.write(m), "; ".join(notes)
    if target == "csv":
        from brdfdb.io import gonio_csv

        return gonio_csv.write(m), ""
    raise BrdfdbError(f"unknown conversion target {target!r}; choose merl or csv")
