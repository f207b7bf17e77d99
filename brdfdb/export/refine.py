"""Fit a target's own parameters to the measurement, through the target's own BRDF.

A mapping from one model's parameters to a target's (Schlick F0 to a conductor's eta and k, a
Walter lobe to glTF's metallic-roughness set) keeps what agrees at one angle and loses the
rest: a Schlick fit with F0 ~ 0 whose lobe lives in the grazing term (1 - c)^5 maps to a
conductor of eta = 1, k = 0, which reflects nothing. So every target that cannot take a fit
as it is gets its *own* parameters fitted to the measurement's samples under the default
metric, with its own evaluation (the "reference BRDF": Mitsuba's ``roughconductor``, pbrt-v4's
height-correlated ``conductor`` mix, glTF 2.0 Appendix B, the UsdPreviewSurface specification),
started from the mapping and from a Fresnel-curve match (below), and the best result kept.

Fresnel-curve match (:func:`conductor_like`): for each channel, the conductor (eta, k) and
weight ks' minimising sum_j q_j (ks' F_c(c_j; eta, k) - ks F_src(c_j))^2 over the samples, where
c_j = cos theta_d and q_j the square of the lobe's D G / (4 cos cos) cos theta_i at sample j:
the conductor lobe closest, under the default metric, to the source lobe where the data
lies, grazing included. The search is a grid over (eta, k) with ks' in closed form.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import least_squares

from brdfdb.export.convert import schlick_as_conductor
from brdfdb.export.lobe import Lobe, as_tuple
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.fresnel import fresnel_conductor
from brdfdb.safemath import FloatArray

if TYPE_CHECKING:
    from brdfdb.export.samples import Samples
    from brdfdb.export.targets import Target

#: Samples used by the local search (the error stated is always over every sample).
MAX_SEARCH_SAMPLES = 5_000
#: Bins of cos theta_d in the Fresnel-curve match (the objective depends on c only).
COS_BINS = 256
#: Grid of the Fresnel-curve match: eta from 0.01 to 10, k 0 or 0.01 to 20 (Walter bounds).
ETA_GRID = np.geomspace(0.01, 10.0, 41)
K_GRID = np.concatenate([[0.0], np.geomspace(0.01, 20.0, 40)])
#: Residual evaluations of one local search (trust-region reflective, numerical Jacobian).
MAX_NFEV = 100


@dataclass(frozen=True)
class Space:
    """A target's parameter vector: start, bounds (in searched coordinates) and its material."""

    x0: FloatArray
    lo: FloatArray
    hi: FloatArray
    make: Callable[[FloatArray], Any]  # vector -> object with eval(wi, wo) -> (N, C)

    def clip(self, x: FloatArray) -> FloatArray:
        return np.clip(x, self.lo, self.hi)


def fit_space(space: Space, error_of: Callable[[Any], float], residuals_of: Callable[[Any], FloatArray],
              starts: list[FloatArray] | None = None) -> tuple[Any, float]:
    """The best material of ``space`` under ``error_of`` (bounded trust-region least squares on
    ``residuals_of``, whose sum of squares is the squared error, from each start)."""
    best_x, best_e = None, np.inf
    for x0 in [space.x0, *(starts or [])]:
        x0 = space.clip(np.asarray(x0, dtype=np.float64))
        e0 = error_of(space.make(x0))
        if e0 < best_e:
            best_x, best_e = x0, e0
        if not np.all(np.isfinite(x0)) or np.all(space.lo == space.hi):
            continue
        free = space.lo < space.hi
        x_start = np.clip(x0, space.lo, space.hi)

        def resid(z: FloatArray, x_start: FloatArray = x_start, free: np.ndarray = free) -> FloatArray:
            x = x_start.copy()
            x[free] = z
            return residuals_of(space.make(x))

        res = least_squares(resid, x_start[free], bounds=(space.lo[free], space.hi[free]), method="trf",
                            max_nfev=MAX_NFEV, x_scale="jac", tr_solver="lsmr")
        x = x_start.copy()
        x[free] = res.x
        x = space.clip(x)
        e = error_of(space.make(x))
        if e < best_e:
            best_x, best_e = x, e
    return space.make(best_x), float(best_e)


