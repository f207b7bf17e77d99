"""Cook-Torrance 1982: analytic cases, the factor-4 relation, energy, reciprocity, frozen values.

References: the published form (Cook & Torrance, ACM TOG 1(1) 1982) and Walter 2007 eq. (20);
analytic values hand-derived in each test; frozen values from the 50-digit mpmath reference
(``reference_mp``) over the shared 20-angle sweep (regenerate: ``BRDFDB_REGEN_REFERENCE=1``).
The frozen values and every variant are also checked against the paper's equations written
independently in ``tests/models/paper_forms.py``.
"""

from __future__ import annotations

import warnings

import mpmath
import numpy as np
import paper_forms
import pytest

from brdfdb.geometry import mirror, spherical_to_vector
from brdfdb.models import get_model
from brdfdb.models.cook_torrance1982 import VARIANTS
from brdfdb.models.distributions import gaussian_norm
from brdfdb.models.fresnel import normal_incidence

KEYS = [cls().key for cls in VARIANTS]
CONDUCTOR = {"kd": [0.05, 0.1, 0.2], "ks": [1.0, 0.8, 0.6], "m": 0.25, "eta": [0.2, 1.5, 3.0],
             "kappa": [3.0, 0.0, 8.0]}
SCHLICK = {"kd": [0.05, 0.1, 0.2], "ks": [1.0, 0.8, 0.6], "m": 0.25, "F0": [0.9, 0.04, 0.5]}
Z = np.array([0.0, 0.0, 1.0])


def _params(key: str) -> dict:
    return dict(SCHLICK if key.endswith("_schlick") else CONDUCTOR)


def test_variant_scheme() -> None:
    assert KEYS == ["cook_torrance1982:beckmann", "cook_torrance1982:beckmann_schlick",
                    "cook_torrance1982:gaussian", "cook_torrance1982:gaussian_schlick",
                    "cook_torrance1982:walter_beckmann", "cook_torrance1982:walter_beckmann_schlick",
                    "cook_torrance1982:walter_gaussian", "cook_torrance1982:walter_gaussian_schlick"]
    assert get_model("cook_torrance1982").key == "cook_torrance1982:beckmann"


@pytest.mark.parametrize("key", KEYS)
def test_reciprocity(key: str, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), _params(key), rng)


@pytest.mark.parametrize("key", KEYS)
def test_shapes_agree(key: str, physics, rng) -> None:
    physics.assert_shapes_agree(get_model(key), _params(key), rng, channels=3)


@pytest.mark.parametrize("m", [1e-4, 0.05, 0.3, 1.0])
def test_normal_incidence_analytic(m: float) -> None:
    """wi = wo = +z: H = N, tan = 0, G = 1, cos_d = 1, so F = F(1) = ((eta-1)^2 + k^2)/((eta+1)^2 + k^2).
    Published: F (pi D_n(0)) / pi = F / (pi m^2) (D_ct(0) = 1/m^2); Walter form: a quarter of it.
    Gaussian: D_n(0) = c(m)."""
    p = {**CONDUCTOR, "m": m}
    f0 = normal_incidence(np.array(p["eta"]), np.array(p["kappa"]))
    diffuse = np.array(p["kd"]) / np.pi
    for key, d0 in (("beckmann", 1 / (np.pi * m * m)), ("gaussian", gaussian_norm(m))):
        published = get_model(f"cook_torrance1982:{key}").eval(p, Z, Z)
        walter = get_model(f"cook_torrance1982:walter_{key}").eval(p, Z, Z)
        np.testing.assert_allclose(published, diffuse + np.array(p["ks"]) * f0 * d0, rtol=1e-13)
        np.testing.assert_allclose(walter, diffuse + np.array(p["ks"]) * f0 * d0 / 4, rtol=1e-13)
    if m == 1e-4:  # the sharpest peak: huge but finite
        assert 1e6 < published[0] < 1e9


@pytest.mark.parametrize("dist", ["beckmann", "gaussian", "beckmann_schlick", "gaussian_schlick"])
def test_published_is_four_times_walter(dist: str, physics, rng) -> None:
    """The published specular term (pi in the denominator, D without 1/pi) = 4 x Walter 2007's."""
    p = {**_params(dist), "kd": 0.0}
    wi, wo = physics.hemisphere(rng, 3000), physics.hemisphere(rng, 3000)
    published = get_model(f"cook_torrance1982:{dist}").eval(p, wi, wo)
    walter = get_model(f"cook_torrance1982:walter_{dist}").eval(p, wi, wo)
    np.testing.assert_allclose(published, 4 * walter, rtol=1e-14, atol=1e-300)


def test_index_one_leaves_only_the_diffuse_term(physics, rng) -> None:
    """eta = 1, kappa = 0: F = 0, so f = kd / pi exactly."""
    wi, wo = physics.hemisphere(rng, 500), physics.hemisphere(rng, 500)
    p = {**CONDUCTOR, "eta": 1.0, "kappa": 0.0}
    f = get_model("cook_torrance1982:beckmann").eval(p, wi, wo)
    np.testing.assert_array_equal(f, np.broadcast_to(np.array(p["kd"]) / np.pi, f.shape))


