"""The renderer-neutral material: lobe evaluation, kind decision, fit choice, conversions, errors."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.export import Lobe, build
from brdfdb.export.choose import choose_fit
from brdfdb.export.convert import lobe_direct
from brdfdb.export.kind import decide_kind
from brdfdb.models import get_model as resolve_model
from brdfdb.records import FitRecord
from tests.export.conftest import record


def _dirs(rng: np.random.Generator, n: int) -> np.ndarray:
    ct, ph = rng.uniform(0.05, 1.0, n), rng.uniform(0, 2 * np.pi, n)
    st = np.sqrt(1 - ct**2)
    return np.column_stack([st * np.cos(ph), st * np.sin(ph), ct])


def test_lobe_is_the_registered_model(rng: np.random.Generator) -> None:
    lobe = Lobe(kd=(0.1, 0.2, 0.3), ks=(0.5, 0.6, 0.7), alpha=0.2, distribution="beckmann",
                fresnel="conductor", eta=(0.2, 0.9, 1.1), k=(3.0, 2.5, 2.0))
    wi, wo = _dirs(rng, 200), _dirs(rng, 200)
    ref = resolve_model("walter2007:beckmann_conductor").eval(lobe.model_params(), wi, wo)
    np.testing.assert_allclose(lobe.eval(wi, wo), ref, rtol=1e-12)


def test_height_correlated_masking_is_at_least_separable(rng: np.random.Generator) -> None:
    lobe = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=0.5, fresnel="none")
    wi, wo = _dirs(rng, 200), _dirs(rng, 200)
    hc = Lobe(**{**lobe.__dict__, "masking": "height_correlated"}).eval(wi, wo)
    assert np.all(hc >= lobe.eval(wi, wo) * (1 - 1e-12))


def test_kind_decided_from_the_fit() -> None:
    metal = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, fresnel="conductor", eta=(0.2,) * 3, k=(3.0,) * 3)
    coat = Lobe(kd=(0.3,) * 3, ks=(1.0,) * 3, fresnel="conductor", eta=(1.5,) * 3, k=(0.01,) * 3)
    assert decide_kind(metal)[0] == "conductor"
    assert decide_kind(coat)[0] == "dielectric"
    assert decide_kind(Lobe(kd=(0.3,) * 3, ks=(0.0,) * 3))[0] == "diffuse"
    assert decide_kind(Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, fresnel="schlick", f0=(0.9,) * 3))[0] == "conductor"


def test_blinn_phong_direct_map_walter() -> None:
    lobe, approx = lobe_direct("blinn1977:normalized", {"kd": [0.1] * 3, "ks": [0.2] * 3, "n": 98.0}, 3)
    assert lobe.distribution == "beckmann" and lobe.alpha == pytest.approx(np.sqrt(2 / 100))
    assert any("sqrt(2/(n+2))" in a for a in approx)


def test_unknown_model_lists_the_fits() -> None:
    with pytest.raises(BrdfdbError, match=r"no fit of model 'walter2007:ggx_conductr'.*closest: walter2007"):
        choose_fit([FitRecord.of(record("walter2007:ggx_conductor", {}))], "x", "walter2007:ggx_conductr")
    with pytest.raises(BrdfdbError, match="has no fits"):
        choose_fit([], "x", None)


def test_spectral_fit_refused(store) -> None:
    rec = record("lambert1760:default", {"kd": [0.5] * 3}) | {"bands": [450.0, 550.0, 650.0]}
    with pytest.raises(BrdfdbError, match="spectral bands"):
        build(store.load("cayman"), [rec], "mitsuba")


def test_exact_target_costs_nothing(store) -> None:
    mat = build(store.load("vch_golden_yellow_rgb"), store.fits("vch_golden_yellow_rgb"), "mitsuba",
                model="walter2007:beckmann_conductor")
    assert mat.kind == "conductor" and mat.form == "blend" and mat.approximations == []
    assert mat.error == pytest.approx(mat.source_error, rel=1e-12)


def test_ggx_target_refits_through_the_fitter(store) -> None:
    mat = build(store.load("cayman"), store.fits("cayman"), "pbrt")
    assert mat.refit is not None and mat.refit["model"] == "walter2007:ggx_dielectric"
    assert mat.lobe.distribution == "ggx" and "refitted" in mat.approximations[0]
    assert np.isfinite(mat.error) and mat.error < 2 * mat.source_error


def test_direct_refused_for_ggx_targets(store) -> None:
    with pytest.raises(BrdfdbError, match="--direct"):
        build(store.load("acryl_blue"), store.fits("acryl_blue"), "gltf", direct=True)


def test_rank_only_fits_the_target_can_take() -> None:
    """A 550 nm fit with a lower error is not compared with an RGB fit, nor chosen for RGB targets
    (before: chosen, then refused with 'fit is on spectral bands [550.0]', even with --model)."""
    params = {"kd": [0.1], "ks": [0.5], "m": 0.1, "eta": [1.5], "kappa": [0.0]}
    spectral = FitRecord.of(record("walter2007:ggx_conductor", params, 0.01)
                            | {"bands": [550.0], "channels": ["550 nm"]})
    rgb = FitRecord.of(record("walter2007:ggx_conductor", params | {"kd": [0.1] * 3}, 0.2))
    assert choose_fit([spectral, rgb], "x", None) is rgb
    assert choose_fit([spectral, rgb], "x", "walter2007:ggx_conductor") is rgb
    assert choose_fit([spectral, rgb], "x", "ggx") is rgb  # the alias fit --models takes
    with pytest.raises(BrdfdbError, match="spectral bands"):
        choose_fit([spectral], "x", None)


def test_model_aliases_are_the_fit_commands() -> None:
    """--model takes what 'fit --models' takes (brdfdb.models.resolve_models)."""
    lam = FitRecord.of(record("lambert1760:default", {"kd": [0.5] * 3}))
    ct = FitRecord.of(record("cook_torrance1982:beckmann_schlick",
                             {"kd": [0.1] * 3, "ks": [0.1] * 3, "m": 0.1, "F0": [0.04] * 3}))
    assert choose_fit([lam, ct], "x", "lambert") is lam
    assert choose_fit([lam, ct], "x", "cook-torrance") is ct
    assert choose_fit([lam, ct], "x", "lambert1760") is lam  # a module name: any of its variants


def test_an_exported_file_states_the_fit_as_the_store_holds_it(store) -> None:
    """The source fit's summary is its stored JSON record (with its id), key for key; the
    exporter's own closed-form Lambertian states only its model, metric, parameters and cut."""
    from brdfdb.export.choose import diffuse_fit
    from brdfdb.export.material import SOLVED_KEYS, SUMMARY_KEYS, fit_summary
    from brdfdb.export.samples import Samples

    (stored, *_) = store.fits("cayman")
    summary = fit_summary(stored)
    assert tuple(summary) == SUMMARY_KEYS and summary["id"] == stored.id
    stated = stored.to_json()
    assert {k: v for k, v in summary.items() if k != "id"} == {k: stated[k] for k in SUMMARY_KEYS[1:]}
    solved = diffuse_fit(Samples(store.load("cayman")))
    assert tuple(fit_summary(solved)) == SOLVED_KEYS == ("model", "metric", "params", "max_theta_deg")
    assert fit_summary(solved)["model"] == "lambert1760:default" and len(solved.params["kd"]) == 3
