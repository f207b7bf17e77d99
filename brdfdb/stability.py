"""Parameter domains and the extreme-case stability sweep every registered model must pass.

DESIGN.md asks that every model be finite and >= 0 for every input inside its declared bounds,
grazing and degenerate directions included, and 0 below the horizon. This module builds the
inputs that break naive code and checks a model on all of them:

* directions: theta 0, 1e-8, 30 and 60 deg, 89.999 deg, cos theta = 2e-12 (just above the mask
  threshold), exactly 90 deg and below the horizon; phi 0, 1e-12, pi/2, pi, -pi, 2 pi
  (wrap-around); plus wi = wo, wo = -wi (zero half vector), wo = mirror(wi) (the specular
  peak) and vectors with z exactly 0;
* parameters: each :class:`~brdfdb.models.base.Param` at and near both bounds and at its
  default, plus the known trouble spots where a model has them (m and alpha 1e-4..1, n 0..1e6,
  F0 0 and 1, eta 1 to 10, kappa 0 to 20).

Checks: every value finite and >= 0 on the whole product (linear parameters at their bounds,
non-linear ones on all their values), exactly 0 below the horizon, finite-difference gradients
with respect to non-linear parameters finite, and accuracy against a 50-digit mpmath reference
where the model provides one.

The reference hook
------------------
A model gives its reference in one of two ways (the first found is used):

1. a method on the model class, ``reference_mp(self, params, wi, wo) -> list[mpf]``;
2. a function in the model's module, ``reference_mp(params, wi, wo) -> list[mpf]``, which may
   also accept a keyword ``variant`` (the variant name) when the module has several variants.

``params`` maps names to floats or per-channel float arrays, ``wi`` and ``wo`` are the exact
float64 3-vectors the float model sees (convert with ``mpmath.mpf(float(x))``, no
renormalisation) and the result has one mpf per channel. The caller sets 50 digits
(``mpmath.workdps``). The reference must apply the same horizon mask (z > COS_EPSILON).

Where the reference exceeds :data:`REFERENCE_FLOOR` the relative error must be <= 1e-9. Below it
float64 cannot represent the value (exp/pow underflow, e.g. (N.H)^1e6 off the peak): there the
model must return (close to) 0, never a large value, so such cases count as "garbage" only when
the float value exceeds the floor.
"""

from __future__ import annotations

import importlib
import inspect
import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import mpmath
import numpy as np
from numpy.typing import ArrayLike

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import above_horizon, mirror, spherical_to_vector
from brdfdb.models.base import Model, Param
from brdfdb.safemath import FloatArray

#: Relative error allowed against the 50-digit reference.
REL_TOL = 1e-9
#: References at or below this are out of float64's reach; the model must return about 0 there.
REFERENCE_FLOOR = 1e-300
#: Digits of the mpmath reference.
REFERENCE_DPS = 50
#: Relative step of the central finite differences (in log space for log-scale parameters).
FD_STEP = 1e-6

_DEG = np.pi / 180.0
THETAS: tuple[tuple[str, float], ...] = (
    ("0", 0.0),
    ("1e-8rad", 1e-8),
    ("30deg", 30 * _DEG),
    ("60deg", 60 * _DEG),
    ("89.999deg", 89.999 * _DEG),
    ("cos=2e-12", float(np.arccos(2e-12))),  # just above the shared mask's threshold
    ("90deg", np.pi / 2),
    ("90.001deg(below)", 90.001 * _DEG),
    ("135deg(below)", 135 * _DEG),
    ("180deg(below)", np.pi),
)
PHIS: tuple[tuple[str, float], ...] = (
    ("0", 0.0),
    ("1e-12", 1e-12),
    ("pi/2", np.pi / 2),
    ("pi", np.pi),
    ("-pi", -np.pi),
    ("2pi", 2 * np.pi),
    ("0.7", 0.7),
)
#: Azimuth pairs (phi_i, phi_o) of the reference subset: in-plane both ways, wrap-around, generic.
_REFERENCE_PHI_PAIRS = (("0", "0"), ("0", "pi"), ("2pi", "1e-12"), ("-pi", "0.7"), ("1e-12", "pi/2"))