def test_vgroove_makes_the_walter_form_energy_conserving(physics, rng) -> None:
    """V-groove G satisfies the projected-area condition (Heitz 2014, V-cavities), so with
    normalised D, ks = 1 and F <= 1 (Schlick F0 = 1: F = 1) the albedo is <= 1; the published
    form, 4 x larger, exceeds 1."""
    for key in ("walter_beckmann_schlick", "walter_gaussian_schlick"):
        model = get_model(f"cook_torrance1982:{key}")
        for m in (0.2, 0.5, 1.0):
            for theta in (0.0, 0.6, 1.2):
                wi = spherical_to_vector(theta, 0.3)
                mean, err = physics.directional_albedo(model, {"kd": 0, "ks": 1, "m": m, "F0": 1}, wi, rng)
                assert 0.3 < mean[0] <= 1.0 + 4 * err[0] + 1e-3, (key, m, theta)
    published = get_model("cook_torrance1982:beckmann_schlick")
    mean, _ = physics.directional_albedo(published, {"kd": 0, "ks": 1, "m": 0.5, "F0": 1}, Z, rng)
    assert mean[0] > 2.0


EXTREME_FRESNEL = ({"eta": 1.0, "kappa": 0.0}, {"eta": 10.0, "kappa": 20.0}, {"F0": 0.0}, {"F0": 1.0})


def test_extreme_inputs_are_finite_without_warnings() -> None:
    """Grazing, degenerate and sharp-peak inputs: finite, >= 0, 0 below the horizon, no warnings."""
    t = np.radians([0.0, 1e-6, 45.0, 89.999, 90.0, 120.0])
    w = spherical_to_vector(t, 0.0)
    wi = np.repeat(w, len(t), axis=0)
    wo = np.tile(w, (len(t), 1))
    wi = np.vstack([wi, w, w, w])
    wo = np.vstack([wo, -w, mirror(w), w])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for key in KEYS:
            model = get_model(key)
            for m in (1e-4, 1.0):
                for extra in EXTREME_FRESNEL:
                    p = {**model.defaults(), "m": m, "kd": 1.0, "ks": 1.0}
                    p.update({k: v for k, v in extra.items() if k in p})
                    f = model.eval(p, wi, wo)
                    assert np.all(np.isfinite(f)) and np.all(f >= 0)
                    below = (wi[:, 2] <= 1e-12) | (wo[:, 2] <= 1e-12)
                    assert np.all(f[below] == 0)


FROZEN = {
    "cook_torrance1982:beckmann": [
        (4.7186086786950011, 1.948056503444799e-1, 2.6610706484964899),
        (4.305654113529651, 1.8049805029744375e-1, 2.4329846911533959),
        (6.0222143418443748e-1, 5.2375133270334848e-2, 3.8740852269879055e-1),
        (4.8647921973960306, 1.9993778203923953e-1, 2.7417859200002557),
        (4.8721640035141535, 2.0022415998797272e-1, 2.7458457386433356),
        (5.3410916103489176, 2.1762401952069862e-1, 3.0044144115833366),
        (6.2832259901822102, 2.5740218603134313e-1, 3.5222039693286297),
        (6.1949260129471673, 2.5755870119087471e-1, 3.4723070026803407),
        (1.5919072985880722e-2, 3.1831112893728023e-2, 6.3663953727852405e-2),
        (3.962392957732222, 2.0399332804627096e-1, 2.2314382565625158),
        (9.4004000895635643, 4.41222613736807e-1, 5.2185027910609501),
        (8.8687528946807738, 4.4060565034905896e-1, 4.9192670840038805),
        (2.9579930966656722e-1, 4.1676730352649733e-2, 2.1819416636662707e-1),
        (1.8725632475291934e+1, 1.4853484235587313, 1.0145986502309535e+1),
        (1.9034771626033295e+1, 1.5496711135313288, 1.0300571002040383e+1),
        (1.6640265361051193e-2, 3.185731978900672e-2, 6.4061847360322802e-2),
        (7.0359441564572384e+1, 1.5423726472746592e+1, 3.5121266371878127e+1),
        (1.6589254183021411e+4, 1.2095055818223979e+4, 9.0804355972545915e+3),
        (1.5919648172711964e-2, 3.1831165855887948e-2, 6.3664260209992801e-2),
        (0.0, 0.0, 0.0),
    ],
    "cook_torrance1982:gaussian": [
        (4.9178392611844466, 2.0171010604967429e-1, 2.7711104112980255),
        (4.4224529526064332, 1.8454588205466782e-1, 2.4974954147540806),
        (6.0372600908415147e-1, 5.2427853535092874e-2, 3.8823931920457886e-1),
        (5.0702158752968167, 2.0705966157943009e-1, 2.8552452021978008),
        (5.0741032614947321, 2.0722651829210722e-1, 2.8573800222615097),
        (5.5666938127167168, 2.2549518021900878e-1, 3.1290000048764365),
        (6.548741913032719, 2.6695855709179026e-1, 3.6687258257696347),
        (6.3947708185269807, 2.648593055023511e-1, 3.5825511915105171),
        (1.6344121148315046e-2, 3.1845873380150008e-2, 6.3898706397674452e-2),
        (3.7885306890945059, 1.9640870728400075e-1, 2.135936760528202),
        (9.7979757465261699, 4.5856657574765155e-1, 5.4368887026463539),
        (9.0566277270017389, 4.4928066238830495e-1, 5.0223126900614824),
        (3.2596895745060798e-1, 4.2738037023477731e-2, 2.3485172733131478e-1),
        (1.9518273556940703e+1, 1.5469269943622084, 1.0573126294173336e+1),
        (1.9800048437461918e+1, 1.6107456515060007, 1.0712481636577395e+1),
        (2.1671905205073811e-2, 3.2040120919004304e-2, 6.6837899799219401e-2),
        (7.3339559791266857e+1, 1.6075807351231551e+1, 3.6606489130492168e+1),
        (1.7292060739500446e+4, 1.2607464044684841e+4, 9.465127457632124e+3),
        (1.641301267852487e-2, 3.1852216787269705e-2, 6.3935414511433296e-2),
        (0.0, 0.0, 0.0),
    ],
}


