"""Single-threaded BLAS for the duration of a fit.

The fitter's products are small or memory-bound (a Gram sum over 30,000 grouped values, a dot
product over 2.7 million entries): a second BLAS thread cannot make them faster, and OpenBLAS
threads wait for each other by spinning. On a shared 2-core machine under load the waiting
thread is often descheduled, and one 30,000-long matrix-vector product then takes 5-16 ms
instead of 0.01 ms (measured here with load average 3-4; ``bench/bench_fit.py`` prints the
effect). :func:`single_threaded_blas` sets every OpenBLAS loaded in the process (numpy's and
scipy's) to one thread and restores the previous counts on exit, like ``threadpoolctl`` does
(not a dependency of this project). Where no OpenBLAS can be found (another BLAS, another OS) it
does nothing; results never depend on it beyond summation-order round-off.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import threading
from collections.abc import Iterator
from pathlib import Path

#: Setter/getter symbol pairs of the OpenBLAS builds numpy and scipy wheels ship.
_SYMBOLS = (
    ("openblas_set_num_threads", "openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
)
_lock = threading.Lock()
_depth = 0
_saved: list[tuple[ctypes._CFuncPtr, int]] = []


def _loaded_openblas() -> list[tuple[ctypes._CFuncPtr, ctypes._CFuncPtr]]:
    """(set, get) functions of every OpenBLAS mapped into this process (Linux /proc/self/maps)."""
    maps = Path("/proc/self/maps")
    if not maps.exists():
        return []
    # file names as the file system gives them: a mapped file (a store's -shm) may not be UTF-8
    paths = sorted({line.split()[-1] for line in os.fsdecode(maps.read_bytes()).splitlines()
                    if "openblas" in line.lower() and ".so" in line})
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in _SYMBOLS:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes, setter.restype, getter.restype = [ctypes.c_int], None, ctypes.c_int
                out.append((setter, getter))
                break
    return out


def blas_threads() -> list[int]:
    """Current thread count of each loaded OpenBLAS (empty if none is found)."""
    return [int(get()) for _, get in _loaded_openblas()]


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with every loaded OpenBLAS on one thread (re-entrant; restores on exit)."""
    global _depth
    with _lock:
        if _depth == 0:
            _saved.clear()
            for setter, getter in _loaded_openblas():
                _saved.append((setter, int(getter())))
                setter(1)
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                for setter, count in _saved:
                    setter(count)
                _saved.clear()
