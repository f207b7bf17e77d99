"""The model commands through the real entry point: models, eval, check-stability."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.models import all_models


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_models_json_lists_every_variant_and_param(capsys) -> None:
    code, out, _ = run(capsys, "models", "--json")
    assert code == 0
    listed = {m["key"]: m for m in json.loads(out)}
    assert set(listed) == {m.key for m in all_models()} | {"empirical:interpolated"}
    n = {p["name"]: p for p in listed["phong1975:normalized"]["params"]}["n"]
    assert n == {"name": "n", "unit": "1", "lower": 0.0, "upper": 1e6, "default": 10.0, "per_channel": False,
                 "log_scale": True, "linear": False, "guide": n["guide"]} and n["guide"]


#: Facts as the papers and DESIGN.md state them, written out here (not read from the classes):
#: Walter et al. 2007's GGX with the exact separable Smith G; Mitsuba 3's Beckmann with Walter's
#: rational G1 (eq. 27); Cook & Torrance 1982's published form, pi in the denominator, 4 x the
#: Walter form; Blinn's classic half-vector lobe scaled by its peak; Lambert without a lobe.
EXPECTED_FACTS = {
    "walter2007:ggx_conductor": ("ggx", "smith", "conductor", "walter2007", "microfacet", 1.0, True),
    "walter2007:beckmann_conductor": ("beckmann", "smith_rational", "conductor", "walter2007", "microfacet",
                                      1.0, True),
    "cook_torrance1982:beckmann_schlick": ("beckmann", "v_groove", "schlick", "cook_torrance1982",
                                           "microfacet", 4.0, True),
    "blinn1977:classic": ("none", "none", "none", "peak", "half_cosine", None, True),
    "lambert1760:default": ("none", "none", "none", "albedo", "none", None, True),
    "empirical:interpolated": ("none", "none", "none", "none", "measured", None, True),
}


def test_models_json_states_each_model_s_facts(capsys) -> None:
    """Every model's facts beside its parameters, named as Model.facts() names them; a model
    without a microfacet specular term has no ks conversion (null, not NaN: valid JSON)."""
    from brdfdb.models.base import FACT_NAMES, FACTS

    code, out, _ = run(capsys, "models", "--json")
    assert code == 0 and "NaN" not in out
    listed = {m["key"]: m for m in json.loads(out)}
    for key, expected in EXPECTED_FACTS.items():
        assert tuple(listed[key]["facts"].values()) == expected, key
    for m in listed.values():
        facts = m["facts"]
        assert tuple(facts) == FACT_NAMES == (*FACTS, "ks_to_walter", "isotropic")
        assert all(facts[name] in values for name, values in FACTS.items())
        assert isinstance(facts["isotropic"], bool)
        assert facts["ks_to_walter"] is None or facts["ks_to_walter"] > 0


def test_models_table_shows_the_facts_compactly(capsys) -> None:
    """One line of facts under each table, without the ones a model does not have."""
    code, out, _ = run(capsys, "models")
    assert code == 0
    text = " ".join(out.split())  # a caption wider than the terminal wraps
    assert "distribution ggx; masking smith; fresnel conductor; normalization walter2007; " \
           "specular_lobe microfacet; ks_to_walter 1; isotropic Walter" in text
    assert "distribution beckmann; masking v_groove; fresnel schlick; normalization cook_torrance1982; " \
           "specular_lobe microfacet; ks_to_walter 4; isotropic Cook" in text
    assert "normalization albedo; isotropic Lambert, Photometria" in text


def test_models_table_names_each_model(capsys) -> None:
    code, out, _ = run(capsys, "models")
    assert code == 0
    for m in all_models():
        assert m.key in out
    assert "per channel" in out and "log scale" in out


def test_eval_per_channel_values(capsys) -> None:
    """Mirror direction, theta 30: f = kd/pi + ks (n+2)/(2 pi), per channel."""
    code, out, _ = run(capsys, "eval", "phong1975:normalized", "-p", "kd=0.1,0.2,0.3", "-p", "ks=0.5",
                       "-p", "n=40", "--theta-i", "30", "--theta-o", "30", "--phi-o", "180", "--json")
    assert code == 0
    values = json.loads(out)["values"]
    expected = np.array([0.1, 0.2, 0.3]) / np.pi + 0.5 * 42 / (2 * np.pi)
    np.testing.assert_allclose(values, expected, rtol=1e-12)


def test_eval_table_and_defaults(capsys) -> None:
    code, out, _ = run(capsys, "eval", "lambert1760", "--theta-i", "10", "--theta-o", "70", "--phi-o", "33")
    assert code == 0 and "0.1591549431" in out  # default kd 0.5 / pi


def test_eval_below_horizon_is_zero(capsys) -> None:
    code, out, _ = run(capsys, "eval", "blinn1977", "--theta-i", "100", "--theta-o", "30", "--phi-o", "0",
                       "--json")
    assert code == 0 and json.loads(out)["values"] == [0.0]


@pytest.mark.parametrize(
    ("args", "message"),
    [(["nomodel"], "unknown model 'nomodel'; known models: lambert1760:default"),
     (["phong1975", "-p", "q=1"], "has no parameter 'q'; its parameters: kd, ks, n"),
     (["phong1975", "-p", "kd=1.5"], "kd=1.5 is outside its bounds [0, 1]"),
     (["phong1975", "-p", "n=-1"], "n=-1 is outside its bounds"),
     (["phong1975", "-p", "kd=x"], "'x' is not a number"),
     (["phong1975", "-p", "n=1,2,3"], "shared across channels"),
     (["phong1975", "-p", "kd=0.1,0.2", "-p", "ks=1,2,3"], "disagree on the channel count")],
)
def test_eval_errors_are_one_line(capsys, args: list[str], message: str) -> None:
    code, out, err = run(capsys, "eval", *args, "--theta-i", "0", "--theta-o", "0", "--phi-o", "0")
    assert code == 1 and out == ""
    assert err.startswith("brdfdb: ") and message in err and err.count("\n") == 1


def test_check_stability_one_model(capsys) -> None:
    code, out, _ = run(capsys, "check-stability", "phong1975:classic", "--json")
    assert code == 0
    (report,) = json.loads(out)
    assert report["model"] == "phong1975:classic" and report["ok"]
    assert report["nonfinite"] == 0 and report["negative"] == 0 and report["worst_rel_err"] <= 1e-9
    assert report["worst_case"]


def test_check_stability_table(capsys) -> None:
    code, out, _ = run(capsys, "check-stability", "lambert1760", "--no-gradients", "--details")
    assert code == 0 and "lambert1760:default" in out and "worst rel. error vs mpmath" in out


def test_check_stability_summary_comes_first(capsys) -> None:
    """One line per model first (verdict, worst error against mpmath, failures); the per-check
    tables follow only for failed models unless --details."""
    from brdfdb.models import get_model
    from brdfdb.stability import check_model

    code, out, _ = run(capsys, "check-stability", "lambert1760", "--no-gradients")
    assert code == 0
    assert out.splitlines()[0].startswith("check-stability: 1 model, every model passed")
    worst = check_model(get_model("lambert1760"), gradients=False).worst_rel_err
    assert f"{worst:.2g}" in out and "none" in out
    assert "values checked" not in out  # no detail table for a model that passed


def test_check_stability_exits_1_on_a_bad_model(capsys, monkeypatch) -> None:
    """A model that returns NaN on the horizon makes the command fail."""
    from brdfdb.cli import model_cmds
    from brdfdb.models.lambert1760 import Lambert

    class Broken(Lambert):
        variant = "broken"

        def eval_prepared(self, params, geom):
            return np.where(geom.cos_i > 0, 1.0, np.nan)[:, None]

    monkeypatch.setattr(model_cmds, "get_model", lambda key: Broken())
    code, out, err = run(capsys, "check-stability", "anything", "--no-reference", "--no-gradients")
    assert code == 1 and "FAILED" in out and "non-finite" in out
    summary = out.split("values checked")[0]  # the summary, before the failed model's details
    assert "1 of 1 models FAILED" in summary and "non-finite" in summary
    assert err == "brdfdb: stability check failed for lambert1760:broken\n"


def test_aliases_resolve_to_registry_keys(capsys) -> None:
    code, out, _ = run(capsys, "eval", "blinn-phong", "-p", "kd=0", "-p", "ks=1", "-p", "n=1",
                       "--theta-i", "0", "--theta-o", "0", "--phi-o", "0", "--json")
    assert code == 0 and json.loads(out)["model"] == "blinn1977:classic"
    assert json.loads(out)["values"] == [1.0]  # (N.H)^1 = 1 at normal incidence


def test_eval_empirical_on_a_stored_measurement(capsys, tmp_path, shared_data) -> None:
    """The measurement's own sample is reproduced: the empirical model at a measured direction pair."""
    from brdfdb.io import read_measurement

    path = shared_data / "cornell_astm" / "garnet_red.astm"
    store = str(tmp_path / "s.sqlite")
    assert run(capsys, "ingest", "--store", store, str(path))[0] == 0
    m = read_measurement(path)
    ti, pi_, to, po = (repr(float(a)) for a in np.degrees(m.angles[100]))
    angles = ["--theta-i", ti, "--phi-i", pi_, "--theta-o", to, "--phi-o", po]
    code, out, err = run(capsys, "eval", "empirical", "--measurement", "garnet_red", "--store", store,
                         *angles, "--json")
    assert code == 0, err
    np.testing.assert_allclose(json.loads(out)["values"], m.values[100], rtol=1e-9)
    code, _, err = run(capsys, "eval", "empirical", "--theta-i", "0", "--theta-o", "0", "--phi-o", "0")
    assert code == 1 and "--measurement" in err


