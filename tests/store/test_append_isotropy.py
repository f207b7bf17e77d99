"""Appending samples decides a measurement's isotropy again from all its samples, where it was
decided from samples before: a first batch lit from one azimuth cannot show an anisotropy, and
later batches from other azimuths can. References: the materials are known (an anisotropic GGX
lobe, Heitz 2014, and Blinn-Phong, isotropic by construction), and the rule is
brdfdb.io.isotropy.decide (tested on its own in tests/io)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.geometry import angles_to_directions
from brdfdb.io.isotropy import decide
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.store import Store

BRUSHED = ("heitz2014:ggx_schlick", {"kd": [0.1], "ks": [1.0], "alpha_u": 0.08, "alpha_v": 0.3,
                                     "rotation": 0.0, "F0": [0.9]})
PLASTIC = ("blinn1977:classic", {"kd": [0.2], "ks": [1.0], "n": 40.0})


def _scan(phi_i: float) -> np.ndarray:
    """A goniometer scan from incidence azimuth ``phi_i``: theta_i and theta_o every 15 degrees,
    outgoing azimuths every 30 degrees relative to the incidence."""
    ti, to, dphi = np.meshgrid(np.radians([15, 30, 45, 60]), np.radians([0, 15, 30, 45, 60, 75]),
                               np.radians(np.arange(0, 360, 30)), indexing="ij")
    phi_o = (phi_i + dphi.ravel()) % (2 * np.pi)
    return np.column_stack([ti.ravel(), np.full(ti.size, phi_i), to.ravel(), phi_o])


def _batch(material: tuple[str, dict], phi_i: float, name: str, seed: int):
    key, params = material
    wi, wo = angles_to_directions(_scan(phi_i))
    m = synthetic_measurement(get_model(key), params, wi, wo, 0.0, np.random.default_rng(seed), name=name,
                              channels=Channels(names=("v",)))
    isotropic, basis = decide(m.angles, m.values, m.valid)  # as a reader of scattered samples decides
    return replace(m, isotropic=isotropic, isotropy_basis=basis)


@pytest.mark.parametrize(("material", "isotropic_after"), [(BRUSHED, False), (PLASTIC, True)])
def test_a_batch_from_another_azimuth_decides_the_flag_again(tmp_path, material, isotropic_after) -> None:
    with Store(tmp_path / "s.sqlite") as s:
        first = _batch(material, 0.0, "sample", 1)
        assert (first.isotropic, first.isotropy_basis) == (True, "sampling")  # one azimuth shows nothing
        s.ingest(first)
        out = s.append_samples("sample", _batch(material, np.pi / 2, "b", 2), {"note": "rotated 90 deg"},
                               isotropy=decide)
        stored = s.load("sample")
    assert (stored.isotropic, stored.isotropy_basis) == (isotropic_after, "values")
    assert out.isotropy_now == (None if isotropic_after else (False, "values"))  # said only when it flips


def test_a_flag_the_format_gave_is_kept(tmp_path) -> None:
    with Store(tmp_path / "s.sqlite") as s:
        s.ingest(replace(_batch(BRUSHED, 0.0, "sample", 1), isotropy_basis="assumed"))
        out = s.append_samples("sample", _batch(BRUSHED, np.pi / 2, "b", 2), {}, isotropy=decide)
        stored = s.load("sample")
    assert (stored.isotropic, stored.isotropy_basis, out.isotropy_now) == (True, "assumed", None)