def cos_d(wi: FloatArray, wo: FloatArray) -> FloatArray:
    """cos theta_d = wi . H (N,), 0 for a degenerate half vector."""
    h = wi + wo  # |h| = 0 only for wi = -wo, which no pair above the horizon has
    n = np.linalg.norm(h, axis=1)
    return np.clip(np.einsum("ij,ij->i", wi, h) / np.maximum(n, 1e-300), 0.0, 1.0)


def conductor_like(lobe: Any, wi: FloatArray, wo: FloatArray, w: FloatArray,
                   cos_i: FloatArray) -> Any:
    """The conductor lobe (same kd, alpha, distribution) nearest the source lobe (module notes).

    ``lobe`` is a :class:`~brdfdb.export.lobe.Lobe`; ``w`` (N,) the sample weights.
    """
    bare = replace(lobe, kd=(0.0,) * lobe.channels, ks=(1.0,) * lobe.channels, fresnel="none",
                   eta=(), k=(), f0=())
    s = bare.eval(wi, wo)[:, 0] * cos_i  # D G / (4 cos cos) cos theta_i, Fresnel-free
    c = cos_d(wi, wo)
    q = w * s * s
    bins = np.minimum((c * COS_BINS).astype(int), COS_BINS - 1)
    qb = np.bincount(bins, weights=q, minlength=COS_BINS)
    cb = (np.arange(COS_BINS) + 0.5) / COS_BINS
    target = np.asarray(lobe.ks) * lobe.fresnel_at(cb)  # (B, C): ks F_src at the bin centres
    e, k = np.meshgrid(ETA_GRID, K_GRID, indexing="ij")
    fc = fresnel_conductor(cb[None, :], e.reshape(-1, 1), k.reshape(-1, 1))  # (G, B)
    eta_out, k_out, ks_out = [], [], []
    for ch in range(lobe.channels):
        # J(s) = s^2 A - 2 s B + const with A = sum q F^2, B = sum q F t; s clipped to [0, 1]
        a, b = (fc * fc) @ qb, fc @ (qb * target[:, ch])
        scale = np.clip(b / np.maximum(a, 1e-300), 0.0, 1.0)
        g = int(np.argmin(scale * scale * a - 2.0 * scale * b))
        eta_out.append(float(e.reshape(-1)[g]))
        k_out.append(float(k.reshape(-1)[g]))
        ks_out.append(float(scale[g]))
    return replace(lobe, ks=tuple(ks_out), fresnel="conductor", eta=tuple(eta_out), k=tuple(k_out), f0=())


def subsample(n: int, seed: int = 0) -> np.ndarray:
    """Row indices of at most MAX_SEARCH_SAMPLES samples (all of them when fewer)."""
    if n <= MAX_SEARCH_SAMPLES:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, MAX_SEARCH_SAMPLES, replace=False))


# ---------------------------------------------------------------------------------------------
# The target's parameters fitted from every start


def fit_own(target: Target, starts: list[Any], source: Lobe, samples: Samples,
            obj: Any, error: float) -> tuple[Any, float, str]:
    """The target's parameters (its ``space``) fitted to the samples from every start (and, for a
    lobe, from the conductor nearest the source lobe); kept only if better than the mapping."""
    assert target.space is not None  # only targets with a parameter space are fitted
    d = samples.data
    rows = subsample(d.wi.shape[0])
    sub = samples.subset(rows)
    best, best_e = obj, error
    extra: list[Any] = []
    if isinstance(obj, Lobe) and source.form != "diffuse" and source.fresnel != "conductor":
        like = conductor_like(replace(source, masking=obj.masking), d.wi[rows], d.wo[rows], d.w[rows],
                              d.cos_i[rows])
        extra = [target.space(replace(obj, ks=like.ks, fresnel="conductor", eta=like.eta, k=like.k, f0=()))]
    for start in starts:
        space = target.space(start)
        more = [sp.x0 for sp in extra if sp.x0.size == space.x0.size]
        cand, _ = fit_space(space, sub.error_of_obj, sub.residuals_of, more)
        e = samples.error_of(cand.eval)
        if e < best_e:
            best, best_e = cand, e
    if best is obj:
        return obj, error, ""
    return best, best_e, (f"{target.name} parameters fitted to the measurement through {target.reference}: "
                          f"error {error:.4g} as mapped from the lobe, {best_e:.4g} fitted")


# ---------------------------------------------------------------------------------------------
# A lobe's parameters as a search space (Mitsuba and pbrt-v4 fit their own parameters)

