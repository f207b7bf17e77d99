"""Walter 2007 microfacet model: analytic cases, energy, reciprocity, masking forms, frozen values.

References: Walter et al., EGSR 2007, eq. (20), (23), (25), (27), (33), (34); analytic values
hand-derived in each test; energy by importance-sampled Monte Carlo (h drawn from D cos theta_h,
the inverse CDFs of Walter eq. 28 and 35); frozen values from the 50-digit mpmath reference over
the shared 20-angle sweep (regenerate: ``BRDFDB_REGEN_REFERENCE=1``). The Mitsuba 3 comparison is
in test_mitsuba_crosscheck.py; the frozen values and every variant are also checked against the
paper's equations written independently in ``tests/models/paper_forms.py``.
"""

from __future__ import annotations

import warnings

import mpmath
import numpy as np
import paper_forms
import pytest

from brdfdb.geometry import mirror, spherical_to_vector
from brdfdb.models import get_model
from brdfdb.models.distributions import DISTRIBUTIONS
from brdfdb.models.fresnel import normal_incidence
from brdfdb.models.walter2007 import VARIANTS

KEYS = [cls().key for cls in VARIANTS]
CONDUCTOR = {"kd": [0.05, 0.1, 0.2], "ks": [1.0, 0.8, 0.6], "m": 0.25, "eta": [0.2, 1.5, 3.0],
             "kappa": [3.0, 0.0, 8.0]}
SCHLICK = {"kd": [0.05, 0.1, 0.2], "ks": [1.0, 0.8, 0.6], "m": 0.25, "F0": [0.9, 0.04, 0.5]}
DIELECTRIC = {"kd": [0.05, 0.1, 0.2], "ks": [1.0, 0.8, 0.6], "m": 0.25, "eta": 1.5}
Z = np.array([0.0, 0.0, 1.0])


def _params(key: str) -> dict:
    fresnel = key.rsplit("_", 1)[1]
    return dict({"conductor": CONDUCTOR, "schlick": SCHLICK, "dielectric": DIELECTRIC}[fresnel])


def test_variant_scheme() -> None:
    stems = ("ggx", "beckmann", "beckmann_exact")
    assert [f"walter2007:{s}_{f}" for s in stems for f in ("conductor", "schlick", "dielectric")] == KEYS
    assert get_model("walter2007").key == "walter2007:ggx_conductor"


@pytest.mark.parametrize("key", KEYS)
def test_reciprocity(key: str, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), _params(key), rng)


@pytest.mark.parametrize("key", KEYS)
def test_shapes_agree(key: str, physics, rng) -> None:
    physics.assert_shapes_agree(get_model(key), _params(key), rng, channels=3)


@pytest.mark.parametrize("key", KEYS)
def test_lobes_reproduce_eval(key: str, physics, rng) -> None:
    """The fitter's split f = kd * lobes["kd"] + ks * lobes["ks"] equals eval."""
    model, p = get_model(key), _params(key)
    wi, wo = physics.hemisphere(rng, 1000), physics.hemisphere(rng, 1000)
    geom = model.prepare(wi, wo)
    lobes = model.lobes(p, geom)
    assert lobes["kd"].shape == (1000, 1) and lobes["ks"].shape[0] == 1000
    np.testing.assert_allclose(lobes["kd"] * p["kd"] + lobes["ks"] * p["ks"], model.eval(p, wi, wo),
                               rtol=1e-13, atol=1e-300)


@pytest.mark.parametrize("stem", ["ggx", "beckmann", "beckmann_exact"])
@pytest.mark.parametrize("m", [1e-4, 0.05, 0.3, 1.0])
def test_normal_incidence_analytic(stem: str, m: float) -> None:
    """wi = wo = +z: tan theta_h = 0, D(0) = 1/(pi m^2) for both D, G1(+z) = 1, F = F(1):
    f = kd/pi + ks F(1) / (4 pi m^2)."""
    p = CONDUCTOR | {"m": m}
    f0 = normal_incidence(np.array(p["eta"]), np.array(p["kappa"]))
    f = get_model(f"walter2007:{stem}_conductor").eval(p, Z, Z)
    expected = np.array(p["kd"]) / np.pi + np.array(p["ks"]) * f0 / (4 * np.pi * m * m)
    np.testing.assert_allclose(f, expected, rtol=1e-13)


