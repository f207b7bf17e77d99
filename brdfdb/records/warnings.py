"""Typed fit warnings: a stable code, its parameters and its text, and the registry of codes.

A :class:`FitWarning` is what a check writes into a fit record (as a dict, :meth:`to_dict`).
Every code is declared once, by the module that raises it (:data:`PRODUCERS`), next to the
function that builds the warning, as a :class:`WarningKind` with

* ``explain``: what the warning means for trusting the fit, in plain words (a template filled
  from the warning's parameters, e.g. ``{label}``), and
* ``advice``: what the user can do about it, naming only options the CLI has.

:func:`kind` looks a code up (loading the producers on first need, so a reader of records, such
as the report, needs no fitting module imported to explain a warning). Records written before
codes existed hold plain strings; :meth:`FitWarning.from_dict` reads the sentences brdfdb wrote
then to their codes, anything else as code ``legacy`` with the string as text.
"""

from __future__ import annotations

import importlib
import re
import string
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: Code of a warning read from a record written before warnings had codes (a plain string).
LEGACY = "legacy"
#: The modules that raise warnings, each declaring its codes (:func:`register`) beside the code
#: that raises them. A new producer adds itself here.
PRODUCERS = ("brdfdb.evaluation.data", "brdfdb.evaluation.select", "brdfdb.fit.diagnostics",
             "brdfdb.fit.fitter", "brdfdb.fit.uncertainty")


@dataclass(frozen=True)
class WarningKind:
    """What one warning code means and what to do about it."""

    code: str
    explain: str  # template over the warning's params
    advice: str  # template over the warning's params; "" when there is nothing to do
    degenerate: bool = False  # the fitted shape itself is not to be trusted (selection avoids it)


_K = WarningKind
#: The warning codes declared so far (:func:`kinds` gives them all). Explanations and advice only
#: name CLI options that exist (``brdfdb fit --help``).
KINDS: dict[str, WarningKind] = {}


def register(*declared: WarningKind) -> None:
    """Declare warning codes (each producer module, beside the code that raises them)."""
    for k in declared:
        if k.code in KINDS and KINDS[k.code] != k:
            raise ValueError(f"warning code {k.code!r} declared twice")
        KINDS[k.code] = k


def kinds() -> dict[str, WarningKind]:
    """Every warning code, its producers loaded."""
    for name in PRODUCERS:
        importlib.import_module(name)
    return KINDS


def kind(code: str) -> WarningKind:
    """What ``code`` means; an unknown code (a newer brdfdb's) reads as ``legacy``."""
    if code not in KINDS:
        kinds()
    return KINDS.get(code, KINDS[LEGACY])


register(_K(LEGACY,
            "A warning recorded by an older brdfdb, before warnings had codes: read its text.",
            "Refit (brdfdb fit NAME --refit) to get the current checks and their explanations."))


@dataclass(frozen=True)
class FitWarning:
    """One warning in a fit record: a stable code, its parameters and its text."""

    code: str
    params: Mapping[str, Any] = field(default_factory=dict, hash=False)
    text: str = ""

    @property
    def kind(self) -> WarningKind:
        return kind(self.code)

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
