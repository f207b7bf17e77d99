"""What the export reads about a model, from the model classes (never from registry key strings).

A model states its facts as class attributes (:data:`brdfdb.models.base.FACTS`, docs/models.md):
``distribution`` (``beckmann``, ``ggx``, ``gaussian``), ``masking`` (``smith`` and
``smith_rational``: separable Smith, its G1 form in ``g1``; ``v_groove``), ``fresnel``
(``conductor``, ``dielectric``, ``schlick``), ``specular_lobe`` (``none`` for Lambert,
``half_cosine`` Blinn-Phong, ``mirror_cosine`` Phong), ``published`` (Cook-Torrance's
pi-denominator normalisation) and ``normalized`` (the cosine-power lobes).
"""

from __future__ import annotations

from typing import Any

from brdfdb.errors import BrdfdbError
from brdfdb.models import get_model
from brdfdb.models.base import Model

#: The Smith G1 form renderers use with each distribution (Mitsuba 3: the rational
#: approximation for Beckmann, the exact form for GGX; TOOLCHAIN.md).
RENDERER_G1: dict[str, str] = {"beckmann": "beckmann_rational", "ggx": "ggx"}


def model_of(key: str) -> Model | None:
    """The registered model of a fit record's key, or None when the registry does not know it."""
    try:
        return get_model(key)
    except BrdfdbError:
        return None


def fact(model: Model | None, name: str) -> Any:
    """A model's class attribute ``name``, or None when it does not state it or states "none"
    (a model without a microfacet distribution, a Fresnel term, ...)."""
    value = getattr(model, name, None)
    return None if value == "none" else value


def is_diffuse_only(model: Model | None) -> bool:
    """A registered model with no specular term whose kd is a Lambertian albedo (Lambert; not
    Oren-Nayar, whose rough-diffuse shape a Lambert kd would lose)."""
    return (model is not None and getattr(model, "specular_lobe", None) == "none"
            and getattr(model, "normalization", None) == "albedo")


#: The shape parameters of an anisotropic renderer lobe (brdfdb.models.tangent).
ANISOTROPIC_SHAPE = frozenset({"alpha_u", "alpha_v", "rotation"})


def is_renderer_lobe(model: Model | None) -> bool:
    """The Walter 2007 form renderers evaluate: separable Smith masking of Beckmann or GGX, one
    lobe of roughness m (isotropic) or of alpha_u, alpha_v and a tangent rotation (anisotropic,
    Heitz 2014); two-lobe fits are refitted."""
    smith = fact(model, "masking") in ("smith", "smith_rational")
    return smith and fact(model, "distribution") in RENDERER_G1 and _one_lobe(model)


def _one_lobe(model: Model | None) -> bool:
    if model is None:
        return False
    names = {p.name for p in model.params}
    return "m" in names if model.isotropic else names >= ANISOTROPIC_SHAPE and "m" not in names


def is_anisotropic(model: Model | None) -> bool:
    """A registered model that depends on the azimuth about the normal (its ``isotropic`` fact)."""
    return model is not None and not model.isotropic


def walter_model(distribution: str, fresnel: str) -> Model:
    """The walter2007 variant of ``distribution`` and ``fresnel`` with the renderers' masking."""
    from brdfdb.models import walter2007

    for cls in walter2007.VARIANTS:
        if (cls.distribution, cls.g1, cls.fresnel) == (distribution, RENDERER_G1[distribution], fresnel):
            return cls()
    raise BrdfdbError(f"no walter2007 model of distribution {distribution!r} and Fresnel {fresnel!r}")


def heitz_model(distribution: str, fresnel: str) -> Model:
    """The heitz2014 (anisotropic) variant of ``distribution`` and ``fresnel`` with the renderers'
    masking."""
    from brdfdb.models import heitz2014

    for cls in heitz2014.VARIANTS:
        if (cls.distribution, cls.g1, cls.fresnel) == (distribution, RENDERER_G1[distribution], fresnel):
            return cls()
    raise BrdfdbError(f"no heitz2014 model of distribution {distribution!r} and Fresnel {fresnel!r}")


def renderer_model(distribution: str, fresnel: str, anisotropic: bool) -> Model:
    """The renderer lobe's model: heitz2014 when anisotropic (a dielectric's Fresnel as a
    conductor's, which it has only), else walter2007."""
    if anisotropic:
        return heitz_model(distribution, "conductor" if fresnel == "dielectric" else fresnel)
    return walter_model(distribution, fresnel)


def lambert_model() -> Model:
    """The Lambertian model (every diffuse-only lobe)."""
    from brdfdb.models import lambert1760

    (cls,) = (c for c in lambert1760.VARIANTS if c.specular_lobe == "none")
    return cls()
