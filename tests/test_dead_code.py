"""No function or class in brdfdb/, cli/ or reports/ is left without a caller outside the tests.

A definition counts as used when its name is referenced (a name, an attribute, an import) by
the library, the CLI, the reports, the benchmarks, the samples' generator or a report template.
The exceptions are named with the reason no reference shows.
"""

from __future__ import annotations

import ast
import re
from collections import Counter
from pathlib import Path

from tests.conftest import REPO

DEFINING = ("brdfdb", "cli", "reports")
USING = (*DEFINING, "bench", "samples")

#: Used without their name written at the call: looked up by string or called by a library.
USED_BY_NAME = {
    "reference_mp": "brdfdb/stability.py finds each model module's mpmath reference by getattr",
    "lut_tan2_i": "MicrofacetGeometry.smith_arg: getattr(self, f'lut_{kind}_{side}')",
    "lut_tan2_o": "MicrofacetGeometry.smith_arg",
    "lut_cot_i": "MicrofacetGeometry.smith_arg",
    "lut_cot_o": "MicrofacetGeometry.smith_arg",
    "format_ticks": "matplotlib's Formatter API, overridden by reports/plots.py DistinctFormatter",
    "setup": "dask.distributed's WorkerPlugin API, called by each worker (brdfdb/jobs/dask_executor.py)",
    "copy_cmd": "a click command: registered by its decorator, run by name ('brdfdb store copy')",
}
#: Library API documented for users, whose only callers in this repository are tests.
DOCUMENTED_API = {
    "dense_scan": "docs/fitting.md: the dense-scan check of the global search (library use)",
    "identity": "Store.identity: what save_fit checks a fit against, for callers that load apart",
    "integrity_check": "Store.integrity_check: SQLite's own check, for callers of the library",
    "isotropic_angles": "docs/data.md: a Measurement's 3D (theta_i, theta_o, phi_o - phi_i) view",
    "tangent_frame": "docs/data.md: a Measurement's tangent, bitangent and normal",
}


def _sources(roots: tuple[str, ...]) -> list[Path]:
    return [p for root in roots for p in sorted((REPO / root).rglob("*.py"))]


def _references() -> Counter[str]:
    refs: Counter[str] = Counter()
    for path in _sources(USING):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Name):
                refs[node.id] += 1
            elif isinstance(node, ast.Attribute):
                refs[node.attr] += 1
            elif isinstance(node, ast.alias):
                refs[node.name.rsplit(".", 1)[-1]] += 1
    for template in sorted((REPO / "reports" / "templates").glob("*")):
        refs.update(re.findall(r"[A-Za-z_]\w*", template.read_text(encoding="utf-8")))
    return refs


def _definitions() -> list[tuple[str, int, str]]:
    found = []
    for path in _sources(DEFINING):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("__"):
                found.append((str(path.relative_to(REPO)), node.lineno, node.name))
    return found


def test_every_definition_has_a_caller_outside_the_tests() -> None:
    refs = _references()
    unused = [f"{where}:{line} {name}" for where, line, name in _definitions()
              if not refs[name] and name not in USED_BY_NAME and name not in DOCUMENTED_API]
    assert unused == []


def test_the_exceptions_are_still_needed() -> None:
    """An exception whose name gained a caller (or lost its definition) leaves the list."""
    refs = _references()
    defined = {name for _, _, name in _definitions()}
    for name in (*USED_BY_NAME, *DOCUMENTED_API):
        assert name in defined and not refs[name], name