def test_dielectric_equals_conductor_without_absorption(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 1000), physics.hemisphere(rng, 1000)
    for stem in ("ggx", "beckmann"):
        a = get_model(f"walter2007:{stem}_dielectric").eval(DIELECTRIC, wi, wo)
        b = get_model(f"walter2007:{stem}_conductor").eval(DIELECTRIC | {"eta": [1.5] * 3, "kappa": 0.0},
                                                          wi, wo)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)


def test_rational_and_exact_masking_differ_by_at_most_0p63_percent(physics, rng) -> None:
    """Same D and F, so the ratio of the two Beckmann variants is the ratio of G1(i) G1(o):
    measured up to 0.63 % (and more than 0.1 % somewhere, or the variants would be the same)."""
    wi, wo = physics.hemisphere(rng, 20_000), physics.hemisphere(rng, 20_000)
    for m in (0.05, 0.3, 1.0):
        p = CONDUCTOR | {"kd": 0.0, "m": m}
        rational = get_model("walter2007:beckmann_conductor").eval(p, wi, wo)
        exact = get_model("walter2007:beckmann_exact_conductor").eval(p, wi, wo)
        ok = exact > 1e-250
        rel = np.abs(rational[ok] / exact[ok] - 1)
        assert 1e-3 < rel.max() <= 0.0063, m


def _importance_albedo(key: str, p: dict, wi: np.ndarray, rng: np.random.Generator,
                       n: int = 100_000) -> tuple[float, float]:
    """int f cos(theta_o) d omega_o, sampling h from D cos(theta_h) (pdf_o = D cos_h / (4 wi.h))."""
    m, dist = p["m"], ("ggx" if key.startswith("walter2007:ggx") else "beckmann")
    u, phi = rng.random(n), 2 * np.pi * rng.random(n)
    tan2 = m * m * u / (1 - u) if dist == "ggx" else -m * m * np.log1p(-u)
    cos_h = 1 / np.sqrt(1 + tan2)
    sin_h = np.sqrt(tan2) * cos_h
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)
    wi = np.broadcast_to(wi, h.shape)
    d = np.einsum("ij,ij->i", wi, h)
    wo = 2 * d[:, None] * h - wi
    pdf = DISTRIBUTIONS[dist](tan2, m) * cos_h / (4 * np.abs(d))
    f = get_model(key).eval(p, wi, wo)[:, 0]
    w = np.where((wo[:, 2] > 0) & (d > 0), f * np.clip(wo[:, 2], 0, None) / pdf, 0.0)
    return float(w.mean()), float(w.std(ddof=1) / np.sqrt(n))


@pytest.mark.parametrize("stem", ["ggx", "beckmann", "beckmann_exact"])
def test_energy_conservation(stem: str, rng) -> None:
    """ks = 1, kd = 0, F = 1 (Schlick F0 = 1): the albedo is <= 1 at every incidence and
    roughness (separable Smith loses the multiple-scattering energy, never adds); close to 1
    for a smooth surface at normal incidence."""
    key = f"walter2007:{stem}_schlick"
    for m in (0.01, 0.1, 0.5, 1.0):
        for theta in (0.0, 0.8, 1.3, 1.55):
            mean, err = _importance_albedo(key, {"kd": 0.0, "ks": 1.0, "m": m, "F0": 1.0},
                                           spherical_to_vector(theta, 0.4), rng)
            assert mean <= 1.0 + 4 * err + 1e-9, (m, theta, mean, err)
            if m == 0.01 and theta == 0.0:
                assert mean > 0.99


