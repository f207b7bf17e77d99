"""The one registry helper: names in registration order, each module imported on first use, and
one error for an unknown name; the readers, models, export targets and CLI commands all use it."""

from __future__ import annotations

import ast
import sys

import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.registry import ModuleRegistry
from tests.conftest import REPO


def test_the_helper_stands_on_the_ground_floor() -> None:
    """Every layer's registry uses it (models included), so it imports nothing of brdfdb but errors."""
    tree = ast.parse((REPO / "brdfdb" / "registry.py").read_text(encoding="utf-8"))
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert {m for m in imported if m and m.startswith("brdfdb")} == {"brdfdb.errors"}


def test_names_in_order_and_modules_loaded_by_name() -> None:
    reg = ModuleRegistry("brdfdb", {"geo": "geometry", "maths": "safemath"}, "piece")
    assert reg.names == ("geo", "maths") and list(reg) == ["geo", "maths"] and len(reg) == 2
    assert "geo" in reg and "geometry" not in reg
    import brdfdb.geometry
    import brdfdb.safemath

    assert reg.load("geo") is brdfdb.geometry
    assert reg.load_all() == [brdfdb.geometry, brdfdb.safemath]
    assert ModuleRegistry("brdfdb", ("geometry",), "piece").load("geometry") is brdfdb.geometry


def test_a_module_is_imported_on_first_use_only(monkeypatch) -> None:
    monkeypatch.delitem(sys.modules, "brdfdb.defaults", raising=False)
    reg = ModuleRegistry("brdfdb", ("defaults",), "piece")
    assert "brdfdb.defaults" not in sys.modules
    assert reg.load("defaults").MAX_THETA_DEG > 0 and "brdfdb.defaults" in sys.modules


def test_an_unknown_name_is_one_error_naming_the_known_ones() -> None:
    reg = ModuleRegistry("brdfdb", {"geo": "geometry", "maths": "safemath"}, "piece")
    with pytest.raises(BrdfdbError, match=r"^unknown piece 'geometry'; known: geo, maths$"):
        reg.load("geometry")


@pytest.mark.parametrize("registry, expected", [
    ("brdfdb.io:READERS", ("rgl", "merl", "astm", "csv", "utia")),
    ("brdfdb.models:MODULES", ("lambert1760", "phong1975", "blinn1977", "cook_torrance1982", "walter2007",
                               "heitz2014", "ward1992", "oren_nayar1994", "ngan2005", "lafortune1997",
                               "ashikhmin_shirley2000")),
    ("brdfdb.export.targets:TARGETS", ("mitsuba", "pbrt", "gltf", "materialx", "usd", "json")),
    ("brdfdb.cli.main:COMMANDS", ("data_cmds", "model_cmds", "fit_cmds", "report_cmds", "export_cmds",
                                  "plan_cmds", "store_cmds")),
])
def test_each_registry_is_one(registry: str, expected: tuple[str, ...]) -> None:
    import importlib

    module, name = registry.split(":")
    reg = getattr(importlib.import_module(module), name)
    assert isinstance(reg, ModuleRegistry) and reg.names == expected
    assert all(m.__name__ == reg.module_name(n) for n, m in zip(reg, reg.load_all(), strict=True))


def _imports_a_built_name(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call) or not node.args:
        return False
    called = getattr(node.func, "attr", getattr(node.func, "id", ""))
    return called == "import_module" and isinstance(node.args[0], ast.JoinedStr | ast.BinOp)


def test_only_the_registry_helper_builds_module_names() -> None:
    """importlib.import_module of a name put together from pieces (an f-string, a + or a %) is a
    registry written again; only brdfdb/registry.py does that."""
    found = []
    for root in ("brdfdb", "cli", "reports"):
        for path in sorted((REPO / root).rglob("*.py")):
            where = str(path.relative_to(REPO))
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if _imports_a_built_name(node) and where != "brdfdb/registry.py":
                    found.append(f"{where}:{node.lineno}")
    assert found == []
