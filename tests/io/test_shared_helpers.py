"""Readers share their helpers through brdfdb/io/text.py, table.py and common.py: no reader
defines one of them again (astm.py, where they used to live, keeps only ASTM), and every reader
refuses unknown options the one way."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.io import FORMATS, reader

HELPER_MODULES = ("brdfdb.io.text", "brdfdb.io.table", "brdfdb.io.common")


def _top_level_names(module_name: str) -> set[str]:
    """Functions, classes and constants a module defines itself."""
    module = importlib.import_module(module_name)
    tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
    names = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    return names


def test_the_helper_modules_hold_the_shared_helpers() -> None:
    shared = set().union(*map(_top_level_names, HELPER_MODULES))
    assert {"iter_lines", "text_encoding", "parse_number_rows", "angles_in_radians", "plan_columns",
            "check_options", "MASKED_COUNT_KEY"} <= shared


@pytest.mark.parametrize("fmt", FORMATS)
def test_no_reader_defines_a_shared_helper_again(fmt: str) -> None:
    shared = set().union(*map(_top_level_names, HELPER_MODULES))
    assert _top_level_names(reader(fmt).__name__) & shared == set()


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_reader_refuses_unknown_options_the_shared_way(fmt: str) -> None:
    with pytest.raises(BrdfdbError, match=r"^x: unknown reader option\(s\) no_such_option; known: "):
        reader(fmt).read(b"", "x", no_such_option=1)
