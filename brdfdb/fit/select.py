"""Model selection: the simplest model whose error is within a tolerance of the best, with BIC.

Rule: among the fits of one material (same metric and channels), keep those whose error is at
most (1 + tolerance) times the best error; choose the one with the fewest parameters, ties
broken by the lower BIC. The Bayesian information criterion (Schwarz, Ann. Stat. 6(2), 1978)
under the fitter's normal likelihood with the noise scale profiled out is

    BIC = n ln(E^2) + k ln(n),

n the valid (sample, channel) entries and k the parameters (the noise scale counted). It is
recorded for every candidate, together with whether it agrees with the tolerance rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from brdfdb.errors import BrdfdbError

DEFAULT_TOLERANCE = 0.05


@dataclass(frozen=True)
class Candidate:
    """What selection needs of one fit."""

    model: str
    error: float
    n_params: int
    n_entries: int

    @property
    def bic(self) -> float:
        k = self.n_params + 1  # the noise scale
        n = max(self.n_entries, 1)
        return float(n * np.log(max(self.error, 1e-300) ** 2) + k * np.log(n))


def select_model(cands: list[Candidate], tolerance: float = DEFAULT_TOLERANCE) -> dict[str, Any]:
    """{"chosen", "reason", "best", "tolerance", "bic": {model: value}, "bic_choice"}."""
    if not cands:
        raise BrdfdbError("model selection needs at least one fit")
    if tolerance < 0:
        raise BrdfdbError(f"--tolerance must be >= 0, got {tolerance:g}")
    best = min(cands, key=lambda c: c.error)
    within = [c for c in cands if c.error <= best.error * (1.0 + tolerance)]
    chosen = min(within, key=lambda c: (c.n_params, c.bic))
    by_bic = min(cands, key=lambda c: c.bic)
    reason = (f"{chosen.model} has the fewest parameters ({chosen.n_params}) among the {len(within)} "
              "model(s) "
              f"within {100 * tolerance:g}% of the best error ({best.model}: {best.error:.5g}); "
              f"its error is {chosen.error:.5g}. BIC prefers {by_bic.model}"
              + (" too." if by_bic.model == chosen.model else "."))
    return {"chosen": chosen.model, "reason": reason, "best": best.model, "tolerance": tolerance,
            "bic": {c.model: c.bic for c in cands}, "bic_choice": by_bic.model}
