"""Defaults that more than one layer applies, each written once (fit, plan, export, reports).

The angle cut follows Ngan, Durand & Matusik, "Experimental Analysis of BRDF Models" (EGSR
2005, Sec. 4): samples with theta_i or theta_o beyond 80 degrees are left out of fits, since
grazing measurements are the least reliable. The planner's candidate grid stops there too, and
a report shows incidence angles up to it.
"""

from __future__ import annotations

#: Largest theta_i and theta_o a fit uses by default, degrees (the grazing cut).
MAX_THETA_DEG = 80.0
