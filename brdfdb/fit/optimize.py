"""nlopt stages: a global search of the shape parameters, then multi-start local polish.

The search runs on the *projected* objective (linear colour parameters solved in closed form,
:mod:`brdfdb.fit.projection`), in search coordinates (log10 for decade-spanning parameters):

1. global: ``GN_DIRECT_L`` (Gablonsky & Kelley 2001, deterministic), ``GN_CRS2_LM`` (Kaelo &
   Ali 2006) or ``GN_MLSL_LDS`` (Kan & Timmer 1987, with BOBYQA as its local optimiser);
2. local: the best few distinct points of stage 1 are polished with ``LN_BOBYQA`` (Powell 2009)
   or ``LD_LBFGS`` (Liu & Nocedal 1989; gradients by central differences), the best one kept;
3. under a non-quadratic metric (``log``, ``cbrt``) every parameter, the linear ones included,
   is polished with BOBYQA under the exact metric from the projected optimum.

Large data sets (more than ``SUBSAMPLE_ABOVE`` entries) run stages 1-2 on an importance
subsample of ``SUBSAMPLE_ROWS`` rows (:func:`importance_subsample`, unbiased for every sum in
the objective) and then polish once more on all the data from the subsample's optimum. The
stochastic algorithms are seeded (``nlopt.srand``), so a fit is deterministic for a seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import nlopt
import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import FitData
from brdfdb.fit.fresnel_scan import refine_conductor
from brdfdb.fit.objective import Problem
from brdfdb.models.base import Model
from brdfdb.safemath import FloatArray

#: Entries (samples x channels) above which the search stages use a subsample.
SUBSAMPLE_ABOVE = 200_000
#: Rows of that subsample.
SUBSAMPLE_ROWS = 20_000
#: Share of the subsample drawn uniformly (the rest in proportion to each row's data energy),
#: so that flat regions keep samples and a sharp highlight is not missed.
SUBSAMPLE_UNIFORM_SHARE = 0.5
#: Evaluations per searched dimension of the all-data polish after a subsampled search: it starts
#: at the subsample's optimum, which is close, and each evaluation reads every sample.
POLISH_EVALS_PER_DIM = 10
#: Relative error change at which that polish stops (the search stages use 1e-12). Its start is
#: already a few 1e-4 of the error from the all-data optimum; past a gain of 1e-7 of the error a
#: step moves the reported error in its seventh digit and the parameters far inside their
#: uncertainty (a repeat measurement with 1% noise moves the error by ~1e-3 of itself), while
#: each step costs an evaluation of every sample: on an anisotropic RGL file's 1.12M pairs the
#: polish went from 40 evaluations (1.9 s) to 23.
POLISH_FTOL_REL = 1e-7
#: Minimum distance (in the unit box of the searched parameters) between two local starts.
START_SEPARATION = 0.05

_ALIASES = {
    "direct": "GN_DIRECT_L", "direct_l": "GN_DIRECT_L", "crs2": "GN_CRS2_LM", "mlsl": "GN_MLSL_LDS",
    "bobyqa": "LN_BOBYQA", "lbfgs": "LD_LBFGS", "none": None,
}
GLOBAL_ALGS = ("GN_DIRECT_L", "GN_CRS2_LM", "GN_MLSL_LDS")
LOCAL_ALGS = ("LN_BOBYQA", "LD_LBFGS")


@dataclass(frozen=True)
class OptimizerSpec:
    """Which nlopt algorithms run and with what budget (evaluations per searched dimension)."""

    global_alg: str | None = "GN_DIRECT_L"
    local_alg: str = "LN_BOBYQA"
    global_evals_per_dim: int = 100
    local_evals_per_dim: int = 100
    starts: int = 3

    @property
    def label(self) -> str:
        return f"{self.global_alg or 'none'}+{self.local_alg}"


def parse_optimizer(text: str | None) -> OptimizerSpec:
    """``GLOBAL+LOCAL`` (e.g. ``direct+bobyqa``, ``crs2+lbfgs``, ``none+bobyqa``), or None: default."""
    if not text:
        return OptimizerSpec()
    parts = [p.strip() for p in text.split("+")]
    if len(parts) != 2:
        raise BrdfdbError(f"--optimizer {text!r}: expected GLOBAL+LOCAL, e.g. direct+bobyqa")
    glob, loc = (_ALIASES.get(p.lower(), p.upper()) for p in parts)
    if glob is not None and glob not in GLOBAL_ALGS:
        raise BrdfdbError(f"--optimizer: unknown global algorithm {parts[0]!r}; "
                          f"known: direct, crs2, mlsl, none")
    if loc not in LOCAL_ALGS:
        raise BrdfdbError(f"--optimizer: unknown local algorithm {parts[1]!r}; known: bobyqa, lbfgs")
    return OptimizerSpec(global_alg=glob, local_alg=loc)


def importance_subsample(data: FitData, rows: int, rng: np.random.Generator) -> FitData:
    """A subsample whose weighted sums estimate the full ones without bias.

    Rows are drawn with replacement with probability p_n (a mix of uniform and data energy
    w_n sum_c v (y cos theta_i)^2); a row drawn k times gets weight w_n k / (rows p_n)
    (the Hansen-Hurwitz estimator). p and its cumulative sum depend on the data only and are
    cached on it; the draw is the one ``rng.choice(n, rows, p=p)`` makes (same random stream).
    """
    p, cdf = data.cached("subsample_p", lambda: _sampling_p(data))
    drawn = cdf.searchsorted(rng.random(rows), side="right")
    idx, counts = np.unique(drawn, return_counts=True)
    return data.take(idx, counts / (rows * p[idx]))


def _sampling_p(data: FitData) -> tuple[FloatArray, FloatArray]:
    energy = data.w * np.einsum("nc,nc->n", data.valid, (data.y * data.cos_i[:, None]) ** 2)
    p = np.full(data.n, SUBSAMPLE_UNIFORM_SHARE / data.n)
    if energy.sum() > 0:
        p += (1.0 - SUBSAMPLE_UNIFORM_SHARE) * energy / energy.sum()
    p /= p.sum()
    cdf = p.cumsum()
    cdf /= cdf[-1]
    return p, cdf


def _unit(u: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    return (u - lo) / np.where(hi > lo, hi - lo, 1.0)


#: What nlopt raises when it stops short of its tolerance at a point that is still a fair result:
#: NLOPT_ROUNDOFF_LIMITED, and NLOPT_FAILURE (LD_LBFGS's line search giving up where the
#: central-difference gradient no longer points downhill, next to the optimum or a kink of the
#: projected objective). nlopt 2.11's Python module raises its own SWIG classes for these
#: (``nlopt.runtime_error``, ``nlopt.roundoff_limited``), which are *not* subclasses of Python's
#: RuntimeError; other builds raise ``RuntimeError`` / ``nlopt.RoundoffLimited``. All are listed.
#: Invalid arguments (``nlopt.invalid_argument``, ``ValueError``) are bugs and propagate.
NLOPT_STOPS: tuple[type[BaseException], ...] = tuple(dict.fromkeys(
    [getattr(nlopt, n) for n in ("RoundoffLimited", "roundoff_limited", "runtime_error") if hasattr(nlopt, n)]
    + [RuntimeError]))


@dataclass
class Minimum:
    """What one nlopt run returns: the best point it visited, its value and how it ended."""

    u: FloatArray
    value: float
    stopped: str | None = None  # the nlopt failure that ended it early, None if it ended normally


def _nlopt_minimize(alg: str, func: Callable[[FloatArray], float], u0: FloatArray, lo: FloatArray,
                    hi: FloatArray, maxeval: int, step: FloatArray | None = None,
                    ftol_rel: float = 1e-12) -> Minimum:
    """Minimise func over the box with one nlopt algorithm; the best point seen (a local
    algorithm stops at ``ftol_rel``, or where a step moves the point by 1e-9 of the box).

    An exception raised by func itself is re-raised as it is (never taken for an nlopt stop);
    an nlopt stop from :data:`NLOPT_STOPS` keeps the best point seen (it is a visited point, not a
    bad one) and is named in ``Minimum.stopped``.
    """
    d = u0.size
    opt = nlopt.opt(getattr(nlopt, alg), d)
    opt.set_lower_bounds(lo)
    opt.set_upper_bounds(hi)
    opt.set_maxeval(int(maxeval))
    best = Minimum(np.clip(u0, lo, hi), np.inf)
    raised: list[BaseException] = []
    # The callback reaches opt only through this list, emptied on return: a closure over opt
    # itself would make a cycle opt -> callback -> opt that the cycle collector cannot see into
    # (SWIG objects), and every fit's problem and data would stay in memory for good.
    live = [opt]

    def wrapped(u: FloatArray, grad: FloatArray) -> float:
        try:
            val = func(u)
            if grad.size:
                grad[:] = _central_gradient(func, u, lo, hi)
        except BaseException as exc:  # re-raised below, after nlopt has unwound
            raised.append(exc)
            live[0].force_stop()
            return float("inf")
        if val < best.value:
            best.u, best.value = u.copy(), float(val)
        return val

    opt.set_min_objective(wrapped)
    if alg == "GN_MLSL_LDS":
        local = nlopt.opt(nlopt.LN_BOBYQA, d)
        local.set_xtol_rel(1e-6)
        local.set_maxeval(max(20, maxeval // 10))
        opt.set_local_optimizer(local)
    if alg.startswith("L"):
        opt.set_xtol_abs(1e-9 * np.maximum(hi - lo, 1e-300))
        opt.set_ftol_rel(ftol_rel)
        if step is not None:
            opt.set_initial_step(step)
    try:
        opt.optimize(best.u.copy())
    except NLOPT_STOPS as exc:
        if not raised:
            best.stopped = _nlopt_name(exc)
    except nlopt.ForcedStop:
        if not raised:
            raise
    finally:
        live.clear()
    if raised:
        raise raised[0]
    return best


def _nlopt_name(exc: BaseException) -> str:
    """'roundoff limited' / 'failure': what nlopt said, in words (its SWIG messages are empty)."""
    name = type(exc).__name__
    if "roundoff" in name.lower():
        return "roundoff limited"
    return f"failure ({name}: {exc})" if str(exc) else f"failure ({name})"


def _central_gradient(func: Callable[[FloatArray], float], u: FloatArray, lo: FloatArray,
                      hi: FloatArray) -> FloatArray:
    """Central differences (one-sided at a bound) for LD_LBFGS."""
    g = np.zeros_like(u)
    for i in range(u.size):
        h = 1e-6 * max(hi[i] - lo[i], 1e-12)
        up, dn = u.copy(), u.copy()
        up[i] = min(u[i] + h, hi[i])
        dn[i] = max(u[i] - h, lo[i])
        g[i] = (func(up) - func(dn)) / max(up[i] - dn[i], 1e-300)
    return g


class _Searched:
    """The projected objective as a function of the searched parameters' search coordinates."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        lay = problem.layout
        self.idx = problem.searched
        self.log = np.array([lay.entries[i].log for i in self.idx], dtype=bool)
        self.lo, self.hi = lay.search_bounds(self.idx)
        self.visited: list[tuple[float, FloatArray]] = []

    def natural(self, u: FloatArray) -> FloatArray:
        return np.where(self.log, 10.0 ** u, u)

    def search_coords(self, x_full: FloatArray) -> FloatArray:
        xs = x_full[self.idx]
        return np.clip(np.where(self.log, np.log10(np.maximum(xs, 1e-300)), xs), self.lo, self.hi)

    def __call__(self, u: FloatArray) -> float:
        err, _ = self.problem.projected(self.natural(u))
        self.visited.append((err, u.copy()))
        return err


