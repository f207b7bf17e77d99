"""pbrt-v4 output checked by a parser of its own, written from pbrt-v4's scene-file documentation
("pbrt-v4 File Format": statements, parameter lists, Materials), sharing no code with
:mod:`brdfdb.export.pbrt` (whose reader the other tests use).

From the documentation: a file is a series of statements; ``#`` starts a comment to the end of
the line; a parameter is a quoted ``"type name"`` followed by one value or a bracketed list;
``rgb`` takes three numbers, ``bool`` ``true``/``false``, ``string`` quoted strings;
``MakeNamedMaterial "name"`` takes ``"string type"`` and that material's parameters:
``diffuse`` (reflectance), ``conductor`` (eta, k, reflectance, roughness, uroughness,
vroughness, remaproughness) and ``mix`` (two named ``materials`` and ``amount``, 0 being the
first); every material also takes displacement and normalmap. pbrt-v4's string escapes are
``\\b \\f \\n \\r \\t \\\\ \\' \\"``.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pytest

from brdfdb.export import build, export_material
from brdfdb.export.pbrt import to_text
from tests.export.conftest import record
from tests.export.pbrt_reader import parse_named_materials

#: One token: a quoted string (escapes kept), a bracket, or a bare word; comments and blanks skipped.
TOKEN = re.compile(r'\s+|#[^\n]*|"(?:[^"\\\n]|\\.)*"|\[|\]|[^\s\[\]"#]+')
ESCAPES = {"b": "\b", "f": "\f", "n": "\n", "r": "\r", "t": "\t", "\\": "\\", "'": "'", '"': '"'}
TYPES = {"integer", "float", "point2", "vector2", "point3", "vector3", "normal", "normal3", "spectrum",
         "rgb", "blackbody", "bool", "string", "texture"}
COMMON = {"type", "displacement", "normalmap"}
MATERIAL_PARAMS = {
    "diffuse": {"reflectance"},
    "conductor": {"eta", "k", "reflectance", "roughness", "uroughness", "vroughness", "remaproughness"},
    "mix": {"materials", "amount"},
}


def tokens(text: str) -> list[str]:
    out, pos = [], 0
    while pos < len(text):
        m = TOKEN.match(text, pos)
        assert m is not None, f"no pbrt token at {text[pos:pos + 20]!r}"
        tok, pos = m.group(), m.end()
        if not tok.isspace() and not tok.startswith("#"):
            out.append(tok)
    return out


def unquote(tok: str) -> str:
    assert tok.startswith('"') and tok.endswith('"') and len(tok) >= 2, tok
    body, out, i = tok[1:-1], [], 0
    while i < len(body):
        if body[i] == "\\":
            assert body[i + 1] in ESCAPES, f"escape pbrt-v4 refuses: \\{body[i + 1]}"
            out.append(ESCAPES[body[i + 1]])
            i += 2
        else:
            out.append(body[i])
            i += 1
    return "".join(out)


def value(ptype: str, tok: str) -> object:
    if ptype == "string":
        return unquote(tok)
    if ptype == "bool":
        word = unquote(tok) if tok.startswith('"') else tok
        assert word in ("true", "false"), tok
        return word == "true"
    if ptype == "integer":
        return int(tok)
    return float(tok)


def parse(text: str) -> dict[str, dict[str, object]]:
    """MakeNamedMaterial statements -> {name: {"type": type, param: [values]}}, every rule checked."""
    toks, out, i = tokens(text), {}, 0
    while i < len(toks):
        assert toks[i] == "MakeNamedMaterial", f"unexpected statement {toks[i]!r}"
        name, params, i = unquote(toks[i + 1]), {}, i + 2
        while i < len(toks) and toks[i].startswith('"'):
            ptype, pname = unquote(toks[i]).split()
            assert ptype in TYPES and pname not in params, (ptype, pname)
            if toks[i + 1] == "[":
                end = toks.index("]", i + 2)
                raw, i = toks[i + 2:end], end + 1
            else:
                raw, i = [toks[i + 1]], i + 2
            params[pname] = [value(ptype, t) for t in raw]
            if ptype == "rgb":
                assert len(raw) == 3, f"rgb {pname} takes three values"
        (kind,) = params.pop("type")
        assert set(params) <= MATERIAL_PARAMS[kind] | COMMON, (kind, set(params))
        if kind == "mix":
            assert len(params["materials"]) == 2 and all(m in out for m in params["materials"])
            assert 0.0 <= params["amount"][0] <= 1.0
        if kind == "conductor":
            assert params["roughness"][0] >= 0.0
        assert name not in out
        out[name] = {"type": kind, **params}
    return out


def test_mix_and_diffuse_read_by_the_grammar(store, tmp_path: Path) -> None:
    mat, (path,) = export_material(store, "vch_golden_yellow_rgb", "pbrt", tmp_path / "v.pbrt",
                                   model="walter2007:ggx_conductor")
    text = path.read_text()
    mats = parse(text)
    assert mats == parse_named_materials(text)  # the project's reader agrees
    top = mats["vch_golden_yellow_rgb"]
    assert top["type"] == "mix" and top["amount"] == [pytest.approx(mat.lobe.ks[0], rel=1e-15)]
    spec = mats[top["materials"][1]]
    assert spec["type"] == "conductor" and spec["remaproughness"] == [False]
    assert spec["roughness"] == [pytest.approx(mat.lobe.alpha, rel=1e-15)]
    assert spec["eta"] == pytest.approx(list(mat.lobe.eta)) and spec["k"] == pytest.approx(list(mat.lobe.k))
    assert mats[top["materials"][0]]["type"] == "diffuse"
    _, (path,) = export_material(store, "paper_white_rgb", "pbrt", tmp_path / "p.pbrt", model="lambert1760")
    (only,) = parse(path.read_text()).values()
    assert only["type"] == "diffuse" and len(only["reflectance"]) == 3


def test_single_conductor_and_hostile_name_read_by_the_grammar(store) -> None:
    """A ks = 1 conductor is one statement; a name with quotes, backslashes and a tab is escaped
    as pbrt-v4 reads it."""
    params = {"kd": [0.0] * 3, "ks": [1.0] * 3, "m": 0.2, "eta": [0.2, 0.4, 1.1], "kappa": [3.0, 2.6, 2.2]}
    mat = build(store.load("garnet_red"), [record("walter2007:ggx_conductor", params)], "pbrt", direct=True)
    name = 'a "quoted" \\ name\twith tab'
    mats = parse(to_text(replace(mat, name=name, notes=[])))
    assert list(mats) == [name]
    assert mats[name]["type"] == "conductor" and mats[name]["roughness"] == [0.2]
    assert mats[name]["eta"] == [0.2, 0.4, 1.1] and mats[name]["k"] == [3.0, 2.6, 2.2]
