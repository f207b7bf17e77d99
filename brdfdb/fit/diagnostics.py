"""Checks that say when a fit cannot be trusted (STYLE.md 6): bounds, mask, conditioning, a
specular lobe the sampling cannot see, and parameters the data does not determine.

Each check returns :class:`~brdfdb.records.warnings.FitWarning` values, built by the functions
at the end of this module, where each code's plain-words explanation and advice are declared
(:func:`brdfdb.records.warnings.register`); :func:`fit_checks` runs them all for the fitter.

The conditioning check uses the Gauss-Newton Hessian J'J of the metric's residuals with respect
to the search coordinates, its columns scaled to unit norm (Jacobi equilibration), so that its
condition number measures how nearly parameters trade off against each other, independent of
units (a pair with correlation rho gives (1 + rho) / (1 - rho)).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from brdfdb.evaluation.data import FitData
from brdfdb.fit.objective import BAD_ERROR, Problem
from brdfdb.fit.projection import quad_cost, solve_constrained
from brdfdb.geometry import mirror
from brdfdb.models.base import Geometry, Model
from brdfdb.records.warnings import FitWarning, WarningKind, register
from brdfdb.safemath import FloatArray

#: Condition number of the equilibrated Hessian above which the optimum is called
#: ill-conditioned: two parameters correlated beyond 1 - 2e-8 are not separately determined.
ILL_CONDITIONED = 1e8
#: Distance to a bound, relative to the search span, that counts as "at the bound".
AT_BOUND_REL = 1e-6
#: Relative finite-difference step of the Jacobian (search coordinates).
JACOBIAN_STEP_REL = 1e-6


def bound_warnings(problem: Problem, x: FloatArray) -> list[FitWarning]:
    """One warning per parameter sitting on a bound (the optimum may lie beyond it)."""
    lay = problem.layout
    u = lay.to_search(x)
    out = []
    for i, e in enumerate(lay.entries):
        lo, hi = e.search_bounds
        # Log coordinates: a fraction of the span in decades; natural units: of the value, as
        # a colour span (0 to 1e6) says nothing about a coefficient's scale.
        scale = hi - lo if e.log else max(abs(u[i]), 1e-3 * min(hi - lo, 1.0))
        tol = AT_BOUND_REL * scale
        lo_nat, hi_nat = e.bounds
        if u[i] - lo <= tol:
            out.append(at_bound(e.label, "lower", lo_nat))
        elif hi - u[i] <= tol:
            out.append(at_bound(e.label, "upper", hi_nat))
    return out


def jacobian(problem: Problem, x: FloatArray) -> FloatArray | None:
    """d residuals / d search coordinates (M, P) by forward differences (backward at an upper bound)."""
    lay = problem.layout
    u = lay.to_search(x)
    lo, hi = lay.search_bounds()
    r0 = problem.residuals(x)
    if r0 is None:
        return None
    cols = []
    for i in range(lay.size):
        span = hi[i] - lo[i] if np.isfinite(hi[i] - lo[i]) else 1.0
        h = JACOBIAN_STEP_REL * max(abs(u[i]), span * 1e-3, 1e-12)
        if u[i] + h > hi[i]:
            h = -h
        v = u.copy()
        v[i] += h
        r = problem.residuals(lay.from_search(v))
        if r is None:
            return None
        cols.append((r - r0) / h)
    return np.stack(cols, axis=1) if cols else np.zeros((r0.size, 0))


def conditioning(problem: Problem, x: FloatArray) -> tuple[float, list[FitWarning]]:
    """(condition number of the equilibrated J'J, warnings) at x; inf if a parameter does nothing."""
    J = jacobian(problem, x)
    if J is None or J.shape[1] == 0:
        return 1.0, []
    labels = problem.layout.labels
    norms = np.linalg.norm(J, axis=0)
    dead = [labels[i] for i in np.flatnonzero(norms <= 1e-300)]
    if dead:
        return float("inf"), [no_effect(dead)]
    Jn = J / norms
    H = Jn.T @ Jn
    sv = np.linalg.svd(H, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    if cond <= ILL_CONDITIONED:
        return cond, []
    corr = np.abs(H - np.eye(H.shape[0]))
    i, j = np.unravel_index(np.argmax(corr), corr.shape)
    return cond, [ill_conditioned(cond, labels[i], labels[j])]


def data_warnings(problem: Problem) -> list[FitWarning]:
    """Masked entries, empty channels, and fewer data values than parameters."""
    d = problem.data
    out = []
    n_values = d.cached("n_weighted_values", lambda: int(np.count_nonzero(d.w_valid > 0)))
    n_params = problem.layout.size
    if n_values < n_params:
        out.append(too_few_values(n_values, n_params))
    if d.n_masked:
        out.append(masked(int(d.n_masked)))
    for c, name in enumerate(d.channels):
        if not d.valid[:, c].any():
            out.append(empty_channel(name))
    return out


# -- the specular lobe against the sampling -------------------------------------------------------
#
# Width: the lobe's half-width at half maximum (HWHM) as the angle between the outgoing direction
# and its peak, along the plane of incidence (in and out of the mirror direction), found
# numerically on the fitted model's own specular term (ks times its basis, so Fresnel and
# masking are included). Analytically, Phong's is arccos(2^(-1/n)) ~ sqrt(2 ln 2 / n) and
# Blinn-Phong's and Beckmann's twice their half-vector widths, arccos(2^(-1/n)) and
# m sqrt(ln 2) (tests/fit/test_degenerate.py checks the numerical widths against these).
#
# Spacing: the measurement's angular sample spacing near the specular direction. For data that
# repeats incidence directions (goniometers, RGL's native grid), per incidence: the median, over
# the LOBE_NEAREST outgoing samples nearest the mirror direction, of the angle to their nearest
# neighbouring outgoing sample; then the median over incidences. For data without repeated
# incidences (the MERL grid, scattered samples) the lobe is seen through its half-vector angle
# theta_h, pooled over all samples: twice the median gap between the LOBE_NEAREST + 1 smallest
# distinct theta_h (an outgoing direction moves by about twice its half vector).

#: Incidence directions closer than this (per component of the unit vector) are one incidence.
INCIDENCE_TOL = 1e-5
_KEY_SCALE = float(1 << 20)  # above twice the largest rounded component (1e5): keys are unique
#: Outgoing samples an incidence needs to count as a goniometric scan.
MIN_SCAN = 8
#: Samples nearest the mirror direction whose neighbour distances give the spacing there.
LOBE_NEAREST = 6
#: Share of the samples that must lie in such scans for the per-incidence spacing to apply.
SCANNED_SHARE = 0.5
#: Incidences whose spacing is measured at most (evenly spread over the sorted incidences).
MAX_SCANS = 64
#: Difference of theta_h (radians) below which two samples share one (pooled spacing): the
#: directions carry rounding of about 1e-9.
THETA_H_TOL = 1e-7
#: The first pool of samples nearest the specular direction searched for distinct theta_h.
THETA_H_POOL = 4096
#: The lobe is narrower than the sampling when its full width at half maximum (2 HWHM) is below
#: the spacing: it fits between two neighbouring samples.
NARROW_FWHM_PER_SPACING = 1.0
#: Incidence angles (degrees, clipped to the data's range) at which the lobe width is measured.
WIDTH_THETA_DEG = np.arange(0.0, 86.0, 5.0)
#: Offsets from the mirror direction (radians) scanned for the lobe's peak and half maximum.
_OFFSETS = np.geomspace(1e-6, 1.5, 400)


def specular_lobes(model: Model) -> list[tuple[str, str]]:
    """(weight, width) parameter names of each specular lobe of ``model``: ("ks", its first shared
    shape parameter) for one lobe, ("ks1", "m1"), ("ks2", "m2") for numbered lobes; [] for none."""
    params = model.params
    shared = [p.name for p in params if not p.per_channel and not p.linear]
    names = {p.name for p in params}
    if "ks" in names:
        return [("ks", shared[0])] if shared else []
    lobes = []
    for k in ("1", "2", "3"):
        width = next((n for n in shared if n.endswith(k)), None)
        if f"ks{k}" in names and width is not None:
            lobes.append((f"ks{k}", width))
    return lobes


def specular_shape(problem: Problem, x: FloatArray, weight: str = "ks") -> tuple[str, float] | None:
    """("n = ..." style name, value) of the shape parameter of the lobe weighted by ``weight``;
    None if the model has no such lobe."""
    width = dict(specular_lobes(problem.model)).get(weight)
    if width is None:
        return None
    params = problem.layout.to_params(x)
    return width, float(np.asarray(params[width]).reshape(-1)[0])


def _specular(problem: Problem, params: dict, wi: FloatArray, wo: FloatArray,
              weight: str = "ks") -> FloatArray:
    """One fitted specular lobe summed over channels (N,): its weight times its basis, 0 below the
    horizon."""
    model = problem.model
    geom = model.prepare(wi, wo)
    with np.errstate(all="ignore"):
        basis = np.asarray(model.lobes(params, geom)[weight], dtype=np.float64)
    ks = np.atleast_1d(np.asarray(params[weight], dtype=np.float64))
    spec = np.sum(np.where(np.isfinite(basis), basis, 0.0) * ks, axis=1)
    return np.where(geom.mask, spec, 0.0)


def lobe_hwhm(problem: Problem, params: dict, theta_i: float, weight: str = "ks") -> float:
    """HWHM (radians) of the fitted specular lobe (weighted by ``weight``) at incidence theta_i,
    along the plane of incidence; nan when the lobe is zero there (nothing to measure)."""
    t = np.concatenate([-_OFFSETS[::-1], [0.0], _OFFSETS])
    theta_o = theta_i + t  # signed polar angle of wo in the plane of incidence, mirror side > 0
    t = t[np.abs(theta_o) < np.radians(89.9)]
    theta_o = theta_i + t
    wo = np.column_stack([-np.sin(theta_o), np.zeros_like(theta_o), np.cos(theta_o)])
    wi = np.tile([np.sin(theta_i), 0.0, np.cos(theta_i)], (t.size, 1))
    spec = _specular(problem, params, wi, wo, weight)
    k = int(np.argmax(spec))
    if not spec[k] > 0:
        return float("nan")
    half = 0.5 * spec[k]
    above = spec >= half
    lo = k
    while lo > 0 and above[lo - 1]:
        lo -= 1
    hi = k
    while hi < t.size - 1 and above[hi + 1]:
        hi += 1
    return 0.5 * (_crossing(t, spec, hi, hi + 1, half) - _crossing(t, spec, lo, lo - 1, half))


def _crossing(t: FloatArray, f: FloatArray, inside: int, outside: int, level: float) -> float:
    """Where f falls through level between t[inside] and t[outside], linearly (t[inside] at an end)."""
    if outside < 0 or outside >= t.size:
        return float(t[inside])
    a, b = f[inside], f[outside]
    s = (a - level) / (a - b) if a > b else 0.0
    return float(t[inside] + s * (t[outside] - t[inside]))


def _angle(a: FloatArray, b: FloatArray) -> FloatArray:
    """Angle between unit vectors (rows), accurate near 0 (atan2 of |a x b| and a.b)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def specular_spacing(wi: FloatArray, wo: FloatArray) -> float:
    """The measurement's angular sample spacing (radians) near the specular direction (see above)."""
    # wi is a unit vector above the horizon: its x and y (rounded) identify it, packed in one
    # float64 that holds both integers exactly (|k| <= 1e5, so |key| < 2^38 < 2^53)
    key = np.rint(wi[:, 0] * (1.0 / INCIDENCE_TOL))
    key *= _KEY_SCALE
    key += np.rint(wi[:, 1] * (1.0 / INCIDENCE_TOL))
    k = np.sort(key)  # a plain sort first: data without scans (MERL) needs no more
    found = _scans(k)
    if found is not None:
        starts, sizes, scans = found
        order = np.argsort(key, kind="stable")
        if scans.size > MAX_SCANS:  # evenly spread incidences stand for all
            scans = scans[np.linspace(0, scans.size - 1, MAX_SCANS).astype(np.intp)]
        per_scan = [_scan_spacing(wi[order[starts[g]]], wo[order[starts[g]:starts[g] + sizes[g]]])
                    for g in scans]
        return float(np.median(per_scan))
    distinct = _smallest_distinct_theta_h(wi, wo, LOBE_NEAREST + 1)
    if distinct.size < 2:
        return float("nan")
    return 2.0 * float(np.median(np.diff(distinct)))


def _scans(k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Group starts, sizes and the groups that are scans (MIN_SCAN samples or more) of the sorted
    incidence keys ``k``; None unless scans hold SCANNED_SHARE of the samples."""
    # A scan of s >= MIN_SCAN samples holds s - MIN_SCAN + 1 >= s / MIN_SCAN runs of MIN_SCAN equal
    # sorted keys: with fewer runs than that, scans cannot hold the share (one cheap pass decides).
    runs = np.count_nonzero(k[MIN_SCAN - 1:] == k[:k.size - MIN_SCAN + 1])
    if runs < SCANNED_SHARE * k.size / MIN_SCAN:
        return None
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    sizes = np.diff(np.r_[starts, k.size])
    scans = np.flatnonzero(sizes >= MIN_SCAN)
    return (starts, sizes, scans) if sizes[scans].sum() >= SCANNED_SHARE * k.size else None


def _smallest_distinct_theta_h(wi: FloatArray, wo: FloatArray, k: int) -> FloatArray:
    """The k smallest distinct half-vector polar angles (rounded to THETA_H_TOL), sorted.

    Only the samples of smallest tan^2(theta_h) (monotone in theta_h, and cheap: no arctan over a
    MERL-sized set) are rounded and sorted, in pools eight times larger each time until they hold
    k distinct angles: the nearest samples to the specular direction have the smallest angles.
    """
    h = wi + wo
    tan2 = h[:, 0] * h[:, 0]
    tan2 += h[:, 1] * h[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tan2 /= h[:, 2] * h[:, 2]
    tan2[np.isnan(tan2)] = np.inf  # wo opposite wi on the horizon: no half vector
    pool = THETA_H_POOL
    while pool < tan2.size:
        distinct = _rounded_theta_h(tan2[tan2 <= np.partition(tan2, pool)[pool]])
        if distinct.size >= k:
            return distinct[:k]
        pool *= 8
    return _rounded_theta_h(tan2)[:k]


def _rounded_theta_h(tan2: FloatArray) -> FloatArray:
    """Distinct theta_h from tan^2(theta_h), rounded to THETA_H_TOL (arctan(sqrt) keeps full
    relative accuracy near 0, unlike arccos of a cosine)."""
    return np.unique(np.round(np.arctan(np.sqrt(tan2)) / THETA_H_TOL)) * THETA_H_TOL


#: Outgoing directions preselected by dot product for each sample of :func:`_scan_spacing`, whose
#: exact angles are then compared: far more than the ties that rounding of a dot product reorders.
SPACING_CANDIDATES = 32


def _scan_spacing(wi: FloatArray, out: FloatArray) -> float:
    """Median angle from the LOBE_NEAREST outgoing directions nearest wi's mirror to their nearest
    other outgoing direction, for one incidence ``wi`` (3,) and its outgoing directions (M, 3).

    The angle to a unit vector falls as the dot product rises, so the nearest directions are
    preselected by dot products (one matrix product) and only those candidates' angles are taken
    exactly (atan2 form); a sample whose candidates are all itself or its duplicates (within
    1e-9 rad) is measured against every direction, as before the preselection.
    """
    idx, _ = _nearest_candidates(out, mirror(wi)[None], 2 * LOBE_NEAREST)
    near = out[idx[:LOBE_NEAREST, 0]]
    _, gaps = _nearest_candidates(out, near, SPACING_CANDIDATES)
    gaps[gaps <= 1e-9] = np.inf  # the sample itself (and exact duplicates)
    nearest = gaps.min(axis=0)
    for j in np.flatnonzero(~np.isfinite(nearest)):  # only duplicates among the candidates
        every = _angle(near[j][None], out)
        every[every <= 1e-9] = np.inf
        nearest[j] = every.min()
    return float(np.median(nearest))


def _nearest_candidates(out: FloatArray, to: FloatArray, k: int) -> tuple[np.ndarray, FloatArray]:
    """(indices into ``out``, exact angles), each (k, len(to)): the k rows of ``out`` of largest
    dot product with each row of ``to`` (every row when there are fewer), sorted by exact angle."""
    dots = out @ to.T  # (M, T)
    if k < out.shape[0]:
        idx = np.argpartition(-dots, k - 1, axis=0)[:k]
    else:
        idx = np.broadcast_to(np.arange(out.shape[0])[:, None], dots.shape)
    angles = _angle(out[idx], to[None, :, :])
    order = np.argsort(angles, axis=0, kind="stable")
    return np.take_along_axis(idx, order, axis=0), np.take_along_axis(angles, order, axis=0)


def _sampling(d: FitData, geom: Geometry) -> tuple[np.ndarray, FloatArray, FloatArray, float]:
    """What the lobe checks need of a data set, whatever the model (cached per data set): which
    samples count (a valid channel, above the horizon), their theta_i and angle to the mirror
    direction, and the sample spacing near the specular direction. ``geom`` is the fitted
    model's geometry of ``d``: its horizon mask and R.V are shared with the fits (Phong's lobe
    has computed R.V already)."""
    keep = d.valid.any(axis=1) & geom.mask
    everything = keep.all()
    wi, wo = (d.wi, d.wo) if everything else (d.wi[keep], d.wo[keep])  # no copies when all count
    cos_mirror = geom.cos_r if everything else geom.cos_r[keep]
    theta_i = np.arccos(np.clip(wi[:, 2], -1.0, 1.0))
    # arccos is exact enough here: its error near 0 is about 1.5e-8 rad, far below any width tested
    offset = np.arccos(np.clip(cos_mirror, -1.0, 1.0))
    return keep, theta_i, offset, specular_spacing(wi, wo) if keep.any() else float("nan")


def lobe_warnings(problem: Problem, x: FloatArray) -> list[FitWarning]:
    """Each specular lobe narrower than the sample spacing near the mirror direction, or lit by no
    sample (none lies within the lobe's HWHM of the mirror direction); two-lobe models lobe by lobe."""
    lobes = specular_lobes(problem.model)
    if not lobes:
        return []
    d = problem.data
    keep, theta_i, offset, spacing = d.cached("specular_sampling", lambda: _sampling(d, problem.geom))
    if not keep.any():
        return []
    sampling = keep, theta_i, offset, spacing
    return [w for weight, _ in lobes for w in _one_lobe(problem, x, weight, sampling)]


def _one_lobe(problem: Problem, x: FloatArray, weight: str,
              sampling: tuple[np.ndarray, FloatArray, FloatArray, float]) -> list[FitWarning]:
    keep, theta_i, offset, spacing = sampling
    params = problem.layout.to_params(x)
    shape = specular_shape(problem, x, weight)
    if shape is None or not np.any(np.atleast_1d(params[weight]) > 0):
        return []  # the lobe is switched off: its bound warning says so
    grid = np.radians(WIDTH_THETA_DEG)
    grid = np.unique(np.clip(grid, theta_i.min(), theta_i.max()))
    widths = np.array([lobe_hwhm(problem, params, t, weight) for t in grid])
    ok = np.isfinite(widths)
    if not ok.any():
        return []
    hwhm = np.interp(theta_i, grid[ok], widths[ok])
    lit = int(np.count_nonzero(offset <= hwhm))
    typical = float(np.median(widths[ok]))
    out = []
    if np.isfinite(spacing) and 2.0 * typical < NARROW_FWHM_PER_SPACING * spacing:
        out.append(lobe_narrow(shape[0], shape[1], float(np.degrees(typical)), float(np.degrees(spacing)),
                                 lit, int(keep.sum())))
    if lit == 0:
        k = int(np.argmin(offset - hwhm))
        reason = (f"the sample nearest the mirror direction, relative to the lobe's half-width, is "
                  f"{np.degrees(offset[k]):.3g} deg from it, the half-width there "
                  f"{np.degrees(hwhm[k]):.3g} deg")
        out.append(lobe_unlit(shape[0], shape[1], reason))
    return out


# -- parameters the data does not determine -------------------------------------------------------
#
# A profile of each non-linear parameter: it is moved over PROFILE_POINTS values spanning its
# whole allowed range (in its search coordinate: decades for log-scale ones), the linear
# parameters solved again at each value and the other non-linear ones held at the optimum.
# Holding them can only make the error rise faster than a full profile would, so the test errs
# towards silence (on the RGL vinyls, letting m follow each F0 value changed the profile by less
# than 0.01 relative: the two are nearly independent there). The parameter is undetermined when
# the stretch around its fitted value where the error stays within PROFILE_REL of the optimum
# covers at least PROFILE_SHARE of the range. A per-channel parameter (F0[R]) is judged on its
# own channel's error: the linear solve is separable by channel, so all channels are moved at
# once and each is read on its own.

#: Relative rise of the error that counts as "changes the error" ("a few per cent").
PROFILE_REL = 0.03
#: Share of the allowed range (search coordinate) over which a rise below PROFILE_REL means
#: "not determined".
PROFILE_SHARE = 0.5
PROFILE_POINTS = 13


def _channel_errors(problem: Problem, x: FloatArray) -> FloatArray | None:
    """Each channel's part of the error at x as given (C,): E^2 is the sum of their squares."""
    f = problem.values(x)
    if f is None:
        return None
    r = problem.metric.transform(f, problem.data.cos_i, problem.scales) - problem.phi_y
    return np.sqrt(np.sum(problem.wv_norm * r * r, axis=0))


def _solved_channel_errors(prob: Problem, x: FloatArray) -> FloatArray:
    """Each channel's part of the error (C,) with the linear parameters solved; inf if not finite."""
    if prob.metric.quadratic:
        g = prob.gram(x)
        if g is None or not (np.all(np.isfinite(g.G)) and np.all(np.isfinite(g.b))):
            return np.full(len(prob.layout.channels), np.inf)
        return np.sqrt(quad_cost(g, solve_constrained(g, prob.coef_lo, prob.coef_hi)))
    _, full = prob.projected(x[prob.searched])
    e = _channel_errors(prob, full)
    return np.full(len(prob.layout.channels), np.inf) if e is None else e


class _Profile:
    """Per-channel errors (C,) at grid point k of the entries idx, each computed once, on demand:
    the stretch search walks out from the fitted value and stops at the first rise, so a
    well-determined parameter costs about three evaluations."""

    def __init__(self, prob: Problem, x: FloatArray, idx: list[int], grid: FloatArray) -> None:
        self.prob, self.x, self.idx, self.grid = prob, x, idx, grid
        self.rows: dict[int, FloatArray] = {}

    def __call__(self, k: int) -> FloatArray:
        if k not in self.rows:
            lay = self.prob.layout
            trial = self.x.copy()
            trial[self.idx] = lay.from_search(np.full(lay.size, self.grid[k]))[self.idx]
            self.rows[k] = _solved_channel_errors(self.prob, trial)
        return self.rows[k]


def profile_warnings(problem: Problem, x: FloatArray) -> list[FitWarning]:
    """One ``undetermined`` warning per non-linear parameter the data does not determine."""
    # A problem of its own: its trials must not touch the fit's best point, trace or counts.
    prob = Problem(problem.model, problem.data, problem.metric, use_form=False)
    lay = prob.layout
    base = _solved_channel_errors(prob, x)
    if not prob.searched or not np.all(np.isfinite(base)):
        return []
    out = []
    for name in dict.fromkeys(lay.entries[i].param.name for i in prob.searched):
        idx = [i for i in prob.searched if lay.entries[i].param.name == name]
        lo, hi = lay.entries[idx[0]].search_bounds
        if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
            continue
        grid = np.linspace(lo, hi, PROFILE_POINTS)
        profile = _Profile(prob, x, idx, grid)
        hits = []  # (entry, stretch, largest relative change within it)
        for i in idx:
            c = lay.entries[i].channel
            e0 = float(np.sqrt(np.sum(base**2))) if c is None else float(base[c])

            def curve(k: int, c: int | None = c, profile: _Profile = profile) -> float:
                row = profile(k)
                return float(np.sqrt(np.sum(row**2))) if c is None else float(row[c])

            found = _flat_stretch(grid, curve, float(lay.to_search(x)[i]), e0)
            if found is not None and (found[1] - found[0]) >= PROFILE_SHARE * (hi - lo):
                hits.append((i, found[:2], max(found[2] / e0 - 1.0, 0.0)))
        if hits:  # one warning per parameter, naming its channels, with the narrowest stretch
            a, b = min((h[1] for h in hits), key=lambda w: w[1] - w[0])
            lo_n, hi_n = (10.0 ** a, 10.0 ** b) if lay.entries[idx[0]].log else (a, b)
            labels = [lay.entries[i].label for i, _, _ in hits]
            out.append(undetermined(labels, [float(x[i]) for i, _, _ in hits], lo_n, hi_n,
                                      (b - a) / (hi - lo), PROFILE_REL, max(h[2] for h in hits)))
    return out


def _flat_stretch(grid: FloatArray, curve: Callable[[int], float], u0: float,
                  e0: float) -> tuple[float, float, float] | None:
    """(low, high, largest error) of the stretch of grid values around u0 where curve(k) <= e0
    (1 + PROFILE_REL), walked out from u0; None if e0 is 0 (an exact fit: every change shows)."""
    if not e0 > 0:
        return None
    limit = e0 * (1.0 + PROFILE_REL)
    k = int(np.argmin(np.abs(grid - u0)))
    top = curve(k)
    if not top <= limit:
        return (u0, u0, e0)
    lo = hi = k
    while lo > 0 and curve(lo - 1) <= limit:
        lo -= 1
        top = max(top, curve(lo))
    while hi < grid.size - 1 and curve(hi + 1) <= limit:
        hi += 1
        top = max(top, curve(hi))
    return float(min(grid[lo], u0)), float(max(grid[hi], u0)), top


def fit_checks(problem: Problem, diagnostic: Problem, x: FloatArray,
               error: float) -> tuple[float, list[FitWarning]]:
    """(condition number, every warning) of a fit at x: data, bounds, conditioning (on the
    ``diagnostic`` problem, a subsample for large data), the lobe against the sampling (all
    data), the profiles (diagnostic problem), and a model not finite anywhere."""
    cond, cond_warn = conditioning(diagnostic, x)
    warnings = data_warnings(problem) + bound_warnings(problem, x) + cond_warn
    if error >= BAD_ERROR:
        return cond, [*warnings, not_finite()]
    return cond, (warnings + lobe_warnings(problem, x) + anisotropy_warnings(problem)
                  + profile_warnings(diagnostic, x))


# -- an anisotropic model on data lit from one azimuth ---------------------------------------------

#: Spread of the incidence azimuths (radians, modulo pi) at or below which every incidence counts
#: as lying in one plane; incidences closer to the normal than SAME_AZIMUTH_THETA have no azimuth.
SAME_AZIMUTH_SPREAD = 1e-6
SAME_AZIMUTH_THETA = 1e-6


def anisotropy_warnings(problem: Problem) -> list[FitWarning]:
    """``anisotropy-unsampled`` for a model with a tangent frame fitted to data whose incidences all
    lie in one azimuth (the Cornell and RGL isotropic files: phi_i = 0 throughout). There the
    data is one slice of the BRDF: alpha_u, alpha_v and the rotation shape the lobe in and across
    the plane of incidence instead of describing the surface's anisotropy, and the fit says
    nothing of other azimuths."""
    if problem.model.isotropic:
        return []
    wi = problem.data.wi
    lit = np.hypot(wi[:, 0], wi[:, 1]) > np.sin(SAME_AZIMUTH_THETA)
    if not lit.any():
        return [anisotropy_unsampled(0.0)]
    phi = np.mod(np.arctan2(wi[lit, 1], wi[lit, 0]), np.pi)
    # the spread on the circle of period pi: the largest gap's complement
    phi = np.sort(phi)
    gaps = np.diff(np.concatenate([phi, phi[:1] + np.pi]))
    spread = float(np.pi - gaps.max())
    return [anisotropy_unsampled(float(np.degrees(phi[0])))] if spread <= SAME_AZIMUTH_SPREAD else []


# -- posterior intervals that span most of the range ----------------------------------------------

#: A 95% interval covering at least this share of a parameter's range (search coordinate:
#: decades for log-scale ones) is unresolved (reports/words.py calls its row so).
UNRESOLVED_SHARE = 0.5


def posterior_warnings(problem: Problem, estimates: list) -> list[FitWarning]:
    """``unresolved`` per sampled parameter whose 95% interval spans UNRESOLVED_SHARE of its range;
    ``optimum-outside-interval`` per parameter whose best-fit value lies outside its 95% interval
    (the posterior, weighted by its noise model, is centred elsewhere than the fit's optimum)."""
    out = []
    for e, est in zip(problem.layout.entries, estimates, strict=True):
        pct = est.percentiles or {}
        if pct.get("2.5") is None or pct.get("97.5") is None:
            continue
        if not pct["2.5"] <= est.value <= pct["97.5"]:
            out.append(optimum_outside_interval(e.label, float(est.value), float(pct["2.5"]),
                                                  float(pct["97.5"])))
        lo, hi = e.search_bounds
        lo95, hi95 = (np.clip([pct["2.5"], pct["97.5"]], *e.bounds))
        a, b = (np.log10(lo95), np.log10(hi95)) if e.log else (lo95, hi95)
        share = float((b - a) / (hi - lo)) if hi > lo else 0.0
        if share >= UNRESOLVED_SHARE:
            out.append(unresolved(e.label, float(pct["2.5"]), float(pct["97.5"]), share))
    return out


# -- the warnings raised here: each code's plain words, and the function that builds it ---------

_K = WarningKind
register(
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
    _K("anisotropy-unsampled",
       "Every incidence of the data lies in one azimuth (phi_i = {phi_deg:.3g} deg): the data is one "
       "slice of the BRDF, so this anisotropic model's two roughnesses and tangent rotation only "
       "reshape the lobe in and across that plane (which can lower the error), and say nothing "
       "about the surface's anisotropy or about the other azimuths.",
       "Use an isotropic model for this material (brdfdb fit --select leaves this fit out); fit an "
       "anisotropic model to data measured at several incidence azimuths.",
       degenerate=True),
    _K("lobe-unlit",
       "No measured sample lies within the fitted highlight's width of its peak ({reason}): the "
       "highlight's size and shape are not seen by the data at all.",
       "Ignore the specular parameters of this fit; use a model the data can see "
       "(brdfdb fits NAME lists the others).",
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
)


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


def anisotropy_unsampled(phi_deg: float) -> FitWarning:
    return FitWarning("anisotropy-unsampled", {"phi_deg": phi_deg},
                      f"anisotropic model on data lit from one azimuth only (phi_i = {phi_deg:.3g} deg): its "
                      "anisotropy is not determined")


def lobe_unlit(shape: str, value: float, reason: str) -> FitWarning:
    return FitWarning("lobe-unlit", {"shape": shape, "value": value, "reason": reason},
                      f"specular lobe ({shape} = {value:.4g}) lit by no sample: {reason}")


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


def unresolved(label: str, lo95: float, hi95: float, share: float) -> FitWarning:
    return FitWarning("unresolved", {"label": label, "lo95": lo95, "hi95": hi95, "share": share},
                      f"{label}: the 95% interval {lo95:.3g} to {hi95:.3g} covers {share:.0%} of its range")


def optimum_outside_interval(label: str, value: float, lo95: float, hi95: float) -> FitWarning:
    params = {"label": label, "value": value, "lo95": lo95, "hi95": hi95}
    return FitWarning("optimum-outside-interval", params,
                      f"{label}: the best fit {value:.4g} lies outside the 95% interval {lo95:.4g} to "
                      f"{hi95:.4g} (the sampler's noise model weighs the data differently)")
