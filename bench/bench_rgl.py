"""Time to resample one RGL ``.bsdf`` file (Dupuy & Jakob 2018) onto the MERL grid.

Prints timings only; nothing is asserted. Run with ``python -m bench.bench_rgl``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from brdfdb.grids import MERL_SIZE
from brdfdb.io import rgl

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "rgl_epfl"
FILE = "cc_ibiza_sunset_rgb.bsdf"
REPEATS = 3


def _best_of(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    path = DATA / FILE
    if not path.is_file():
        print(f"bench_rgl: {path} not present, skipped")
        return
    data = path.read_bytes()
    parse = _best_of(lambda: rgl.RGLMaterial.from_bytes(data, str(path)))
    native = _best_of(lambda: rgl.read(data, str(path), grid="native"))
    merl = _best_of(lambda: rgl.read(data, str(path), grid="merl"))
    print(f"rgl {FILE}: parse + tables {parse * 1e3:.1f} ms; "
          f"native grid {native:.2f} s; MERL grid ({MERL_SIZE:,} pairs x 3) {merl:.2f} s "
          f"(best of {REPEATS})")


if __name__ == "__main__":
    main()
