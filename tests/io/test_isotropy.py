"""Anisotropic data through the scattered formats (goniometer CSV, ASTM E1392), and the isotropy
decision of brdfdb.io.isotropy.

The files are written here as text, by hand (not by the project's writers), from the known
anisotropic GGX of tests/io/aniso_brdf.py and, for the isotropic cases, from the same lobe with
alpha_x = alpha_y (which depends on phi_o - phi_i only). The goniometer set samples every
(theta_i, theta_o, phi_o - phi_i) at several phi_i, as a rotating sample stage does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.io import isotropy, read_measurement
from brdfdb.store import Store
from tests.io.aniso_brdf import angles_brdf, aniso_ggx

ISO = aniso_ggx(0.3, 0.3)


def stage_angles(phi_i_deg: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0)) -> np.ndarray:
    """(N, 4) degrees: theta_i, theta_o in 10..70 by 20, phi_o - phi_i every 30 deg, at each phi_i."""
    t = np.arange(10.0, 71.0, 20.0)
    d = np.arange(-180.0, 180.0, 30.0)
    ti, to, dp, pi_ = (a.reshape(-1) for a in np.meshgrid(t, t, d, phi_i_deg, indexing="ij"))
    return np.column_stack([ti, pi_, to, np.mod(pi_ + dp + 180.0, 360.0) - 180.0])


def _csv(angles_deg: np.ndarray, values: np.ndarray) -> bytes:
    rows = [",".join(f"{x:.10g}" for x in (*a, *v)) for a, v in zip(angles_deg, values, strict=True)]
    return ("# sample_name: brushed steel\ntheta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B\n"
            + "\n".join(rows) + "\n").encode()


def _astm(angles_deg: np.ndarray, values: np.ndarray) -> bytes:
    rows = [",".join(f"{x:.12g}" for x in (*np.radians(a), *v))
            for a, v in zip(angles_deg, values, strict=True)]
    head = (f"SAMPLE_NAME Brushed steel\nNUM_POINTS {len(rows)}\nVARS theta_i,phi_i,theta_s,phi_s,R,G,B\n\n")
    return (head + "\n".join(rows) + "\n").encode()


WRITERS = {"brushed.csv": _csv, "brushed.astm": _astm}


@pytest.mark.parametrize("file_name", sorted(WRITERS))
def test_anisotropic_data_goes_through_and_is_stored_anisotropic(tmp_path: Path, file_name: str) -> None:
    deg = stage_angles()
    values = angles_brdf(aniso_ggx())(np.radians(deg))
    path = tmp_path / file_name
    path.write_bytes(WRITERS[file_name](deg, values))
    m = read_measurement(path)
    # every phi_i kept, every value as written (10 and 12 significant digits)
    np.testing.assert_allclose(m.angles, np.radians(deg), atol=1e-9)
    np.testing.assert_allclose(m.values, values, rtol=1e-9)
    assert (m.isotropic, m.isotropy_basis) == (False, "values")
    with Store(tmp_path / "s.sqlite") as s:
        s.ingest(m)
        back, entry = s.load("brushed"), s.summary("brushed")
    assert (back.isotropic, back.isotropy_basis, entry.isotropic) == (False, "values", False)
    np.testing.assert_array_equal(back.angles, m.angles)


@pytest.mark.parametrize("file_name", sorted(WRITERS))
def test_isotropic_data_at_several_phi_i_is_isotropic(tmp_path: Path, file_name: str) -> None:
    deg = stage_angles()
    values = angles_brdf(ISO)(np.radians(deg))
    path = tmp_path / file_name
    path.write_bytes(WRITERS[file_name](deg, values))
    m = read_measurement(path)
    assert (m.isotropic, m.isotropy_basis) == (True, "values")
    iso3 = m.isotropic_angles()
    assert iso3.shape == (m.n_samples, 3)
    np.testing.assert_allclose(np.cos(iso3[:, 2]), np.cos(np.radians(deg[:, 3] - deg[:, 1])), atol=1e-9)


def test_one_incidence_azimuth_cannot_show_anisotropy() -> None:
    deg = stage_angles((30.0,))
    values = angles_brdf(aniso_ggx())(np.radians(deg))
    assert isotropy.decide(np.radians(deg), values, np.ones(values.shape, bool)) == (True, "sampling")


def test_several_azimuths_with_nothing_to_compare_stay_4d() -> None:
    gen = np.random.default_rng(5)
    a = np.column_stack([gen.uniform(0.1, 1.2, 300), gen.uniform(-np.pi, np.pi, 300),
                         gen.uniform(0.1, 1.2, 300), gen.uniform(-np.pi, np.pi, 300)])
    values = angles_brdf(ISO)(a)
    assert isotropy.decide(a, values, np.ones(values.shape, bool)) == (False, "sampling")


def test_noise_below_the_threshold_is_still_isotropic() -> None:
    """A 3% goniometer noise on isotropic data: the spread of equal-coordinate values stays below
    ANISOTROPIC_SPREAD; the anisotropic lobe with the same noise is well above it."""
    gen = np.random.default_rng(8)
    a = np.radians(stage_angles())
    ok = np.ones((a.shape[0], 3), bool)
    noisy_iso = angles_brdf(ISO)(a) * (1 + 0.03 * gen.standard_normal((a.shape[0], 1)))
    noisy_aniso = angles_brdf(aniso_ggx())(a) * (1 + 0.03 * gen.standard_normal((a.shape[0], 1)))
    assert isotropy.decide(a, noisy_iso, ok) == (True, "values")
    assert isotropy.decide(a, noisy_aniso, ok) == (False, "values")


def test_normal_incidence_azimuths_and_invalid_samples_are_ignored() -> None:
    """phi_i means nothing at theta_i = 0, and masked samples carry no value to compare."""
    deg = stage_angles((0.0,))
    normal = deg.copy()
    normal[:, 0], normal[:, 1] = 0.0, 77.0
    both = np.radians(np.vstack([deg, normal]))
    values = angles_brdf(aniso_ggx())(both)
    assert isotropy.decide(both, values, np.ones(values.shape, bool)) == (True, "sampling")
    other = deg.copy()
    other[:, 1] += 90.0
    a = np.radians(np.vstack([deg, other]))
    values = angles_brdf(aniso_ggx())(a)
    valid = np.ones(values.shape, bool)
    valid[len(deg):, 1] = False  # the second azimuth's samples all masked in one channel
    assert isotropy.decide(a, values, valid) == (True, "sampling")
