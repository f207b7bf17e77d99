"""Wavelengths are checked where channels are made: every reader's spectra and every stored one.

The reference for each case is the rule as stated in brdfdb/measurement.py, re-written here as
a plain predicate: finite, within MIN_WAVELENGTH_NM-MAX_WAVELENGTH_NM, strictly increasing. The
readers sort their columns by wavelength, so for them the rule is: unique and in range.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.errors import BrdfdbError
from brdfdb.io import astm, gonio_csv
from brdfdb.measurement import (
    MAX_WAVELENGTH_NM,
    MIN_WAVELENGTH_NM,
    Channels,
    Measurement,
    SourceInfo,
    band_name,
    mask_invalid,
    masked_sample_counts,
)
from tests.conftest import make_measurement
from tests.reliability.budget import examples

SETTINGS = settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: Wavelengths of every kind the issue names: NaN, infinities, negative, 0, tiny, huge, plus
#: plausible ones (so that duplicates and unsorted lists of good values are drawn too).
WAVELENGTH = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -400.0, 0.0, 1.0, 2.0, 199.99, 200.0, 15000.0,
                     15000.01, 1e5, 1e300, 400.0, 550.0, 700.0]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=MIN_WAVELENGTH_NM, max_value=MAX_WAVELENGTH_NM),
)


def _plausible(w: float) -> bool:
    return math.isfinite(w) and MIN_WAVELENGTH_NM <= w <= MAX_WAVELENGTH_NM


@SETTINGS
@given(st.lists(WAVELENGTH, min_size=0, max_size=8))
def test_channels_keep_only_finite_plausible_increasing_wavelengths(wl: list[float]) -> None:
    ok = bool(wl) and all(map(_plausible, wl)) and all(b > a for a, b in itertools.pairwise(wl))
    if ok:
        ch = Channels.spectral(wl)
        assert ch.wavelengths_nm == tuple(wl) and len(ch) == len(wl)
        written = astm.write(make_measurement(n=2, channels=ch))  # band names a reader takes back
        assert astm.read(written, "w.astm").channels == ch
    else:
        with pytest.raises(BrdfdbError) as exc:
            Channels.spectral(wl)
        assert "\n" not in str(exc.value) and len(str(exc.value)) < 300


def test_single_band_is_a_spectrum() -> None:
    """One band is allowed (fits use --bands all; colour needs 3, brdfdb/spectral.py)."""
    assert Channels.spectral([550.0]).describe() == "550 nm"


#: Header words for a wavelength column: the readers' forms, and digit strings too long for a
#: float (``999...9nm``, which float() reads as inf).
NAME_NUMBER = st.one_of(
    st.sampled_from(["0", "1", "2", "199", "200", "550", "550.5", "15000", "15001", "100000", "9" * 400,
                     "0.000", "400.", "12345678901234567890"]),
    st.integers(min_value=0, max_value=10**7).map(str),
    st.floats(min_value=0, max_value=1e6, allow_nan=False).map(lambda f: f"{f:.3f}"),
)
NAME = st.tuples(NAME_NUMBER, st.sampled_from(["nm", " nm", "", "NM"])).map("".join)


def _astm(names: list[str]) -> bytes:
    row = " ".join(["0.3", "0", "0.3", "3.1"] + ["0.2"] * len(names))
    return (f"SAMPLE_NAME w\nNUM_POINTS 2\nVARS theta_i,phi_i,theta_s,phi_s,{','.join(names)}\n\n"
            f"{row}\n{row}\n").encode()


def _csv(names: list[str]) -> bytes:
    row = ",".join(["0.3", "0", "0.3", "3.1"] + ["0.2"] * len(names))
    return (f"theta_i,phi_i,theta_o,phi_o,{','.join(names)}\n{row}\n{row}\n").encode()


@SETTINGS
@given(st.lists(NAME, min_size=1, max_size=6), st.sampled_from(["astm", "csv"]))
def test_readers_refuse_implausible_wavelengths_naming_the_file(names: list[str], fmt: str) -> None:
    """ASTM and CSV headers: stored spectra are unique, in range and sorted; else one line naming
    the file and its header line."""
    wl = [float(n.strip().lower().removesuffix("nm")) for n in names]
    ok = all(map(_plausible, wl)) and len(set(wl)) == len(wl)
    module, data, source = ((astm, _astm(names), "w.astm") if fmt == "astm"
                            else (gonio_csv, _csv(names), "w.csv"))
    if ok:
        m = module.read(data, source)
        assert m.channels.wavelengths_nm == tuple(sorted(wl))
    else:
        with pytest.raises(BrdfdbError) as exc:
            module.read(data, source)
        text = str(exc.value)
        assert text.startswith(f"{source}: line ") and "\n" not in text, text
        if "wavelength" in text:  # this check's own message stays short for a 400-digit name
            assert len(text) < 300, text


@pytest.mark.parametrize("fmt", ["astm", "csv"])
@pytest.mark.parametrize("names", [["9" * 400 + "nm", "500nm"], ["0nm", "1nm", "2nm"],
                                   ["100000nm", "100010nm", "100020nm"], ["500nm", "500.0nm"]])
def test_ingest_refuses_bad_wavelengths_in_one_line(tmp_path, capsys, fmt: str, names: list[str]) -> None:
    """The cases of issue 11 through the CLI: exit 1, one line, nothing stored."""
    from brdfdb.cli.main import main
    from brdfdb.store import Store

    path = tmp_path / f"bad.{fmt}"
    path.write_bytes(_astm(names) if fmt == "astm" else _csv(names))
    store = tmp_path / "s.sqlite"
    assert main(["ingest", "--store", str(store), str(path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"brdfdb: {path}: line ") and err.count("\n") == 1 and "Traceback" not in err, err
    if store.exists():
        with Store(store) as s:
            assert s.names() == []


def test_measurement_with_spectral_channels_of_wrong_count_is_refused() -> None:
    with pytest.raises(BrdfdbError):
        Channels(names=("a",), wavelengths_nm=(400.0, 500.0))
    assert make_measurement(channels=Channels.spectral([400, 410, 420])).channels.kind == "spectral"


@pytest.mark.parametrize("bands", [[400, 500, 600], [450, 555.5, 700], [380, 390, 405, 640, 780]])
def test_colour_of_bands_at_any_spacing(bands: list[float]) -> None:
    """Spacings ASTM E308 has no table for (colour-science raised ValueError): linear to 1 nm.
    Reference: a spectrally flat BRDF v is (v, v, v) in sRGB under D65, the space's white (the
    tristimulus normalisation makes the illuminant's Y 1; brdfdb/spectral.py)."""
    import numpy as np

    from brdfdb.spectral import to_rgb

    m = make_measurement(n=30, channels=Channels.spectral(bands))
    m.values[:] = 0.25
    m.valid[:] = True
    rgb = to_rgb(m)
    assert np.allclose(rgb.values, 0.25, atol=2e-3), rgb.values[0]


