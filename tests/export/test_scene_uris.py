"""A scene's external references never make brdfdb read a file outside the scene's folder.

The bug: ``export --scene evil.gltf`` with ``buffers[0].uri = "/etc/passwd"`` (or ``../../x``)
copied the whole file into the output as a base64 data URI. Hypothesis composes URIs from
absolute paths, ``..``, ``file:`` and other schemes, links inside the folder that point out of
it, and percent-encoding of any character; the reference is the file system: a URI is accepted
only if the file it names, after percent-decoding and resolution, is inside the scene's folder,
and the secret's bytes never reach the output. ``data:`` URIs stay allowed.
"""

from __future__ import annotations

import base64
import json
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.errors import BrdfdbError
from brdfdb.export.scene import _embed_buffers, fill_scene, scene_file
from tests.reliability.budget import examples

pygltflib = pytest.importorskip("pygltflib")

SECRET = b"secret outside the scene folder: never copied\n" * 3
INSIDE = b"a buffer of the scene itself\n"


@pytest.fixture(scope="module")
def layout(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``base/outside/secret.bin`` and ``base/scene/`` with files, and links out of and within it."""
    base = tmp_path_factory.mktemp("uris")
    (base / "outside").mkdir()
    (base / "outside" / "secret.bin").write_bytes(SECRET)
    scene = base / "scene"
    (scene / "sub").mkdir(parents=True)
    (scene / "inside.bin").write_bytes(INSIDE)
    (scene / "sub" / "inside2.bin").write_bytes(INSIDE)
    (scene / "a b%.bin").write_bytes(INSIDE)
    (scene / "link_out.bin").symlink_to(base / "outside" / "secret.bin")
    (scene / "link_dir").symlink_to(base / "outside", target_is_directory=True)
    (scene / "link_in.bin").symlink_to("inside.bin")
    (scene / "s.gltf").write_text("{}")
    return base


def _encode(text: str, mask: list[bool]) -> str:
    """Percent-encode the ASCII characters where ``mask`` (repeated) is set."""
    return "".join(f"%{ord(ch):02X}" if mask and mask[i % len(mask)] and ord(ch) < 128 else ch
                   for i, ch in enumerate(text))


PREFIXES = ["", "./", "../", "../../", "/", "//", "sub/../", "sub/../../", "file:", "file://", "file:///",
            "http://example.com/", "link_dir/", "link_dir/../", "sub/", "%2e%2e/", "..%2f", ".%2e/",
            "\\..\\", "C:/", "data/../"]
NAMES = ["inside.bin", "sub/inside2.bin", "link_in.bin", "link_out.bin", "secret.bin", "outside/secret.bin",
         "a%20b%25.bin", "a b%.bin", "nothing.bin", "", ".", "..", "sub"]


@st.composite
def uris(draw, base: Path) -> str:
    prefix = draw(st.sampled_from([*PREFIXES, str(base) + "/", str(base / "outside") + "/"]))
    name = draw(st.sampled_from(NAMES))
    mask = draw(st.lists(st.booleans(), max_size=8))
    encode = draw(st.booleans())
    text = prefix + name
    return _encode(text, mask) if encode else text


def _check_uri(layout: Path, uri: str) -> None:
    scene = layout / "scene" / "s.gltf"
    folder = (layout / "scene").resolve()
    try:
        path = scene_file(scene, uri, "buffers[0].uri")
    except BrdfdbError as exc:
        assert "\n" not in str(exc) and "buffers[0].uri" in str(exc)
        return
    assert path.resolve().is_relative_to(folder), (uri, path)
    assert path.read_bytes() == INSIDE, uri


@settings(max_examples=examples(400), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_buffer_uris_never_leave_the_scene_folder(layout: Path, data) -> None:
    _check_uri(layout, data.draw(uris(layout)))


@settings(max_examples=examples(200), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(st.characters(codec="utf-8"), max_size=40))
def test_arbitrary_uri_text_never_leaves_the_scene_folder(layout: Path, text: str) -> None:
    _check_uri(layout, text)


@pytest.mark.parametrize("uri", ["/etc/passwd", "../outside/secret.bin", "link_out.bin",
                                 "link_dir/secret.bin", "%2E%2E/outside/secret.bin", "file:///etc/passwd",
                                 "ABSOLUTE"])
def test_embedding_refuses_outside_files(layout: Path, uri: str) -> None:
    uri = str(layout / "outside" / "secret.bin") if uri == "ABSOLUTE" else uri
    doc = pygltflib.GLTF2(buffers=[pygltflib.Buffer(uri=uri, byteLength=len(SECRET))])
    with pytest.raises(BrdfdbError, match="outside the scene's folder"):
        _embed_buffers(doc, layout / "scene" / "s.gltf")
    assert doc.buffers[0].uri == uri


def test_embedding_keeps_data_uris_and_reads_inside_files(layout: Path) -> None:
    data_uri = "data:application/octet-stream;base64," + base64.b64encode(b"1234").decode()
    doc = pygltflib.GLTF2(buffers=[pygltflib.Buffer(uri=data_uri, byteLength=4),
                                   pygltflib.Buffer(uri="sub/inside2.bin", byteLength=len(INSIDE)),
                                   pygltflib.Buffer(uri="a%20b%25.bin", byteLength=len(INSIDE))])
    _embed_buffers(doc, layout / "scene" / "s.gltf")
    assert doc.buffers[0].uri == data_uri
    for b in doc.buffers[1:]:
        assert base64.b64decode(b.uri.split(",", 1)[1]) == INSIDE


def _gltf_scene(folder: Path, uri: str) -> Path:
    doc = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0"),
                          materials=[pygltflib.Material(name="brdfdb:paper_white_rgb")],
                          buffers=[pygltflib.Buffer(uri=uri, byteLength=len(SECRET))])
    path = folder / "evil.gltf"
    path.write_text(doc.gltf_to_json())
    return path


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_evil_scene_is_refused_end_to_end(store, layout: Path, tmp_path: Path, suffix: str) -> None:
    """The reported case: buffers[0].uri naming a file outside; refused, and nothing written."""
    src = _gltf_scene(layout / "scene", str(layout / "outside" / "secret.bin"))
    if suffix == ".glb":  # a glb with only a JSON chunk, whose buffer is the external file
        chunk = src.read_bytes() + b" " * (-len(src.read_bytes()) % 4)
        src = layout / "scene" / "evil.glb"
        src.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + 8 + len(chunk))
                        + struct.pack("<I", len(chunk)) + b"JSON" + chunk)
        assert pygltflib.GLTF2().load(str(src)).buffers[0].uri.endswith("secret.bin")
    with pytest.raises(BrdfdbError, match="outside the scene's folder"):
        fill_scene(store, src, tmp_path / "out")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.gl*"))


def test_inside_buffer_is_embedded_end_to_end(store, layout: Path, tmp_path: Path) -> None:
    src = _gltf_scene(layout / "scene", "inside.bin")
    result = fill_scene(store, src, tmp_path / "out")
    text = result.scene.read_text()
    uri = json.loads(text)["buffers"][0]["uri"]
    assert base64.b64decode(uri.split(",", 1)[1]) == INSIDE
    assert base64.b64encode(SECRET).decode()[:40] not in text


def test_mitsuba_include_is_rewritten_like_filename(store, layout: Path, tmp_path: Path) -> None:
    """<include> paths become absolute like filename ones (the output lives elsewhere)."""
    scene = layout / "scene" / "m.xml"
    scene.write_text('<scene version="3.0.0"><include filename="sub/part.xml"/>'
                     '<shape type="obj"><string name="filename" value="mesh.obj"/>'
                     '<ref id="brdfdb:paper_white_rgb"/></shape></scene>')
    result = fill_scene(store, scene, tmp_path / "out")
    root = ET.fromstring(result.scene.read_text())
    folder = scene.parent.resolve()
    assert root.find("include").get("filename") == str(folder / "sub" / "part.xml")
    assert root.find("shape/string").get("value") == str(folder / "mesh.obj")


def test_mitsuba_external_entity_is_not_read(store, layout: Path, tmp_path: Path) -> None:
    """An XML external entity naming a file outside: refused or left unexpanded, never copied."""
    secret = layout / "outside" / "secret.bin"
    scene = layout / "scene" / "e.xml"
    scene.write_text(f'<!DOCTYPE scene [<!ENTITY leak SYSTEM "file://{secret}">]>\n'
                     '<scene version="3.0.0"><shape type="sphere"><string name="note" value="x"/>'
                     '<ref id="brdfdb:paper_white_rgb"/></shape><bsdf type="diffuse" id="t">&leak;</bsdf>'
                     '</scene>')
    try:
        result = fill_scene(store, scene, tmp_path / "out")
    except BrdfdbError as exc:
        assert "\n" not in str(exc)
        return
    assert SECRET.decode().splitlines()[0] not in result.scene.read_text()


#: Folder-name pieces special to Mitsuba's attribute substitution ($name, \$) or to paths.
FOLDER_PIECES = st.sampled_from(["$", "$$", "${x}", "$x", "\\", "\\$", "\\\\", "a", " ", "{", "}", "é",
                                 "\U0001f600", "%", "&", "'", '"', "<", ">", "#", ";"])
OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
PART = '<scene version="3.0.0"><shape type="sphere"/></scene>'


@settings(max_examples=examples(25), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pieces=st.lists(FOLDER_PIECES, min_size=1, max_size=6))
def test_mitsuba_scene_in_any_folder_loads_in_mitsuba(store, tmp_path_factory, pieces: list[str]) -> None:
    """A scene in a folder named with ``$`` (Mitsuba substitutes ``$name`` in attributes), ``\\$``
    or backslashes: the filled scene, written elsewhere, loads in Mitsuba 3 itself with its mesh
    and its included file found (before the fix a ``$`` in the folder gave "undefined parameter")."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    base = tmp_path_factory.mktemp("mi")
    folder = base / "".join(pieces).replace("/", "_")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "mesh.obj").write_text(OBJ)
    (folder / "sub").mkdir(exist_ok=True)
    (folder / "sub" / "part.xml").write_text(PART)
    scene = folder / "m.xml"
    scene.write_text('<scene version="3.0.0"><include filename="sub/part.xml"/>'
                     '<shape type="obj"><string name="filename" value="mesh.obj"/>'
                     '<ref id="brdfdb:paper_white_rgb"/></shape></scene>')
    result = fill_scene(store, scene, base / "out")
    loaded = mi.load_file(str(result.scene))
    assert len(loaded.shapes()) == 2  # the mesh and the included sphere


def test_mitsuba_scene_in_a_folder_xml_cannot_name_is_one_line(store, tmp_path: Path) -> None:
    folder = tmp_path / "a\x01b"
    folder.mkdir()
    scene = folder / "m.xml"
    scene.write_text('<scene version="3.0.0"><shape type="obj"><string name="filename" value="mesh.obj"/>'
                     '<ref id="brdfdb:paper_white_rgb"/></shape></scene>')
    with pytest.raises(BrdfdbError, match="cannot be written in a Mitsuba scene"):
        fill_scene(store, scene, tmp_path / "out")
