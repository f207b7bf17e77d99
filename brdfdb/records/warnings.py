"""Typed fit warnings: a stable code, its parameters, its text, and plain words beside each code.

A :class:`FitWarning` is what a check writes into a fit record (as a dict, :meth:`to_dict`).
Every code is declared once here, in :data:`KINDS`, with

* ``explain``: what the warning means for trusting the fit, in plain words (a template filled
  from the warning's parameters, e.g. ``{label}``), and
* ``advice``: what the user can do about it, naming only options the CLI has.

The functions below the registry build each warning, its text and parameters together, so a
producer (diagnostics, the MCMC summary, model selection) writes one call. Records written
before codes existed hold plain strings; :meth:`FitWarning.from_dict` reads those as code
``legacy`` with the string as text (their explanation says only that).
"""

from __future__ import annotations

import re
import string
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: Code of a warning read from a record written before warnings had codes (a plain string).
LEGACY = "legacy"


@dataclass(frozen=True)
class WarningKind:
    """What one warning code means and what to do about it."""

    code: str
    explain: str  # template over the warning's params
    advice: str  # template over the warning's params; "" when there is nothing to do
    degenerate: bool = False  # the fitted shape itself is not to be trusted (selection avoids it)


_K = WarningKind
#: Every warning code a fit can carry. Explanations and advice only name CLI options that exist
#: (``brdfdb fit --help``).
KINDS: dict[str, WarningKind] = {k.code: k for k in (
    _K("at-bound",
       "The best value of {label} sits on the edge of its allowed range: the true optimum may lie "
       "beyond it, or this term is not needed by the data (a colour coefficient at 0 means that "
       "part of the model is unused).",
       "Read {label} as 'at least' or 'at most' this value, not as a measurement of it; if the model "
       "needs it beyond the edge, compare another model (brdfdb fit NAME --models ...)."),
    _K("ill-conditioned",
       "Some parameters trade off against each other ({a} and {b}): many combinations fit almost "
       "equally well, so their individual values are not determined even if the curve is.",
       "Use the fitted curve, not the individual values of {a} and {b}."),
    _K("no-effect",
       "Changing {labels} does not change the fitted values at all: the value means nothing here.",
       "Ignore the value of {labels}; a simpler model without it fits the same."),
    _K("too-few-values",
       "There are fewer valid data values ({n_values}) than parameters ({n_params}): the "
       "parameters cannot all be determined.",
       "Fit a model with fewer parameters (brdfdb fit NAME --models lambert) or fewer channels "
       "(--bands 550)."),
    _K("masked",
       "Some (sample, channel) entries were invalid (negative, NaN or flagged by the file) and "
       "never entered the fit.",
       ""),
    _K("empty-channel",
       "Channel {channel} has no valid samples at all: its colour parameters are arbitrary "
       "(they stay at their defaults) and say nothing about the material.",
       "Ignore channel {channel}'s parameters, or fit only the channels with data (--bands)."),
    _K("gross-outliers",
       "{n_outliers} of {n_valid} valid data values ({samples}; the largest {largest:.3g} sr^-1) are "
       "beyond anything a measured reflectance can be: above {bound:g} sr^-1, or more than {multiple:g} "
       "times their channel's median. They are almost surely damaged or mis-scaled entries of the file, "
       "and were left out of this fit: kept in, one such value outweighs all the others and the fit "
       "collapses (every coefficient at 0).",
       "Check the file at those samples (brdfdb show NAME); if it is wrong there, correct it and ingest "
       "it again (brdfdb ingest FILE --name NAME --replace)."),
    _K("not-finite",
       "The model produced no usable values anywhere the search went: the fit is not usable.",
       "Ignore this fit."),
    _K("lobe-narrower-than-spacing",
       "The fitted highlight is narrower than the gaps between the measured directions near the "
       "mirror direction (half-width {hwhm_deg:.3g} deg, sample spacing {spacing_deg:.3g} deg): its "
       "{shape} is set by the few samples that happen to fall inside it ({n_lit} of {n_samples}), "
       "not by the highlight's shape, and any narrower lobe would fit about as well.",
       "Do not use {shape} as the material's glossiness; compare the models with a Fresnel term "
       "(brdfdb fits NAME), and prefer data measured with finer steps near the mirror direction (an "
       "RGL file: ingest it again with --grid merl --replace, finer there).",
       degenerate=True),
    _K("lobe-unlit",
       "No measured sample lies within the fitted highlight's width of its peak ({reason}): the "
       "highlight's size and shape are not seen by the data at all.",
       "Ignore the specular parameters of this fit; use a model the data can see "
       "(brdfdb fits NAME lists the others).",
       degenerate=True),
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
    _K("undetermined",
       "The data does not determine {label}: moving it from {lo:.3g} to {hi:.3g} ({share:.0%} of "
       "its allowed range or more, the other shape parameters held) changes the error by less than "
       "{rel:.0%}. Its fitted value ({value}) is one of many that fit equally well.",
       "Do not read {label} as a property of the material: report it as unknown, or compare a model "
       "without it (brdfdb fit NAME --models ...)."),
    _K("unresolved",
       "The uncertainty sampler's 95% interval for {label} ({lo95:.3g} to {hi95:.3g}) covers {share:.0%} "
       "of its allowed range: the data hardly narrows it down.",
       "Read {label} as unknown within that interval, not as the best-fit value."),
    _K("optimum-outside-interval",
       "The best-fit value of {label} ({value:.4g}) lies outside its own 95% interval ({lo95:.4g} to "
       "{hi95:.4g}): the fit minimises the error metric with the data's own weights, while the "
       "uncertainty sampler weighs each sample by its noise model (with --noise auto, noise that "
       "grows with the signal) and, for a model that does not describe the data exactly, settles "
       "on another compromise. The interval is that other fit's uncertainty, not this value's.",
       "Quote the best-fit value without this interval, or refit with --refit --noise additive for "
       "intervals around the metric's optimum; a better-fitting model removes the gap."),
    _K("mcmc-frozen",
       "The uncertainty sampler's walkers did not move along {labels}: there are no intervals for "
       "these parameters.",
       "Read the best-fit values only; the posterior of {labels} is degenerate (often a parameter "
       "against a bound or with no effect; see the other warnings)."),
    _K("negative-values",
       "Negative values are not light: they come from a colour outside the RGB working space "
       "(a saturated spectrum converted to RGB gives a negative channel) or from noise around 0. "
       "{use}",
       "{advice}"),
    _K("mcmc-time-limit",
       "The uncertainty sampler stopped at its {max_time_s:g} s time limit after {steps} steps: the "
       "chain may be too short a sample to trust (see the chain-length warning).",
       "Rerun with a longer limit (brdfdb fit NAME --refit --mcmc-time 60), or fit fewer parameters "
       "(--bands 550)."),
    _K("mcmc-laplace",
       "One step of the uncertainty sampler would take about {step_s:.2g} s, too long for "
       "{min_steps} steps in the {max_time_s:g} s time limit: the intervals are the Laplace (normal) "
       "approximation at the optimum, not sampled.",
       "Treat the intervals as approximate, or rerun with a longer limit (brdfdb fit NAME --refit "
       "--mcmc-time 600) or on a coarser grid (an RGL file: ingest it with --grid merl)."),
    _K("mcmc-short",
       "The uncertainty sampler's chain ({steps} steps) is shorter than {multiple:g} "
       "autocorrelation times (tau = {tau:.3g} steps): the intervals are approximate.",
       "Treat the intervals as rough, or rerun with a longer chain (brdfdb fit NAME --refit "
       "--mcmc-steps 20000 --mcmc-time 120); fewer parameters converge faster (--bands 550)."),
    _K("mcmc-low-acceptance",
       "The uncertainty sampler accepted only {acceptance:.0%} of its moves: the posterior is far "
       "from normal or badly scaled, and the intervals are rough.",
       "Treat the intervals as rough; look for parameters at a bound or undetermined."),
    _K("mcmc-failed",
       "The uncertainty sampler could not run ({message}): the fit has no intervals.",
       "Use the best-fit values only; the fit itself stands."),
    _K(LEGACY,
       "A warning recorded by an older brdfdb, before warnings had codes: read its text.",
       "Refit (brdfdb fit NAME --refit) to get the current checks and their explanations."),
)}


