"""brdfdb/convert.py: a stored measurement written as MERL ``.binary`` or goniometer CSV.

References, each independent of the code under test:
- the MERL file is parsed here from its published layout (Matusik et al. 2003, ``BRDFRead.cpp``:
  three int32 dimensions 90, 90, 180, then R, G, B blocks of float64 scaled by 1/1500, 1.15/1500,
  1.66/1500; negative = no data), not with brdfdb.io.merl;
- the MERL bins a sample falls in and the bins above the horizon are computed here from
  Rusinkiewicz's half/difference angles (1998) and MERL's index rule (sqrt-spaced theta_h);
- a spectrally flat BRDF v is (v, v, v) in linear sRGB under D65, the space's white;
- the percentages follow the rule stated in ``_percent``'s docstring, worked by hand.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from brdfdb.convert import SPARSE_MERL_COVERAGE, _percent, convert_measurement
from brdfdb.errors import BrdfdbError
from brdfdb.io import gonio_csv
from brdfdb.measurement import Channels
from tests.conftest import make_measurement

MERL_SCALES = (1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0)
N_TH, N_TD, N_PD = 90, 90, 180


def _parse_merl(data: bytes) -> tuple[tuple[int, ...], np.ndarray]:
    """(dimensions, BRDF (bins, 3) with NaN where no data) straight from the file layout."""
    dims = tuple(int(d) for d in np.frombuffer(data[:12], dtype="<i4"))
    raw = np.frombuffer(data[12:], dtype="<f8").reshape(3, -1).T
    return dims, np.where(raw >= 0.0, raw * np.array(MERL_SCALES), np.nan)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _merl_bins(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """MERL flat index of each pair: half vector, then the light rotated into the half frame."""
    h = _unit(wi + wo)
    th, ph = np.arccos(np.clip(h[:, 2], -1, 1)), np.arctan2(h[:, 1], h[:, 0])
    cz, sz, cy, sy = np.cos(-ph), np.sin(-ph), np.cos(-th), np.sin(-th)
    x = cz * wi[:, 0] - sz * wi[:, 1]
    y = sz * wi[:, 0] + cz * wi[:, 1]
    d = np.column_stack([cy * x + sy * wi[:, 2], y, -sy * x + cy * wi[:, 2]])
    td, pd = np.arccos(np.clip(d[:, 2], -1, 1)), np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    ih = np.clip(np.floor(np.sqrt(th / (np.pi / 2)) * N_TH), 0, N_TH - 1)
    jd = np.clip(np.floor(td / (np.pi / 2) * N_TD), 0, N_TD - 1)
    kd = np.clip(np.floor(pd / np.pi * N_PD), 0, N_PD - 1)
    return (kd + N_PD * (jd + N_TD * ih)).astype(np.int64)


def _bins_above_horizon() -> int:
    """Bins whose centre has both directions above the surface: h in the x-z plane (isotropy),
    the light at (theta_d, phi_d) about h, the view its mirror image about h."""
    ih, jd, kd = np.meshgrid(np.arange(N_TH), np.arange(N_TD), np.arange(N_PD), indexing="ij")
    th = ((ih + 0.5) / N_TH) ** 2 * (np.pi / 2)
    td, pd = (jd + 0.5) / N_TD * (np.pi / 2), (kd + 0.5) / N_PD * np.pi
    dx, dz = np.sin(td) * np.cos(pd), np.cos(td)  # d_y drops out of both z components
    wi_z = -np.sin(th) * dx + np.cos(th) * dz
    wo_z = 2.0 * dz * np.cos(th) - wi_z  # wo = 2 (wi.h) h - wi, and wi.h = d_z
    return int(np.count_nonzero((wi_z > 1e-12) & (wo_z > 1e-12)))


def test_the_source_format_gives_the_original_bytes() -> None:
    m = make_measurement(n=20)  # read from a "csv"
    same = convert_measurement(m, "csv", original=b"the file as it came")
    assert (same.data, same.warnings) == (b"the file as it came", [])
    assert same.notes == ["the original file, unchanged"]
    assert convert_measurement(m, "merl", original=b"the file as it came").data[:12] != b"the file as "


def test_csv_is_the_measurement_as_measured() -> None:
    m = make_measurement(n=200, channels=Channels.spectral([450, 550, 650]))
    back = gonio_csv.read(convert_measurement(m, "csv").data, "m.csv")
    np.testing.assert_array_max_ulp(back.angles, m.angles, maxulp=2)  # written in degrees (gonio_csv.write)
    np.testing.assert_array_equal(back.valid, m.valid)
    np.testing.assert_array_equal(back.values[back.valid], m.values[m.valid])
    assert back.channels == m.channels


def test_spectral_data_becomes_a_merl_file_of_its_colour() -> None:
    m = make_measurement(n=500, channels=Channels.spectral(list(range(400, 701, 10))))
    m.values[:] = 0.25
    m.valid[:] = True
    result = convert_measurement(m, "merl")
    dims, brdf = _parse_merl(result.data)
    assert dims == (N_TH, N_TD, N_PD) and brdf.shape == (N_TH * N_TD * N_PD, 3)
    filled = np.isfinite(brdf).all(axis=1)
    np.testing.assert_allclose(brdf[filled], 0.25, atol=2e-3)
    assert set(np.flatnonzero(filled)) == set(_merl_bins(*m.directions()))
    assert result.notes[0] == "spectral converted to linear sRGB under D65"
    assert result.notes[1] == ("500 samples resampled onto the MERL grid "
                               "(each bin the mean of the samples in it)")


def test_merl_coverage_is_counted_over_the_bins_above_the_horizon() -> None:
    m = make_measurement(n=500)
    m.valid[:] = True
    result = convert_measurement(m, "merl")
    filled, defined = len(set(_merl_bins(*m.directions()))), _bins_above_horizon()
    share = filled / defined
    assert share < SPARSE_MERL_COVERAGE
    assert result.notes[-1] == (f"data in {filled:,} of the {defined:,} bins above the horizon "
                                f"({100 * share:.2g}%); the other bins are masked (written as -1, no data)")
    (warning,) = result.warnings
    assert warning.startswith(f"{m.name}: the MERL file has data in only {100 * share:.2g}% of its bins")
    assert "Convert --to csv" in warning


def test_a_full_merl_grid_is_written_as_it_is_without_a_warning() -> None:
    from brdfdb.fit.synthetic import merl_measurement
    from brdfdb.models import get_model

    m = merl_measurement(get_model("lambert"), {"kd": [0.2, 0.4, 0.6]}, 0.0, np.random.default_rng(0))
    result = convert_measurement(m, "merl")
    _, brdf = _parse_merl(result.data)
    defined = _bins_above_horizon()
    assert result.warnings == [] and not any("resampled" in n for n in result.notes)
    assert result.notes[-1].startswith(f"data in {defined:,} of the {defined:,} bins above the horizon "
                                       "(100.0%)")
    np.testing.assert_allclose(np.nanmax(brdf, axis=0), np.array([0.2, 0.4, 0.6]) / np.pi, rtol=1e-12)


def test_anisotropic_data_written_to_merl_says_its_anisotropy_is_averaged_away() -> None:
    """MERL's bins have no half-vector azimuth (Matusik et al. 2003: theta_h, theta_d, phi_d), so
    an anisotropic measurement loses its anisotropy there: the user is told, CSV keeps it."""
    m = replace(make_measurement(n=500), isotropic=False, isotropy_basis="values")
    m.valid[:] = True
    anisotropic = [w for w in convert_measurement(m, "merl").warnings if "anisotropic" in w]
    assert len(anisotropic) == 1 and anisotropic[0].startswith(f"{m.name}: an anisotropic measurement")
    assert "averaged away" in anisotropic[0] and "--to csv" in anisotropic[0]
    isotropic = replace(m, isotropic=True)
    assert not [w for w in convert_measurement(isotropic, "merl").warnings if "anisotropic" in w]
    assert convert_measurement(m, "csv").warnings == []


def test_named_channels_cannot_be_a_merl_file() -> None:
    m = make_measurement(n=20, channels=Channels(names=("X", "Y", "Z")))
    with pytest.raises(BrdfdbError, match=r"MERL holds RGB; channels X,Y,Z cannot be written"):
        convert_measurement(m, "merl")


def test_an_unknown_target_names_the_known_ones() -> None:
    with pytest.raises(BrdfdbError, match=r"^unknown conversion target 'exr'; choose one of merl, csv$"):
        convert_measurement(make_measurement(n=5), "exr")


@pytest.mark.parametrize(("share", "text"), [
    (0.0, "0.0%"),  # nothing: 0
    (1e-6, "0.0001%"),  # never rounded to 0: two significant digits below 1%
    (0.004567, "0.46%"),
    (0.5, "50.0%"),
    (0.989, "98.9%"),
    (0.99994, "99.99%"),  # never rounded to 100: two decimals above 99%
    (0.999999, "99.99%"),  # and capped below 100
    (1.0, "100.0%"),
])
def test_percent_never_rounds_to_nothing_or_everything(share: float, text: str) -> None:
    assert _percent(share) == text
