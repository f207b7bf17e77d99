"""Plain words for what a fit recorded: warnings explained, parameter intervals judged.

A fit's warnings are typed (:class:`brdfdb.records.warnings.FitWarning`: code, parameters, text);
their plain-words explanation and advice are looked up by code (:func:`brdfdb.records.warnings.kind`)
as the module that raises each declared them, never guessed from the text. Warnings of
records written before codes existed are read by :func:`brdfdb.records.warnings.from_legacy`.
Parameter intervals are called *unresolved* when the data does not narrow them much beyond the
parameter's allowed range, and never *resolved* when a warning says the data does not
determine the parameter or that the fit is degenerate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from brdfdb.records import FitRecord, ParamEstimate
from brdfdb.records.warnings import FitWarning, as_warning

#: A 95% interval wider than this share of the allowed range (in the search coordinate: decades
#: for log-scale parameters) is "unresolved": the data hardly constrains the parameter.
UNRESOLVED_SHARE = 0.5
#: Chain length, in autocorrelation times, below which estimates are not converged (emcee's advice).
MIN_TAU_MULTIPLE = 50
#: Warning codes that say the data does not determine the parameter they name.
UNDETERMINED_CODES = ("undetermined", "no-effect", "ill-conditioned", "mcmc-frozen")


def explain(warning: FitWarning | dict[str, Any] | str) -> str:
    """A plain-language reading of a fit warning and what to do about it, by its code."""
    w = as_warning(warning)
    advice = w.advice
    return w.explanation + (f" What to do: {advice}" if advice else "")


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


def param_rows(record: FitRecord, log_params: set[str]) -> list[ParamRow]:
    """Table rows for a fit's estimates, with a note saying what the interval means."""
    mcmc = record.mcmc or {}
    # a chain that did not converge gives rough intervals however narrow they look
    unconverged = mcmc.get("converged") is False and mcmc.get("method") != "laplace"
    rows = []
    for e in record.estimates:
        pct = e.percentiles or {}

        def get(k: str, pct: dict = pct) -> float | None:
            return None if pct.get(k) is None else float(pct[k])

        lo95, hi95 = get("2.5"), get("97.5")
        note = _note(e, lo95, hi95, e.name in log_params, unconverged)
        rows.append(ParamRow(label=e.label, unit=e.unit, value=e.value, median=get("50"), lo68=get("16"),
                             hi68=get("84"), lo95=lo95, hi95=hi95, tau=e.tau, ess=e.ess,
                             note=_judged(note, _flagged(e.label, record.warnings))))
    return rows


def _judged(note: str, flag: str) -> str:
    """The interval's reading, with a warning's verdict in place of "resolved" (or after it)."""
    if not flag:
        return note
    if note == "resolved" or note.startswith(("few effective", "rough")):
        return flag
    return f"{note}; {flag}"


def _flagged(label: str, warnings: list[FitWarning]) -> str:
    """The note a warning imposes on parameter ``label`` ('' when none does)."""
    for w in warnings:
        if w.code in UNDETERMINED_CODES and w.names(label):
            return f"not determined by the data ({w.code}): see the warnings below"
    for w in warnings:
        lobe = "shape" in w.params  # a lobe warning: its shape and its weights
        if w.degenerate and (not lobe or w.names(label) or label.startswith("ks")):
            return f"degenerate fit ({w.code}): the value describes a collapsed solution, see the warnings"
    for w in warnings:
        if w.code == "optimum-outside-interval" and w.names(label):
            return "the best fit lies outside this interval: see the warnings"
    for w in warnings:
        if w.code == "at-bound" and w.names(label):  # the interval is cut by the bound
            return f"at its {w.params.get('side', 'allowed')} bound: read as a limit, not a measurement"
    return ""


def _note(e: ParamEstimate, lo95: float | None, hi95: float | None, log: bool,
          unconverged: bool = False) -> str:
    if lo95 is None or hi95 is None:
        return "not sampled (fit run without uncertainty): best-fit value only"
    lower, upper = float(e.lower), float(e.upper)
    allowed = _span(lower, upper, log)
    width = _span(max(lo95, 1e-300) if log else lo95, hi95, log)
    if allowed > 0 and width >= UNRESOLVED_SHARE * allowed:
        return (f"unresolved: the 95% interval covers {width / allowed:.0%} of the allowed range "
                "— the data does not determine this parameter")
    if e.tau is not None and e.ess is not None and e.ess < MIN_TAU_MULTIPLE:
        return "few effective samples: treat the interval as rough"
    if unconverged:
        return "rough: the sampler's chain did not converge (see the warnings)"
    return "resolved"