@dataclass(frozen=True)
class FitWarning:
    """One warning in a fit record: a stable code, its parameters and its text."""

    code: str
    params: Mapping[str, Any] = field(default_factory=dict, hash=False)
    text: str = ""

    @property
    def kind(self) -> WarningKind:
        return KINDS.get(self.code, KINDS[LEGACY])

    @property
    def explanation(self) -> str:
        return _fill(self.kind.explain, self.params)

    @property
    def advice(self) -> str:
        return _fill(self.kind.advice, self.params)

    @property
    def degenerate(self) -> bool:
        return self.kind.degenerate

    def names(self, label: str) -> bool:
        """Whether this warning concerns parameter ``label`` (e.g. "n" or "F0[R]")."""
        p = self.params
        named = (p.get("label"), p.get("a"), p.get("b"), p.get("shape"))
        return label in named or label in (p.get("labels") or ())

    def to_dict(self) -> dict[str, Any]:
        return {"code": self.code, "params": dict(self.params), "text": self.text}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | str) -> FitWarning:
        """From a record's entry: a dict of this form, or a plain string (an older record)."""
        if isinstance(d, str):
            return from_legacy(d)
        return cls(str(d.get("code", LEGACY)), dict(d.get("params") or {}), str(d.get("text", "")))

    def __str__(self) -> str:
        return self.text