def test_eval_of_spectral_measurement_labels_channels_by_wavelength(capsys, tmp_path, shared_data) -> None:
    """The empirical model of a 31-band ASTM file names each value by its band, as the file does."""
    from brdfdb.io import read_measurement

    path = shared_data / "cornell_astm" / "cayman.astm"
    store = str(tmp_path / "s.sqlite")
    assert run(capsys, "ingest", "--store", store, str(path))[0] == 0
    wl = read_measurement(path).channels.wavelengths_nm
    angles = ["--theta-i", "30", "--theta-o", "30", "--phi-o", "180"]
    code, out, err = run(capsys, "eval", "empirical", "--measurement", "cayman", "--store", store, *angles,
                         "--json")
    assert code == 0, err
    assert json.loads(out)["channels"] == [f"{w:g} nm" for w in wl]
    code, out, _ = run(capsys, "eval", "empirical", "--measurement", "cayman", "--store", store, *angles)
    assert code == 0 and f"{wl[0]:g} nm" in out and f"{wl[-1]:g} nm" in out and "ch0" not in out


def test_check_stability_reports_each_stage_of_each_model() -> None:
    """The sweep calls back as each stage of each model starts (what the progress bar shows)."""
    from brdfdb.models import get_model
    from brdfdb.stability import STAGES, check_models

    seen = []
    models = [get_model("lambert"), get_model("phong")]
    reports = check_models(models, gradients=False,
                           on_stage=lambda m, i, stage: seen.append((m.key, i, stage)))
    assert [r.key for r in reports] == [m.key for m in models]
    assert seen == [(m.key, i, stage) for i, m in enumerate(models) for stage in STAGES[:2]]


def test_check_stability_shows_progress_in_a_terminal() -> None:
    from tests.cli.test_layout import _run_in_terminal

    status, out = _run_in_terminal(["check-stability", "lambert", "--no-gradients"], 100)
    assert status == 0, out
    assert "model 1/1 lambert1760:default: values" in out or "model 1/1 lambert1760:default: mpmath" in out
    assert "check-stability: 1 model, every model passed" in out
