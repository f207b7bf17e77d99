"""Spectral to RGB through colour-science, checked against colour's own direct computation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.measurement import Channels
from brdfdb.spectral import spectral_to_rgb_matrix, to_rgb
from tests.conftest import make_measurement

WAVELENGTHS = tuple(float(w) for w in range(400, 701, 10))


def test_matrix_equals_colour_direct_path(rng):
    """The precomputed matrix gives what colour.sd_to_XYZ + XYZ_to_RGB give for one spectrum."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour

        spectrum = rng.uniform(0, 3, len(WAVELENGTHS))
        sd = colour.SpectralDistribution(dict(zip(WAVELENGTHS, spectrum, strict=True)))
        xyz = colour.sd_to_XYZ(sd, colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"],
                               colour.SDS_ILLUMINANTS["D65"]) / 100
        direct = colour.XYZ_to_RGB(xyz, "sRGB", illuminant=[0.3127, 0.329], apply_cctf_encoding=False)
    np.testing.assert_allclose(spectrum @ spectral_to_rgb_matrix(WAVELENGTHS), direct, rtol=1e-10)


def test_flat_spectrum_is_grey_under_d65():
    """A spectrally flat BRDF is neutral in sRGB (white D65); the residual is the sRGB matrix rounding."""
    rgb = np.ones(len(WAVELENGTHS)) @ spectral_to_rgb_matrix(WAVELENGTHS)
    np.testing.assert_allclose(rgb, 1.0, atol=3e-4)


def test_to_rgb_keeps_mask_and_geometry():
    m = make_measurement(channels=Channels.spectral(WAVELENGTHS))
    out = to_rgb(m)
    assert out.channels.kind == "rgb" and out.values.shape == (m.n_samples, 3)
    np.testing.assert_array_equal(out.valid[:, 0], m.valid.all(axis=1))
    assert (out.values[~out.valid] == 0).all()
    np.testing.assert_array_equal(out.angles, m.angles)


def test_unknown_illuminant_or_space():
    with pytest.raises(BrdfdbError, match="illuminant"):
        spectral_to_rgb_matrix(WAVELENGTHS, "D99")
    with pytest.raises(BrdfdbError, match="working space"):
        spectral_to_rgb_matrix(WAVELENGTHS, "D65", "NoSuchRGB")


@pytest.mark.parametrize("bands", [(550.0,), (450.0, 650.0)])
def test_too_few_bands_for_a_colour_is_a_user_error(bands, tmp_path, capsys):
    """One or two bands have no colour: a one-line error naming the measurement and the way out
    (before: an IndexError traceback from inside colour-science)."""
    from brdfdb.cli.main import main
    from brdfdb.store import Store

    m = make_measurement(n=40, channels=Channels.spectral(bands), name="few_bands")
    with pytest.raises(BrdfdbError, match=r"few_bands: .*too few to make a colour.*--bands all"):
        to_rgb(m)
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        store.ingest(m)
    assert main(["fit", "few_bands", "--models", "lambert", "--no-uncertainty", "--store", str(path)]) != 0
    err = capsys.readouterr().err
    assert "too few to make a colour" in err and "Traceback" not in err
    assert main(["fit", "few_bands", "--models", "lambert", "--no-uncertainty", "--bands", "all",
                 "--store", str(path)]) == 0
