"""Lobes: the scene holds one actor per (incidence, radius, colouring, model), in manifest order."""

from __future__ import annotations

import numpy as np

from brdfdb.models import get_model
from brdfdb.reports import lobes
from brdfdb.reports.data import FitView, Material, incidence_angles
from tests.conftest import make_measurement


def _material() -> Material:
    m = make_measurement(n=600)
    rec = {"model": "lambert1760:default", "metric": "l2", "error": 0.1, "errors": {"l2": 0.1},
           "params": {"kd": [0.5, 0.4, 0.3]}, "estimates": [], "warnings": []}
    fit = FitView(id=7, record=rec, model=get_model("lambert1760:default"))
    return Material(name=m.name, summary={}, metadata=m.metadata, measurement=m, fits=[fit], page="x.html")


def test_scene_manifest_matches_actors() -> None:
    mat = _material()
    lobe_set = lobes.compute_lobes(mat)
    data, manifest = lobes.build_scene(mat, lobe_set)
    n_inc = len(mat.incidence_deg)
    per_inc = 2 + (1 + len(mat.fits)) * len(lobes.RADIUS_MODES) * len(lobes.COLOURINGS)
    assert len(manifest) == n_inc * per_inc
    lobe_entries = [e for e in manifest if e["kind"] == "lobe"]
    assert {e["model"] for e in lobe_entries} == {"measured", "7"}
    assert {e["colour"] for e in lobe_entries} == set(lobes.COLOURINGS)
    assert data[:2] == b"PK"  # a zip, as vtk.js's loader expects


def test_lobes_are_scaled_to_the_measured_peak() -> None:
    mat = _material()
    lobe_set = lobes.compute_lobes(mat)
    for lobe in lobe_set.lobes:
        if lobe.model == "measured":
            radius = np.linalg.norm(lobe.points, axis=1)
            assert np.isclose(radius.max(), 1.0)
        else:
            assert lobe.residual is not None and np.all(np.isfinite(lobe.residual))


def test_incidence_angles_are_measured_ones() -> None:
    m = make_measurement(n=400)
    m.angles[:, 0] = np.radians(np.repeat([10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 85.0, 89.0], 50))
    assert incidence_angles(m) == [10.0, 30.0, 40.0, 60.0]  # four of them, evenly; grazing left out
