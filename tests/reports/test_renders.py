"""The lit sphere against the analytic Lambert image, and the OpenEXR round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.reports import renders
from tests.reports.exr import read_exr


def test_lambert_sphere_is_albedo_times_cosine() -> None:
    kd = np.array([0.2, 0.5, 0.8])
    img = renders.render(lambda wi, wo: np.tile(kd / np.pi, (len(wi), 1)), size=64)
    mask, wi, _ = renders.sphere_geometry(64)
    expected = kd[None, :] * np.clip(wi[:, 2], 0, None)[:, None]
    np.testing.assert_allclose(img[mask], expected, rtol=1e-6, atol=1e-7)
    assert np.all(img[~mask] == 0)
    # the pixel facing the light reads the albedo (irradiance pi)
    assert np.isclose(img[mask].max(axis=0), kd, rtol=2e-2).all()


def test_exr_round_trip_is_exact(tmp_path: Path) -> None:
    img = np.random.default_rng(3).random((16, 16, 3)).astype(np.float32) * 50
    renders.write_exr(tmp_path / "a.exr", img)
    np.testing.assert_array_equal(read_exr(tmp_path / "a.exr"), img)


def test_tone_map_is_monotone_and_keeps_background() -> None:
    img = np.zeros((4, 4, 3), np.float32)
    img[1:3, 1:3] = np.array([0.1, 1.0, 10.0])
    out = renders.tone_map(img, 1.0)
    assert out[0, 0].tolist() == [renders.BACKGROUND] * 3
    assert out[1, 1, 0] < out[1, 1, 1] < out[1, 1, 2]


def test_exposure_keeps_a_grey_fit_of_a_saturated_measurement_below_white() -> None:
    """A saturated blue has little luminance: exposing for its luminance blew a grey fit to white."""
    blue, grey = np.array([0.02, 0.02, 0.9]), np.array([0.3, 0.3, 0.3])
    measured = renders.render(lambda wi, wo: np.tile(blue / np.pi, (len(wi), 1)), size=64)
    fit = renders.render(lambda wi, wo: np.tile(grey / np.pi, (len(wi), 1)), size=64)
    out = renders.tone_map(fit, renders.exposure_for(measured))
    _, sphere = renders.sphere_mask(64)
    assert out[sphere].max() < 250


def _astm_like(model, params):
    """``model`` sampled at the directions of a Cornell ASTM file (sparse, scattered)."""
    from brdfdb.geometry import angles_to_directions
    from brdfdb.io import read_measurement
    from brdfdb.measurement import Channels, Measurement
    from tests.conftest import SHARED_DATA

    path = SHARED_DATA / "cornell_astm" / "cayman.astm"
    if not path.is_file():
        pytest.skip(f"{path} is not present")
    src = read_measurement(path, "auto", None)
    values = model.eval(params, *angles_to_directions(src.angles))
    return Measurement(name="t", angles=src.angles, values=values, valid=np.ones_like(values, bool),
                       channels=Channels.rgb(), source=src.source, grid="scattered")


def test_interpolated_scattered_highlight_follows_the_model() -> None:
    """The measurement render of sparse data against the analytic render of the BRDF it sampled
    (Blinn-Phong n = 60): no star, no uncovered gap through the highlight."""
    from brdfdb.models import get_model
    from brdfdb.reports.data import Material
    from brdfdb.reports.plots import coverage_mask
    from brdfdb.tabulated.empirical import Empirical

    model = get_model("blinn1977:classic")
    params = {"kd": np.array([0.2] * 3), "ks": np.array([2.0] * 3), "n": np.array(60.0)}
    m = _astm_like(model, params)
    truth = renders.render(lambda wi, wo: model.eval(params, wi, wo))[..., 1]
    got = renders.render(lambda wi, wo: Empirical(m).eval({}, wi, wo))[..., 1]
    lit = truth > 0.05 * truth.max()
    rel = np.abs(got - truth)[lit] / truth[lit]
    assert np.median(rel) < 0.06, np.median(rel)  # 0.12 with the former IDW embedding; 0.035 now
    highlight = truth > 0.5 * truth.max()
    covered = renders.covered_pixels(lambda wi, wo: coverage_mask(Material("t", {}, {}, m), wi, wo))
    assert covered[highlight].all(), "pixels of the highlight are marked as having no data"


#: A patch of no-data pixels this small, wholly inside the lit, covered area, is a hole in the
#: coverage picture (specks), not a region the measurement does not reach.
SPECK_PIXELS = 12


def _isolated_holes(covered: np.ndarray) -> int:
    """Pixels of no-data specks: 8-connected no-data patches of at most SPECK_PIXELS that touch no
    unlit or background pixel (the edges of the lit area, at grazing angles no measurement
    reaches, are honest gaps)."""
    from scipy import ndimage

    size = covered.shape[0]
    mask, wi, _ = renders.sphere_geometry(size)
    lit = np.zeros_like(mask)
    lit[mask] = wi[:, 2] > 0
    labels, n = ndimage.label(~covered, structure=np.ones((3, 3)))
    edge = ndimage.binary_dilation(~lit, structure=np.ones((3, 3)))
    count = 0
    for k in range(1, n + 1):
        patch = labels == k
        if patch.sum() <= SPECK_PIXELS and not (patch & edge).any():
            count += int(patch.sum())
    return count


@pytest.mark.parametrize("sample", ["matte_clay.astm", "satin_paint.bsdf"])
def test_no_isolated_no_data_pixels(sample: str) -> None:
    """The demo's matte_clay (scattered) and satin_paint (RGL grid) showed specks of no-data pixels:
    a ring round the highlight (phi_d kept apart at theta_h = 0) and holes left by thinning."""
    from brdfdb.io import read_measurement
    from brdfdb.reports.data import Material
    from brdfdb.reports.plots import coverage_mask

    m = read_measurement(Path(__file__).parents[2] / "samples" / sample, "auto", None)
    covered = renders.covered_pixels(lambda wi, wo: coverage_mask(Material("m", {}, {}, m), wi, wo))
    assert _isolated_holes(covered) == 0
