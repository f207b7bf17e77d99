"""The lit sphere against the analytic Lambert image, and the OpenEXR round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from brdfdb.reports import renders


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
    np.testing.assert_array_equal(renders.read_exr(tmp_path / "a.exr"), img)


def test_tone_map_is_monotone_and_keeps_background() -> None:
    img = np.zeros((4, 4, 3), np.float32)
    img[1:3, 1:3] = np.array([0.1, 1.0, 10.0])
    out = renders.tone_map(img, 1.0)
    assert out[0, 0].tolist() == [renders.BACKGROUND] * 3
    assert out[1, 1, 0] < out[1, 1, 1] < out[1, 1, 2]