#: Known trouble spots by parameter name, used where a model has the parameter (clipped to bounds).
SPECIFIC_EXTREMES: dict[str, tuple[float, ...]] = {
    "m": (1e-4, 1e-3, 0.01, 1.0),
    "alpha": (1e-4, 1e-3, 0.01, 1.0),
    "m1": (1e-4, 0.01, 1.0),
    "m2": (1e-4, 0.3, 1.0),
    "alpha_u": (1e-4, 0.01, 1.0),
    "alpha_v": (1e-4, 0.3, 1.0),
    "rotation": (0.0, 0.3, np.pi / 4, np.pi / 2, np.pi),
    "psi": (0.0, np.pi / 2, 0.75 * np.pi, np.pi),
    "psi1": (0.0, np.pi / 2, 0.75 * np.pi, np.pi),
    "psi2": (0.0, np.pi / 2, 0.75 * np.pi, np.pi),
    "n_u": (0.0, 1.0, 1e3, 1e6),
    "n_v": (0.0, 10.0, 1e6),
    "Rs": (0.0, 1.0),
    "n1": (0.0, 1e-8, 1.0, 1e3, 1e6),
    "n2": (0.0, 1e-8, 1.0, 1e3, 1e6),
    "n": (0.0, 1e-8, 1.0, 1e3, 1e6),
    "F0": (0.0, 1.0),
    "f0": (0.0, 1.0),
    "eta": (1.0, 1.0 + 1e-6, 1.5, 10.0),
    "kappa": (0.0, 1e-6, 20.0),
    "k": (0.0, 1e-6, 20.0),
}


# ---------------------------------------------------------------------------------------------
# Parameter domains


def validate_params(model: Model, values: Mapping[str, ArrayLike], channels: int | None = None
                    ) -> dict[str, FloatArray]:
    """Complete ``values`` with defaults and check names, shapes and bounds.

    Per-channel parameters take one value or one per channel (all of the same count); shared
    parameters take one value. Raises :class:`BrdfdbError` naming what is wrong.
    """
    known = {p.name: p for p in model.params}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise BrdfdbError(f"model {model.key} has no parameter {unknown[0]!r}; "
                          f"its parameters: {', '.join(known)}")
    out: dict[str, FloatArray] = {}
    for p in model.params:
        arr = np.atleast_1d(np.asarray(values.get(p.name, p.default), dtype=np.float64)).reshape(-1)
        _check_param_values(model, p, arr)
        out[p.name] = arr
    sizes = {a.size for name, a in out.items() if known[name].per_channel and a.size > 1}
    if channels is not None:
        sizes.add(channels)
    if len(sizes) > 1:
        raise BrdfdbError(f"model {model.key}: per-channel parameters disagree on the channel count "
                          f"({', '.join(str(s) for s in sorted(sizes))})")
    return out


def _check_param_values(model: Model, p: Param, arr: FloatArray) -> None:
    if arr.size == 0:
        raise BrdfdbError(f"model {model.key}: parameter {p.name!r} has no value")
    if not p.per_channel and arr.size != 1:
        raise BrdfdbError(f"model {model.key}: parameter {p.name!r} is shared across channels; "
                          f"give one value, got {arr.size}")
    bad = arr[~((arr >= p.lower) & (arr <= p.upper))]  # NaN fails both comparisons
    if bad.size:
        raise BrdfdbError(f"model {model.key}: {p.name}={bad[0]:g} is outside its bounds "
                          f"[{p.lower:g}, {p.upper:g}]")


def param_values(p: Param) -> list[float]:
    """Values of one parameter to sweep: bounds, just inside them, default, named extremes."""
    span = p.upper - p.lower
    if p.log_scale and p.lower > 0:
        near = [p.lower * (1 + FD_STEP), p.upper / (1 + FD_STEP)]
    elif p.log_scale:  # log scale down to exactly 0: "near 0" means tiny, not a fraction of span
        near = [1e-8 * min(1.0, p.upper), p.upper / (1 + FD_STEP)]
    else:
        near = [p.lower + FD_STEP * span, p.upper - FD_STEP * span]
    extremes = [v for v in SPECIFIC_EXTREMES.get(p.name, ()) if p.lower <= v <= p.upper]
    return sorted({p.lower, p.upper, p.default, *near, *extremes})


ParamSet = tuple[str, dict[str, "float | FloatArray"]]


def describe(params: Mapping[str, object]) -> str:
    """Compact ``name=value`` text of a parameter set."""
    def fmt(v: object) -> str:
        a = np.atleast_1d(np.asarray(v, dtype=np.float64))
        return ",".join(f"{x:.6g}" for x in a)
    return " ".join(f"{k}={fmt(v)}" for k, v in params.items())


