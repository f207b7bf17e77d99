"""Model selection rule, and the fit/fits commands end to end on a small store."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.fit.select import Candidate, select_model
from brdfdb.fit.synthetic import random_directions, synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model


def test_simplest_model_within_tolerance_is_chosen() -> None:
    cands = [Candidate("lambert", 0.103, 1, 500), Candidate("blinn", 0.100, 3, 500),
             Candidate("ct", 0.099, 4, 500)]
    sel = select_model(cands, 0.05)
    assert sel["chosen"] == "lambert" and "within 5%" in sel["reason"]
    assert select_model(cands, 0.02)["chosen"] == "blinn"
    assert set(sel["bic"]) == {"lambert", "blinn", "ct"}


def test_bic_prefers_the_better_model_when_errors_differ_a_lot() -> None:
    sel = select_model([Candidate("a", 1.0, 1, 1000), Candidate("b", 0.1, 4, 1000)])
    assert sel["chosen"] == "b" and sel["bic_choice"] == "b"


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
            # distinct identities (the store keys measurements by the sha256 of their source)
            m = replace(m, source=replace(m.source, sha256=f"synthetic-{name}"))
            assert store.ingest(m).status == "added"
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


def test_unknown_name_and_bad_model_are_one_line_errors(store_path, capsys) -> None:
    assert main(["fit", "nosuch", "--store", str(store_path)]) == 1
    assert main(["fit", "shiny", "--models", "torrance-sparrow", "--store", str(store_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("brdfdb: ") == 2 and "Traceback" not in err
