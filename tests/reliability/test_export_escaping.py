"""Hostile names in every export target, read back by the target's own library or a strict parser.

Names come from other labs' files: control characters, quotes, backslashes, ``<&>``, line
breaks, Mitsuba's ``$`` parameters, bidirectional overrides, characters outside the BMP and
very long names are written to every target, and each file must be accepted by what reads it:

* Mitsuba 3 XML: expat (a strict XML 1.0 parser) and ``mitsuba.load_file``; the BSDF's id is
  the name, with only the characters XML 1.0 cannot hold replaced (U+FFFD);
* MaterialX: expat, ``MaterialX.readFromXmlFile`` and ``validate`` against the standard
  libraries; the name round-trips through the ``brdfdb`` attribute;
* USD: ``pxr.Usd.Stage.Open``; customData and the layer comment round-trip;
* glTF: ``pygltflib`` and ``json``; JSON: ``json``;
* pbrt-v4: :func:`pbrt_tokens`, written here from pbrt-v4's lexer (src/pbrt/parser.cpp,
  ``Tokenizer::Next`` and ``decodeEscaped``, mmp/pbrt-v4): that is the reference, not brdfdb's
  own reader.
"""

from __future__ import annotations

import json
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.export import build, get_target
from brdfdb.sanitize import REPLACEMENT, xml_text
from tests.conftest import make_measurement
from tests.reliability.budget import examples

#: Characters and sequences each format treats specially somewhere.
SPECIAL = ["\x00", "\x01", "\x08", "\x0b", "\x0c", "\x1b", "\x7f", "\x85", "\x9f", '"', "'", "\\", "<",
           "&", ">", "\n", "\r", "\t", "\r\n", "$", "${x}", "\\$", "$$", "--", "-", "#", "[", "]", "]]>",
           "<!--", "-->", "&amp;", "%", "{", "}", ",", ".", "/", " ", "\u2028", "\u2029", "\ufeff",
           "\ufffe", "\uffff", "\U0001f600", "\U00010000", "\U0010fffd",
           *(chr(c) for c in range(0x202A, 0x202F)), *(chr(c) for c in range(0x2066, 0x206A))]

#: Any code point but lone surrogates (a store cannot hold them: SQLite takes UTF-8).
PIECES = st.one_of(st.sampled_from(SPECIAL), st.characters(exclude_categories=("Cs",)))
NAMES = st.one_of(
    st.lists(PIECES, max_size=30).map("".join),
    st.tuples(st.lists(PIECES, min_size=1, max_size=5).map("".join), st.integers(200, 2000)).map(
        lambda t: t[0] * t[1]),  # very long
)

FIT = {"model": "walter2007:ggx_conductor", "metric": "l2", "error": 0.5, "errors": {"l2": 0.5},
       "params": {"kd": [0.2, 0.2, 0.2], "ks": [0.5] * 3, "m": 0.2, "eta": [1.5] * 3, "kappa": [0.0] * 3},
       "channels": ["R", "G", "B"], "bands": None, "max_theta_deg": 80.0, "warnings": []}

SUFFIX = {"mitsuba": ".xml", "pbrt": ".pbrt", "gltf": ".gltf", "materialx": ".mtlx", "usd": ".usda",
          "json": ".json"}
