"""Defaults shared by several layers have one owner, and every layer applies that one.

Two kinds of check: behaviour (each layer, given no option, uses the owner's value: with the
owner's value changed for the test, the layer follows), and a scan of the source for a copy
written out again (an 80.0 literal, a ("native", "merl") tuple).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from brdfdb import defaults, grids
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import prepare_data
from brdfdb.fit.fitter import FitOptions
from brdfdb.plan.candidates import hemisphere_grid
from brdfdb.reports.data import incidence_angles
from tests.conftest import REPO, make_measurement

SOURCES = ("brdfdb", "cli", "reports")


def test_each_layer_defaults_to_the_one_angle_cut() -> None:
    assert defaults.MAX_THETA_DEG == 80.0  # Ngan et al. 2005, Sec. 4
    assert FitOptions().max_theta_deg == defaults.MAX_THETA_DEG
    grid = np.degrees(hemisphere_grid().angles)
    assert max(grid[:, 0].max(), grid[:, 2].max()) == pytest.approx(defaults.MAX_THETA_DEG)


def test_the_fit_data_and_the_report_cut_where_the_owner_says() -> None:
    """Samples at 75 degrees are in at the default cut and out at 70: the fit data's default is the
    owner's value, and the report's incidence angles read it from the owner when called."""
    m = make_measurement(n=400)
    m.angles[:, 0] = np.radians(np.repeat([10.0, 30.0, 60.0, 75.0], 100))
    m.angles[:, 2] = np.radians(20.0)
    assert prepare_data(m).n == prepare_data(m, max_theta_deg=defaults.MAX_THETA_DEG).n
    assert prepare_data(m, max_theta_deg=70.0).n < prepare_data(m).n
    assert 75.0 in incidence_angles(m)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("brdfdb.reports.data.MAX_THETA_DEG", 70.0)
        assert 75.0 not in incidence_angles(m)


def test_rgl_grids_are_the_grids_module_s() -> None:
    from brdfdb.cli.data_cmds import ingest
    from brdfdb.io import rgl

    (grid_option,) = [p for p in ingest.params if p.name == "grid"]
    assert tuple(grid_option.type.choices) == grids.GRIDS == ("native", "merl")
    with pytest.raises(BrdfdbError, match="choose one of native, merl"):
        rgl.read(b"", "x.bsdf", grid="dense")


def test_convert_targets_are_the_converter_s() -> None:
    from brdfdb.cli.data_cmds import convert
    from brdfdb.convert import TARGETS, convert_measurement

    (to,) = [p for p in convert.params if p.name == "target"]
    assert tuple(to.type.choices) == TARGETS == ("merl", "csv")
    with pytest.raises(BrdfdbError, match="choose one of merl, csv"):
        convert_measurement(make_measurement(n=3), "exr")


def _constants(root: Path) -> Iterator[tuple[str, int, ast.AST]]:
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            yield str(path.relative_to(REPO)), getattr(node, "lineno", 0), node


def test_no_layer_writes_the_angle_cut_or_the_grids_again() -> None:
    """An 80.0 (a polar angle: float) or a ("native", "merl") tuple outside the owners is a copy."""
    copies = []
    for root in SOURCES:
        for where, line, node in _constants(REPO / root):
            if (isinstance(node, ast.Constant) and type(node.value) is float and node.value == 80.0
                    and where != "brdfdb/defaults.py"):
                copies.append(f"{where}:{line}: 80.0")
            values = {getattr(e, "value", None) for e in node.elts} if isinstance(node, ast.Tuple) else set()
            if values == set(grids.GRIDS) and where != "brdfdb/grids.py":
                copies.append(f"{where}:{line}: {grids.GRIDS}")
    assert copies == []
