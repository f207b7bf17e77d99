"""Ranking and model selection: the one place that orders fits by error and chooses among them.

:func:`rank` orders fits by their error under one metric (the report's "best fit", the export's
default fit); :func:`select` is ``brdfdb fit --select`` and the report's choice where no selection
is stored. Both break ties the same way: among equal errors the model with fewer parameters
(the simpler one, as the selection rule prefers), then the model key (a stable order).

Selection rule: among the fits of one material (same metric and channels), keep those whose error is at
most (1 + tolerance) times the best error; choose the one with the fewest parameters, ties
broken by the lower BIC. The Bayesian information criterion (Schwarz, Ann. Stat. 6(2), 1978)
under the fitter's normal likelihood with the noise scale profiled out is

    BIC = n ln(E^2) + k ln(n),

n the valid (sample, channel) entries and k the parameters (the noise scale counted). It is
recorded for every candidate, together with whether it agrees with the tolerance rule.

Fits that cannot describe the material at all are left out before the comparison: an anisotropic
model on data lit from one azimuth (``anisotropy-unsampled``), whose lower error comes from a
lobe reshaped within that slice; they compete only when nothing else was fitted.

Degenerate fits (a warning whose kind is ``degenerate``: a lobe narrower than the sampling or lit
by no sample, or an error identical to another model's) are passed over while a non-degenerate
fit is within the tolerance; when every fit within it is degenerate the choice is made anyway and
the reason says so. Two models whose errors agree within ``IDENTICAL_REL`` relative are flagged
here, which only the comparison shows: with as many parameters, both most likely collapsed to the
same degenerate solution (``identical-errors``: Phong and Blinn-Phong needles on the Cornell files
agree to 5 digits); with more, the extra ones do nothing (``no-better-than-simpler``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.metrics import DEFAULT_METRIC
from brdfdb.records.fit import FitRecord
from brdfdb.records.selection import Selection
from brdfdb.records.warnings import FitWarning, WarningKind, kind, register

DEFAULT_TOLERANCE = 0.05
#: Fits of different metrics are ranked under this one (every fit records its error under each).
RANK_METRIC = DEFAULT_METRIC
#: Relative error difference under which two models' fits count as identical: far below what
#: two different model shapes give on real data (Phong and Blinn-Phong differ by 1e-3 to 1e-2
#: where they fit), far above the optimisers' tolerance.
IDENTICAL_REL = 1e-4
#: Warnings recomputed at every selection (never carried over from an earlier one).
SELECTION_CODES = ("identical-errors", "no-better-than-simpler")
#: Warning codes that leave a fit out of the selection (it does not describe the material).
INELIGIBLE_CODES = ("anisotropy-unsampled",)


@dataclass(frozen=True)
class Candidate:
    """What selection needs of one fit."""

    model: str
    error: float
    n_params: int
    n_entries: int
    codes: tuple[str, ...] = ()  # the fit's warning codes

    @classmethod
    def from_record(cls, rec: FitRecord, metric: str | None = None) -> Candidate:
        """A fit as a candidate, its error under ``metric`` (None: the fit's own); the warnings of an
        earlier selection are left out (the comparison recomputes them)."""
        codes = tuple(w.code for w in rec.warnings if w.code not in SELECTION_CODES)
        error = rec.error_under(metric or rec.metric)
        return cls(rec.model, float("nan") if error is None else error, rec.n_params, rec.n_entries, codes)

    def degenerate(self, extra: tuple[str, ...] = ()) -> tuple[str, ...]:
        """The codes of this fit (and ``extra`` ones) that mark it degenerate."""
        return tuple(dict.fromkeys(c for c in (*self.codes, *extra) if kind(c).degenerate))

    @property
    def bic(self) -> float:
        k = self.n_params + 1  # the noise scale
        n = max(self.n_entries, 1)
        return float(n * np.log(max(self.error, 1e-300) ** 2) + k * np.log(n))


def identical_error_warnings(cands: list[Candidate]) -> dict[str, list[FitWarning]]:
    """Warnings per model from pairs of models whose errors agree within IDENTICAL_REL.

    Of such a pair, a model with more parameters than the other gets ``no-better-than-simpler``
    (the simpler one is fine: Lambert on a matte sample equals a lobe model whose lobe is off);
    with as many, both get ``identical-errors`` (Phong and Blinn-Phong needles). Variants of one
    model are not compared: some are reparameterisations of each other (Blinn-Phong classic and
    normalized fit the same curves).
    """
    out: dict[str, list[FitWarning]] = {c.model: [] for c in cands}
    for a in cands:
        for b in cands:
            if a.model.split(":")[0] == b.model.split(":")[0] or a.n_params < b.n_params:
                continue
            scale = max(abs(a.error), abs(b.error), 1e-300)
            if abs(a.error - b.error) > IDENTICAL_REL * scale:
                continue
            make = identical_errors if a.n_params == b.n_params else no_better_than_simpler
            out[a.model].append(make(b.model, a.error, b.error, IDENTICAL_REL))
    return out


def rank_error(record: FitRecord, metric: str = RANK_METRIC) -> float | None:
    """The error a fit is ranked by: under ``metric``, None when it has none (not finite)."""
    return record.error_under(metric)


def rank(records: Iterable[FitRecord], metric: str = RANK_METRIC) -> list[FitRecord]:
    """The fits with an error under ``metric``, lowest first; equal errors: fewer parameters first,
    then by model key."""
    scored = [(e, r) for r in records if (e := rank_error(r, metric)) is not None]
    scored.sort(key=lambda t: (t[0], t[1].n_params, t[1].model))
    return [r for _, r in scored]


def select(cands: list[Candidate], tolerance: float = DEFAULT_TOLERANCE) -> Selection:
    """The simplest model within ``tolerance`` of the best error (module docstring): fewest
    parameters, ties by the lower BIC, then the lower error, then the model key."""
    if not cands:
        raise BrdfdbError("model selection needs at least one fit")
    if tolerance < 0:
        raise BrdfdbError(f"--tolerance must be >= 0, got {tolerance:g}")
    left_out = [c for c in cands if set(c.codes) & set(INELIGIBLE_CODES)]
    eligible = [c for c in cands if c not in left_out] or cands
    same = identical_error_warnings(cands)
    flags = {c.model: c.degenerate(tuple(w.code for w in same[c.model])) for c in cands}
    best = min(eligible, key=lambda c: (c.error, c.n_params, c.model))
    within = [c for c in eligible if c.error <= best.error * (1.0 + tolerance)]
    sound = [c for c in within if not flags[c.model]]
    chosen = min(sound or within, key=lambda c: (c.n_params, c.bic, c.error, c.model))
    by_bic = min(eligible, key=lambda c: c.bic)
    pool = sound or within
    reason = (f"{chosen.model} has the fewest parameters ({chosen.n_params}) among the {len(pool)} "
              f"{'non-degenerate ' if sound and len(sound) < len(within) else ''}model(s) "
              f"within {100 * tolerance:g}% of the best error ({best.model}: {best.error:.5g}); "
              f"its error is {chosen.error:.5g}. BIC prefers {by_bic.model}"
              + (" too." if by_bic.model == chosen.model else ".") + _degenerate_note(chosen, within, flags)
              + _left_out_note(left_out if eligible is not cands else []))
    return Selection(chosen=chosen.model, reason=reason, best=best.model, tolerance=tolerance,
                     bic={c.model: c.bic for c in cands}, bic_choice=by_bic.model,
                     degenerate={m: list(v) for m, v in flags.items() if v},
                     warnings={m: list(ws) for m, ws in same.items() if ws})


def _degenerate_note(chosen: Candidate, within: list[Candidate], flags: dict[str, tuple[str, ...]]) -> str:
    if flags[chosen.model]:
        return (f" WARNING: {chosen.model} is flagged degenerate ({', '.join(flags[chosen.model])}), as is "
                "every model within the tolerance: its error may be usable, its shape parameters are not "
                "(see its warnings).")
    passed = [c.model for c in within if flags[c.model]]
    if passed:
        listed = "; ".join(f"{m} ({', '.join(flags[m])})" for m in passed)
        return f" Passed over as degenerate: {listed}."
    return ""


def _left_out_note(left_out: list[Candidate]) -> str:
    if not left_out:
        return ""
    listed = "; ".join(f"{c.model} ({c.error:.5g})" for c in left_out)
    return (f" Left out (anisotropic, but every incidence in one azimuth: anisotropy-unsampled): "
            f"{listed}.")


def annotate(record: FitRecord, selection: Selection) -> FitRecord:
    """The record with the selection written in (``selected`` when it is the chosen fit) and its
    selection-time warnings (identical errors) replacing any from an earlier selection."""
    kept = [w for w in record.warnings if w.code not in SELECTION_CODES]
    return replace(record, warnings=kept + list(selection.warnings.get(record.model, [])),
                   selection=selection.for_model(record.model))


# -- the warnings raised here: each code's plain words, and the function that builds it ---------

_K = WarningKind
register(
    _K("identical-errors",
       "This fit and {other} have the same error to {rel:.1g} relative ({error:.6g} and "
       "{other_error:.6g}): both most likely collapsed to the same degenerate solution (for example "
       "a needle lobe on a few samples), which neither model's parameters describe.",
       "Do not choose between these two by their error; check their other warnings and compare "
       "with a third model (brdfdb fit NAME --models cook-torrance).",
       degenerate=True),
    _K("no-better-than-simpler",
       "This fit's error equals that of {other}, a model with fewer parameters, to {rel:.1g} relative "
       "({error:.6g} and {other_error:.6g}): the extra parameters do nothing for this data (for example "
       "a specular lobe switched off or fitted to no sample), so their values mean nothing.",
       "Use {other} for this material (brdfdb export NAME --model ... takes the same aliases).",
       degenerate=True),
)


def identical_errors(other: str, error: float, other_error: float, rel: float) -> FitWarning:
    return FitWarning("identical-errors",
                      {"other": other, "error": error, "other_error": other_error, "rel": rel},
                      f"error {error:.6g} identical to {other}'s ({other_error:.6g}) within {rel:.1g} "
                      "relative: both fits likely degenerate")


def no_better_than_simpler(other: str, error: float, other_error: float, rel: float) -> FitWarning:
    return FitWarning("no-better-than-simpler",
                      {"other": other, "error": error, "other_error": other_error, "rel": rel},
                      f"error {error:.6g} no better than the simpler {other}'s ({other_error:.6g}) within "
                      f"{rel:.1g} relative: the extra parameters do nothing")