#: Names per target and run: 25 times the fuzz scale (``EXPORT_NAMES=500`` sets it outright);
#: MaterialX and USD, slower, half.
EXAMPLES = int(os.environ.get("EXPORT_NAMES", "0")) or examples(25)
SETTINGS = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
SLOW = settings(SETTINGS, max_examples=max(EXAMPLES // 2, 1))


@pytest.fixture(scope="module")
def materials() -> dict:
    """One exported material per target, built once (a blend: pbrt writes three statements)."""
    m = make_measurement(300, name="base")
    return {t: build(m, [FIT], t) for t in SUFFIX}


def hostile(mat, name: str):
    """The material under a hostile name, from a hostile file, with its own lists (notes grow)."""
    return replace(mat, name=name, provenance={**mat.provenance, "name": name, "file_name": name,
                                               "description": name},
                   notes=list(mat.notes), approximations=list(mat.approximations))


def write(mat, target: str, folder: Path) -> Path:
    """A fresh file per call: USD caches layers by path, and hypothesis reuses ``tmp_path``."""
    path = Path(tempfile.mkdtemp(dir=folder)) / f"m{SUFFIX[target]}"
    (path,) = get_target(target).write(mat, path)
    return path


# ---------------------------------------------------------------------------------------------
# pbrt-v4's lexer, from src/pbrt/parser.cpp (mmp/pbrt-v4), on the file's bytes


class PbrtSyntaxError(ValueError):
    pass


#: ``decodeEscaped``: the only characters allowed after a backslash, and what they mean.
PBRT_ESCAPES = {ord("b"): 8, ord("f"): 12, ord("n"): 10, ord("r"): 13, ord("t"): 9, ord("\\"): 92,
                ord("'"): 39, ord('"'): 34}


def pbrt_tokens(data: bytes) -> list[bytes]:
    """``Tokenizer::Next``: whitespace is ' ', '\\n', '\\t', '\\r'; a quoted string ends at the next
    unescaped '"', is refused at a raw '\\n' ("unterminated string") or the end of the file, and
    its escapes are decoded (any other escaped character is an error); '[' and ']' are tokens;
    '#' starts a comment to '\\n' or '\\r'; anything else runs to whitespace, '"', '[' or ']'.
    ``CheckUTF`` refuses a UTF-16 byte-order mark. Comments are dropped here."""
    if data[:2] in (b"\xfe\xff", b"\xff\xfe"):
        raise PbrtSyntaxError("UTF-16 file")
    out, i, n = [], 0, len(data)
    while i < n:
        ch = data[i]
        if ch in b" \n\t\r":
            i += 1
        elif ch == ord('"'):
            j, buf = i + 1, bytearray(b'"')
            while True:
                if j >= n:
                    raise PbrtSyntaxError("premature EOF")
                c = data[j]
                if c == ord('"'):
                    break
                if c == ord("\n"):
                    raise PbrtSyntaxError("unterminated string")
                if c == ord("\\"):
                    j += 1
                    if j >= n:
                        raise PbrtSyntaxError("premature EOF")
                    if data[j] not in PBRT_ESCAPES:
                        raise PbrtSyntaxError(f"unexpected escaped character {chr(data[j])!r}")
                    c = PBRT_ESCAPES[data[j]]
                buf.append(c)
                j += 1
            out.append(bytes(buf + b'"'))
            i = j + 1
        elif ch in b"[]":
            out.append(bytes([ch]))
            i += 1
        elif ch == ord("#"):
            while i < n and data[i] not in b"\n\r":
                i += 1
        else:
            j = i
            while j < n and data[j] not in b' \n\t\r"[]':
                j += 1
            out.append(data[i:j])
            i = j
    return out


def pbrt_named_materials(data: bytes) -> dict[str, str]:
    """``MakeNamedMaterial "name" "string type" [ "kind" ] <params>`` statements -> {name: kind},
    names decoded as strict UTF-8 (pbrt-v4's ``dequoteString`` needs the quotes)."""
    toks, out, i = pbrt_tokens(data), {}, 0
    while i < len(toks):
        if toks[i] != b"MakeNamedMaterial":
            raise PbrtSyntaxError(f"unexpected token {toks[i]!r}")
        name = toks[i + 1]
        if not (len(name) >= 2 and name.startswith(b'"') and name.endswith(b'"')):
            raise PbrtSyntaxError(f"expected quoted string, got {name!r}")
        i += 2
        params: dict[bytes, list[bytes]] = {}
        while i < len(toks) and toks[i].startswith(b'"'):
            decl = toks[i]
            if toks[i + 1] == b"[":
                end = toks.index(b"]", i + 2)
                params[decl], i = toks[i + 2:end], end + 1
            else:
                params[decl], i = [toks[i + 1]], i + 2
        out[name[1:-1].decode("utf-8")] = params[b'"string type"'][0][1:-1].decode("utf-8")
    return out


def test_pbrt_lexer_reference_refuses_what_pbrt_refuses() -> None:
    """The reference lexer itself: pbrt-v4's errors for a raw line feed and an unknown escape."""
    for bad in (b'MakeNamedMaterial "a\nb"', b'MakeNamedMaterial "a\\qb"', b'MakeNamedMaterial "ab'):
        with pytest.raises(PbrtSyntaxError):
            pbrt_tokens(bad)
    assert pbrt_tokens(b'"a\\\\b\\"c" # x\r[ 1 ]') == [b'"a\\b"c"', b"[", b"1", b"]"]


def test_backslash_in_a_pbrt_name(materials, tmp_path: Path) -> None:
    """The issue's case: a backslash (and a quote) in a name; before, ``a\\nb`` was written raw,
    and pbrt-v4 read a line feed in its place (and a quote became an apostrophe)."""
    mat = hostile(materials["pbrt"], 'a\\nb "q"')
    names = pbrt_named_materials(write(mat, "pbrt", tmp_path).read_bytes())
    assert set(names) == {'a\\nb "q"', 'a\\nb "q".diffuse', 'a\\nb "q".specular'}


@SETTINGS
@given(name=NAMES)
def test_pbrt(materials, tmp_path: Path, name: str) -> None:
    from brdfdb.export.pbrt import written_name

    mat = hostile(materials["pbrt"], name)
    names = pbrt_named_materials(write(mat, "pbrt", tmp_path).read_bytes())
    stem = written_name(name)
    assert names == {f"{stem}.diffuse": "diffuse", f"{stem}.specular": "conductor", stem: "mix"}
    assert (stem == name) == (not any(REPLACEMENT in n for n in mat.notes if "is written as" in n))


# ---------------------------------------------------------------------------------------------
# XML targets


def test_control_character_in_a_mitsuba_name(materials, tmp_path: Path) -> None:
    """The issue's case: a control character in a name (before: written raw, not XML at all)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    mat = hostile(materials["mitsuba"], "paint\x01 $HOME")
    path = write(mat, "mitsuba", tmp_path)
    ET.parse(path)
    assert mi.load_file(str(path)).id() == f"paint{REPLACEMENT} $HOME"
    assert any("U+FFFD" in n and "is written as" in n for n in mat.notes)


@SETTINGS
@given(name=NAMES)
def test_mitsuba(materials, tmp_path: Path, name: str) -> None:
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    path = write(hostile(materials["mitsuba"], name), "mitsuba", tmp_path)
    ET.parse(path)  # expat: well-formed XML 1.0
    assert mi.load_file(str(path)).id() == xml_text(name)


def test_lt_in_a_materialx_doc_attribute(materials, tmp_path: Path) -> None:
    """The issue's case: ``<`` in a name reaches the ``doc`` attribute (before: written raw)."""
    path = write(hostile(materials["materialx"], "a<b>&c"), "materialx", tmp_path)
    ET.parse(path)


@SLOW
@given(name=NAMES)
def test_materialx(materials, tmp_path: Path, name: str) -> None:
    mx = pytest.importorskip("MaterialX")
    from brdfdb.export.materialx import to_document, validate

    mat = hostile(materials["materialx"], name)
    path = write(mat, "materialx", tmp_path)
    ET.parse(path)
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(path))
    validate(doc)
    own = mx.createDocument()  # what MaterialX reads from its own writer's text (lenient pugixml)
    mx.readFromXmlString(own, mx.writeToXmlString(to_document(mat)))
    assert doc == own
    for m in doc.getMaterialNodes():
        assert json.loads(m.getAttribute("brdfdb"))["material"] == name


# ---------------------------------------------------------------------------------------------
# USD, glTF, JSON


@SLOW
@given(name=NAMES)
def test_usd(materials, tmp_path: Path, name: str) -> None:
    pxr = pytest.importorskip("pxr")
    from brdfdb.export.usd import layer_comment

    mat = hostile(materials["usd"], name)
    path = write(mat, "usd", tmp_path)
    stage = pxr.Usd.Stage.Open(str(path))
    (material,) = [p for p in stage.Traverse() if p.GetTypeName() == "Material"]
    assert json.loads(material.GetCustomDataByKey("brdfdb"))["material"] == name
    assert stage.GetRootLayer().comment == layer_comment(mat)  # before: cut at a NUL in the file name


@SETTINGS
@given(name=NAMES)
def test_gltf_and_json(materials, tmp_path: Path, name: str) -> None:
    pygltflib = pytest.importorskip("pygltflib")
    path = write(hostile(materials["gltf"], name), "gltf", tmp_path)
    (m,) = pygltflib.GLTF2().load(str(path)).materials
    assert (m.name or "") == name and m.extras["brdfdb"].get("material", "") == name  # pygltflib drops ""
    assert json.loads(path.read_text(encoding="utf-8"))["materials"][0].get("name", "") == name
    path = write(hostile(materials["json"], name), "json", tmp_path)
    assert json.loads(path.read_bytes().decode("ascii"))["name"] == name  # ASCII: every escape JSON's own


# ---------------------------------------------------------------------------------------------
# What the export command says


def test_gate_hint_names_each_commands_own_option(tmp_path: Path) -> None:
    """The Lambertian hint: ``fit`` takes ``--models``, ``export`` takes ``--model`` (before: the
    hint read as 'fit ... --models lambert, then --model lambert'), with the name shell-quoted."""
    import re

    import numpy as np

    from brdfdb.export import ExportGateError, export_material
    from brdfdb.store import Store
    from tests.export.conftest import record

    m = make_measurement(400, name="matte paint")
    wi, _ = m.directions()
    m.values = np.where(wi[:, 2:3] > 0, np.full((len(m.values), 3), 0.5 / np.pi), 0.0)  # Lambert 0.5
    m.valid = np.ones_like(m.valid)
    bad = record("walter2007:ggx_conductor", {"kd": [0.0] * 3, "ks": [1.0] * 3, "m": 0.01,
                                              "eta": [1.5] * 3, "kappa": [3.0] * 3})
    with Store(tmp_path / "s.db") as store:
        store.ingest(m)
        store.save_fit("matte paint", bad, {"trace": np.zeros((1, 3))})
        with pytest.raises(ExportGateError) as info:
            export_material(store, "matte paint", "mitsuba", tmp_path / "m.xml")
    text = str(info.value)
    assert "brdfdb fit 'matte paint' --models lambert; then export with --model lambert" in text
    assert not re.search(r"brdfdb fit [^;]*--model\b(?!s)", text)


def test_library_warnings_become_our_lines() -> None:
    """numpy's RuntimeWarning inside an export becomes one line of ours; nothing is shown."""
    import warnings

    import numpy as np

    from brdfdb.export import library_warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning escaping the block fails the test
        with library_warnings() as messages:
            np.divide(np.ones(1), np.zeros(1))
            np.divide(np.ones(1), np.zeros(1))
            warnings.warn("old API", DeprecationWarning, stacklevel=1)  # for developers: dropped
    assert len(messages) == 1 and "numerical warning" in messages[0] and "divide by zero" in messages[0]


def test_no_python_warning_lines_on_stderr(tmp_path: Path) -> None:
    """``export --scene`` of a glTF scene with an external buffer: pygltflib's UserWarning
    ("Conversion will leave data.bin file orphaned", with its source line) reached stderr."""
    import subprocess
    import sys

    import numpy as np

    from brdfdb.store import Store
    from tests.conftest import REPO
    from tests.export.conftest import record

    with Store(tmp_path / "s.db") as store:
        store.ingest(make_measurement(300, name="clay"))
        store.save_fit("clay", record("lambert1760:default", {"kd": [0.5] * 3}), {"trace": np.zeros((1, 3))})
    (tmp_path / "data.bin").write_bytes(bytes(12))
    (tmp_path / "s.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "buffers": [{"uri": "data.bin", "byteLength": 12}],
        "bufferViews": [{"buffer": 0, "byteLength": 12}], "materials": [{"name": "brdfdb:clay"}]}))
    argv = ["export", "--scene", str(tmp_path / "s.gltf"), "-o", str(tmp_path / "out"), "--force",
            "--store", str(tmp_path / "s.db")]
    run = subprocess.run([sys.executable, "-m", "brdfdb.cli.main", *argv], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    for line in run.stderr.splitlines():
        assert line.startswith("brdfdb: "), run.stderr
    assert "Warning:" not in run.stderr and "warnings.warn" not in run.stderr


# ---------------------------------------------------------------------------------------------
# Readers: line splitting and UTF-16 (the text that becomes names and metadata)

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _latin1_astm(value: str) -> bytes:
    """matte_clay.astm with its SAMPLE_NAME replaced, as Latin-1 bytes (invalid UTF-8 when
    ``value`` holds a byte above 0x7f, so the reader falls back to Latin-1)."""
    text = (SAMPLES / "matte_clay.astm").read_text()
    rest = text.split("\n", 1)[1]
    return f"SAMPLE_NAME {value}\n{rest}".encode("latin-1")


@pytest.mark.parametrize("ch", ["\x85", "\x1c", "\x1d", "\x1e", "\x0b", "\x0c"])
def test_latin1_header_byte_does_not_split_a_line(ch: str) -> None:
    """Byte 0x85 in a Latin-1 header is U+0085, where ``str.splitlines`` breaks a line (as at
    U+001C-U+001E, vertical tab and form feed): the header lost its tail and line numbers shifted."""
    from brdfdb.errors import FormatError
    from brdfdb.io import astm

    value = f"clay{ch}batch \xe9 2"
    m = astm.read(_latin1_astm(value), "clay.astm")
    assert m.metadata["SAMPLE_NAME"] == value
    row = b"\n0.17453292519943295,0.0,0.0,0.0,"  # the first data row, on line 5
    bad = _latin1_astm(value).replace(row, row.replace(b",0.0,0.0,0.0,", b",x,0.0,0.0,"), 1)
    with pytest.raises(FormatError, match="line 5"):  # the line a text editor shows
        astm.read(bad, "clay.astm")


def test_csv_header_byte_does_not_split_a_line() -> None:
    from brdfdb.io import gonio_csv

    text = (SAMPLES / "red_lacquer.csv").read_text().replace("# SAMPLE_NAME: Red lacquer",
                                                              "# SAMPLE_NAME: Red\x85lacquer \xe9", 1)
    m = gonio_csv.read(text.encode("latin-1"), "red.csv")
    assert "Red\x85lacquer \xe9" in m.description


@pytest.mark.parametrize("codec", ["utf-16", "utf-16-le", "utf-16-be", "utf-32"])
@pytest.mark.parametrize("sample", ["matte_clay.astm", "red_lacquer.csv"])
def test_utf16_text_is_read(codec: str, sample: str) -> None:
    """A UTF-16 file (with or without its byte-order mark) was refused as "binary data (NUL
    byte)": it reads as the same measurement as its UTF-8 original, format detected."""
    from brdfdb import io as bio

    text = (SAMPLES / sample).read_text(encoding="utf-8").replace("\n", "\r\n")
    data = text.encode(codec)
    fmt = bio.detect_format(data, "no-extension")
    want = bio.reader(fmt).read(text.encode("utf-8"), sample)
    got = bio.reader(fmt).read(data, sample)
    assert fmt == Path(sample).suffix.lstrip(".") and got.metadata == want.metadata
    assert (got.values == want.values).all() and (got.angles == want.angles).all()


def test_broken_utf16_says_save_as_utf8() -> None:
    from brdfdb.errors import FormatError
    from brdfdb.io import astm

    data = (SAMPLES / "matte_clay.astm").read_text().encode("utf-16")[:-1]  # odd length: truncated
    with pytest.raises(FormatError, match=r"UTF-16 text .*save it as UTF-8"):
        astm.read(data, "clay.astm")


@SETTINGS
@given(text=st.text(st.characters(exclude_categories=("Cs",)), max_size=200))
def test_split_lines_breaks_only_at_line_feeds(text: str) -> None:
    """Reference: the text split at '\\n' with one '\\r' before it dropped (what a reader of
    the file in a text editor with Unix or Windows line ends counts)."""
    from brdfdb.io.text import split_lines

    if "\n" not in text and "\r" in text:
        return  # a classic-Mac file: its own rule
    want = [line.removesuffix("\r") for line in text.split("\n")]
    if want and want[-1] == "":
        want.pop()
    assert split_lines(text) == want


# ---------------------------------------------------------------------------------------------
# Bidirectional overrides in the report and on the terminal

BIDI = [chr(c) for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A))]  # UAX #9 explicit controls
TROJAN = "paint\u202etxt.exe\u202c \u2067iso\u2069"


