"""The export gate: an exported material that is worse than its fit by more than a stated
factor, or no better than black, is refused (unless ``--force``), naming the better options.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from brdfdb.errors import BrdfdbError

if TYPE_CHECKING:
    from brdfdb.export.material import ExportMaterial

#: The export gate: an exported material whose error exceeds the source fit's by more than this
#: factor is refused (unless --force), as is one no better than black (error >= the data RMS) ...
GATE_FACTOR = 1.5
#: ... except when the excess is below this share of the data RMS (a difference at noise level,
#: e.g. against a near-perfect fit of noise-free data).
GATE_FLOOR = 0.02


class ExportGateError(BrdfdbError):
    """An exported material failed the export gate (see :func:`gate_problem`)."""


def gate_problem(mat: ExportMaterial) -> str | None:
    """Why an exported material is not trustworthy, in words, or None (the export gate)."""
    e, src, rms = mat.error, mat.source_error, mat.data_rms
    if not np.isfinite(e) or e >= rms:
        fit = "the fit itself is no better" if src >= rms else f"the source fit's error is {src:.4g}"
        return f"error {e:.4g} is no better than black (the data's RMS is {rms:.4g}; {fit})"
    if e > GATE_FACTOR * src and e - src > GATE_FLOOR * rms:
        ratio = f"{e / src:.3g} times" if src > 0 else "far above"
        return (f"error {e:.4g} is {ratio} the source fit's {src:.4g} (the gate allows {GATE_FACTOR:g} "
                f"times, or {GATE_FLOOR:.0%} of the data's RMS {rms:.4g} more)")
    return None
