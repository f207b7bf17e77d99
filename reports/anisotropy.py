"""The frame the report's anisotropic views are drawn in: which pages get them, the azimuths they
show, and each anisotropic fit's tangent.

An anisotropic BRDF depends on the light's azimuth as well as theta_i, so one lobe or one cut at
phi_i = 0 shows a single slice of it. A page shows the anisotropic views when its measurement is
anisotropic (``Measurement.isotropic`` false) or one of its fits is (``Model.isotropic`` false);
every other page keeps the isotropic views.

Azimuths on the page are measured from the measurement's tangent (``Measurement.tangent_phi``,
DESIGN.md: phi from the tangent +x). Fits are made and evaluated on the measurement's own angles
(:func:`brdfdb.evaluation.data.prepare_data` takes ``Measurement.directions`` as they are), so a
fit's ``rotation`` is the azimuth of its u axis in those angles; the angle from the measurement's
tangent is ``rotation - tangent_phi``. Both are lines, not arrows: every anisotropic model here
depends on the tangent components through their squares, so r and r + pi are the same BRDF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfdb.models.tangent import AXIS_PAIRS
from brdfdb.reports.data import FitView, Material

__all__ = ["AZIMUTHS_DEG", "View", "axis_values", "fit_u_phi", "frame_text", "lobe_views", "reason",
           "shows_anisotropy", "wrap_deg"]

#: Light azimuths of the anisotropic lobes and residual maps, degrees from the tangent: along it,
#: half way, across it (with the pi symmetry these span every distinct azimuth's extremes).
AZIMUTHS_DEG = (0.0, 45.0, 90.0)
#: Light this close to the normal (degrees) has no azimuth: one view of it (the lobe's own shape
#: still shows the anisotropy).
NORMAL_DEG = 1.0


@dataclass(frozen=True)
class View:
    """One light direction a lobe is drawn for: theta_i and its azimuth from the tangent (degrees),
    and the azimuth in the measurement's angles (radians), where the BRDFs are evaluated."""

    theta_deg: float
    phi_deg: float
    phi_abs: float

    def label(self, anisotropic: bool) -> str:
        """The view's title: the isotropic pages' "θi = 30°", or with the azimuth from the tangent."""
        head = f"θi = {self.theta_deg:g}°"
        if not anisotropic or self.theta_deg <= NORMAL_DEG:  # normal incidence has no azimuth
            return head
        return f"{head}, φi = {self.phi_deg:g}° from the tangent"


def shows_anisotropy(mat: Material) -> bool:
    """True when the page needs the anisotropic views (the data or a fit depends on phi_i)."""
    return (not mat.measurement.isotropic) or any(not f.model.isotropic for f in mat.fits)


def reason(mat: Material) -> str:
    """Why the page shows the anisotropic views, in words."""
    if not mat.measurement.isotropic:
        return "the measurement is anisotropic (its values depend on the light's azimuth)"
    names = ", ".join(f.short for f in mat.fits if not f.model.isotropic)
    return f"the measurement is isotropic but these fits are not: {names}"


def lobe_views(mat: Material) -> list[View]:
    """The page's lobes: each incidence at phi_i = 0 (isotropic pages, as before), or each
    incidence at every azimuth of AZIMUTHS_DEG from the tangent, grouped by incidence."""
    if not shows_anisotropy(mat):
        return [View(ti, 0.0, 0.0) for ti in mat.incidence_deg]
    tp = mat.measurement.tangent_phi
    return [View(ti, a, tp + np.radians(a)) for ti in mat.incidence_deg
            for a in (AZIMUTHS_DEG[:1] if ti <= NORMAL_DEG else AZIMUTHS_DEG)]


def fit_u_phi(fit: FitView) -> float | None:
    """Azimuth (radians, in the measurement's angles) of an anisotropic fit's u axis; None for a
    fit with no tangent frame."""
    if fit.model.isotropic or "rotation" not in fit.record.params:
        return None
    return float(np.ravel(fit.record.params["rotation"])[0])


#: How the report writes each tangent-frame parameter pair's quantity (by its name before "_u").
AXIS_SYMBOLS = {"alpha": "α", "n": "n"}


def axis_values(fit: FitView) -> str:
    """The fit's roughness along its u axis and across it, in words ('' if it has none)."""
    p = fit.record.params
    for u, v in AXIS_PAIRS:
        if u in p and v in p:
            quantity = u.removesuffix("_u")
            symbol = AXIS_SYMBOLS.get(quantity, quantity)
            along, across = float(np.ravel(p[u])[0]), float(np.ravel(p[v])[0])
            return f"{symbol}_u {along:.3g} along it, {symbol}_v {across:.3g} across"
    return ""


def wrap_deg(angle_deg: float, period: float = 180.0) -> float:
    """An angle in [0, period) degrees: a line's direction, whose two ends are the same."""
    return float(np.mod(angle_deg, period))


def frame_text(mat: Material) -> str:
    """One sentence naming the frame of the anisotropic figures: the measurement's tangent, and
    each anisotropic fit's u axis where it is turned from it."""
    tp = mat.measurement.tangent_phi
    at = wrap_deg(np.degrees(tp), 360.0)
    head = f"Azimuths from the measurement's tangent (φ = {at:.3g}° in its angles)"
    turned = []
    for f in mat.fits:
        u = fit_u_phi(f)
        if u is None:
            continue
        rel = wrap_deg(np.degrees(u - tp))
        if min(rel, 180.0 - rel) >= 0.05:  # below the shown precision it is the tangent itself
            turned.append(f"{f.short} {rel:.1f}°")
    if not turned:
        return head + "."
    return head + "; fitted u axis turned from it by: " + ", ".join(turned) + "."