def as_warning(w: FitWarning | Mapping[str, Any] | str) -> FitWarning:
    return w if isinstance(w, FitWarning) else FitWarning.from_dict(w)


def load_warnings(entries: Iterable[Any] | None) -> list[FitWarning]:
    """A record's ``warnings`` list (dicts, or strings in older records) as FitWarnings."""
    return [as_warning(w) for w in entries or []]


def merge(existing: Iterable[Any], new: Iterable[Any]) -> list[dict[str, Any]]:
    """Record warnings plus new ones, as dicts, without repeating a (code, text) pair."""
    out, seen = [], set()
    for w in (*load_warnings(existing), *load_warnings(new)):
        if (w.code, w.text) not in seen:
            seen.add((w.code, w.text))
            out.append(w.to_dict())
    return out


class _Blank(dict):
    def __missing__(self, key: str) -> str:
        return "?"


class _Formatter(string.Formatter):
    """str.format with a float without a format spec shown to 4 significant digits."""

    def format_field(self, value: Any, format_spec: str) -> str:
        if not format_spec and isinstance(value, float):
            return format(value, ".4g")
        return super().format_field(value, format_spec)


def _fill(template: str, params: Mapping[str, Any]) -> str:
    """The template with the warning's parameters; a missing or ill-typed one reads "?"."""
    values = _Blank({k: ", ".join(map(str, v)) if isinstance(v, list | tuple) else v
                     for k, v in params.items()})
    try:
        return _Formatter().vformat(template, (), values)
    except (ValueError, TypeError):  # e.g. a number format applied to "?" or to a string
        plain = re.sub(r"\{(\w+):[^}]*\}", r"{\1}", template)
        return _Formatter().vformat(plain, (), values)


# -- builders: the text and the parameters of each warning, in one place ------------------------

def at_bound(label: str, side: str, bound: float) -> FitWarning:
    return FitWarning("at-bound", {"label": label, "side": side, "bound": bound},
                      f"{label} at its {side} bound {bound:g}")


def ill_conditioned(cond: float, a: str, b: str) -> FitWarning:
    return FitWarning("ill-conditioned", {"cond": cond, "a": a, "b": b},
                      f"ill-conditioned optimum (Hessian condition number {cond:.2g}): {a} and {b} trade off")


def no_effect(labels: list[str]) -> FitWarning:
    return FitWarning("no-effect", {"labels": labels},
                      f"{', '.join(labels)} do(es) not change the fit: not determined by the data")


def too_few_values(n_values: int, n_params: int) -> FitWarning:
    return FitWarning("too-few-values", {"n_values": n_values, "n_params": n_params},
                      f"only {n_values} valid data values for {n_params} parameters: the parameters are "
                      "not determined by the data")


def masked(n_masked: int) -> FitWarning:
    return FitWarning("masked", {"n_masked": n_masked},
                      f"{n_masked} masked (sample, channel) entries left out of the fit")


def empty_channel(channel: str) -> FitWarning:
    return FitWarning("empty-channel", {"channel": channel},
                      f"channel {channel} has no valid samples: its colour parameters are not determined")


def gross_outliers(n_outliers: int, n_valid: int, samples: list[int], largest: float, bound: float,
                   multiple: float) -> FitWarning:
    """Values left out of a fit as gross outliers; ``samples`` are 0-based sample indices."""
    shown = ", ".join(str(k + 1) for k in samples[:5]) + (", ..." if len(samples) > 5 else "")
    where = f"sample{'s' if len(samples) > 1 else ''} {shown}"
    return FitWarning("gross-outliers",
                      {"n_outliers": n_outliers, "n_valid": n_valid, "samples": where, "largest": largest,
                       "bound": bound, "multiple": multiple},
                      f"{n_outliers} gross outlier value(s) left out of the fit ({where}, the largest "
                      f"{largest:.3g} sr^-1): above {bound:g} sr^-1 or {multiple:g} times the channel median")


