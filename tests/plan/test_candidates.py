"""Candidate direction pairs: the default grid, the instrument's limits and a reachable file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.plan.candidates import hemisphere_grid, limit_theta, read_reachable


def test_default_grid_counts_and_limits() -> None:
    c = hemisphere_grid()
    deg = np.degrees(c.angles)
    # 17 theta_i x (16 theta_o > 0 x 19 phi_o + 1 pole direction)
    assert c.n == 17 * (16 * 19 + 1)
    assert deg[:, [0, 2]].max() == pytest.approx(80.0)
    assert np.all(deg[:, 1] == 0.0)
    assert np.unique(c.angles, axis=0).shape[0] == c.n


def test_min_separation_leaves_out_pairs_near_retroreflection() -> None:
    c = hemisphere_grid(40.0, 30.0, min_separation_deg=10.0)
    wi, wo = c.directions()
    assert np.degrees(np.arccos(np.clip(np.sum(wi * wo, axis=1), -1, 1))).min() >= 10.0 - 1e-9
    assert c.n < hemisphere_grid(40.0, 30.0).n


@pytest.mark.parametrize("flags", [dict(theta_max_deg=90.0), dict(theta_max_deg=0.0), dict(phi_step_deg=0.0),
                                   dict(min_separation_deg=-1.0)])
def test_bad_limits(flags: dict) -> None:
    with pytest.raises(BrdfdbError):
        hemisphere_grid(**flags)


def test_reachable_file_in_degrees_with_values_ignored(tmp_path: Path) -> None:
    text = b"# units: degrees\ntheta_i,phi_i,theta_o,phi_o,R\n30,0,30,180,0.5\n60,0,10,90,0.1\n"
    c = read_reachable(tmp_path / "r.csv", text)
    assert np.allclose(np.degrees(c.angles), [[30, 0, 30, 180], [60, 0, 10, 90]])
    assert limit_theta(c, 45.0).n == 1


@pytest.mark.parametrize(("text", "match"), [
    (b"theta_i,phi_i,theta_o,phi_o\n", "empty"),
    (b"# only a comment\n", "empty"),
    (b"theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg\n30,0,95,0\n", r"line 2, column 3 \(theta_o_deg\)"),
    (b"theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg\n90,0,90,0\n", "horizon"),
    (b"theta_i,phi_i,theta_o\n1,2,3\n", "no phi_o column"),
])
def test_bad_reachable_files_name_file_and_place(tmp_path: Path, text: bytes, match: str) -> None:
    with pytest.raises(BrdfdbError, match=match) as exc:
        read_reachable(tmp_path / "r.csv", text)
    assert str(exc.value).startswith(str(tmp_path / "r.csv"))
    assert "\n" not in str(exc.value)