def test_no_colour_from_bands_outside_the_visible() -> None:
    from brdfdb.spectral import to_rgb

    m = make_measurement(n=30, channels=Channels.spectral([1000, 1010, 1020]))
    with pytest.raises(BrdfdbError, match="360-830 nm"):
        to_rgb(m)


# --- the Measurement type itself --------------------------------------------------------------

def _small(valid: list[list[bool]], angles: list[list[float]] | None = None):
    valid_a = np.array(valid, dtype=bool)
    n, c = valid_a.shape
    ang = np.array(angles if angles is not None else [[0.1 * k, 0.0, 0.2, 3.0] for k in range(n)])
    names = tuple(f"c{k}" for k in range(c))
    return Measurement(name="m", angles=ang, values=np.where(valid_a, 0.5, 0.0), valid=valid_a,
                       channels=Channels(names=names), source=SourceInfo("m.csv", "csv"))


def test_masked_counts_count_samples_and_values() -> None:
    """A direction pair masked in every channel is one masked sample, not C of them."""
    m = _small([[True, True, True], [False, False, False], [True, False, True], [False, False, False]])
    assert m.n_samples == 4
    assert m.n_masked == 7  # (sample, channel) values
    assert (m.n_masked_samples, m.n_partly_masked) == (2, 1)
    assert masked_sample_counts([True, False, False]) == (2, 0)  # one channel, 1-d mask


def test_shapes_are_checked_naming_the_file() -> None:
    ok = {"channels": Channels.rgb(), "source": SourceInfo("f.astm", "astm")}
    with pytest.raises(BrdfdbError, match=r"f\.astm: angles must be \(N, 4\)"):
        Measurement("m", np.zeros((3, 3)), np.zeros((3, 3)), np.ones((3, 3), bool), **ok)
    with pytest.raises(BrdfdbError, match=r"f\.astm: values \(3, 2\) and mask \(3, 2\) do not match 3"):
        Measurement("m", np.zeros((3, 4)), np.zeros((3, 2)), np.ones((3, 2), bool), **ok)
    m = Measurement("m", np.zeros((3, 4), np.float32), [[1, 2, 3]] * 3, np.ones((3, 3), int), **ok)
    assert m.angles.dtype == np.float64 and m.values.dtype == np.float64 and m.valid.dtype == bool


