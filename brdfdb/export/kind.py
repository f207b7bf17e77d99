"""Conductor, dielectric or diffuse: what kind of material an exported lobe is, and why.

Decided from the lobe's Fresnel (and stated in every file): a conductor fit whose extinction
stays small with eta >= 1 is a dielectric, a small Schlick F0 is a dielectric's, no specular
lobe is diffuse, and a lobe without Fresnel is coated (with a diffuse term) or metal-like.
"""

from __future__ import annotations

import numpy as np

from brdfdb.export.lobe import Lobe

#: A conductor fit whose extinction stays below this in every channel (and eta >= 1) is a
#: dielectric: kappa = 0.1 changes F at normal incidence of eta = 1.5 by under 0.25 percentage points.
DIELECTRIC_KAPPA_MAX = 0.1
#: A Schlick F0 at or below this (mean over channels) is a dielectric's: dielectrics have F0
#: 0.02-0.08, metals 0.5-1 (Real-Time Rendering, 4th ed., Table 9.2).
DIELECTRIC_F0_MAX = 0.15


def decide_kind(lobe: Lobe) -> tuple[str, str]:
    """Conductor or dielectric (or diffuse), decided from the fit's Fresnel, with the reason."""
    if not lobe.has_specular:
        return "diffuse", "no specular lobe (ks = 0)"
    if lobe.fresnel == "dielectric":
        return "dielectric", f"dielectric Fresnel, ior {lobe.ior:.4g}"
    if lobe.fresnel == "conductor":
        kmax, emin = max(lobe.k), min(lobe.eta)
        if kmax <= DIELECTRIC_KAPPA_MAX and emin >= 1.0:
            return "dielectric", (f"kappa <= {kmax:.3g} (at most {DIELECTRIC_KAPPA_MAX:g}) and eta >= 1 "
                                  "in every channel")
        return "conductor", f"kappa up to {kmax:.3g}, eta from {emin:.3g}"
    if lobe.fresnel == "schlick":
        f0 = float(np.mean(lobe.f0))
        if f0 <= DIELECTRIC_F0_MAX:
            return "dielectric", f"Schlick F0 mean {f0:.3g} <= {DIELECTRIC_F0_MAX:g}"
        return "conductor", f"Schlick F0 mean {f0:.3g} > {DIELECTRIC_F0_MAX:g}"
    if lobe.has_diffuse:
        return "dielectric", "no Fresnel in the fit and a diffuse term: a coated (plastic-like) surface"
    return "conductor", "no Fresnel in the fit and no diffuse term: a metal-like surface"
