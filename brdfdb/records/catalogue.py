"""A catalogue entry: one measurement as the store's listing shows it (no arrays).

:meth:`brdfdb.store.Store.summaries` and :meth:`~brdfdb.store.Store.summary` return these; they are
the plain-SQL ``measurements`` row (DESIGN.md, Store) with its lists decoded and its fit count.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from brdfdb.measurement import Channels


@dataclass(frozen=True)
class CatalogueEntry:
    """One measurement in the catalogue."""

    id: int  # the store's row id (not in the JSON form)
    name: str
    description: str
    source_file: str
    format: str
    sha256: str
    grid: str
    ingested_at: str
    n_samples: int
    n_channels: int
    n_masked: int  # invalid (sample, channel) values
    channel_kind: str  # "rgb" or "spectral"
    channel_names: tuple[str, ...]
    rgb_space: str | None
    wavelengths_nm: tuple[float, ...] | None
    value_semantics: str
    angle_unit: str
    angle_unit_stated: bool
    theta_i_min_deg: float
    theta_i_max_deg: float
    theta_o_min_deg: float
    theta_o_max_deg: float
    n_masked_samples: int  # direction pairs with no valid channel
    n_partly_masked: int  # direction pairs with some channels invalid
    n_fits: int = 0
    # The surface frame (schema step "surface frame"); a row from before it: isotropic, unrecorded.
    isotropic: bool = True  # values depend on phi_o - phi_i only
    isotropy_basis: str = "unrecorded"  # how that was decided (brdfdb.measurement.ISOTROPY_BASES)
    tangent_phi_rad: float = 0.0  # azimuth of the surface's tangent in the measurement's angles

    def describe_channels(self) -> str:
        """The channels as :meth:`Channels.describe` shows them (``ls``, the report's index)."""
        return Channels.text(self.channel_names, self.wavelengths_nm, self.rgb_space)

    def to_json(self) -> dict[str, Any]:
        """Every field but the row id, in the catalogue's column order, lists as JSON lists
        (``brdfdb ls --json``, ``show --json``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "id"}
        out["channel_names"] = list(self.channel_names)
        out["wavelengths_nm"] = None if self.wavelengths_nm is None else list(self.wavelengths_nm)
        out["angle_unit_stated"] = int(self.angle_unit_stated)
        out["n_fits"] = out.pop("n_fits")  # the fit count last, after the columns
        return out

    @classmethod
    def from_row(cls, row: Mapping[str, Any], channel_names: list[str],
                 wavelengths_nm: list[float] | None) -> CatalogueEntry:
        """From a ``measurements`` row (columns this version does not know are left out) with its
        decoded channel names and wavelengths."""
        known = {f.name for f in fields(cls)}
        values = {k: row[k] for k in row if k in known}
        values["channel_names"] = tuple(channel_names)
        values["wavelengths_nm"] = None if wavelengths_nm is None else tuple(float(w) for w in wavelengths_nm)
        values["angle_unit_stated"] = bool(values.get("angle_unit_stated"))
        if values.get("isotropic") is None:  # recorded since the surface-frame step
            for name in ("isotropic", "isotropy_basis", "tangent_phi_rad"):
                values.pop(name, None)
        else:
            values["isotropic"] = bool(values["isotropic"])
        return cls(**values)
