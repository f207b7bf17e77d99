"""Fitting speed at MERL resolution (1,458,000 direction pairs x RGB), printed as figures.

Material: a shared RGL measurement (colodur_napoli_4f) resampled onto the MERL grid, solid-angle
weights (a synthetic Cook-Torrance MERL material if the file is missing). Figures (min of
``REPEATS`` runs, the machine is shared): wall time of each model's fit (no
uncertainty) and of the four together; a baseline ``scipy.optimize.least_squares`` fit of
Cook-Torrance (numerical Jacobian, every parameter, all samples, same metric) for the speed-up
at equal or lower error; fit time against sample count; emcee time against its limit (what
stopped the chain), effective samples and the noise model, a GGX conductor included.

The fitter runs its BLAS single-threaded (:mod:`brdfdb.fit.threads`). The baseline runs as a
typical user would run it, with numpy's default BLAS threads; it is also timed single-threaded,
so that the ratio does not rest on OpenBLAS's thread contention on this shared machine.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import METRICS
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import merl_measurement
from brdfdb.fit.threads import blas_threads, single_threaded_blas
from brdfdb.models import get_model

MODELS = ("lambert1760:default", "phong1975:classic", "blinn1977:classic",
          "cook_torrance1982:beckmann_schlick")
#: An exact-likelihood model (more shape parameters than emulated): its chain shows the time limit.
CONDUCTOR = "walter2007:ggx_conductor"
#: Pairs of the conductor's data (a random subset: its search on all pairs would dominate the bench).
CONDUCTOR_PAIRS = 20_000
RGL_FILE = Path("/work/shared/data/rgl_epfl/colodur_napoli_4f_rgb.bsdf")
REPEATS = 3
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


def _material(rng: np.random.Generator):
    if RGL_FILE.exists():
        from brdfdb.io import read_measurement

        return read_measurement(RGL_FILE, grid="merl")
    return merl_measurement(get_model(MODELS[-1]), TRUTH, 1e-3, rng)


def main() -> None:
    rng = np.random.default_rng(0)
    ct = get_model(MODELS[-1])
    m = _material(rng)
    for key in MODELS:  # imports (scipy.special ...) are not fit time
        get_model(key)
    print(f"bench_fit: {m.name} on the MERL grid; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores; OpenBLAS threads {blas_threads()} (the fitter uses 1)")
    best: dict[str, float] = {}
    results = {}
    for _ in range(REPEATS):
        t = time.perf_counter()
        data = prepare_data(m)  # fresh: geometry and metric arrays shared by the four fits count
        best["prepare"] = min(best.get("prepare", np.inf), time.perf_counter() - t)
        total = 0.0
        for key in MODELS:
            r = fit(data, key, FitOptions(uncertainty=False))
            results[key] = r
            total += r.wall_time_s
            best[key] = min(best.get(key, np.inf), r.wall_time_s)
        best["total"] = min(best.get("total", np.inf), total)
    print(f"  {data.n} kept pairs x {data.n_channels} channels "
          f"({m.n_samples} stored, theta <= {data.max_theta_deg:g} deg)")
    for key in MODELS:
        r = results[key]
        print(f"  {key:38s} error {r.error:.6g}  {best[key]:6.2f} s  {r.n_evals:5d} evals  "
              f"eval {r.ns_per_sample:5.0f} ns/pair  stages {'; '.join(r.stages)}")
    print(f"  four models: {best['total']:.2f} s wall, min of {REPEATS} (target <= 3 s); "
          f"plus {best['prepare']:.2f} s once for prepare_data (angle cut, weights)")
    problem = Problem(ct, data, METRICS["l2"], use_form=False)
    t_base, e_base = _baseline(problem, problem.layout.defaults())
    with single_threaded_blas():
        t_base1, e_base1 = _baseline(problem, problem.layout.defaults())
    r = results[MODELS[-1]]
    ok = "yes" if r.error <= min(e_base, e_base1) * (1 + 1e-6) else "NO"
    print(f"  baseline least_squares (Cook-Torrance): {t_base:.1f} s (default BLAS threads), "
          f"{t_base1:.1f} s (1 thread); errors {e_base:.6g}, {e_base1:.6g}; ours {best[MODELS[-1]]:.2f} s, "
          f"error {r.error:.6g}")
    print(f"  speed-up {t_base / best[MODELS[-1]]:.1f}x (default threads), {t_base1 / best[MODELS[-1]]:.1f}x "
          f"(1 thread) (target >= 30x); equal or lower error: {ok}")
    for n in (10_000, 100_000, data.n):
        idx = np.sort(rng.choice(data.n, size=n, replace=False))
        sub = data.take(idx)
        rs = fit(sub, MODELS[-1], FitOptions(uncertainty=False))
        print(f"  growth: {n:8d} pairs  Cook-Torrance fit {rs.wall_time_s:6.2f} s, error {rs.error:.6g}")
    small = data.take(np.sort(rng.choice(data.n, size=CONDUCTOR_PAIRS, replace=False)))
    for key in (*MODELS, CONDUCTOR):
        r = fit(small if key == CONDUCTOR else data, key, FitOptions(uncertainty=True))
        mc = r.mcmc or {}
        noise = (mc.get("noise") or {}).get("model")
        print(f"  emcee {key:30s} {r.uncertainty_time_s:6.2f} s of {mc.get('max_time_s', 0):g} s "
              f"(stopped by {mc.get('stopped_by')}, {mc.get('steps', 0)} steps)  "
              f"ESS min {mc.get('ess_min', 0):7.0f}  tau {mc.get('tau_max', 0):5.2f}  "
              f"converged {mc.get('converged')}  noise {noise}  ({mc.get('likelihood')})")


if __name__ == "__main__":
    main()
