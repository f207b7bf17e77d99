"""A model selection (``brdfdb fit --select``): which fit of a material was kept, and why.

Made by :func:`brdfdb.evaluation.select.select`, written into every fit record it compared (each with
``selected`` saying whether that fit is the chosen one), read back by the report and the CLI.
The JSON keys are the field names (version 1 records hold the same object).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from brdfdb.records.warnings import FitWarning, load_warnings


@dataclass(frozen=True)
class Selection:
    """The choice among one material's fits of one run (same metric and channels)."""

    chosen: str  # the model kept
    reason: str  # one paragraph: the rule, the numbers, the fits passed over
    best: str  # the model with the lowest error
    tolerance: float
    bic: dict[str, float | None] = field(default_factory=dict, hash=False)  # per model
    bic_choice: str = ""  # the model BIC alone would keep
    degenerate: dict[str, list[str]] = field(default_factory=dict, hash=False)  # model: codes
    #: Warnings only the comparison shows (identical errors), per model, written into its record.
    warnings: dict[str, list[FitWarning]] = field(default_factory=dict, hash=False)
    selected: bool = False  # in a fit's record: whether that fit is ``chosen``

    def for_model(self, model: str) -> Selection:
        """This selection as the record of ``model`` holds it."""
        return replace(self, selected=self.chosen == model)

    def to_json(self) -> dict[str, Any]:
        return {"chosen": self.chosen, "reason": self.reason, "best": self.best, "tolerance": self.tolerance,
                "bic": dict(self.bic), "bic_choice": self.bic_choice,
                "degenerate": {m: list(c) for m, c in self.degenerate.items()},
                "warnings": {m: [w.to_dict() for w in ws] for m, ws in self.warnings.items()},
                "selected": self.selected}

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Selection:
        return cls(chosen=str(d.get("chosen", "")), reason=str(d.get("reason", "")),
                   best=str(d.get("best", "")), tolerance=float(d.get("tolerance") or 0.0),
                   bic=dict(d.get("bic") or {}), bic_choice=str(d.get("bic_choice", "")),
                   degenerate={m: list(c) for m, c in (d.get("degenerate") or {}).items()},
                   warnings={m: load_warnings(ws) for m, ws in (d.get("warnings") or {}).items()},
                   selected=bool(d.get("selected", False)))
