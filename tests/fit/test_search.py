"""The shape search: nlopt's stops and failures are handled, and every optimizer choice runs.

References: the nlopt 2.11 Python module's own exception classes (``nlopt.runtime_error`` is a
SWIG class, not a subclass of Python's RuntimeError); the default optimizer's error on the same
data (a different algorithm pair must reach the same optimum, within 1%).
"""

from __future__ import annotations

import gc
import weakref
from pathlib import Path

import nlopt
import numpy as np
import pytest

from brdfdb.evaluation.data import prepare_data
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.optimize import NLOPT_STOPS, _nlopt_minimize
from brdfdb.io import read_measurement

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def test_nlopt_failure_classes_are_caught() -> None:
    # In nlopt 2.11 these are nlopt's own classes; a `except RuntimeError` misses them.
    for name in ("runtime_error", "roundoff_limited"):
        if hasattr(nlopt, name):
            assert issubclass(getattr(nlopt, name), NLOPT_STOPS)
    assert issubclass(nlopt.RoundoffLimited, NLOPT_STOPS)


def test_objective_errors_are_not_swallowed() -> None:
    """An exception raised by the objective is a bug and propagates as it is."""
    def broken(u: np.ndarray) -> float:
        if u[0] > 0.3:
            raise ValueError("objective bug")
        return float(np.sum(u ** 2))

    for alg in ("GN_DIRECT_L", "LN_BOBYQA", "LD_LBFGS"):
        with pytest.raises(ValueError, match="objective bug"):
            _nlopt_minimize(alg, broken, np.array([0.5, 0.5]), np.zeros(2) - 1, np.ones(2), 200,
                            step=np.full(2, 0.1))


def test_minimum_is_the_best_point_visited() -> None:
    res = _nlopt_minimize("LD_LBFGS", lambda u: float(np.sum((u - 0.25) ** 2)), np.array([0.9, -0.9]),
                          -np.ones(2), np.ones(2), 200, step=np.full(2, 0.1))
    np.testing.assert_allclose(res.u, [0.25, 0.25], atol=1e-5)
    assert res.value < 1e-9


class _Objective:
    def __call__(self, u: np.ndarray) -> float:
        return float(np.sum((u - 0.25) ** 2))


@pytest.mark.parametrize("alg", ["GN_DIRECT_L", "LN_BOBYQA", "LD_LBFGS", "GN_MLSL_LDS"])
def test_objective_is_released_after_the_search(alg: str) -> None:
    """nlopt's SWIG objects are invisible to the cycle collector: a callback that refers back to
    its optimizer keeps the objective (in a fit: the problem and all its data) alive for good."""
    func = _Objective()
    ref = weakref.ref(func)
    _nlopt_minimize(alg, func, np.array([0.9, -0.9]), -np.ones(2), np.ones(2), 60, step=np.full(2, 0.1))
    del func
    gc.collect()
    assert ref() is None


def test_fit_data_is_released_after_a_fit() -> None:
    """A batch of fits holds one data set at a time, not every one it has fitted."""
    data = prepare_data(read_measurement(SAMPLES / "red_lacquer.csv"))
    ref = weakref.ref(data)
    for key in ("lambert", "blinn", "ggx"):
        fit(data, key, FitOptions(uncertainty=False))
    del data
    gc.collect()
    assert ref() is None


@pytest.fixture(scope="module")
def lacquer():
    return prepare_data(read_measurement(SAMPLES / "red_lacquer.csv"))


@pytest.mark.parametrize("optimizer", ["direct+lbfgs", "crs2+lbfgs"])
def test_lbfgs_runs_on_ggx_and_reaches_the_default_optimum(lacquer, optimizer: str) -> None:
    """crs2+lbfgs used to end in 'runtime_error:' here (LBFGS's line search gives up next to the
    optimum, where the central-difference gradient is round-off): the best point is kept."""
    ref = fit(lacquer, "ggx", FitOptions(uncertainty=False))
    r = fit(lacquer, "ggx", FitOptions(uncertainty=False, optimizer=optimizer))
    assert r.error <= ref.error * 1.01
    assert any("LD_LBFGS" in s for s in r.stages)


def test_cli_fit_with_crs2_lbfgs_on_ggx(tmp_path, capsys) -> None:
    """The command a user typed: it used to print 'runtime_error:' and count a failure."""
    from brdfdb.cli.main import main

    store = str(tmp_path / "s.sqlite")
    assert main(["ingest", "--store", store, str(SAMPLES / "red_lacquer.csv")]) == 0
    code = main(["fit", "red_lacquer", "--store", store, "--models", "ggx", "--optimizer", "crs2+lbfgs",
                 "--no-uncertainty", "--jobs", "1"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "runtime_error" not in out.out + out.err
