"""Plain words for what a fit recorded: warnings explained, parameter intervals judged.

The fitter's warnings are short technical sentences ("kd[R] at its lower bound 0"); a report
reader also needs what they mean for trusting the fit. Parameter intervals are called
*unresolved* when the data does not narrow them much beyond the parameter's allowed range.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

#: A 95% interval wider than this share of the allowed range (in the search coordinate: decades
#: for log-scale parameters) is "unresolved": the data hardly constrains the parameter.
UNRESOLVED_SHARE = 0.5
#: Chain length, in autocorrelation times, below which estimates are not converged (emcee's advice).
MIN_TAU_MULTIPLE = 50

_EXPLAIN: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"at its (lower|upper) bound"),
     "The best value sits on the edge of the allowed range, so the true optimum may lie beyond it, "
     "or this term is not needed by the data (a colour coefficient at 0 means the lobe is unused)."),
    (re.compile(r"ill-conditioned|condition number", re.I),
     "Some parameters trade off against each other: many combinations fit almost equally well, "
     "so individual values are not determined even if the curve is."),
    (re.compile(r"not determined|do\(es\) not change", re.I),
     "Changing this parameter does not change the fit at all: its value means nothing here."),
    (re.compile(r"mask", re.I),
     "Some samples were invalid (negative, NaN or flagged) and never entered the fit."),
    (re.compile(r"autocorrelation|not converged|chain", re.I),
     "The MCMC chain is too short to trust its intervals; rerun with more steps."),
    (re.compile(r"not finite", re.I),
     "The model produced no usable values anywhere the search went: ignore this fit."),
)


def explain(warning: str) -> str:
    """A plain-language reading of a fitter warning ('' when none applies)."""
    for pattern, text in _EXPLAIN:
        if pattern.search(warning):
            return text
    return ""


@dataclass
class ParamRow:
    """One row of a parameter table."""

    label: str
    unit: str
    value: float
    median: float | None
    lo68: float | None
    hi68: float | None
    lo95: float | None
    hi95: float | None
    tau: float | None
    ess: float | None
    note: str


def _span(lo: float, hi: float, log: bool) -> float:
    if log:
        lo = max(lo, hi * 1e-9, 1e-300)
        return math.log10(hi) - math.log10(lo) if hi > 0 else 0.0
    return hi - lo


def param_rows(record: dict[str, Any], log_params: set[str]) -> list[ParamRow]:
    """Table rows for a fit's estimates, with a note saying what the interval means."""
    rows = []
    for e in record.get("estimates") or []:
        pct = e.get("percentiles") or {}

        def get(k: str, pct: dict = pct) -> float | None:
            return None if pct.get(k) is None else float(pct[k])

        lo95, hi95 = get("2.5"), get("97.5")
        rows.append(ParamRow(label=e.get("label", "?"), unit=e.get("unit", ""),
                             value=float(e.get("value", 0.0)), median=get("50"), lo68=get("16"),
                             hi68=get("84"), lo95=lo95, hi95=hi95, tau=e.get("tau"), ess=e.get("ess"),
                             note=_note(e, lo95, hi95, e.get("name") in log_params)))
    return rows


def _note(e: dict[str, Any], lo95: float | None, hi95: float | None, log: bool) -> str:
    if lo95 is None or hi95 is None:
        return "not sampled (fit run without uncertainty): best-fit value only"
    lower, upper = float(e.get("lower", 0.0)), float(e.get("upper", 0.0))
    allowed = _span(lower, upper, log)
    width = _span(max(lo95, 1e-300) if log else lo95, hi95, log)
    if allowed > 0 and width >= UNRESOLVED_SHARE * allowed:
        return (f"unresolved: the 95% interval covers {width / allowed:.0%} of the allowed range "
                "— the data does not determine this parameter")
    tau = e.get("tau")
    if tau is not None and e.get("ess") is not None and e["ess"] < MIN_TAU_MULTIPLE:
        return "few effective samples: treat the interval as rough"
    return "resolved"
