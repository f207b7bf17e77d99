"""Evaluation throughput of every registered model on the MERL grid (1,458,000 pairs x 3 channels).

For each model: ``eval`` from raw directions (cold: geometry built each call), ``eval_prepared``
on geometry prepared once, and ``lobes`` (what the fitter calls repeatedly). Best of a few runs,
in ms per call and ns per direction pair. If ``cook_torrance1982`` is registered, a
straightforward numpy Cook-Torrance (everything recomputed from wi, wo, (N, C) arrays throughout)
is timed as the baseline for the ratio. Prints only; nothing is asserted.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from brdfdb.grids import merl_directions
from brdfdb.models import all_models
from brdfdb.models.base import Model

CHANNELS = 3
REPEATS = 3


def best_ms(func: Callable[[], object], repeats: int = REPEATS) -> float:
    """Fastest of ``repeats`` calls, in milliseconds."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def bench_params(model: Model) -> dict[str, object]:
    """Defaults, per-channel parameters spread over CHANNELS channels."""
    return {p.name: np.full(CHANNELS, p.default) if p.per_channel else p.default for p in model.params}


def naive_cook_torrance(wi: np.ndarray, wo: np.ndarray, kd: np.ndarray, ks: np.ndarray, m: float,
                        f0: np.ndarray) -> np.ndarray:
    """The baseline: Beckmann D, Schlick F, Cook-Torrance G, written the obvious way in numpy."""
    h = wi + wo
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    ci, co, ch = wi[:, 2:3], wo[:, 2:3], h[:, 2:3]
    cd = np.sum(wi * h, axis=1, keepdims=True)
    tan2 = (1 - ch**2) / ch**2
    d = np.exp(-tan2 / m**2) / (np.pi * m**2 * ch**4)
    f = f0 + (1 - f0) * (1 - cd) ** 5
    g = np.minimum(1, np.minimum(2 * ch * co / cd, 2 * ch * ci / cd))
    spec = ks * d * f * g / (np.pi * ci * co)
    out = kd / np.pi + spec
    return np.where((ci > 0) & (co > 0), out, 0.0)


def main() -> None:
    wi, wo = merl_directions()
    n = wi.shape[0]
    print(f"{n:,} direction pairs x {CHANNELS} channels, float64, best of {REPEATS}")
    print(f"{'model':28s} {'cold ms':>9s} {'prepared ms':>12s} {'lobes ms':>9s} {'ns/pair':>8s}")
    timings: dict[str, float] = {}
    for model in all_models():
        params = bench_params(model)
        cold = best_ms(lambda: model.eval(params, wi, wo))  # noqa: B023
        geom = model.prepare(wi, wo)
        model.eval_prepared(params, geom)  # fill the geometry caches once
        prepared = best_ms(lambda: model.eval_prepared(params, geom))  # noqa: B023
        lobes = best_ms(lambda: model.lobes(params, geom))  # noqa: B023
        timings[model.key] = prepared
        print(f"{model.key:28s} {cold:9.1f} {prepared:12.1f} {lobes:9.1f} {prepared * 1e6 / n:8.1f}")
    ct = [k for k in timings if k.startswith("cook_torrance1982")]
    if not ct:
        print("(cook_torrance1982 not registered: no baseline ratio)")
        return
    kd, ks, f0 = np.full(CHANNELS, 0.3), np.full(CHANNELS, 0.5), np.full(CHANNELS, 0.04)
    with np.errstate(all="ignore"):
        baseline = best_ms(lambda: naive_cook_torrance(wi, wo, kd, ks, 0.2, f0))
    print(f"{'numpy Cook-Torrance baseline':28s} {baseline:9.1f} {'':12s} {'':9s} {baseline * 1e6 / n:8.1f}")
    for key in ct:
        print(f"  {key} prepared / baseline: {timings[key] / baseline:.2f}")