#: Bounds of the searched conductor index and extinction (the walter2007 model's bounds).
ETA_BOUNDS = (0.01, 10.0)
K_MAX = 20.0


def as_conductor(lobe: Lobe) -> Lobe:
    """The same lobe with a conductor Fresnel: a dielectric's ior as eta with k = 0, F = 1 as the
    near-perfect reflector eta = 1, k = K_MAX (F0 = 0.99), Schlick through its F0."""
    if lobe.fresnel == "conductor" or lobe.form == "diffuse":
        return lobe
    n = lobe.channels
    if lobe.fresnel == "dielectric":
        return replace(lobe, fresnel="conductor", eta=(lobe.ior,) * n, k=(0.0,) * n)
    if lobe.fresnel == "none":
        return replace(lobe, fresnel="conductor", eta=(1.0,) * n, k=(K_MAX,) * n)
    return schlick_as_conductor(lobe)[0]


def lobe_space(lobe: Lobe, grey_ks: bool) -> Space:
    """The lobe's own parameters: kd (or, with ``grey_ks``, the diffuse reflectance of a mix and
    its grey amount), ks, the roughness (log alpha; log alpha_u, log alpha_v and the rotation when
    anisotropic), log eta, k; a diffuse lobe varies kd only."""
    lobe = as_conductor(lobe)
    c = lobe.channels
    kd, ks = np.asarray(lobe.kd), np.asarray(lobe.ks)
    if lobe.form == "diffuse":
        return Space(kd.copy(), np.zeros(c), np.ones(c), lambda x: replace(lobe, kd=as_tuple(x)))
    if grey_ks:
        a = float(min(ks.mean(), 1.0))
        head = np.r_[np.clip(kd / max(1.0 - a, 1e-12), 0, 1), a]
        head_lo, head_hi = np.zeros(c + 1), np.ones(c + 1)
    else:
        head, head_lo, head_hi = np.r_[kd, ks], np.zeros(2 * c), np.ones(2 * c)
    shape, shape_lo, shape_hi, make_shape = _shape_space(lobe)
    nh, ns = head.size, shape.size
    x0 = np.r_[head, shape, np.log(np.clip(lobe.eta, *ETA_BOUNDS)), np.clip(lobe.k, 0.0, K_MAX)]
    lo = np.r_[head_lo, shape_lo, np.full(c, np.log(ETA_BOUNDS[0])), np.zeros(c)]
    hi = np.r_[head_hi, shape_hi, np.full(c, np.log(ETA_BOUNDS[1])), np.full(c, K_MAX)]

    def make(x: FloatArray) -> Lobe:
        if grey_ks:
            a = float(x[c])
            kd_, ks_ = (1.0 - a) * x[:c], np.full(c, a)
        else:
            kd_, ks_ = x[:c], x[c:2 * c]
        e = nh + ns
        return replace(lobe, kd=as_tuple(kd_), ks=as_tuple(ks_), eta=as_tuple(np.exp(x[e:e + c])),
                       k=as_tuple(x[e + c:]), **make_shape(x[nh:e]))

    return Space(x0, lo, hi, make)


#: How far the searched tangent rotation may move from its start (radians): a quarter turn each
#: way covers every orientation of the lobe (a turn by pi is the same BRDF).
ROTATION_SPAN = 0.5 * np.pi


def _shape_space(lobe: Lobe) -> tuple[FloatArray, FloatArray, FloatArray, Callable[[FloatArray], dict]]:
    """Start, bounds and maker of the roughness: log alpha, or log alpha_u, log alpha_v, rotation."""
    log_lo = np.log(ALPHA_MIN)
    if lobe.isotropic:
        return (np.r_[np.log(max(lobe.alpha, ALPHA_MIN))], np.r_[log_lo], np.r_[0.0],
                lambda x: {"alpha": float(np.exp(x[0]))})
    au, av = lobe.alphas
    r = lobe.rotation
    x0 = np.r_[np.log(max(au, ALPHA_MIN)), np.log(max(av, ALPHA_MIN)), r]
    lo, hi = np.r_[log_lo, log_lo, r - ROTATION_SPAN], np.r_[0.0, 0.0, r + ROTATION_SPAN]
    return x0, lo, hi, lambda x: {"alpha": float(np.exp(x[0])), "alpha_v": float(np.exp(x[1])),
                                  "rotation": float(x[2])}