def not_finite() -> FitWarning:
    return FitWarning("not-finite", {}, "the model is not finite anywhere the search went: no usable fit")


def lobe_narrow(shape: str, value: float, hwhm_deg: float, spacing_deg: float, n_lit: int,
                n_samples: int) -> FitWarning:
    return FitWarning("lobe-narrower-than-spacing",
                      {"shape": shape, "value": value, "hwhm_deg": hwhm_deg, "spacing_deg": spacing_deg,
                       "n_lit": n_lit, "n_samples": n_samples},
                      f"specular lobe ({shape} = {value:.4g}) is narrower than the sample spacing: "
                      f"half-width {hwhm_deg:.3g} deg against {spacing_deg:.3g} deg between samples near "
                      f"the mirror direction; {n_lit} of {n_samples} samples lie inside it")


def lobe_unlit(shape: str, value: float, reason: str) -> FitWarning:
    return FitWarning("lobe-unlit", {"shape": shape, "value": value, "reason": reason},
                      f"specular lobe ({shape} = {value:.4g}) lit by no sample: {reason}")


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


def undetermined(labels: list[str], values: list[float], lo: float, hi: float, share: float, rel: float,
                 change: float) -> FitWarning:
    """Parameter entries (one, or the channels of one per-channel parameter) the data does not
    determine; lo, hi, share and change are the narrowest stretch and the largest change found."""
    name = labels[0].split("[")[0]
    label = ", ".join(labels) if len(labels) <= 4 else f"{name} in {len(labels)} channels"
    shown = ", ".join(f"{v:.4g}" for v in values[:4]) + (", ..." if len(values) > 4 else "")
    verb = "is" if len(labels) == 1 else "are"
    return FitWarning("undetermined",
                      {"label": label, "labels": list(labels), "value": shown, "lo": lo, "hi": hi,
                       "share": share, "rel": rel, "change": change},
                      f"{label} = {shown} {verb} not determined by the data: from {lo:.3g} to {hi:.3g} "
                      f"({share:.0%} of the range) the error changes by at most {100 * change:.2g}%")


def optimum_outside_interval(label: str, value: float, lo95: float, hi95: float) -> FitWarning:
    params = {"label": label, "value": value, "lo95": lo95, "hi95": hi95}
    return FitWarning("optimum-outside-interval", params,
                      f"{label}: the best fit {value:.4g} lies outside the 95% interval {lo95:.4g} to "
                      f"{hi95:.4g} (the sampler's noise model weighs the data differently)")


def unresolved(label: str, lo95: float, hi95: float, share: float) -> FitWarning:
    return FitWarning("unresolved", {"label": label, "lo95": lo95, "hi95": hi95, "share": share},
                      f"{label}: the 95% interval {lo95:.3g} to {hi95:.3g} covers {share:.0%} of its range")


def negative_values(n_negative: int, n_valid: int, metric: str, masks_them: bool) -> FitWarning:
    share = n_negative / max(n_valid, 1)
    head = (f"{n_negative:,} of {n_valid:,} valid values ({100.0 * share:.1f}%) are negative "
            "(out-of-gamut colour, or noise around 0)")
    if masks_them:
        use = (f"The {metric} metric cannot use them, so this fit and its {metric} error leave them out.")
        advice = "Fit with --metric l2 or --metric rel to use every value."
        text = (f"{head}: the {metric} metric cannot use them, so this fit and its {metric} error "
                "leave them out; fit with --metric l2 or rel to use them")
    else:
        use = f"This {metric} fit uses them as they are; the log and cbrt errors leave them out."
        advice = ""
        text = f"{head}: this {metric} fit uses them as they are; the log and cbrt errors leave them out"
    return FitWarning("negative-values", {"n_negative": n_negative, "n_valid": n_valid, "share": share,
                                          "metric": metric, "use": use, "advice": advice}, text)


def mcmc_time_limit(max_time_s: float, steps: int) -> FitWarning:
    return FitWarning("mcmc-time-limit", {"max_time_s": max_time_s, "steps": steps},
                      f"MCMC stopped by its {max_time_s:g} s time limit after {steps} steps: intervals "
                      "may be too short a sample to trust (see the chain-length warning)")