def _starts(visited: list[tuple[float, FloatArray]], lo: FloatArray, hi: FloatArray,
            k: int) -> list[FloatArray]:
    """The best k visited points that are pairwise at least START_SEPARATION apart."""
    chosen: list[FloatArray] = []
    for _, u in sorted(visited, key=lambda t: t[0]):
        z = _unit(u, lo, hi)
        if all(np.max(np.abs(z - _unit(c, lo, hi))) >= START_SEPARATION for c in chosen):
            chosen.append(u)
        if len(chosen) >= k:
            break
    return chosen


def _global_stages(alg: str, model: Model) -> tuple[str, ...]:
    """The global stages: ``alg``; after DIRECT, CRS2 too for a model whose search space holds each
    BRDF more than once: several lobes (a copy of each basin per ordering of the lobes) or a
    tangent rotation (rotation and rotation + pi, and the quarter turn with the two roughnesses
    swapped, are one BRDF). CRS2's random population reaches basins that DIRECT's box division,
    spread over the copies, leaves between its samples (a dense scan found DIRECT alone 8-660%
    above the optimum of anisotropic Beckmann fits, tests/fit/test_dense_scan.py); the local
    starts are drawn from both stages' points."""
    copies = model.specular_lobes > 1 or not model.isotropic
    return (alg, "GN_CRS2_LM") if copies and alg == "GN_DIRECT_L" else (alg,)