@pytest.mark.parametrize("key", sorted(FROZEN))
def test_frozen_values_over_angle_sweep(key: str, physics) -> None:
    """20 angle triples: the float model and the mpmath reference against the frozen table."""
    model = get_model(key)
    wi, wo = physics.sweep_directions()

    def regenerate() -> list[list[str]]:
        with mpmath.workdps(50):
            return [[mpmath.nstr(x, 17) for x in model.reference_mp(CONDUCTOR, wi[i], wo[i])]
                    for i in range(len(wi))]

    physics.check_frozen(model.eval(CONDUCTOR, wi, wo), FROZEN[key], regenerate, rtol=1e-12)
    with mpmath.workdps(50):
        ref = [[float(x) for x in model.reference_mp(CONDUCTOR, wi[i], wo[i])] for i in range(len(wi))]
    np.testing.assert_allclose(ref, FROZEN[key], rtol=1e-15)


def _paper(key: str, p: dict, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Cook & Torrance 1982 from the paper's equations (tests/models/paper_forms.py), per channel."""
    model = get_model(key)
    cols = []
    for c in range(3):
        fres = (("schlick", p["F0"][c], 0.0) if model.fresnel == "schlick"
                else ("conductor", p["eta"][c], p["kappa"][c]))
        cols.append(paper_forms.cook_torrance(wi, wo, kd=p["kd"][c], ks=p["ks"][c], m=p["m"],
                                              dist=model.distribution, fresnel=fres,
                                              published=model.normalization == "cook_torrance1982"))
    return np.column_stack(cols)


@pytest.mark.parametrize("key", sorted(FROZEN))
def test_frozen_values_match_the_paper(key: str, physics) -> None:
    """The frozen table (from the project's mpmath code) against the paper's equations, written
    independently: angles by arccos, the published D without 1/pi, the Gaussian's c by quadrature."""
    wi, wo = physics.sweep_directions()
    above = (wi[:, 2] > 1e-12) & (wo[:, 2] > 1e-12)
    np.testing.assert_allclose(_paper(key, CONDUCTOR, wi[above], wo[above]), np.array(FROZEN[key])[above],
                               rtol=1e-9)
    assert np.all(np.array(FROZEN[key])[~above] == 0.0)


@pytest.mark.parametrize("key", KEYS)
def test_every_variant_matches_the_paper(key: str, physics, rng) -> None:
    """Random pairs, a rough and a smooth surface, both Fresnel forms, both normalisations."""
    wi, wo = physics.hemisphere(rng, 400), physics.hemisphere(rng, 400)
    for m in (0.08, 0.25, 0.6):
        p = {**_params(key), "m": m}
        np.testing.assert_allclose(get_model(key).eval(p, wi, wo), _paper(key, p, wi, wo), rtol=1e-9)


def test_conductor_fresnel_at_real_index_is_the_papers() -> None:
    """kappa = 0: the complex-index Fresnel of the model is Cook & Torrance's real-index formula
    (to 1e-9: the paper's form cancels as n -> 1, the model's does not, see models/fresnel.py)."""
    from brdfdb.models.fresnel import fresnel_conductor

    c = np.linspace(0.0, 1.0, 101)
    for n in (1.0001, 1.33, 1.5, 2.4, 9.0):
        np.testing.assert_allclose(fresnel_conductor(c, n, 0.0), paper_forms.fresnel_cook_torrance(c, n),
                                   rtol=1e-9, atol=1e-300)