def _no_raw_bidi(text: str) -> bool:
    return not any(ch in text for ch in BIDI)


def test_report_pages_neutralise_bidi_controls() -> None:
    """Every ``{{ }}`` value of a page (text and attributes) shows bidirectional controls as
    escapes; markup passed as markup stays markup. Before: written raw, reordering the page."""
    from markupsafe import Markup

    from brdfdb.reports.site import environment

    env = environment()
    template = env.from_string('<p title="{{ x }}">{{ x }}</p>{{ m }}')
    html = template.render(x=TROJAN, m=Markup("<b>\u202e</b>"))
    assert _no_raw_bidi(html) and "paint\\u202etxt.exe\\u202c" in html and "<b>\\u202e</b>" in html
    row = {"name": TROJAN, "page": "materials/p.html", "thumb": "t.png", "format": "astm", "channels": "RGB",
           "samples": 10, "best": None, "kept": None, "kept_why": TROJAN, "best_error": None,
           "kept_error": None, "fit_time": None}
    page = env.get_template("index.html").render(rows=[row], version="0", rank_metric="l2")
    assert _no_raw_bidi(page) and page.count("paint\\u202etxt.exe") >= 2


@SETTINGS
@given(text=st.text(st.one_of(st.sampled_from(BIDI), st.characters(exclude_categories=("Cs",))), max_size=40))
def test_terminal_text_has_no_control_or_bidi_character(text: str) -> None:
    """What the CLI prints of a name: nothing unprintable (controls, bidi, line breaks) is sent,
    and every printable character is kept."""
    from brdfdb.cli.common import printable

    shown = printable(text)
    assert shown.isprintable()
    assert all(ch in shown for ch in text if ch.isprintable())


def test_cli_lines_show_bidi_as_escapes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``ls`` and a one-line error with a name holding RTL overrides (before: ``\\x202e``, which
    reads as byte 0x20 and '2e')."""
    from brdfdb.cli.main import main
    from brdfdb.store import Store

    with Store(tmp_path / "s.db") as store:
        store.ingest(make_measurement(50, name=TROJAN))
    assert main(["ls", "--store", str(tmp_path / "s.db")]) == 0
    out = capsys.readouterr().out
    assert _no_raw_bidi(out) and "\\u202e" in out
    assert main(["show", TROJAN + "x", "--store", str(tmp_path / "s.db")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("brdfdb: ") and _no_raw_bidi(err) and "\\u202e" in err