def search_shape(problem: Problem, spec: OptimizerSpec, u0: FloatArray | None = None,
                 polish_only: bool = False, ftol_rel: float = 1e-12) -> tuple[FloatArray, float, list[str]]:
    """Global + multi-start local search on the projected objective; (u, error, stages). The local
    stages stop at ``ftol_rel`` (:data:`POLISH_FTOL_REL` for the all-data polish of a subsampled
    search)."""
    s = _Searched(problem)
    d = len(s.idx)
    start = u0 if u0 is not None else s.search_coords(problem.layout.defaults())
    if d == 0:
        err, _ = problem.projected(np.zeros(0))
        return np.zeros(0), err, ["closed form"]
    stages: list[str] = []
    s(start)
    starts = [start] if polish_only else []
    if spec.global_alg and not polish_only:
        for k, alg in enumerate(_global_stages(spec.global_alg, problem.model)):
            mark = len(s.visited) if k else 0
            res = _nlopt_minimize(alg, s, start, s.lo, s.hi, spec.global_evals_per_dim * d)
            stages.append(alg + _stops_note([res.stopped] if res.stopped else []))
            # each stage's own best points are polished: one stage's basin must not crowd the
            # other's out of the starts
            starts += _starts(s.visited[mark:], s.lo, s.hi, spec.starts)
    elif not polish_only:
        starts = _starts(s.visited, s.lo, s.hi, spec.starts)
    frac = 0.01 if polish_only else 0.05
    best_u, best_err = start, np.inf
    stops: list[str] = []
    for u in starts:
        budget = POLISH_EVALS_PER_DIM * d + 10 if polish_only else spec.local_evals_per_dim * d + 10
        res = _nlopt_minimize(spec.local_alg, s, u, s.lo, s.hi, budget, step=frac * (s.hi - s.lo),
                              ftol_rel=ftol_rel)
        if res.stopped:
            stops.append(res.stopped)
        if res.value < best_err:
            best_u, best_err = res.u, res.value
    stages.append(f"{spec.local_alg} x{len(starts)}" + _stops_note(stops))
    # Conductors: per-channel Fresnel scan and polish (fresnel_scan.py); a polish-only run starts
    # from a point that has had it (on the subsample).
    refined = None if polish_only else refine_conductor(problem, problem.projected(s.natural(best_u))[1])
    if refined is not None and refined[1] <= best_err:
        best_u, best_err = s.search_coords(refined[0]), refined[1]
        stages.append("conductor Fresnel scan, per-channel and joint polish")
    return best_u, best_err, stages


def _stops_note(stops: list[str]) -> str:
    """' (2 ended early by nlopt failure ...; ...)' for the stage label, or '' if none did."""
    if not stops:
        return ""
    kinds = ", ".join(sorted(set(stops)))
    return f" ({len(stops)} ended early by nlopt {kinds}; each keeps the best point it reached)"


def polish_all(problem: Problem, x0: FloatArray, maxeval: int) -> tuple[FloatArray, float]:
    """BOBYQA over every parameter under the exact metric, from x0 (natural units)."""
    lay = problem.layout
    lo, hi = lay.search_bounds()
    u0 = np.clip(lay.to_search(x0), lo, hi)
    span = hi - lo
    # Shape parameters: 1% of their span; colour parameters: 5% of their value (spans can be 1e6).
    step = np.array([0.01 * span[i] if i in problem.searched
                     else max(0.05 * abs(u0[i]), 1e-6 * min(span[i], 1.0)) for i in range(lay.size)])
    step = np.minimum(step, np.maximum(span, 1e-300))

    def func(u: FloatArray) -> float:
        return problem.full_error(lay.from_search(u))

    res = _nlopt_minimize("LN_BOBYQA", func, u0, lo, hi, maxeval, step=step)
    return lay.from_search(res.u), res.value
