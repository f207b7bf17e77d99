"""What a page shows of a material's fits: the best (one rank) and the kept fit (one select)."""

from __future__ import annotations

from brdfdb.models import get_model
from brdfdb.records import FitRecord, ParamEstimate, Selection
from brdfdb.reports.data import FitView, Material
from tests.conftest import make_measurement


def _view(k: int, model: str, l2: float, n_params: int, warnings: list | None = None) -> FitView:
    est = [ParamEstimate(f"p{i}", f"p{i}", None, "1", 0.5, 0.0, 1.0) for i in range(n_params)]
    rec = FitRecord(model=model, metric="l2", error=l2, errors={"l2": l2}, estimates=est, n_samples=1000,
                    channels=("R", "G", "B"), warnings=warnings or [], id=k)
    return FitView(id=k, record=rec, model=get_model(model))


def _material(*fits: FitView) -> Material:
    m = make_measurement(n=50)
    return Material(name=m.name, summary=None, metadata={}, measurement=m, fits=list(fits))


def test_kept_without_a_stored_selection_follows_the_select_rule() -> None:
    """No --select stored: the report applies brdfdb.evaluation.select.select, so a degenerate fit within
    the tolerance is passed over as --select would."""
    from brdfdb.fit.diagnostics import lobe_narrow

    needle = [lobe_narrow("n", 9e3, 0.5, 5.0, 2, 1000)]
    mat = _material(_view(1, "cook_torrance1982:beckmann_schlick", 0.100, 10),
                    _view(2, "blinn1977:classic", 0.101, 7, needle))
    assert mat.best.key == "cook_torrance1982:beckmann_schlick"
    kept, why = mat.kept
    assert kept.key == "cook_torrance1982:beckmann_schlick" and "no --select result stored" in why
    mat = _material(_view(1, "cook_torrance1982:beckmann_schlick", 0.100, 10),
                    _view(2, "blinn1977:classic", 0.101, 7))
    assert mat.kept[0].key == "blinn1977:classic"  # the simplest within 5%


def test_a_stored_selection_is_what_the_page_keeps() -> None:
    sel = Selection(chosen="lambert1760:default", reason="the simplest", best="blinn1977:classic",
                    tolerance=0.05)
    a, b = _view(1, "blinn1977:classic", 0.1, 7), _view(2, "lambert1760:default", 0.2, 3)
    a.record.selection, b.record.selection = sel.for_model(a.key), sel.for_model(b.key)
    kept, why = _material(a, b).kept
    assert kept is b and why == "brdfdb fit --select: the simplest"