def _named(sets: Iterable[dict[str, float | FloatArray]]) -> list[ParamSet]:
    seen: dict[str, dict[str, float | FloatArray]] = {}
    for s in sets:
        seen.setdefault(describe(s), s)
    return list(seen.items())


def product_param_sets(model: Model) -> list[ParamSet]:
    """The full sweep: linear parameters at their bounds, non-linear ones on all their values,
    plus one set with different values per channel."""
    grids = [[p.lower, p.upper] if p.linear else param_values(p) for p in model.params]
    sets: list[dict[str, float | FloatArray]] = [
        dict(zip((p.name for p in model.params), combo, strict=True)) for combo in itertools.product(*grids)
    ]
    mixed: dict[str, float | FloatArray] = model.defaults()
    for p in model.params:
        if p.per_channel:
            mixed[p.name] = np.array([p.lower, p.default, p.upper])
    return _named([*sets, mixed])


def reference_param_sets(model: Model) -> list[ParamSet]:
    """The accuracy sweep: each parameter alone over its values; then each linear lobe isolated
    (the other linear parameters 0) while each non-linear parameter runs over its values."""
    base = model.defaults()
    sets: list[dict[str, float | FloatArray]] = [dict(base)]
    for p in model.params:
        sets.extend({**base, p.name: v} for v in param_values(p))
    linear = [p for p in model.params if p.linear]
    for lp in linear:
        alone = {**base, **{q.name: 0.0 for q in linear}, lp.name: max(lp.default, lp.upper / 2)}
        sets.append(alone)
        for q in model.params:
            if not q.linear:
                sets.extend({**alone, q.name: v} for v in param_values(q))
    return _named(sets)


# ---------------------------------------------------------------------------------------------
# Directions


@dataclass(frozen=True)
class Directions:
    """Labelled direction pairs, (K, 3) each."""

    labels: list[str]
    wi: FloatArray
    wo: FloatArray

    @property
    def below(self) -> np.ndarray:
        """Pairs with either direction at or below the horizon (the model must return 0)."""
        return ~above_horizon(self.wi, self.wo)


_HORIZON = np.array([1.0, 0.0, 0.0])  # z exactly 0: spherical_to_vector(pi/2, .) gives z = 6e-17


def _vec(theta: float, phi: float) -> FloatArray:
    return spherical_to_vector(theta, phi)


def _special_pairs(thetas: Sequence[tuple[str, float]], phis: Sequence[tuple[str, float]]
                   ) -> list[tuple[str, FloatArray, FloatArray]]:
    out = []
    for (tl, t), (pl, p) in itertools.product(thetas, phis):
        w = _vec(t, p)
        out.append((f"wi=wo theta={tl} phi={pl}", w, w))
        out.append((f"wo=-wi (zero half vector) theta_i={tl} phi_i={pl}", w, -w))
        out.append((f"wo=mirror(wi) theta={tl} phi_i={pl}", w, mirror(w)))
        out.append((f"wi=(1,0,0) exactly on the horizon, theta_o={tl} phi_o={pl}", _HORIZON, w))
        out.append((f"wo=(0,-1,0) exactly on the horizon, theta_i={tl} phi_i={pl}", w, -_HORIZON[[1, 0, 2]]))
    return out


def direction_cases(reference_subset: bool = False) -> Directions:
    """The stability directions; ``reference_subset`` gives the smaller set used against mpmath."""
    phis = dict(PHIS)
    if reference_subset:
        phi_pairs = [(a, phis[a], b, phis[b]) for a, b in _REFERENCE_PHI_PAIRS]
        special_phis = [("0.7", 0.7)]
    else:
        phi_pairs = [(a, pa, b, pb) for (a, pa), (b, pb) in itertools.product(PHIS, PHIS)]
        special_phis = list(PHIS)
    rows: list[tuple[str, FloatArray, FloatArray]] = []
    for (tli, ti), (tlo, to) in itertools.product(THETAS, THETAS):
        for pli, pi_, plo, po in phi_pairs:
            rows.append((f"theta_i={tli} phi_i={pli} theta_o={tlo} phi_o={plo}", _vec(ti, pi_), _vec(to, po)))
    rows.extend(_special_pairs(THETAS, special_phis))
    labels, wi, wo = zip(*rows, strict=True)
    return Directions(list(labels), np.array(wi), np.array(wo))


# ---------------------------------------------------------------------------------------------
# The checks

