"""Fits that degenerate say so: typed warnings with codes, on synthetic cases built to trigger
each one, on the real Cornell files, and never on a well-posed fit.

References: the lobe half-widths are checked against their closed forms (Phong:
arccos(2^(-1/n)) from the mirror direction; classic Blinn-Phong: twice arccos(2^(-1/n)) in the
plane of incidence, where the half vector turns by half the outgoing angle); the sample spacing
against grids whose spacing is known by construction; the Cornell figures are those of issue 10
(Phong and Blinn-Phong at n = 2,107-13,002 with errors equal to 5 digits; Cook-Torrance F0 on a
bound).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.evaluation.select import Candidate, select
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.diagnostics import (
    LOBE_NEAREST,
    THETA_H_POOL,
    THETA_H_TOL,
    anisotropy_warnings,
    lobe_hwhm,
    lobe_warnings,
    specular_spacing,
)
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.geometry import angles_to_directions
from brdfdb.grids import merl_directions
from brdfdb.io import read_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.records.warnings import FitWarning, kinds, load_warnings

REPO = Path(__file__).resolve().parents[2]
CORNELL = REPO.parent / "shared" / "data" / "cornell_astm"
SAMPLES = REPO / "samples"
NO_MCMC = FitOptions(uncertainty=False)


def codes(result) -> set[str]:
    return {w.code for w in result.warnings}


def gonio(step_o_deg: float, step_phi_deg: float, theta_i_deg=range(10, 81, 10),
          max_o_deg: float = 80.0) -> tuple[np.ndarray, np.ndarray]:
    """A four-axis goniometer's directions (samples/generate.py's layout, steps as given)."""
    ti, to, po = np.meshgrid(np.radians(np.asarray(theta_i_deg, float)),
                             np.radians(np.arange(0.0, max_o_deg + 1e-9, step_o_deg)),
                             np.radians(np.arange(0.0, 180.0 + 1e-9, step_phi_deg)), indexing="ij")
    keep = ~((to == 0) & (po > 0))
    angles = np.column_stack([ti[keep], np.zeros(keep.sum()), to[keep], po[keep]])
    return angles_to_directions(angles)


def grey(model_key: str, params: dict, wi, wo, seed: int = 0, sigma: float = 0.002):
    rng = np.random.default_rng(seed)
    return synthetic_measurement(get_model(model_key), params, wi, wo, sigma, rng,
                                 channels=Channels(names=("v",)))


# -- the definitions ------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [10.0, 180.0, 3000.0])
def test_lobe_half_width_matches_closed_forms(n: float) -> None:
    wi, wo = gonio(5.0, 15.0)
    theta_i = np.radians(30.0)
    for key, factor in (("phong1975:classic", 1.0), ("blinn1977:classic", 2.0)):
        m = grey(key, {"kd": [0.1], "ks": [1.0], "n": n}, wi, wo)
        prob = Problem(get_model(key), prepare_data(m), get_metric("l2"))
        width = lobe_hwhm(prob, {"kd": np.array([0.1]), "ks": np.array([1.0]), "n": n}, theta_i)
        assert width == pytest.approx(factor * np.arccos(2.0 ** (-1.0 / n)), rel=2e-3), key


def test_sample_spacing_of_known_grids() -> None:
    # one incidence, outgoing samples every 4 degrees in the plane of incidence
    theta_o = np.radians(np.arange(0.0, 80.1, 4.0))
    wi = np.tile([np.sin(np.radians(30.0)), 0.0, np.cos(np.radians(30.0))], (theta_o.size, 1))
    wo = np.column_stack([-np.sin(theta_o), np.zeros_like(theta_o), np.cos(theta_o)])
    assert np.degrees(specular_spacing(wi, wo)) == pytest.approx(4.0, rel=1e-9)
    # no repeated incidence: half-vector angles every 0.5 degree -> outgoing spacing 1 degree
    th = np.radians(np.arange(0.0, 20.0, 0.5))
    ti = np.radians(40.0) + np.radians(0.37) * np.arange(th.size)  # all incidences distinct
    wi = np.column_stack([np.sin(ti), np.zeros_like(ti), np.cos(ti)])
    h = np.column_stack([-np.sin(th), np.zeros_like(th), np.cos(th)])
    wo = 2.0 * np.sum(wi * h, axis=1)[:, None] * h - wi
    assert np.degrees(specular_spacing(wi, wo)) == pytest.approx(1.0, rel=1e-6)


def _every_pair_spacing(wi: np.ndarray, out: np.ndarray) -> float:
    """The scan spacing by its definition: the angle of every outgoing direction to wi's mirror
    and to every other one (arccos of the clipped dot product, rounding 1e-8 rad at worst)."""
    mir = np.array([-wi[0], -wi[1], wi[2]])
    to_mirror = np.arccos(np.clip(out @ mir, -1.0, 1.0))
    near = out[np.argsort(to_mirror, kind="stable")[:LOBE_NEAREST]]
    gaps = np.arccos(np.clip(near @ out.T, -1.0, 1.0))
    gaps[gaps <= 1e-7] = np.inf  # itself and its duplicates
    return float(np.median(gaps.min(axis=1)))


def test_scan_spacing_preselection_finds_what_every_pair_finds() -> None:
    """The spacing of a scan preselects neighbours by dot product: on random scans, with
    duplicated samples (more than its candidates, for some) and coarsely rounded directions, it
    agrees with the definition taken over every pair."""
    rng = np.random.default_rng(7)
    for trial in range(200):
        m = int(rng.integers(LOBE_NEAREST + 2, 300))
        out = rng.normal(size=(m, 3))
        out[:, 2] = np.abs(out[:, 2])
        if trial % 4 == 1:
            out = np.round(out, 1)
            out[:, 2] += 0.1
        out /= np.linalg.norm(out, axis=1)[:, None]
        if trial % 3 == 0:  # duplicates, some samples 40 times over
            out = np.concatenate([out, np.repeat(out[:3], 40, axis=0), out[rng.integers(0, m, m)]])
        wi = np.array([np.sin(0.6), 0.0, np.cos(0.6)])
        got = specular_spacing(np.tile(wi, (out.shape[0], 1)), out)
        assert got == pytest.approx(_every_pair_spacing(wi, out), rel=1e-6, abs=1e-7), trial


def test_pooled_spacing_of_the_merl_grid_is_the_definition() -> None:
    """The MERL grid repeats no incidence, and its smallest half-vector angles are shared by tens of
    thousands of samples: the pooled search must find what sorting every angle finds (the
    definition, computed here directly: arctan2 over all samples, rounded, np.unique)."""
    wi, wo = merl_directions()
    h = wi + wo
    theta_h = np.arctan2(np.hypot(h[:, 0], h[:, 1]), h[:, 2])
    distinct = np.unique(np.round(theta_h / THETA_H_TOL))[:LOBE_NEAREST + 1] * THETA_H_TOL
    assert wi.shape[0] > 64 * THETA_H_POOL
    assert specular_spacing(wi, wo) == pytest.approx(2.0 * np.median(np.diff(distinct)), rel=1e-9)

# -- each warning fires on a case built for it ------------------------------------------------------

def test_needle_lobe_on_coarse_sampling_is_narrower_than_the_spacing() -> None:
    """Blinn-Phong n = 20,000 (half-width 0.8 deg) measured every 5 deg: the fit cannot see its
    width; the record says so with code and numbers."""
    wi, wo = gonio(5.0, 15.0)
    m = grey("blinn1977:classic", {"kd": [0.2], "ks": [50.0], "n": 2e4}, wi, wo)
    r = fit(m, "blinn1977:classic", NO_MCMC)
    narrow = [w for w in r.warnings if w.code == "lobe-narrower-than-spacing"]
    assert narrow, r.warnings
    p = narrow[0].params
    assert p["shape"] == "n" and p["spacing_deg"] == pytest.approx(5.0)
    assert p["hwhm_deg"] < 0.5 * p["spacing_deg"]
    assert "gaps between the measured directions" in narrow[0].explanation


def test_each_lobe_of_a_two_lobe_model_is_checked() -> None:
    """Ngan's two GGX lobes, a broad one (m1 = 0.3) and a needle (m2 = 0.005, half-width about
    0.3 deg) measured every 5 deg: the needle is flagged by its own parameter, the broad one not.
    The half-widths come from the same definition as the one-lobe models' (tested above against
    closed forms); here only which lobe is named is under test."""
    wi, wo = gonio(5.0, 15.0)
    params = {"kd": np.array([0.2]), "ks1": np.array([0.5]), "ks2": np.array([0.5]), "m1": 0.3,
              "m2": 0.005, "F0": np.array([0.9])}
    m = grey("ngan2005:ggx_schlick", params, wi, wo)
    prob = Problem(get_model("ngan2005:ggx_schlick"), prepare_data(m), get_metric("l2"))
    x = np.concatenate([np.atleast_1d(np.asarray(params[p.name], float)) for p in prob.model.params])
    narrow = [w for w in lobe_warnings(prob, x) if w.code == "lobe-narrower-than-spacing"]
    assert [w.params["shape"] for w in narrow] == ["m2"]
    assert narrow[0].params["spacing_deg"] == pytest.approx(5.0)
    switched_off = x.copy()
    switched_off[[i for i, e in enumerate(prob.layout.entries) if e.param.name == "ks2"]] = 0.0
    assert not [w for w in lobe_warnings(prob, switched_off) if w.code.startswith("lobe")]


def test_lobe_that_no_sample_lights() -> None:
    """Samples kept at least 10 deg off the mirror direction, and a lobe of half-width 0.2 deg."""
    wi, wo = gonio(5.0, 15.0)
    off = np.degrees(np.arccos(np.clip(np.sum(wo * wi * [-1, -1, 1], axis=1), -1, 1))) > 10.0
    m = grey("phong1975:classic", {"kd": [0.3], "ks": [0.0], "n": 10.0}, wi[off], wo[off])
    prob = Problem(get_model("phong1975:classic"), prepare_data(m), get_metric("l2"))
    x = np.array([0.3, 5.0, 2e5])  # kd, ks, n: a needle between the samples
    found = {w.code: w for w in lobe_warnings(prob, x)}
    assert "lobe-unlit" in found and found["lobe-unlit"].degenerate
    x[2] = 10.0  # half-width 21 deg: it reaches samples
    assert "lobe-unlit" not in {w.code for w in lobe_warnings(prob, x)}


def test_schlick_f0_that_only_near_normal_data_sees_is_undetermined() -> None:
    """Cook-Torrance measured only within 25 deg of the normal: Schlick's F hardly leaves F0 there,
    so F0 trades with ks and the error cannot tell F0 = 0.1 from 1."""
    wi, wo = gonio(2.5, 15.0, theta_i_deg=(5, 10, 15, 20, 25), max_o_deg=25.0)
    params = {"kd": [0.3], "ks": [0.5], "m": 0.15, "F0": [0.3]}
    r = fit(grey("cook_torrance1982:beckmann_schlick", params, wi, wo), "cook-torrance", NO_MCMC)
    und = [w for w in r.warnings if w.code == "undetermined" and w.params["labels"] == ["F0[v]"]]
    assert und and und[0].params["share"] >= 0.5, r.warnings


def test_identical_errors_and_extra_parameters_doing_nothing() -> None:
    same = select([Candidate("phong1975:classic", 2.827561, 7, 4000),
                         Candidate("blinn1977:classic", 2.827570, 7, 4000),
                         Candidate("cook_torrance1982:beckmann_schlick", 0.1648, 10, 4000)])
    assert {w.code for w in same.warnings["phong1975:classic"]} == {"identical-errors"}
    assert {w.code for w in same.warnings["blinn1977:classic"]} == {"identical-errors"}
    assert "cook_torrance1982:beckmann_schlick" not in same.warnings
    # a lobe model no better than Lambert: only the lobe model is flagged, Lambert is chosen
    dull = select([Candidate("lambert1760:default", 0.0019549, 3, 4000),
                         Candidate("blinn1977:classic", 0.0019549, 7, 4000)])
    assert dull.chosen == "lambert1760:default"
    assert [w.code for w in dull.warnings["blinn1977:classic"]] == ["no-better-than-simpler"]
    assert "lambert1760:default" not in dull.warnings
    # variants of one model may be reparameterisations of each other: not compared
    variants = select([Candidate("blinn1977:classic", 0.5, 7, 100),
                             Candidate("blinn1977:normalized", 0.5, 7, 100)])
    assert variants.warnings == {}


def test_selection_passes_over_degenerate_fits_and_says_so() -> None:
    cands = [Candidate("phong1975:classic", 0.100, 7, 4000, ("lobe-narrower-than-spacing",)),
             Candidate("cook_torrance1982:beckmann_schlick", 0.099, 10, 4000)]
    sel = select(cands)
    assert sel.chosen == "cook_torrance1982:beckmann_schlick"
    assert "Passed over as degenerate: phong1975:classic (lobe-narrower-than-spacing)" in sel.reason
    alone = select(cands[:1])
    assert alone.chosen == "phong1975:classic" and "WARNING" in alone.reason
    assert alone.degenerate == {"phong1975:classic": ["lobe-narrower-than-spacing"]}


# -- and not on a well-posed fit -------------------------------------------------------------------

def _problem(model_key: str, params: dict, wi, wo) -> Problem:
    m = grey(model_key, params, wi, wo)
    return Problem(get_model(model_key), prepare_data(m, None, 80.0, "auto"), get_metric("l2"))


def test_anisotropic_model_on_one_azimuth_is_flagged() -> None:
    """gonio() lights every sample from phi_i = 0 (as the Cornell and RGL isotropic files): an
    anisotropic model there gets ``anisotropy-unsampled``; the same directions turned to four
    incidence azimuths do not, nor does an isotropic model on the one-azimuth set."""
    p = {"kd": [0.1], "ks": [0.5], "alpha_u": 0.1, "alpha_v": 0.3, "rotation": 0.4, "F0": [0.04]}
    wi, wo = gonio(10.0, 30.0)
    (w,) = anisotropy_warnings(_problem("heitz2014:ggx_schlick", p, wi, wo))
    assert w.code == "anisotropy-unsampled" and w.degenerate
    iso = {"kd": [0.1], "ks": [0.5], "m": 0.2, "F0": [0.04]}
    assert anisotropy_warnings(_problem("walter2007:ggx_schlick", iso, wi, wo)) == []
    turns = [np.radians(a) for a in (0.0, 45.0, 90.0, 135.0)]
    c, s = np.cos(turns), np.sin(turns)
    def turned(w: np.ndarray) -> np.ndarray:
        return np.concatenate([np.column_stack([ci * w[:, 0] - si * w[:, 1], si * w[:, 0] + ci * w[:, 1],
                                                w[:, 2]]) for ci, si in zip(c, s, strict=True)])
    assert anisotropy_warnings(_problem("heitz2014:ggx_schlick", p, turned(wi), turned(wo))) == []


def test_selection_leaves_out_anisotropy_the_data_cannot_see() -> None:
    """A lower error from an anisotropy-unsampled fit does not win; the reason names it. Alone, it
    is still chosen (there is nothing else)."""
    cands = [Candidate("heitz2014:ggx_schlick", 0.05, 12, 4000, ("anisotropy-unsampled",)),
             Candidate("cook_torrance1982:beckmann_schlick", 0.12, 10, 4000),
             Candidate("lambert1760:default", 0.3, 3, 4000)]
    s = select(cands)
    assert s.chosen == "cook_torrance1982:beckmann_schlick" and s.best == "cook_torrance1982:beckmann_schlick"
    assert "Left out" in s.reason and "heitz2014:ggx_schlick (0.05)" in s.reason
    assert select(cands[:1]).chosen == "heitz2014:ggx_schlick"


def test_well_posed_blinn_phong_fit_has_none_of_them() -> None:
    """samples/blue_plastic.astm: Blinn-Phong n = 180 on the goniometer grid (2% noise)."""
    m = read_measurement(SAMPLES / "blue_plastic.astm")
    r = fit(m, "blinn1977:normalized", NO_MCMC)
    assert r.params["n"] == pytest.approx(180.0, rel=0.1)
    new = {"lobe-narrower-than-spacing", "lobe-unlit", "undetermined"}
    assert not codes(r) & new, r.warnings


# -- the Cornell files ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cayman():
    path = CORNELL / "cayman.astm"
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    return read_measurement(path, fmt="astm")


def test_cornell_needles_are_flagged(cayman) -> None:
    data = prepare_data(cayman)
    fits = {k: fit(data, k, NO_MCMC) for k in ("phong1975:classic", "blinn1977:classic",
                                               "cook_torrance1982:beckmann_schlick")}
    for key in ("phong1975:classic", "blinn1977:classic"):
        r = fits[key]
        assert r.params["n"] > 2000, (key, r.params)  # the needle of the issue
        assert {"lobe-narrower-than-spacing", "undetermined"} <= codes(r), (key, r.warnings)
    ct = fits["cook_torrance1982:beckmann_schlick"]
    assert "lobe-narrower-than-spacing" in codes(ct)
    assert any(w.code == "at-bound" and w.params["label"].startswith("F0") for w in ct.warnings)
    sel = select([Candidate.from_record(r.to_record()) for r in fits.values()])
    assert {w.code for w in sel.warnings["phong1975:classic"]} == {"identical-errors"}
    assert "WARNING" in sel.reason  # every model within the tolerance is degenerate: said


def test_fit_cli_lists_the_warnings_with_codes(tmp_path, capsys) -> None:
    from brdfdb.cli.main import main

    path = CORNELL / "acryl_blue.astm"
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    store = str(tmp_path / "s.sqlite")
    assert main(["ingest", str(path), "--store", store]) == 0
    assert main(["fit", "acryl_blue", "--models", "phong,blinn-phong", "--select", "--no-uncertainty",
                 "--store", store]) == 0
    out = capsys.readouterr().out
    assert "[lobe-narrower-than-spacing]" in out and "[identical-errors]" in out
    assert main(["fits", "acryl_blue", "--json", "--store", store]) == 0
    records = json.loads(capsys.readouterr().out)
    for rec in records:  # stored as dicts with a code, and read back as FitWarnings
        assert all(set(w) == {"code", "params", "text"} for w in rec["warnings"])
        assert "identical-errors" in {w.code for w in load_warnings(rec["warnings"])}


# -- the type -------------------------------------------------------------------------------------

def test_fit_warning_round_trips_through_json_and_old_records_load() -> None:
    w = FitWarning("at-bound", {"label": "kd[R]", "side": "lower", "bound": 0.0},
                   "kd[R] at its lower bound 0")
    assert FitWarning.from_dict(json.loads(json.dumps(w.to_dict()))) == w
    old = load_warnings(["kd[R] at its lower bound 0", "a sentence nobody wrote"])
    assert old[0] == w and old[1].code == "legacy" and old[1].text == "a sentence nobody wrote"


def test_advice_names_only_options_the_cli_has() -> None:
    import re

    from brdfdb.cli.main import cli

    options = {opt for cmd in cli.commands.values() for p in cmd.params for opt in getattr(p, "opts", [])}
    for kind in kinds().values():
        for opt in re.findall(r"--[a-z][a-z-]*", kind.advice):
            assert opt in options, (kind.code, opt)


def test_records_with_string_warnings_still_load_and_show(tmp_path, capsys) -> None:
    """A store written before warnings had codes: its sentences show, with codes where known."""
    import sqlite3

    from brdfdb.cli.main import main
    from brdfdb.store import Store

    m = read_measurement(SAMPLES / "matte_clay.astm")
    record = fit(m, "lambert", NO_MCMC).to_record().to_json()
    record["warnings"] = ["kd[R] at its lower bound 0", "a sentence from a future version"]
    path = tmp_path / "old.sqlite"
    with Store(path) as store:
        store.ingest(m)
        fit_id = store.save_fit(m.name, record, {})
    with sqlite3.connect(path) as conn:  # the record as such a store holds it: plain sentences
        conn.execute("UPDATE fits SET record = ? WHERE id = ?", (json.dumps(record), fit_id))
    assert main(["fits", m.name, "--store", str(path)]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "[at-bound]" in out and "[legacy]" in out


def test_posterior_interval_over_most_of_the_range_is_a_warning() -> None:
    """95% intervals of n from 1e-2 to 1e5 (7 of its 9 decades) and of kd from 0.4 to 0.45."""
    from brdfdb.fit.diagnostics import posterior_warnings
    from brdfdb.fit.result import ParamEstimate

    wi, wo = gonio(5.0, 15.0)
    m = grey("phong1975:classic", {"kd": [0.42], "ks": [0.0], "n": 10.0}, wi, wo)
    prob = Problem(get_model("phong1975:classic"), prepare_data(m), get_metric("l2"))

    def est(label: str, lo: float, hi: float) -> ParamEstimate:
        p = {"2.5": lo, "16": lo, "50": (lo + hi) / 2, "84": hi, "97.5": hi}
        return ParamEstimate(label, label, None, "1", (lo + hi) / 2, 0.0, 1e6, percentiles=p)

    found = posterior_warnings(prob, [est("kd[v]", 0.4, 0.45), est("ks[v]", 0.0, 1e-3), est("n", 1e-2, 1e5)])
    assert [(w.code, w.params["label"]) for w in found] == [("unresolved", "n")]
    assert found[0].params["share"] == pytest.approx(7.0 / 9.0)


def test_a_best_fit_outside_its_own_interval_is_flagged() -> None:
    """The posterior's 95% interval must hold the best-fit value, or the record says why not (the
    demo's blue_plastic Cook-Torrance had m = 0.131 against an interval 0.101-0.104, silently).
    Reference: the interval is given here, so the check alone is tested; the reading follows."""
    from brdfdb.fit.diagnostics import posterior_warnings
    from brdfdb.reports.words import param_rows

    wi, wo = gonio(5.0, 15.0)
    m = grey("lambert1760:default", {"kd": [0.5]}, wi, wo)
    r = fit(m, "lambert1760:default", FitOptions(uncertainty=False))
    prob = Problem(get_model("lambert1760:default"), prepare_data(m), get_metric("l2"))
    (est,) = r.estimates
    v = est.value
    inside = {"2.5": v * 0.99, "16": v, "50": v, "84": v, "97.5": v * 1.01}
    est.percentiles = inside
    assert "optimum-outside-interval" not in {w.code for w in posterior_warnings(prob, r.estimates)}
    est.percentiles = {k: v * 1.1 for k, v in inside.items()}  # centred 10% above the optimum
    (w,) = [w for w in posterior_warnings(prob, r.estimates) if w.code == "optimum-outside-interval"]
    assert w.names(est.label) and "outside the 95% interval" in w.text
    record = replace(r.to_record(), estimates=list(r.estimates), warnings=[w])
    assert param_rows(record, log_params=set())[0].note.startswith("the best fit lies outside")
