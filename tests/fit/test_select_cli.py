"""Model selection rule, and the fit/fits commands end to end on a small store."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.evaluation.select import Candidate, select
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from tests.directions import random_directions


def test_simplest_model_within_tolerance_is_chosen() -> None:
    cands = [Candidate("lambert", 0.103, 1, 500), Candidate("blinn", 0.100, 3, 500),
             Candidate("ct", 0.099, 4, 500)]
    sel = select(cands, 0.05)
    assert sel.chosen == "lambert" and "within 5%" in sel.reason
    assert select(cands, 0.02).chosen == "blinn"
    assert set(sel.bic) == {"lambert", "blinn", "ct"}


def test_bic_prefers_the_better_model_when_errors_differ_a_lot() -> None:
    sel = select([Candidate("a", 1.0, 1, 1000), Candidate("b", 0.1, 4, 1000)])
    assert sel.chosen == "b" and sel.bic_choice == "b"


def test_rank_orders_by_error_and_breaks_ties_by_the_simpler_model() -> None:
    """One rank for the report's best fit and the export's default: lowest error under the metric;
    an exact tie goes to the model with fewer parameters (the selection rule's preference)."""
    from brdfdb.evaluation.select import rank
    from brdfdb.records import FitRecord, ParamEstimate

    def rec(model: str, l2: float | None, n_params: int, metric: str = "l2") -> FitRecord:
        est = [ParamEstimate(f"p{i}", f"p{i}", None, "1", 0.5, 0.0, 1.0) for i in range(n_params)]
        return FitRecord(model=model, metric=metric, error=l2, errors={} if l2 is None else {"l2": l2},
                         estimates=est)

    fits = [rec("c:x", 0.2, 7), rec("b:x", 0.1, 7), rec("a:x", 0.1, 3), rec("none:x", None, 1)]
    assert [r.model for r in rank(fits)] == ["a:x", "b:x", "c:x"]  # no error under l2: not ranked
    log_fit = FitRecord(model="d:x", metric="log", error=0.01, errors={"log": 0.01, "l2": 0.3})
    assert rank([log_fit, *fits])[-1] is log_fit  # ranked by its l2 error, not its own metric's


@pytest.fixture
def store_path(tmp_path):
    from brdfdb.store import Store

    path = tmp_path / "s.sqlite"
    rng = np.random.default_rng(0)
    wi, wo = random_directions(200, rng)
    model = get_model("blinn1977:classic")
    with Store(path) as store:
        for name, ks in (("shiny", 5.0), ("dull", 0.0)):
            m = synthetic_measurement(model, {"kd": [0.3], "ks": [ks], "n": 200.0}, wi, wo, 0.01, rng,
                                      name=name, channels=Channels(names=("v",)))
            assert store.ingest(m).status == "added"  # other samples: another identity
    return path


def test_fit_all_then_resume_then_fits_json(store_path, capsys) -> None:
    args = ["fit", "--all", "--models", "lambert,blinn-phong", "--no-uncertainty", "--select",
            "--store", str(store_path)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "shiny: selected" in out and "dull: selected lambert1760:default" in out
    assert main(args) == 0  # resumable: everything is fitted already
    assert "fitted already" in capsys.readouterr().out
    assert main(["fits", "shiny", "--json", "--store", str(store_path)]) == 0
    records = json.loads(capsys.readouterr().out)
    assert {r["model"] for r in records} == {"lambert1760:default", "blinn1977:classic"}
    chosen = [r for r in records if r["selection"]["selected"]]
    assert [r["model"] for r in chosen] == ["blinn1977:classic"]
    for r in records:
        assert {"errors", "wall_time_s", "ns_per_sample", "n_evals", "params", "warnings", "optimizer",
                "seed", "versions"} <= set(r)


def test_fit_and_select_take_the_newer_models_by_key_and_alias(store_path, capsys) -> None:
    """--models takes the newer models' keys and aliases, and --select chooses among them."""
    models = "lambert,ward,oren-nayar,heitz2014:ggx_schlick,lafortune1997"
    assert main(["fit", "shiny", "--models", models, "--no-uncertainty", "--select", "--store",
                 str(store_path)]) == 0
    assert "shiny: selected" in capsys.readouterr().out
    assert main(["fits", "shiny", "--json", "--store", str(store_path)]) == 0
    records = json.loads(capsys.readouterr().out)
    assert {r["model"] for r in records} == {"lambert1760:default", "ward1992:isotropic",
                                             "oren_nayar1994:qualitative", "heitz2014:ggx_schlick",
                                             "lafortune1997:one_lobe"}
    assert sum(r["selection"]["selected"] for r in records) == 1


def test_unknown_name_and_bad_model_are_one_line_errors(store_path, capsys) -> None:
    assert main(["fit", "nosuch", "--store", str(store_path)]) == 1
    assert main(["fit", "shiny", "--models", "torrance-sparrow", "--store", str(store_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("brdfdb: ") == 2 and "Traceback" not in err


# --- options are checked before any work ------------------------------------------------------


@pytest.fixture
def spectral_store(store_path, shared_data):
    cayman = shared_data / "cornell_astm" / "cayman.astm"
    assert main(["ingest", "--store", str(store_path), str(cayman)]) == 0
    return store_path


def _no_fits(store_path) -> bool:
    from brdfdb.store import Store

    with Store(store_path) as s:
        return all(not s.fits(name) for name in s.names())


@pytest.mark.parametrize("args, words", [
    (["cayman", "--bands", "555"], ["cayman", "no band at 555 nm", "400-700 nm every 10 nm", "31 bands"]),
    (["cayman", "--bands", "550,abc"], ["'abc' is not a wavelength"]),
    (["cayman", "shiny", "--bands", "550"], ["shiny", "needs spectral data"]),
    (["cayman", "--optimizer", "foo"], ["--optimizer 'foo'"]),
    (["cayman", "--optimizer", "direct+foo"], ["unknown local algorithm 'foo'"]),
    (["--all", "--jobs", "0"], ["--jobs must be at least 1"]),
    (["--all", "--tolerance", "-0.1"], ["--tolerance"]),
])
def test_bad_options_fail_once_before_any_fit(spectral_store, capsys, args, words) -> None:
    """One line naming the mistake (and the material and its bands), no per-model failures, no fit."""
    code = main(["fit", *args, "--models", "lambert,blinn-phong", "--no-uncertainty", "--store",
                 str(spectral_store)])
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    assert err.startswith("brdfdb: ") and err.count("\n") == 1, err
    assert all(w in err for w in words), err
    assert _no_fits(spectral_store)


def test_a_material_that_fails_every_model_counts_once(store_path, capsys) -> None:
    """No sample inside the fit's angle cut: each model fails, the summary names one material."""
    from brdfdb.store import Store
    from tests.conftest import make_measurement

    m = make_measurement(n=50, name="grazing")
    m.angles[:, 0] = np.radians(88.0)  # every incidence beyond the default 80-degree cut
    with Store(store_path) as s:
        s.ingest(m)
    code = main(["fit", "grazing", "--models", "lambert,blinn-phong", "--no-uncertainty", "--store",
                 str(store_path)])
    err = capsys.readouterr().err
    assert code == 1 and "2 fit(s) of 1 material(s) failed (grazing)" in err


def test_fit_output_starts_with_its_first_line(store_path, capsys) -> None:
    """No blank line before the table when the output is not a terminal (a pipe, a file)."""
    assert main(["fit", "shiny", "--models", "lambert", "--no-uncertainty", "--store", str(store_path)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].strip() != ""


def test_fit_all_on_an_empty_store_says_so(tmp_path, capsys) -> None:
    from brdfdb.store import Store

    path = tmp_path / "empty.sqlite"
    Store(path).close()
    assert main(["fit", "--all", "--store", str(path)]) == 1
    assert "holds no measurements" in capsys.readouterr().err