Reference = Callable[[Mapping[str, object], Sequence[float], Sequence[float]], list]


def find_reference(model: Model) -> Reference | None:
    """The model's mpmath reference (see the module docstring), or None."""
    method = getattr(model, "reference_mp", None)
    if callable(method):
        return method
    func = getattr(importlib.import_module(type(model).__module__), "reference_mp", None)
    if not callable(func):
        return None
    if "variant" in inspect.signature(func).parameters:
        return lambda params, wi, wo: func(params, wi, wo, variant=model.variant)
    return func


@dataclass
class StabilityReport:
    """What the sweep found for one model; :attr:`ok` is False if any check failed."""

    key: str
    evaluations: int = 0
    nonfinite: int = 0
    negative: int = 0
    nonzero_below_horizon: int = 0
    raised: int = 0
    has_reference: bool = False
    compared: int = 0
    inaccurate: int = 0
    underflowed: int = 0  # compared cases whose reference is > 0 but below REFERENCE_FLOOR
    underflow_garbage: int = 0
    worst_rel_err: float = 0.0
    worst_case: str = ""
    gradients: int = 0
    gradient_nonfinite: int = 0
    examples: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        bad = (self.nonfinite + self.negative + self.nonzero_below_horizon + self.raised
               + self.inaccurate + self.underflow_garbage + self.gradient_nonfinite)
        return bad == 0

    def note(self, text: str) -> None:
        """Keep the first few failing cases for the message."""
        if len(self.examples) < 8:
            self.examples.append(text)


def _eval(model: Model, params: Mapping[str, object], geom: object, report: StabilityReport,
          where: str) -> FloatArray | None:
    try:
        return np.asarray(model.eval_prepared(params, geom), dtype=np.float64)  # type: ignore[arg-type]
    except Exception as exc:  # any exception on an in-bounds input is a model bug
        report.raised += 1
        report.note(f"raised {type(exc).__name__}: {exc} [{where}]")
        return None


def check_values(model: Model, report: StabilityReport, dirs: Directions) -> None:
    """Finite, >= 0 and 0 below the horizon on the full direction x parameter product."""
    geom = model.prepare(dirs.wi, dirs.wo)
    below = dirs.below
    for label, params in product_param_sets(model):
        f = _eval(model, params, geom, report, label)
        if f is None:
            continue
        report.evaluations += f.size
        for kind, bad in (("non-finite", ~np.isfinite(f)), ("negative", f < 0),
                          ("non-zero below horizon", below[:, None] & (f != 0))):
            count = int(bad.sum())
            if count:
                setattr(report, _COUNTERS[kind], getattr(report, _COUNTERS[kind]) + count)
                i = int(np.argwhere(bad)[0, 0])
                report.note(f"{kind} {f[i].tolist()} at {dirs.labels[i]} | {label}")


_COUNTERS = {
    "non-finite": "nonfinite", "negative": "negative", "non-zero below horizon": "nonzero_below_horizon",
}


def check_reference(model: Model, report: StabilityReport, dirs: Directions, rel_tol: float) -> None:
    """Relative error against the mpmath reference; about 0 where float64 underflows."""
    reference = find_reference(model)
    report.has_reference = reference is not None
    if reference is None:
        return
    geom = model.prepare(dirs.wi, dirs.wo)
    for label, params in reference_param_sets(model):
        f = _eval(model, params, geom, report, label)
        if f is None:
            continue
        with mpmath.workdps(REFERENCE_DPS):
            for i in range(len(dirs.labels)):
                ref = reference(params, dirs.wi[i], dirs.wo[i])
                _compare_row(report, f[i], ref, f"{dirs.labels[i]} | {label}", rel_tol)


def _compare_row(report: StabilityReport, row: FloatArray, ref: Sequence, where: str, rel_tol: float) -> None:
    if len(ref) != row.size and row.size != 1:
        report.raised += 1
        report.note(f"reference gave {len(ref)} channels, model {row.size} [{where}]")
        return
    for c, r in enumerate(ref):
        value = float(row[c if row.size > 1 else 0])
        report.compared += 1
        if r > REFERENCE_FLOOR:
            err = float(abs(mpmath.mpf(value) - r) / r)
            if not np.isfinite(value):
                err = np.inf
            if err > report.worst_rel_err or not report.worst_case:
                report.worst_rel_err, report.worst_case = err, where
            if err > rel_tol:
                report.inaccurate += 1
                report.note(f"rel. error {err:.3g} (f={value!r}, ref={mpmath.nstr(r, 17)}) at {where}")
            continue
        report.underflowed += int(r > 0)
        if not abs(value) <= REFERENCE_FLOOR:  # underflow: must be ~0, never garbage or NaN
            report.underflow_garbage += 1
            report.note(f"f={value!r} where the reference {mpmath.nstr(r, 5)} underflows at {where}")


