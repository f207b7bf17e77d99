"""Plain words for warnings and parameter intervals."""

from __future__ import annotations

from brdfdb.reports.words import explain, param_rows


def _estimate(**kw):
    base = {"label": "n", "name": "n", "unit": "1", "value": 50.0, "lower": 0.0, "upper": 1e6, "tau": 10.0,
            "ess": 400.0}
    return {**base, **kw}


def test_unresolved_interval_is_said_in_words() -> None:
    wide = {"2.5": 1e-3, "16": 1.0, "50": 50.0, "84": 1e4, "97.5": 9e5}
    narrow = {"2.5": 45.0, "16": 48.0, "50": 50.0, "84": 52.0, "97.5": 55.0}
    rows = param_rows({"estimates": [_estimate(percentiles=wide), _estimate(percentiles=narrow),
                                     _estimate(percentiles=None)]}, log_params={"n"})
    assert rows[0].note.startswith("unresolved")
    assert rows[1].note == "resolved"
    assert rows[2].note.startswith("not sampled")


def test_linear_parameter_interval() -> None:
    e = _estimate(name="kd", label="kd[R]", lower=0.0, upper=1.0, value=0.5,
                  percentiles={"2.5": 0.05, "16": 0.3, "50": 0.5, "84": 0.7, "97.5": 0.95})
    assert param_rows({"estimates": [e]}, log_params=set())[0].note.startswith("unresolved")


def test_warnings_are_explained() -> None:
    assert "edge of the allowed range" in explain("kd[R] at its lower bound 0")
    assert "trade off" in explain("ill-conditioned optimum (condition number 3e9)")
    assert explain("something new") == ""