def test_directions_and_theta_range_use_valid_samples() -> None:
    m = _small([[True], [False], [True]], [[0.1, 0.0, 0.3, 0.0], [1.5, 0.0, 1.5, 0.0], [0.5, 1.0, 0.2, 2.0]])
    wi, wo = m.directions()
    np.testing.assert_allclose(wi[:, 2], np.cos([0.1, 1.5, 0.5]), rtol=1e-15)
    np.testing.assert_allclose(wo[:, 2], np.cos([0.3, 1.5, 0.2]), rtol=1e-15)
    np.testing.assert_allclose(m.theta_range_deg(), np.degrees([0.1, 0.5, 0.2, 0.3]), rtol=1e-14)
    none = _small([[False], [False]])
    assert none.theta_range_deg()[1] == pytest.approx(np.degrees(0.1))  # no valid sample: all of them


def test_mask_invalid_keeps_nothing_non_finite() -> None:
    clean, valid = mask_invalid([[1.0, np.nan], [-0.5, np.inf], [0.0, 2.0]])
    np.testing.assert_array_equal(valid, [[True, False], [False, False], [True, True]])
    np.testing.assert_array_equal(clean, [[1.0, 0.0], [0.0, 0.0], [0.0, 2.0]])


def test_channel_descriptions() -> None:
    rgb, one, bands, named = (Channels.rgb(), Channels.spectral([550]), Channels.spectral([400, 500, 700]),
                              Channels(names=("a", "b")))
    assert [c.kind for c in (rgb, one, bands, named)] == ["rgb", "spectral", "spectral", "named"]
    assert rgb.describe() == "RGB (sRGB, linear)" and len(rgb) == 3
    assert one.describe() == "550 nm" and bands.describe() == "3 bands 400-700 nm"
    assert named.describe() == "a,b" and bands.names == ("400nm", "500nm", "700nm")
    assert band_name(412.5) == "412.5nm" and band_name(400.0) == "400nm"
    assert band_name(1000.625) == "1000.625nm"  # beyond :g's 6 digits: exact, not 1000.62nm


@pytest.mark.parametrize("channels", [Channels.rgb(), Channels.rgb("ACEScg"), Channels.spectral([550]),
                                      Channels.spectral([400.5, 500, 700]), Channels(names=("X", "Y", "Z"))])
def test_channels_round_trip_through_the_store_and_its_catalogue(tmp_path, channels: Channels) -> None:
    """The store keeps every kind of channels whole, and its catalogue entry describes them as the
    measurement does (the one description ``ls``, ``show`` and the reports print)."""
    from brdfdb.store import Store

    with Store(tmp_path / "s.sqlite") as store:
        store.ingest(make_measurement(n=20, channels=channels, name="m"))
        assert store.load("m").channels == channels
        assert store.summary("m").describe_channels() == channels.describe()


def test_surface_frame_isotropic_angles_and_tangent() -> None:
    a = [[0.3, 3.0, 0.4, -3.0], [0.5, 0.2, 0.6, 0.7], [0.1, -1.0, 0.2, 2.5]]
    m = _small([[True]] * 3, a)
    assert (m.isotropic, m.isotropy_basis, m.tangent_phi) == (True, "assumed", 0.0)  # the defaults
    iso = m.isotropic_angles()
    # phi_o - phi_i wrapped into (-pi, pi]: -6.0 is 2 pi - 6.0, 3.5 is 3.5 - 2 pi
    expect = [[0.3, 0.4, 2 * np.pi - 6.0], [0.5, 0.6, 0.5], [0.1, 0.2, 3.5 - 2 * np.pi]]
    np.testing.assert_allclose(iso, expect, rtol=1e-12)
    m.tangent_phi = np.pi / 2
    t, b, n = m.tangent_frame()
    np.testing.assert_allclose([t, b, n], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert np.cross(t, b) @ n == pytest.approx(1.0)  # right-handed, normal +z


def test_surface_frame_is_checked() -> None:
    ok = {"channels": Channels(names=("v",)), "source": SourceInfo("f.csv", "csv")}
    args = ("m", np.zeros((1, 4)), np.zeros((1, 1)), np.ones((1, 1), bool))
    with pytest.raises(BrdfdbError, match="unknown isotropy basis"):
        Measurement(*args, **ok, isotropy_basis="guessed")
    with pytest.raises(BrdfdbError, match="tangent azimuth must be finite"):
        Measurement(*args, **ok, tangent_phi=float("nan"))
    m = Measurement(*args, **ok, isotropic=np.bool_(False))
    assert m.isotropic is False and isinstance(m.tangent_phi, float)