def _fd_points(p: Param, v: float) -> tuple[float, float]:
    """Two points around v inside the bounds (one-sided at a bound)."""
    if p.log_scale and v > 0:
        lo, hi = v / (1 + FD_STEP), v * (1 + FD_STEP)
    else:
        h = FD_STEP * max(abs(v), (p.upper - p.lower) * 1e-3)
        lo, hi = v - h, v + h
    return max(lo, p.lower), min(hi, p.upper)


def check_gradients(model: Model, report: StabilityReport, dirs: Directions) -> None:
    """Central (one-sided at bounds) differences w.r.t. each non-linear parameter are finite."""
    keep = ~dirs.below
    geom = model.prepare(dirs.wi[keep], dirs.wo[keep])
    labels = [lab for lab, k in zip(dirs.labels, keep, strict=True) if k]
    for label, params in reference_param_sets(model):
        for p in model.params:
            if p.linear:
                continue
            v = float(np.atleast_1d(np.asarray(params[p.name], np.float64))[0])
            lo, hi = _fd_points(p, v)
            f_lo = _eval(model, {**params, p.name: lo}, geom, report, label)
            f_hi = _eval(model, {**params, p.name: hi}, geom, report, label)
            if f_lo is None or f_hi is None or hi <= lo:
                continue
            with np.errstate(all="ignore"):
                grad = (f_hi - f_lo) / (hi - lo)
            report.gradients += grad.size
            bad = ~np.isfinite(grad)
            if bad.any():
                report.gradient_nonfinite += int(bad.sum())
                i = int(np.argwhere(bad)[0, 0])
                report.note(f"d f/d {p.name} not finite at {labels[i]} | {label}")


#: The stages of :func:`check_model`, in order (for progress reports).
STAGES = ("values", "mpmath reference", "gradients")


def check_model(model: Model, *, reference: bool = True, gradients: bool = True,
                rel_tol: float = REL_TOL, on_stage: Callable[[str], None] | None = None) -> StabilityReport:
    """Run the whole sweep on one model variant; ``on_stage(name)`` as each of :data:`STAGES` starts."""
    report = StabilityReport(model.key)
    stage = on_stage or (lambda name: None)
    with np.errstate(all="ignore"):  # the checks count bad values; warnings would only repeat them
        stage(STAGES[0])
        check_values(model, report, direction_cases())
        subset = direction_cases(reference_subset=True)
        if reference:
            stage(STAGES[1])
            check_reference(model, report, subset, rel_tol)
        if gradients:
            stage(STAGES[2])
            check_gradients(model, report, subset)
    return report


def check_models(models: Sequence[Model], *, reference: bool = True, gradients: bool = True,
                 rel_tol: float = REL_TOL,
                 on_stage: Callable[[Model, int, str], None] | None = None) -> list[StabilityReport]:
    """:func:`check_model` on each model in turn; ``on_stage(model, index, stage)`` as each stage
    of each model starts (the sweep takes seconds per model: a caller shows progress with it)."""
    reports = []
    for i, model in enumerate(models):
        def stage(name: str, model: Model = model, i: int = i) -> None:
            if on_stage is not None:
                on_stage(model, i, name)

        reports.append(check_model(model, reference=reference, gradients=gradients, rel_tol=rel_tol,
                                   on_stage=stage))
    return reports


#: The failure counters of a report, with the words a summary uses for each.
FAILURE_KINDS = (("nonfinite", "non-finite"), ("negative", "negative"),
                 ("nonzero_below_horizon", "non-zero below horizon"), ("raised", "raised"),
                 ("inaccurate", "beyond tolerance"), ("underflow_garbage", "not ~0 where float64 underflows"),
                 ("gradient_nonfinite", "non-finite gradients"))


def failures(report: StabilityReport) -> list[str]:
    """What failed, in words with counts (``["3 negative", "1 raised"]``); empty when ok."""
    return [f"{getattr(report, attr):,} {words}" for attr, words in FAILURE_KINDS if getattr(report, attr)]