def mcmc_laplace(step_s: float, min_steps: int, max_time_s: float) -> FitWarning:
    return FitWarning("mcmc-laplace", {"step_s": step_s, "min_steps": min_steps, "max_time_s": max_time_s},
                      f"MCMC not run: one step of the chain would take about {step_s:.2g} s, too long "
                      f"for {min_steps} steps in the {max_time_s:g} s time limit; intervals are the "
                      "Laplace (normal) approximation at the optimum, not sampled")


def mcmc_frozen(labels: list[str], still: int, walkers: int) -> FitWarning:
    return FitWarning("mcmc-frozen", {"labels": labels, "still": still, "walkers": walkers},
                      f"MCMC: {', '.join(labels)} did not move in some walkers' kept chain "
                      f"({still} of {walkers} walkers never moved at all): intervals not sampled")


def mcmc_short(steps: int, multiple: float, tau: float) -> FitWarning:
    return FitWarning("mcmc-short", {"steps": steps, "multiple": multiple, "tau": tau},
                      f"MCMC chain of {steps} steps is shorter than {multiple:g} tau "
                      f"(tau = {tau:.3g} steps): intervals are approximate")


def mcmc_low_acceptance(acceptance: float) -> FitWarning:
    return FitWarning("mcmc-low-acceptance", {"acceptance": acceptance},
                      f"MCMC acceptance fraction {acceptance:.2f} is low: the posterior is "
                      "far from normal or badly scaled")


def mcmc_failed(message: str) -> FitWarning:
    message = " ".join(message.split())
    return FitWarning("mcmc-failed", {"message": message}, f"MCMC not run, no intervals: {message}")


# -- records written before codes existed --------------------------------------------------------
#
# Their warnings are the exact sentences the producers above wrote then. Each pattern matches one
# whole sentence (anchored at both ends), so a sentence is given a code only when it is that
# warning; anything else stays ``legacy`` (read its text) rather than being explained wrongly.
_NUM = r"([-+0-9.eE]+|inf|nan)"
_LEGACY_FORMS: tuple[tuple[str, re.Pattern[str], tuple[str, ...]], ...] = tuple(
    (code, re.compile(pattern + r"\Z"), names) for code, pattern, names in (
        ("at-bound", rf"(\S+) at its (lower|upper) bound {_NUM}", ("label", "side", "bound")),
        ("ill-conditioned", rf"ill-conditioned optimum \(Hessian condition number {_NUM}\): (\S+) and (\S+) "
         r"trade off", ("cond", "a", "b")),
        ("no-effect", r"(.+) do\(es\) not change the fit: not determined by the data", ("labels",)),
        ("too-few-values", r"only (\d+) valid data values for (\d+) parameters: the parameters are not "
         r"determined by the data", ("n_values", "n_params")),
        ("masked", r"(\d+) masked \(sample, channel\) entries left out of the fit", ("n_masked",)),
        ("empty-channel", r"channel (.+) has no valid samples: its colour parameters are not determined",
         ("channel",)),
        ("not-finite", r"the model is not finite anywhere the search went: no usable fit", ()),
        ("mcmc-frozen", r"MCMC: (.+) did not move in some walkers' kept chain \((\d+) of (\d+) walkers never "
         r"moved at all\): intervals not sampled", ("labels", "still", "walkers")),
        ("mcmc-short", rf"MCMC chain of (\d+) steps is shorter than {_NUM} tau \(tau = {_NUM} steps\): "
         r"intervals are approximate", ("steps", "multiple", "tau")),
        ("mcmc-low-acceptance", rf"MCMC acceptance fraction {_NUM} is low: the posterior is far from normal "
         r"or badly scaled", ("acceptance",)),
        ("mcmc-failed", r"MCMC not run, no intervals: (.*)", ("message",)),
    ))


def _value(name: str, text: str) -> Any:
    if name == "labels":
        return [t.strip() for t in text.split(",")]
    if name in ("label", "side", "a", "b", "channel", "message"):
        return text
    counts = ("n_values", "n_params", "n_masked", "still", "walkers", "steps")
    return int(text) if name in counts else float(text)


def from_legacy(text: str) -> FitWarning:
    """A warning sentence of an older record: its code and parameters when it is one of the
    sentences brdfdb wrote then, else code ``legacy``."""
    for code, pattern, names in _LEGACY_FORMS:
        m = pattern.match(text)
        if m:
            return FitWarning(code, {n: _value(n, v) for n, v in zip(names, m.groups(), strict=True)}, text)
    return FitWarning(LEGACY, {}, text)
