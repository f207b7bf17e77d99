"""An exhaustive dense scan of the shape parameters: an independent check of the global search.

The fitter's search (:mod:`brdfdb.fit.optimize`) visits a few hundred points chosen by DIRECT
and BOBYQA. This module visits every point of a regular grid over the shape parameters in the
searched coordinates (log10 for log-scale parameters, the same bounds the search has), with the
colour parameters solved in closed form at each point (variable projection,
:mod:`brdfdb.fit.projection`). Its best point bounds the global optimum from above, so a fit
whose error exceeds the scan's best has missed the optimum.

Independent of the search's own shortcuts: by default the scan uses the model's plain lobes
(``use_form=False``: no grouped sums, no reparameterised Fresnel), so per-channel shape
parameters (Schlick F0, conductor eta and kappa) are scanned as the model declares them.

Per-channel shape parameters are cheap to scan exhaustively because, for fixed shared shape
parameters (m, n), each channel's cost depends on that channel's own parameters only: the grid's
best is sum_c min_v cost_c(s, v), minimised over the shared grid points s. All V per-channel
points are evaluated in one call, on the data with its channels repeated V times (copy v of
channel c carries value v); a grid of S shared and V per-channel points thus costs S calls on
C V channels, not S V^C evaluations.

Quadratic metrics only (``l2``, ``rel``): there the projection is the exact minimum over the
colour parameters and the cost splits into per-channel sums.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import FitData
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit.objective import Problem
from brdfdb.fit.projection import quad_cost, solve_constrained
from brdfdb.models import get_model
from brdfdb.models.base import Model
from brdfdb.safemath import FloatArray

#: Grid points per shape parameter unless the caller says otherwise.
DEFAULT_POINTS = 41
#: Zoom levels after the full grid: each re-grids +-1 step of the previous level around its best
#: point (an odd count keeps that point), so a basin narrower than the coarse step is resolved.
DEFAULT_REFINE = 2
REFINE_POINTS = 9


@dataclass(frozen=True)
class ScanResult:
    """The best grid point: its error, full parameter vector (natural units) and labels."""

    error: float
    x: FloatArray
    labels: list[str]
    n_points: int  # grid points visited, all levels (each a full assignment of the shape)

    def params(self) -> dict[str, float]:
        return {label: float(v) for label, v in zip(self.labels, self.x, strict=True)}


@dataclass
class _Grid:
    """One level: shared points (S, Ds) and per-channel points (V, C, Dc), search coordinates."""

    shared: FloatArray
    chan: FloatArray
    step_shared: FloatArray  # (Ds,) spacing of this level
    step_chan: FloatArray  # (Dc,)


def dense_scan(model: Model | str, data: FitData, metric: str = "l2",
               points: int | Mapping[str, int] = DEFAULT_POINTS, refine: int = DEFAULT_REFINE,
               use_form: bool = False) -> ScanResult:
    """Evaluate the projected objective on a regular grid of the shape parameters; best point.

    ``points`` is the grid size per shape parameter, one number or a mapping by parameter name
    (missing names get ``DEFAULT_POINTS``). Grids span the parameter's search bounds
    (``Layout.search_bounds``) end points included, uniformly in the searched coordinate; then
    ``refine`` zoom levels of ``REFINE_POINTS`` per parameter around the best point so far.
    ``use_form`` scans through the model's LinearForm (grouped sums: fast on large data, and a
    reparameterised Schlick F0 is then solved in closed form instead of scanned).
    """
    model = get_model(model) if isinstance(model, str) else model
    met = get_metric(metric)
    if not met.quadratic:
        raise BrdfdbError(f"dense_scan: metric {metric!r} is not quadratic; use l2 or rel")
    problem = Problem(model, data, met, use_form=use_form)
    lay = problem.layout
    n_ch = len(lay.channels)
    shared = [i for i in problem.searched if lay.entries[i].channel is None]
    per_channel = [p.name for p in model.params
                   if any(lay.entries[i].param.name == p.name and lay.entries[i].channel is not None
                          for i in problem.searched)]
    chan_idx = np.array([lay.linear_index(n) for n in per_channel], dtype=int).reshape(len(per_channel), n_ch)
    bounds_s = np.array([lay.entries[i].search_bounds for i in shared]).reshape(-1, 2)
    bounds_c = np.array([lay.entries[i].search_bounds for i in chan_idx[:, 0]]).reshape(-1, 2)

    def count(i: int) -> int:
        k = points if isinstance(points, int) else points.get(lay.entries[i].param.name, DEFAULT_POINTS)
        return max(int(k), 2)

    axes_s = [_axis(b, count(i)) for b, i in zip(bounds_s, shared, strict=True)]
    axes_c = [_axis(b, count(i)) for b, i in zip(bounds_c, chan_idx[:, 0], strict=True)]
    pts_c = _product(axes_c)
    level = _Grid(_product(axes_s), np.repeat(pts_c[:, None, :], n_ch, axis=1),
                  np.array([_spacing(a) for a in axes_s]), np.array([_spacing(a) for a in axes_c]))
    best_cost, best_s, best_c, visited = np.inf, level.shared[0], level.chan[0], 0
    for depth in range(refine + 1):
        if depth:
            level = _zoom(best_s, best_c, level, bounds_s, bounds_c)
        costs = _level_costs(problem, data, level, chan_idx)  # (S, V, C)
        visited += costs.shape[0] * costs.shape[1]
        total = costs.min(axis=1).sum(axis=1)  # every channel at its own best per-channel point
        a = int(np.argmin(total))
        if total[a] < best_cost:
            b = np.argmin(costs[a], axis=0)  # (C,)
            best_cost, best_s, best_c = float(total[a]), level.shared[a], level.chan[b, np.arange(n_ch)]
    u = lay.to_search(problem.x_template)
    u[shared] = best_s
    for j in range(len(per_channel)):
        u[chan_idx[j]] = best_c[:, j]
    err, x = problem.projected(lay.from_search(u)[problem.searched])
    return ScanResult(error=err, x=x, labels=lay.labels, n_points=visited)


def _axis(bounds: FloatArray, k: int) -> FloatArray:
    lo, hi = bounds
    return np.linspace(lo, hi, k if hi > lo else 1)


def _spacing(axis: FloatArray) -> float:
    return float(axis[1] - axis[0]) if axis.size > 1 else 0.0


def _zoom(best_s: FloatArray, best_c: FloatArray, prev: _Grid, bounds_s: FloatArray,
          bounds_c: FloatArray) -> _Grid:
    """+-1 step of the previous level around the best point, REFINE_POINTS per parameter."""
    t = np.linspace(-1.0, 1.0, REFINE_POINTS)
    axes_s = [np.unique(np.clip(c + h * t, lo, hi))
              for c, h, (lo, hi) in zip(best_s, prev.step_shared, bounds_s, strict=True)]
    offsets = _product([h * t for h in prev.step_chan])  # (V, Dc), the same for every channel
    chan = np.clip(best_c[None, :, :] + offsets[:, None, :], bounds_c[:, 0], bounds_c[:, 1])
    step = 2.0 / (REFINE_POINTS - 1)
    return _Grid(_product(axes_s), chan, prev.step_shared * step, prev.step_chan * step)


def _level_costs(problem: Problem, data: FitData, level: _Grid, chan_idx: np.ndarray) -> FloatArray:
    """Per-channel squared errors (S, V, C) of one level's grid (see the module docstring)."""
    n_s, n_v, n_ch = level.shared.shape[0], level.chan.shape[0], chan_idx.shape[1]
    wide = _repeated(problem, data, n_v)
    u_wide = wide.layout.to_search(wide.x_template)
    for j in range(chan_idx.shape[0]):  # copy v of channel c carries level.chan[v, c, j]
        name = problem.layout.entries[chan_idx[j, 0]].param.name
        u_wide[wide.layout.linear_index(name)] = level.chan[:, :, j].reshape(-1)
    wide_shared = [i for i in wide.searched if wide.layout.entries[i].channel is None]
    costs = np.empty((n_s, n_v, n_ch))
    for a, s in enumerate(level.shared):
        u_wide[wide_shared] = s
        costs[a] = _channel_costs(wide, u_wide).reshape(n_v, n_ch)
    return costs * n_v  # each copy was normalised by the V-fold total weight


