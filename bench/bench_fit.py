"""Fitting speed at MERL resolution (1,458,000 direction pairs x RGB), printed as figures.

Material: a synthetic Cook-Torrance material on the MERL grid with solid-angle weights
(:func:`brdfdb.fit.synthetic.merl_measurement`). Figures: wall time of each model's fit (no
uncertainty) and of the four together; a baseline ``scipy.optimize.least_squares`` fit of
Cook-Torrance (numerical Jacobian, every parameter, all samples, same metric) for the speed-up
at equal or lower error; fit time against sample count; emcee time and effective samples.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from brdfdb.fit import FitOptions, fit
from brdfdb.fit.data import prepare_data
from brdfdb.fit.metrics import METRICS
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import merl_measurement
from brdfdb.models import get_model

MODELS = ("lambert1760:default", "phong1975:classic", "blinn1977:classic",
          "cook_torrance1982:beckmann_schlick")
TRUTH = {"kd": [0.2, 0.1, 0.05], "ks": [0.3, 0.3, 0.3], "m": 0.08, "F0": [0.04, 0.04, 0.04]}


def _baseline(problem: Problem, x0: np.ndarray) -> tuple[float, float]:
    """least_squares over every parameter with a 2-point numerical Jacobian; (seconds, error)."""
    lay = problem.layout
    lo, hi = lay.search_bounds()
    u0 = np.clip(lay.to_search(x0), lo, hi)
    t = time.perf_counter()
    res = least_squares(lambda u: problem.residuals(lay.from_search(u)), u0, bounds=(lo, hi),
                        jac="2-point", x_scale="jac")
    return time.perf_counter() - t, problem.exact_error(lay.from_search(res.x))


def main() -> None:
    rng = np.random.default_rng(0)
    ct = get_model(MODELS[-1])
    m = merl_measurement(ct, TRUTH, 1e-3, rng)
    data = prepare_data(m)
    print(f"bench_fit: MERL grid, {data.n} kept pairs x {data.n_channels} channels "
          f"({m.n_samples} stored, theta <= 80 deg)")
    total, results = 0.0, {}
    for key in MODELS:
        r = fit(data, key, FitOptions(uncertainty=False))
        results[key] = r
        total += r.wall_time_s
        print(f"  {key:38s} error {r.error:.6g}  {r.wall_time_s:6.2f} s  {r.n_evals:5d} evals  "
              f"{r.ns_per_sample:6.2f} ns/sample-eval")
    print(f"  four models: {total:.2f} s wall (target <= 3 s)")
    problem = Problem(ct, data, METRICS["l2"])
    t_base, e_base = _baseline(problem, problem.layout.defaults())
    r = results[MODELS[-1]]
    ok = "yes" if r.error <= e_base * (1 + 1e-6) else "NO"
    print(f"  baseline least_squares (Cook-Torrance): {t_base:.1f} s, error {e_base:.6g}; "
          f"ours {r.wall_time_s:.2f} s, error {r.error:.6g}")
    print(f"  speed-up {t_base / r.wall_time_s:.1f}x (target >= 30x); equal or lower error: {ok}")
    for n in (10_000, 100_000, data.n):
        idx = np.sort(rng.choice(data.n, size=n, replace=False))
        sub = data.take(idx)
        t = time.perf_counter()
        rs = fit(sub, MODELS[-1], FitOptions(uncertainty=False))
        dt = time.perf_counter() - t
        print(f"  growth: {n:8d} pairs  Cook-Torrance fit {dt:6.2f} s, error {rs.error:.6g}")
    for key in MODELS[:3]:
        r = fit(data, key, FitOptions(uncertainty=True))
        mc = r.mcmc or {}
        print(f"  emcee {key:30s} {r.uncertainty_time_s:6.2f} s  ESS min {mc.get('ess_min', 0):7.0f}  "
              f"tau {mc.get('tau_max', 0):5.2f}  converged {mc.get('converged')}  ({mc.get('likelihood')})")


if __name__ == "__main__":
    main()
