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


# -- tangent strokes on anisotropic spheres ----------------------------------------------------


def test_strokes_at_the_sphere_centre_point_along_the_azimuth() -> None:
    """Facing the camera the local frame is the world's (t = +x, b = +y: the sphere's normal is +z),
    so a stroke there points at phi counter-clockwise from the image's right, foreshortened by
    nothing: analytic."""
    for phi in np.radians([0.0, 30.0, 90.0, 150.0]):
        d = renders.tangent_on_screen(phi, np.array([0.0]), np.array([0.0]))[0]
        assert np.allclose(d, [np.cos(phi), np.sin(phi)], atol=1e-12)
    # off the centre the surface leans away: the stroke along x shortens as cos of the lean (analytic:
    # at screen (x, 0) the tangent t = (n_z, 0, -n_x) projects to length n_z)
    x = np.array([0.6])
    assert np.allclose(renders.tangent_on_screen(0.0, x, np.zeros(1)), [[np.sqrt(1 - 0.36), 0.0]])


def test_strokes_follow_the_frame_the_brdf_was_evaluated_in() -> None:
    """An anisotropic GGX with a smooth u axis (alpha_u 0.03) and a rough v axis (0.4) turned by
    r: its highlight on the sphere is a streak across u, along v (the half vector's u slope must
    stay near 0, its v slope is free). The highlight's long axis (second moments of its pixels)
    is perpendicular, within 10°, to the stroke drawn for r at the highlight's centre. Drawn
    for -r instead (a sign error) the angle is off by 60° for r = 30°."""
    from brdfdb.models import get_model

    model = get_model("heitz2014:ggx_schlick")
    for r_deg in (30.0, 75.0, 120.0):
        p = {"kd": np.zeros(3), "ks": np.ones(3), "alpha_u": np.array(0.03), "alpha_v": np.array(0.4),
             "rotation": np.array(np.radians(r_deg)), "F0": np.ones(3)}
        img = renders.render(lambda wi, wo, p=p: model.eval(p, wi, wo)).mean(axis=-1)
        rows, cols = np.nonzero(img >= 0.3 * img.max())
        w = img[rows, cols]
        c0, r0 = np.average(cols, weights=w), np.average(rows, weights=w)
        cov = np.cov(np.vstack([cols - c0, r0 - rows]), aweights=w)  # screen y up
        major = np.linalg.eigh(cov)[1][:, 1]
        x, y = (c0 + 0.5) / renders.SIZE * 2 - 1, 1 - (r0 + 0.5) / renders.SIZE * 2
        stroke = renders.tangent_on_screen(np.radians(r_deg), np.array([x]), np.array([y]))[0]
        cos = abs(stroke @ major) / np.linalg.norm(stroke)
        assert np.degrees(np.arccos(cos)) > 80.0, r_deg


def test_drawn_strokes_are_in_the_png_along_their_direction() -> None:
    """The stroke-coloured pixels round each stroke's centre lie on its segment (within half a
    pixel's diagonal of the line) and run its whole length; 4 pixels to its side the picture is
    kept."""
    grey = np.full((renders.SIZE, renders.SIZE, 3), 128, np.uint8)
    strokes = renders.tangent_strokes(np.radians(30.0))
    out = renders.draw_strokes(grey, strokes)
    rows, cols = np.nonzero(np.all(out == renders.STROKE_COLOUR, axis=-1))
    for (c0, r0), (c1, r1) in strokes:
        centre, d = np.array([(c0 + c1) / 2, (r0 + r1) / 2]), np.array([c1 - c0, r1 - r0])
        length = np.hypot(*d)
        unit, normal = d / length, np.array([-d[1], d[0]]) / length
        rel = np.column_stack([cols, rows]) - centre
        mine = np.hypot(*rel.T) <= length / 2 + 1.5
        assert np.abs(rel[mine] @ normal).max() <= np.sqrt(0.5) + 1e-9
        along = rel[mine] @ unit
        assert along.min() <= -length / 2 + 1 and along.max() >= length / 2 - 1
        side = np.rint(centre + 4 * normal).astype(int)
        assert tuple(out[side[1], side[0]]) == (128, 128, 128)