def _product(grids: list[FloatArray]) -> FloatArray:
    """Every combination of the grids' values, (points, len(grids)); one empty row if no grids."""
    combos = list(itertools.product(*grids))
    return np.array(combos, dtype=np.float64).reshape(len(combos), len(grids))


def _repeated(problem: Problem, data: FitData, copies: int) -> Problem:
    """The same problem on the data's channels repeated ``copies`` times (copy-major order).

    The data scales are the original's (repeating channels leaves them unchanged anyway); the
    normalised weights are 1/copies of the original's, which the caller undoes.
    """
    if copies == 1:
        return problem
    wide = replace(data, y=np.tile(data.y, (1, copies)), valid=np.tile(data.valid, (1, copies)),
                   channels=tuple(f"{c}#{k}" for k in range(copies) for c in data.channels), bands_nm=None)
    wide.cached("scales", data.scales)
    return Problem(problem.model, wide, problem.metric, use_form=problem.form is not None)


def _channel_costs(problem: Problem, u: FloatArray) -> FloatArray:
    """Per-channel squared error (C,) at search coordinates u, colour parameters projected."""
    x = problem.layout.from_search(u)
    g = problem.gram(x)
    if g is None or not (np.all(np.isfinite(g.G)) and np.all(np.isfinite(g.b))):
        return np.full(len(problem.layout.channels), np.inf)
    a = solve_constrained(g, problem.coef_lo, problem.coef_hi, problem.coef_rows, problem.coef_limits)
    return quad_cost(g, a)