def test_importance_and_cosine_sampling_agree(physics, rng) -> None:
    """Two estimators of the same albedo (checks D's sampling density against the model)."""
    p = {"kd": 0.0, "ks": 1.0, "m": 0.5, "F0": 1.0}
    wi = spherical_to_vector(0.7, 0.0)
    for key in ("walter2007:ggx_schlick", "walter2007:beckmann_schlick"):
        a, ea = _importance_albedo(key, p, wi, rng)
        b, eb = physics.directional_albedo(get_model(key), p, wi, rng)
        assert abs(a - b[0]) <= 4 * np.hypot(ea, eb[0])


def test_extreme_inputs_are_finite_without_warnings() -> None:
    t = np.radians([0.0, 1e-6, 45.0, 89.999, 90.0, 120.0])
    w = spherical_to_vector(t, 0.0)
    wi = np.vstack([np.repeat(w, len(t), axis=0), w, w, w])
    wo = np.vstack([np.tile(w, (len(t), 1)), -w, mirror(w), w])
    below = (wi[:, 2] <= 1e-12) | (wo[:, 2] <= 1e-12)
    extremes = ({"eta": 1.0, "kappa": 0.0}, {"eta": 10.0, "kappa": 20.0}, {"eta": 0.01, "kappa": 0.0},
                {"F0": 0.0}, {"F0": 1.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for key in KEYS:
            model = get_model(key)
            for m in (1e-4, 1.0):
                for extra in extremes:
                    p = model.defaults() | {"m": m, "kd": 1.0, "ks": 1.0}
                    p.update({k: v for k, v in extra.items() if k in p and model.param(k).lower <= v})
                    f = model.eval(p, wi, wo)
                    assert np.all(np.isfinite(f)) and np.all(f >= 0)
                    assert np.all(f[below] == 0)


FROZEN = {
    ("walter2007:beckmann_conductor", "conductor"): [
        (1.1915887904056424, 7.2574654049904277e-2, 7.1301414505169108e-1),
        (1.0883501491143049, 6.8997754038145239e-2, 6.5599265571591757e-1),
        (1.6249197927800152e-1, 3.6967024781368014e-2, 1.4459861360226624e-1),
        (1.2281346700808998, 7.3857686973594184e-2, 7.3319296292763253e-1),
        (1.2299776216104305, 7.3929281460777481e-2, 7.3420791758840252e-1),
        (1.3472095233191216, 7.8279246343958956e-2, 7.9885008582340276e-1),
        (1.5827431182774447, 8.8223787971620084e-2, 9.2829747525972602e-1),
        (1.560668123968684, 8.8262916761502978e-2, 9.1582323359765379e-1),
        (1.5916716450007558e-2, 3.1831031059200003e-2, 6.3662652221019419e-2),
        (1.0025348601649476, 7.4871573475352042e-2, 6.0560604706819756e-1),
        (2.3620366431227832, 1.3417889489798605e-1, 1.3523721806928061),
        (2.2291248444020856, 1.3402465405104904e-1, 1.2775632539285387),
        (8.5886448148533956e-2, 3.4292424051946735e-2, 1.0229502451922537e-1),
        (4.6933447395548757, 3.9521034735346713e-1, 2.5842431085049524),
        (4.7706295272402158, 4.112910198466165e-1, 2.6228892334376643),
        (1.6205220997096645e-2, 3.1841514484216385e-2, 6.3821825020683579e-2),
        (1.7026701516636437e+1, 3.753967980969329, 8.541448635485412),
        (2.003137415912103e+2, 1.4606668636683612e+2, 1.0969972419159205e+2),
        (1.5922145675969108e-2, 3.1831272419633561e-2, 6.3665632843700855e-2),
        (0.0, 0.0, 0.0),
    ],
    ("walter2007:ggx_conductor", "conductor"): [
        (1.1915887904056424, 7.2574654049904277e-2, 7.1301414505169108e-1),
        (9.7752592073103233e-1, 6.5156981007646527e-2, 5.9478184898184928e-1),
        (1.7612950474598306e-1, 3.7444883313670377e-2, 1.5212898547577811e-1),
        (1.2269583062594801, 7.3816903352556909e-2, 7.3254323551477851e-1),
        (1.2213034255539238, 7.3628498792784254e-2, 7.2941702030175843e-1),
        (1.3417265574619767, 7.8087948099030584e-2, 7.9582219625872312e-1),
        (1.5666314602657394, 8.7643901911658364e-2, 9.1940644523458218e-1),
        (1.4329179168617877, 8.359602682112808e-2, 8.4534995852540234e-1),
        (5.1694770321557423e-2, 3.3073481974295143e-2, 8.3422750980841938e-2),
        (6.5767162076852241e-1, 5.9827154084275078e-2, 4.1617474867517917e-1),
        (2.2914645770239532, 1.3110023751036827e-1, 1.3136073702282964),
        (1.8566015007785501, 1.1682360348503493e-1, 1.0732416146750628),
        (1.3758994071572396e-1, 3.6111247458817649e-2, 1.3084206244589399e-1),
        (4.3003060286924352, 3.6467602022143641e-1, 2.3724417307578036),
        (4.2863469437947801, 3.7264182181604331e-1, 2.3622238856011864),
        (8.194533880764385e-2, 3.4229874580422085e-2, 1.0009191191852057e-1),
        (1.2564158918739789e+1, 2.7775172242687529, 6.3174194784165947),
        (7.0354467354541403e+1, 5.1314865101294654e+1, 3.8564538387574321e+1),
        (1.3710954206568845e-1, 3.7002109672164207e-2, 1.3027051305757695e-1),
        (0.0, 0.0, 0.0),
    ],
    ("walter2007:beckmann_exact_conductor", "conductor"): [
        (1.1915887904056424, 7.2574654049904277e-2, 7.1301414505169108e-1),
        (1.0883501491143049, 6.8997754038145239e-2, 6.5599265571591757e-1),
        (1.6249197924461613e-1, 3.6967024780198191e-2, 1.4459861358383149e-1),
        (1.2281346700808998, 7.3857686973594184e-2, 7.3319296292763253e-1),
        (1.2299776216104305, 7.3929281460777481e-2, 7.3420791758840252e-1),
        (1.3472095233191216, 7.8279246343958956e-2, 7.9885008582340276e-1),
        (1.5827431182774447, 8.8223787971620084e-2, 9.2829747525972602e-1),
        (1.560668123968684, 8.8262916761502978e-2, 9.1582323359765378e-1),
        (1.5916716395845245e-2, 3.1831031057319129e-2, 6.3662652191105755e-2),
        (1.0024911355907714, 7.4869666021160187e-2, 6.0558202942319607e-1),
        (2.3620366420540419, 1.3417889485136295e-1, 1.352372180105753),
        (2.2291247498135366, 1.3402464968347734e-1, 1.2775632020486023),
        (8.5886448132596832e-2, 3.4292424051386099e-2, 1.0229502451042601e-1),
        (4.6929301641326173, 3.9517813988582009e-1, 2.5840197013870587),
        (4.7700628768052097, 4.1124579710760976e-1, 2.6225842335516645),
        (1.6204394972294108e-2, 3.1841484474463702e-2, 6.3821369286919089e-2),
        (1.6963708058632989e+1, 3.7401843568614842, 8.5100541368938935),
        (1.9946892699558278e+2, 1.4545074170234342e+2, 1.0923730207064e+2),
        (1.5922131634105802e-2, 3.1831271820493782e-2, 6.3665625126259509e-2),
        (0.0, 0.0, 0.0),
    ],
    ("walter2007:ggx_dielectric", "dielectric"): [
        (6.6845076098596042e-2, 7.2574654049904277e-2, 9.4219726310402041e-2),
        (5.7572984795773855e-2, 6.5156981007646527e-2, 8.8656471528708729e-2),
        (2.2932862678303669e-2, 3.7444883313670377e-2, 6.7872398258226619e-2),
        (6.8397887726911831e-2, 7.3816903352556909e-2, 9.5151413287391515e-2),
        (6.8162382027196013e-2, 7.3628498792784254e-2, 9.5010109867562024e-2),
        (7.3736693660003926e-2, 7.8087948099030584e-2, 9.8354696847246771e-2),
        (8.568163592578865e-2, 8.7643901911658364e-2, 1.0552166220671761e-1),
        (8.0621792062625794e-2, 8.359602682112808e-2, 1.0248575588881989e-1),
        (1.7468611004084627e-2, 3.3073481974295143e-2, 6.4593847253695193e-2),
        (5.0910701141559543e-2, 5.9827154084275078e-2, 8.4659101336180142e-2),
        (1.4000205542417603e-1, 1.3110023751036827e-1, 1.3811391390575003e-1),
        (1.2215626289250935e-1, 1.1682360348503493e-1, 1.2740643838675002e-1),
        (2.126581785973776e-2, 3.6111247458817649e-2, 6.6872171367087073e-2),
        (4.3197178381301119e-1, 3.6467602022143641e-1, 3.1329575093905112e-1),
        (4.4192903580626981e-1, 3.7264182181604331e-1, 3.192701021350063e-1),
        (1.8914101761743304e-2, 3.4229874580422085e-2, 6.54611417082904e-2),
        (3.4480232888721566, 2.7775172242687529, 2.1229266539745383),
        (6.411970813515453e+1, 5.1314865101294654e+1, 3.8525937561743961e+1),
        (2.2379395626420957e-2, 3.7002109672164207e-2, 6.7540318027096991e-2),
        (0.0, 0.0, 0.0),
    ],
}


@pytest.mark.parametrize(("key", "fresnel"), sorted(FROZEN))
def test_frozen_values_over_angle_sweep(key: str, fresnel: str, physics) -> None:
    """20 angle triples: the float model and the mpmath reference against the frozen table."""
    model = get_model(key)
    p = DIELECTRIC if fresnel == "dielectric" else CONDUCTOR
    wi, wo = physics.sweep_directions()

    def regenerate() -> list[list[str]]:
        with mpmath.workdps(50):
            return [[mpmath.nstr(x, 17) for x in model.reference_mp(p, wi[i], wo[i])] for i in range(len(wi))]

    physics.check_frozen(model.eval(p, wi, wo), FROZEN[key, fresnel], regenerate, rtol=1e-12)
    with mpmath.workdps(50):
        ref = [[float(x) for x in model.reference_mp(p, wi[i], wo[i])] for i in range(len(wi))]
    np.testing.assert_allclose(ref, FROZEN[key, fresnel], rtol=1e-15)


def _paper(key: str, p: dict, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Walter et al. 2007 from the paper's equations (tests/models/paper_forms.py), per channel."""
    model = get_model(key)
    cols = []
    for c in range(3):
        if model.fresnel == "schlick":
            fres = ("schlick", p["F0"][c], 0.0)
        elif model.fresnel == "dielectric":
            fres = ("dielectric", p["eta"], 0.0)
        else:
            fres = ("conductor", p["eta"][c], p["kappa"][c])
        cols.append(paper_forms.walter(wi, wo, kd=p["kd"][c], ks=p["ks"][c], m=p["m"],
                                       dist=model.distribution, g1=model.g1, fresnel=fres))
    return np.column_stack(cols)


@pytest.mark.parametrize(("key", "fresnel"), sorted(FROZEN))
def test_frozen_values_match_the_paper(key: str, fresnel: str, physics) -> None:
    """The frozen table (from the project's mpmath code) against Walter 2007's equations written
    independently (angles by arccos, tan of the angle, the textbook Fresnel)."""
    p = DIELECTRIC if fresnel == "dielectric" else CONDUCTOR
    wi, wo = physics.sweep_directions()
    above = (wi[:, 2] > 1e-12) & (wo[:, 2] > 1e-12)
    np.testing.assert_allclose(_paper(key, p, wi[above], wo[above]), np.array(FROZEN[key, fresnel])[above],
                               rtol=1e-9)


@pytest.mark.parametrize("key", KEYS)
def test_every_variant_matches_the_paper(key: str, physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 400), physics.hemisphere(rng, 400)
    for m in (0.08, 0.25, 0.6):
        p = {**_params(key), "m": m}
        np.testing.assert_allclose(get_model(key).eval(p, wi, wo), _paper(key, p, wi, wo), rtol=1e-9)
