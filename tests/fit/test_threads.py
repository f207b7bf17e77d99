"""The fitter's BLAS runs on one thread and the caller's setting comes back afterwards."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.fit import FitOptions, fit
from brdfdb.fit import fitter as fitter_module
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.fit.threads import blas_threads, single_threaded_blas
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from tests.directions import random_directions


def test_single_threaded_inside_and_restored_after_even_on_error() -> None:
    before = blas_threads()
    if not before:
        pytest.skip("no OpenBLAS loaded in this process")
    with single_threaded_blas():
        assert blas_threads() == [1] * len(before)
        with single_threaded_blas():  # re-entrant: the inner exit does not restore
            pass
        assert blas_threads() == [1] * len(before)
    assert blas_threads() == before
    with pytest.raises(RuntimeError), single_threaded_blas():
        raise RuntimeError("boom")
    assert blas_threads() == before


def test_a_fit_runs_single_threaded(monkeypatch: pytest.MonkeyPatch) -> None:
    if not blas_threads():
        pytest.skip("no OpenBLAS loaded in this process")
    seen: list[list[int]] = []
    inner = fitter_module._fit

    def spy(*args, **kwargs):
        seen.append(blas_threads())
        return inner(*args, **kwargs)

    monkeypatch.setattr(fitter_module, "_fit", spy)
    rng = np.random.default_rng(0)
    wi, wo = random_directions(200, rng)
    model = get_model("blinn1977:classic")
    m = synthetic_measurement(model, {"kd": [0.3], "ks": [2.0], "n": 80.0}, wi, wo, 0.01, rng,
                              channels=Channels(names=("v",)))
    r = fit(m, model, FitOptions(uncertainty=False))
    assert seen and all(t == 1 for t in seen[0])
    assert np.isfinite(r.ns_per_sample) and r.ns_per_sample > 0
