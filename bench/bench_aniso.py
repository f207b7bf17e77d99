"""Anisotropic fitting speed: an anisotropic GGX fit (heitz2014, Schlick Fresnel) of a UTIA-sized
measurement (82,944 direction pairs x RGB) and of an anisotropic RGL file on its native grid,
each beside a ``scipy.optimize.least_squares`` baseline measured in the same run (issue 14's
figures: target 1 s or less per fit on this machine).

Both files are written by the project's own tabulators (``brdfdb.io.utia.tabulate``,
``brdfdb.io.rgl.tabulate``, each tested against Mitsuba 3 or the published layout) from a known
anisotropic GGX material (alpha_u 0.1, alpha_v 0.3, tangent rotated by 25 deg) plus 1% noise,
then read back by the readers, so the fit sees what a user's file would give. The baseline is as
in ``bench_fit``: every parameter at once, numerical Jacobian, from the model's defaults. Each
fit gets freshly prepared data, so its time includes the one-time geometry work (distinct
directions, slopes, grouped sums); the figure is the best of ``REPEATS`` (the machine is shared)
with the first beside it; the recovered rotation and
roughnesses are printed beside the truth.
"""

from __future__ import annotations

import time

import numpy as np

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.objective import Problem
from brdfdb.fit.threads import single_threaded_blas
from brdfdb.io import rgl, utia
from brdfdb.models import get_model

MODEL = "heitz2014:ggx_schlick"
TRUTH = {"kd": [0.05, 0.08, 0.12], "ks": [0.9, 0.8, 0.7], "alpha_u": 0.1, "alpha_v": 0.3,
         "rotation": np.radians(25.0), "F0": [0.9, 0.85, 0.8]}
NOISE = 0.01
REPEATS = 3
#: The RGL file's incidences (theta every 15 deg, phi every 30 deg over the full circle).
RGL_THETA_I = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0)
RGL_PHI_I = tuple(float(p) for p in np.arange(-180.0, 181.0, 30.0))


def _truth(rng: np.random.Generator):
    model = get_model(MODEL)
    params = {k: np.asarray(v, dtype=np.float64) if isinstance(v, list) else v for k, v in TRUTH.items()}

    def brdf(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        f = model.eval(params, np.atleast_2d(wi), np.atleast_2d(wo))
        return f * (1.0 + NOISE * rng.standard_normal(f.shape))

    return brdf


def _baseline(problem: Problem) -> tuple[float, float]:
    from bench.bench_fit import _baseline as least_squares_fit

    return least_squares_fit(problem, problem.layout.defaults())


def _one(label: str, m) -> None:
    best, result, cold = np.inf, None, 0.0
    for k in range(REPEATS):
        data = prepare_data(m)  # fresh: each fit pays its geometry's one-time preparation
        t = time.perf_counter()
        r = fit(data, MODEL, FitOptions(uncertainty=False))
        wall = time.perf_counter() - t
        cold = wall if k == 0 else cold
        if wall < best:
            best, result = wall, r
    problem = Problem(get_model(MODEL), data, get_metric("l2"))
    with single_threaded_blas():
        t_base, e_base = _baseline(problem)
    p = result.params
    rot = np.degrees(float(p["rotation"])) % 180.0
    print(f"  {label}: {data.n:,} pairs x {len(m.channels.names)}: fit {best:.2f} s (target <= 1 s; first "
          f"of {REPEATS}: {cold:.2f} s), error "
          f"{result.error:.5g}; least_squares baseline {t_base:.2f} s, error {e_base:.5g} "
          f"(speed-up {t_base / best:.1f}x)")
    print(f"    recovered alpha_u {float(p['alpha_u']):.4g}, alpha_v {float(p['alpha_v']):.4g}, rotation "
          f"{rot:.2f} deg (truth {TRUTH['alpha_u']}, {TRUTH['alpha_v']}, 25 deg; a 90 deg turn with the "
          "two swapped is the same lobe)")


def main() -> None:
    rng = np.random.default_rng(14)
    t = time.perf_counter()
    on_utia = utia.read(utia.tabulate(_truth(rng), "raw"), "aniso-ggx (UTIA raw)")
    on_rgl = rgl.read(rgl.tabulate(_truth(rng), RGL_THETA_I, "aniso-ggx", phi_i_deg=RGL_PHI_I),
                      "aniso-ggx.bsdf")
    print(f"aniso: {MODEL} on files written and read back ({time.perf_counter() - t:.1f} s); "
          f"truth alpha_u {TRUTH['alpha_u']}, alpha_v {TRUTH['alpha_v']}, rotation 25 deg, "
          f"{NOISE:.0%} noise; best of {REPEATS}")
    _one("UTIA grid", on_utia)
    _one("RGL anisotropic, native grid", on_rgl)


if __name__ == "__main__":
    main()
