"""Safe file names: hostile material names never write outside the output folder."""

from __future__ import annotations

import os
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdfdb.errors import BrdfdbError
from brdfdb.sanitize import EMPTY_STEM, MAX_STEM, safe_filename, safe_join
from tests.reliability.budget import examples

PORTABLE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")

HOSTILE = [
    "../../etc/x", "/etc/passwd", "..", ".", "", "...", "a/../../b", "C:\\Windows\\system32",
    "\\\\server\\share", "con", "NUL.txt", "lpt1", "x\x00y", "\x1b[31mred\x1b[0m", "a\nb", "~root",
    "<script>alert(1)</script>", "x'); DROP TABLE measurements; --", "é" * 300, "🙂🙂", ".hidden",
    "name.html", " spaced out ", "a" * 5000,
]


@pytest.mark.parametrize("name", HOSTILE)
def test_hostile_names_become_one_portable_component(name, tmp_path):
    out = safe_filename(name, ext=".html")
    assert PORTABLE.match(out), out
    assert "/" not in out and "\\" not in out and ".." not in out
    assert len(out.encode()) <= 255
    assert out.split(".")[0].lower() not in {"con", "nul", "lpt1"}
    target = safe_join(tmp_path, out)
    assert target.parent == tmp_path.resolve()


def test_plain_names_are_kept():
    assert safe_filename("cayman", ext=".html") == "cayman.html"
    assert safe_filename("Garnet Red") == "Garnet_Red"
    assert safe_filename("crème brûlée") == "creme_brulee"
    assert safe_filename("") == EMPTY_STEM
    assert len(safe_filename("b" * 1000)) == MAX_STEM


def test_collisions_are_resolved_deterministically():
    names = ["a b", "a_b", "a/b", "A B", "a b", "a?b"]
    taken: set[str] = set()
    out = [safe_filename(n, taken, ".json") for n in names]
    assert len({o.lower() for o in out}) == len(out)
    assert out[0] == "a_b.json"
    again: set[str] = set()
    assert [safe_filename(n, again, ".json") for n in names] == out


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(st.text(max_size=120), min_size=1, max_size=12))
def test_any_names_map_to_distinct_safe_names_inside_root(tmp_path_factory, names):
    root = tmp_path_factory.mktemp("out")
    taken: set[str] = set()
    out = [safe_filename(n, taken, ".html") for n in names]
    assert len({o.lower() for o in out}) == len(out)
    for o in out:
        assert PORTABLE.match(o) and o not in (".", "..")
        assert safe_join(root, o).parent == root.resolve()


@pytest.mark.parametrize("name", ["../x", "/etc/x", "a/../../x", "x\x00", "a\\..\\b", "", "sub/\x1b"])
def test_safe_join_refuses_escapes(tmp_path, name):
    with pytest.raises(BrdfdbError):
        safe_join(tmp_path, name)


def test_safe_join_refuses_a_symlink_out_of_root(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    root = tmp_path / "site"
    root.mkdir()
    os.symlink(outside, root / "link")
    with pytest.raises(BrdfdbError, match="outside"):
        safe_join(root, "link/x.html")
    assert safe_join(root, "sub/x.html") == root.resolve() / "sub" / "x.html"


def test_unsafe_extension_is_refused():
    with pytest.raises(BrdfdbError):
        safe_filename("x", ext="/../../x")
