"""Plain words for warnings and parameter intervals."""

from __future__ import annotations

from brdfdb.fit.diagnostics import at_bound, empty_channel, ill_conditioned, lobe_narrow, undetermined
from brdfdb.fit.uncertainty import mcmc_frozen, mcmc_short
from brdfdb.records import FitRecord
from brdfdb.reports.words import ParamRow, explain, param_rows


def _rows(record: dict, log_params: set[str]) -> list[ParamRow]:
    """param_rows of a record given by its JSON fields (model and metric filled in)."""
    full = {"model": "blinn1977:classic", "metric": "l2", **record}
    return param_rows(FitRecord.from_json(full), log_params)


def _estimate(**kw):
    base = {"label": "n", "name": "n", "unit": "1", "value": 50.0, "lower": 0.0, "upper": 1e6, "tau": 10.0,
            "ess": 400.0}
    return {**base, **kw}


def test_unresolved_interval_is_said_in_words() -> None:
    wide = {"2.5": 1e-3, "16": 1.0, "50": 50.0, "84": 1e4, "97.5": 9e5}
    narrow = {"2.5": 45.0, "16": 48.0, "50": 50.0, "84": 52.0, "97.5": 55.0}
    rows = _rows({"estimates": [_estimate(percentiles=wide), _estimate(percentiles=narrow),
                                     _estimate(percentiles=None)]}, log_params={"n"})
    assert rows[0].note.startswith("unresolved")
    assert rows[1].note == "resolved"
    assert rows[2].note.startswith("not sampled")


def test_linear_parameter_interval() -> None:
    e = _estimate(name="kd", label="kd[R]", lower=0.0, upper=1.0, value=0.5,
                  percentiles={"2.5": 0.05, "16": 0.3, "50": 0.5, "84": 0.7, "97.5": 0.95})
    assert _rows({"estimates": [e]}, log_params=set())[0].note.startswith("unresolved")


def test_warnings_are_explained_by_code() -> None:
    assert "edge of its allowed range" in explain(at_bound("kd[R]", "lower", 0.0))
    assert "trade off" in explain(ill_conditioned(3e9, "m", "F0[R]").to_dict())
    # the record's dict form and the object explain alike, advice included
    w = mcmc_short(120, 50.0, 33.0)
    assert explain(w) == explain(w.to_dict()) and "What to do:" in explain(w)


def test_regex_misreadings_are_gone() -> None:
    """The regex table explained "did not move in some walkers' kept chain" as a too-short chain
    and "channel R has no valid samples" as a parameter without effect; by code each gets its own."""
    frozen = explain(mcmc_frozen(["n"], 3, 16))
    assert "did not move" in frozen and "too short" not in frozen
    empty = explain(empty_channel("R"))
    assert "no valid samples" in empty and "does not change" not in empty
    # older records hold the same sentences as strings: read to the same codes
    assert explain(mcmc_frozen(["n"], 3, 16).text) == frozen
    assert explain(empty_channel("R").text) == empty


def test_unknown_old_sentences_are_legacy_not_guessed() -> None:
    text = explain("something new")
    assert "older brdfdb" in text and "--refit" in text


def test_flagged_parameter_is_never_called_resolved() -> None:
    """An interval that looks narrow is not "resolved" when a warning says the data does not
    determine the parameter (the Cornell needles had narrow posteriors for n)."""
    narrow = {"2.5": 45.0, "16": 48.0, "50": 50.0, "84": 52.0, "97.5": 55.0}
    rec = {"estimates": [_estimate(percentiles=narrow)],
           "warnings": [undetermined(["n"], [50.0], 1e-3, 1e6, 1.0, 0.03, 0.02).to_dict()]}
    assert _rows(rec, log_params={"n"})[0].note.startswith("not determined")
    rec["warnings"] = [lobe_narrow("n", 50.0, 1.0, 5.0, 2, 1000).to_dict()]
    assert _rows(rec, log_params={"n"})[0].note.startswith("degenerate")


def test_a_parameter_on_its_bound_is_read_as_a_limit() -> None:
    """kd[R] = 0 on its lower bound: the posterior is cut by the bound, so a narrow interval next
    to 0 is a limit ("at most"), not a resolved measurement (blue_plastic's fits showed it so)."""
    e = _estimate(name="kd", label="kd[R]", lower=0.0, upper=1.0, value=0.0,
                  percentiles={"2.5": 3e-7, "16": 2e-6, "50": 7e-6, "84": 2e-5, "97.5": 4e-5})
    record = {"estimates": [e, _estimate(label="kd[G]", name="kd", lower=0.0, upper=1.0, value=0.14,
                                         percentiles={"2.5": 0.139, "16": 0.14, "50": 0.14, "84": 0.141,
                                                      "97.5": 0.142})],
              "warnings": [at_bound("kd[R]", "lower", 0.0).to_dict()]}
    rows = _rows(record, log_params=set())
    assert rows[0].note == "at its lower bound: read as a limit, not a measurement"
    assert rows[1].note == "resolved"


def test_an_unconverged_chain_is_never_resolved() -> None:
    """A narrow interval from a chain that did not converge is rough, whatever its width."""
    narrow = {"2.5": 45.0, "16": 48.0, "50": 50.0, "84": 52.0, "97.5": 55.0}
    record = {"estimates": [_estimate(percentiles=narrow)], "mcmc": {"converged": False, "method": "emcee"}}
    note = _rows(record, log_params={"n"})[0].note
    assert note.startswith("rough: the sampler's chain did not converge")
    record["mcmc"]["converged"] = True
    assert _rows(record, log_params={"n"})[0].note == "resolved"
