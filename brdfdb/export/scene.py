"""Fill database materials into a scene: only those it references, each as simple as allowed.

A scene refers to a stored measurement by name (or by the first 8 or more hex digits of its
sha256) with the prefix ``brdfdb:``:

* Mitsuba 3 XML: a placeholder ``<bsdf type="..." id="brdfdb:NAME"/>`` (replaced in place)
  and/or ``<ref id="brdfdb:NAME"/>`` (a definition is inserted at the top of the scene when
  the scene has none). Relative ``filename`` values (``<string name="filename">`` and
  ``<include filename=...>``) are rewritten as absolute paths of the input's folder, so meshes,
  textures and included files still load from the output folder. brdfdb reads none of them.
* glTF 2.0 (``.gltf``/``.glb``): a material whose ``name`` is ``brdfdb:NAME`` (or whose
  ``extras.brdfdb`` is ``NAME``) is replaced in place, index kept, so meshes keep pointing at it.
  External buffers are embedded as data URIs, so the written ``.gltf`` stands alone; a buffer
  is read only if its URI (percent-decoded, after symlink resolution) names a file inside the
  scene's own folder, otherwise the fill is refused: a scene from elsewhere cannot make brdfdb
  copy ``/etc/passwd`` or ``../../secret`` into its output. ``data:`` URIs are kept; image URIs
  are never read.

For each referenced material the candidates are the closed-form Lambertian
(:func:`~brdfdb.export.choose.diffuse_fit`) and the export of its best stored fit; the
simplest one is written whose error exceeds the best candidate's by at most ``tolerance``
times the data's weighted RMS of f cos(theta_i) (so 5 % means "costs at most 5 % of the
signal"): a matte material becomes a plain ``diffuse``, not a microfacet blend. Nothing the
scene does not reference is written.

Nothing is swapped silently: when the simplest candidate is kept although the stored fit
itself is better by more than the tolerance (because the target could not keep the fit:
its export fails the export gate, :func:`~brdfdb.export.gate.gate_problem`), or when the
material written fails the gate, the fill is refused with the reason (``force`` writes it,
and the reason goes into the material's notes and :attr:`SceneResult.problems`). A
simplification within the tolerance is stated in the material's notes and returned in
:attr:`SceneResult.choices`. The input is never modified; the scene goes to
``DIR/<its file name>`` and one JSON record per material (provenance and errors) to
``DIR/materials/<safe name>.json``, every name through :mod:`brdfdb.sanitize`.
"""

from __future__ import annotations

import copy
import difflib
import json
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brdfdb.errors import BrdfdbError
from brdfdb.export.assemble import finish
from brdfdb.export.choose import diffuse_fit
from brdfdb.export.convert import lobe_from_params
from brdfdb.export.gate import gate_problem
from brdfdb.export.material import ExportMaterial
from brdfdb.export.samples import Samples
from brdfdb.export.session import ExportSession
from brdfdb.export.targets import get_target, scene_target
from brdfdb.safeio import OutputRoot, shown
from brdfdb.sanitize import safe_filename, safe_join, xml_text

#: Prefix that marks a reference to a database material.
PREFIX = "brdfdb:"
#: Default tolerance: 5 % of the data's RMS.
DEFAULT_TOLERANCE = 0.05
#: Shortest sha256 prefix accepted as an id.
MIN_SHA_PREFIX = 8


@dataclass
class SceneResult:
    """What a fill wrote: the scene file, the material records, and each material chosen."""

    scene: Path
    records: list[Path] = field(default_factory=list)
    materials: dict[str, ExportMaterial] = field(default_factory=dict)  # reference -> material
    choices: dict[str, str] = field(default_factory=dict)  # reference -> why this candidate, in words
    problems: list[str] = field(default_factory=list)  # what failed the gate (written only with force)


def parse_tolerance(text: str | float) -> float:
    """``5%`` or ``0.05`` -> 0.05."""
    raw = str(text).strip()
    try:
        value = float(raw[:-1]) / 100.0 if raw.endswith("%") else float(raw)
    except ValueError:
        raise BrdfdbError(f"--tolerance {raw!r}: expected a fraction (0.05) or a percentage (5%)") from None
    if not 0.0 <= value < 10.0:
        raise BrdfdbError(f"--tolerance {raw!r}: expected a value from 0 to 1000%")
    return value


def resolve_reference(store: Any, ref: str, source: Path) -> str:
    """The stored measurement a reference names; a one-line error listing the closest names."""
    names = store.names()
    if ref in names:
        return ref
    low = ref.lower()
    if len(low) >= MIN_SHA_PREFIX and all(c in "0123456789abcdef" for c in low):
        hits = [s.name for s in store.summaries() if s.sha256.startswith(low)]
        if len(hits) == 1:
            return hits[0]
    close = difflib.get_close_matches(ref, names, n=3, cutoff=0.3) or names[:3]
    hint = f"; closest: {', '.join(close)}" if close else "; the store is empty"
    raise BrdfdbError(f"{source}: material reference {PREFIX}{ref} is not in the store{hint}")


def simplest_material(store: Any, name: str, target: str, tolerance: float, seed: int = 0,
                      session: ExportSession | None = None) -> tuple[ExportMaterial, str, str | None]:
    """The simplest candidate within ``tolerance`` (module notes), why it was chosen, and the
    problem that makes it untrustworthy (a silent swap or a gate failure), if any."""
    session = session or ExportSession()
    m = store.load(name)
    samples = Samples(m)
    record = diffuse_fit(samples)
    mapped = lobe_from_params(record.model, record.params, len(record.params["kd"]))
    assert mapped is not None
    diffuse = finish(m, record, get_target(target), mapped[0],
                     ["closed-form Lambertian (the simplest candidate)"], None, samples)
    candidates = [diffuse]
    records = store.fits(name)
    fitted = session.build(m, records, target, seed=seed, samples=samples) if records else None
    if fitted is not None:
        candidates.append(fitted)
    best = min(c.error for c in candidates)
    chosen = next(c for c in candidates if c.error - best <= tolerance * samples.rms)
    allowed = tolerance * samples.rms
    chosen.notes.append(f"simplest of {len(candidates)} candidates within tolerance {tolerance:.3g} "
                        f"of the data RMS (best error {best:.6g})")
    if fitted is None:
        return chosen, "a plain diffuse: the material has no stored fit", gate_problem(chosen)
    if chosen is fitted:
        return chosen, f"the {fitted.source_model} fit", gate_problem(chosen)
    why = (f"a plain diffuse (error {diffuse.error:.4g}) in place of the {fitted.source_model} fit "
           f"(source error {fitted.source_error:.4g}, exported {fitted.error:.4g})")
    if diffuse.error - fitted.source_error > allowed:
        loss = gate_problem(fitted) or "error above the fit's"
        problem = (f"{why}: the {target} export of the fit loses it ({loss}), so the diffuse was the better "
                   f"of the two written; the fit itself is better than the diffuse by more than the "
                   f"tolerance ({allowed:.4g})")
        return chosen, why, problem
    return chosen, f"{why}: within the tolerance ({allowed:.4g}) of the fit's error", gate_problem(chosen)


def fill_scene(store: Any, scene: str | Path, out_dir: str | Path, tolerance: float = DEFAULT_TOLERANCE,
               seed: int = 0, force: bool = False) -> SceneResult:
    """Write the scene with its referenced materials filled in (Mitsuba XML or glTF); refused
    (nothing written) when a material was swapped or fails the gate, unless ``force``."""
    scene = Path(scene)
    if not scene.is_file():
        raise BrdfdbError(f"{scene}: no such scene file")
    target = scene_target(scene)
    assert target.scene is not None
    out_dir = Path(out_dir)
    name = safe_filename(scene.stem, ext=scene.suffix.lower())
    if out_dir.is_dir():  # a planted link is refused (named) before the (slow) choice of materials
        OutputRoot(out_dir, create=False).refuse_links(out_dir / name, out_dir / "materials")
    out = safe_join(out_dir, name)
    if out.resolve() == scene.resolve():
        raise BrdfdbError(f"{scene}: the output would overwrite the input scene; choose another folder")
    choices = _materials(store, target.scene.references(scene), scene, target.name, tolerance, seed)
    problems = [f"{scene}: {PREFIX}{ref}: {problem}" for ref, (_, _, problem) in choices.items() if problem]
    if problems and not force:
        raise BrdfdbError(f"{'; '.join(problems)}; nothing written (--force writes the scene anyway)")
    mats = {ref: mat for ref, (mat, _, _) in choices.items()}
    for mat, _, problem in choices.values():
        if problem:
            mat.warnings.append(problem)
            mat.notes.append(f"WARNING (written with --force): {problem}")
    root = OutputRoot(out_dir)
    root.refuse_links(out, out_dir / "materials")  # every link refused before anything is written
    result = target.scene.fill(scene, out, mats, root)
    result.choices = {ref: why for ref, (_, why, _) in choices.items()}
    result.problems = problems
    result.records = _write_records(root, result.materials)
    return result


def _write_records(root: OutputRoot, materials: dict[str, ExportMaterial]) -> list[Path]:
    from brdfdb.export import json_export

    folder = root.mkdir(root.path / "materials")
    taken: set[str] = set()
    paths = []
    for mat in materials.values():
        path = safe_join(folder, safe_filename(mat.name, taken, ".json"))
        text = json.dumps(json_export.to_json(mat), indent=2, allow_nan=False, default=str)
        root.write_text(path, text + "\n")
        paths.append(path)
    return paths


def _materials(store: Any, refs: list[str], source: Path, target: str, tolerance: float,
               seed: int) -> dict[str, tuple[ExportMaterial, str, str | None]]:
    names = {ref: resolve_reference(store, ref, source) for ref in dict.fromkeys(refs)}
    session = ExportSession()  # one refit per material and model, whatever refers to it
    return {ref: simplest_material(store, name, target, tolerance, seed, session)
            for ref, name in names.items()}


# ---------------------------------------------------------------------------------------------
# Mitsuba 3 XML


def _parse_xml(path: Path) -> ET.ElementTree:
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        return ET.parse(path, parser=parser)
    except ET.ParseError as exc:
        raise BrdfdbError(f"{path}: not well-formed XML ({exc})") from None


def mitsuba_references(scene: Path) -> list[str]:
    """The ``brdfdb:`` references of a Mitsuba scene, in order of appearance."""
    root = _parse_xml(scene).getroot()
    return [el.get("id", "")[len(PREFIX):] for el in root.iter() if el.get("id", "").startswith(PREFIX)]


def fill_mitsuba(scene: Path, out: Path, mats: dict[str, ExportMaterial], root: OutputRoot) -> SceneResult:
    output, root = root, _parse_xml(scene).getroot()
    parents = {child: parent for parent in root.iter() for child in parent}
    defined = set()
    for el in list(root.iter()):
        obj_id = el.get("id", "")
        if el.tag != "ref" and obj_id.startswith(PREFIX):
            parent = parents[el]
            i = list(parent).index(el)
            parent.remove(el)
            _insert(parent, i, mats[obj_id[len(PREFIX):]], obj_id)
            defined.add(obj_id)
    pos = 0
    for ref in (r for r in mats if PREFIX + r not in defined):
        pos = _insert(root, pos, mats[ref], PREFIX + ref)  # each block after the previous one
    _absolute_filenames(root, scene)
    ET.indent(root)
    output.write_text(out, ET.tostring(root, encoding="unicode") + "\n")
    return SceneResult(out, materials=mats)


def _insert(parent: ET.Element, index: int, mat: ExportMaterial, obj_id: str) -> int:
    """Insert the material's comment block and its BSDF at ``index``; returns the index after them."""
    from brdfdb.export import mitsuba

    block = [*mitsuba.comments(mat), mitsuba.bsdf_element(mat, obj_id)]
    for k, el in enumerate(block):
        parent.insert(index + k, el)
    return index + len(block)


def _absolute_filenames(root: ET.Element, scene: Path) -> None:
    """Relative file references made absolute (the output lives elsewhere); none is read here.

    The value as written stays as it is (it is Mitsuba's text already: a ``$param`` in it is the
    scene's own); the scene's folder put before it is written as Mitsuba reads it: each ``$`` as
    ``\\$`` (its parser substitutes ``$name`` in every attribute, ``\\$`` is a literal ``$``, other
    backslashes are kept; checked with ``mitsuba.load_file``)."""
    folder: str | None = None
    for el in root.iter():
        attr = "value" if el.tag == "string" and el.get("name") == "filename" else \
            "filename" if el.tag == "include" else None
        value = el.get(attr, "") if attr else ""
        if value and not Path(value).is_absolute():
            folder = folder or _mitsuba_folder(scene)
            el.set(attr, f"{folder}/{value}")


def _mitsuba_folder(scene: Path) -> str:
    """The scene's resolved folder as Mitsuba attribute text; one that XML cannot hold is refused."""
    from brdfdb.export import mitsuba

    folder = str(scene.parent.resolve())
    if xml_text(folder) != folder:  # control characters, or bytes that are not UTF-8
        raise BrdfdbError(f"{shown(scene)}: the path of its folder ({shown(folder)}) cannot be written in "
                          "a Mitsuba scene (XML 1.0 holds no control characters and the file is UTF-8), "
                          "so its relative file names cannot be made absolute; move the scene and its "
                          "files to a folder with a plain name")
    return mitsuba.attribute_text(folder)


# ---------------------------------------------------------------------------------------------
# glTF 2.0


def _gltf_reference(material: Any) -> str | None:
    name = material.name or ""
    if name.startswith(PREFIX):
        return name[len(PREFIX):]
    extra = (material.extras or {}).get("brdfdb") if isinstance(material.extras, dict) else None
    return extra if isinstance(extra, str) else None


def _load_gltf(scene: Path) -> Any:
    import pygltflib

    try:
        return pygltflib.GLTF2().load(str(scene))
    except Exception as exc:  # pygltflib raises assorted errors for a bad file
        raise BrdfdbError(f"{scene}: not a readable glTF file ({exc})") from None


def gltf_references(scene: Path) -> list[str]:
    """The ``brdfdb:`` references of a glTF scene, in order of its materials."""
    doc = _load_gltf(scene)
    _buffer_files(doc, scene)  # a reference outside the scene's folder is refused before any work
    return [r for r in (_gltf_reference(m) for m in doc.materials) if r is not None]


def fill_gltf(scene: Path, out: Path, mats: dict[str, ExportMaterial], root: OutputRoot) -> SceneResult:
    import pygltflib

    from brdfdb.export import gltf

    doc = copy.deepcopy(_load_gltf(scene))
    _embed_buffers(doc, scene)  # before pygltflib could open a buffer file itself
    used = set(doc.extensionsUsed or [])
    for i, material in enumerate(doc.materials):
        ref = _gltf_reference(material)
        if ref is not None:
            doc.materials[i], exts = gltf.gltf_material(mats[ref], name=material.name)
            used.update(exts)
    doc.extensionsUsed = sorted(used)
    if out.suffix == ".glb":
        root.write_bytes(out, b"".join(doc.save_to_bytes()))
    else:
        doc.convert_buffers(pygltflib.BufferFormat.DATAURI)
        root.write_text(out, doc.gltf_to_json() + "\n")
    return SceneResult(out, materials=mats)


#: A URI with a scheme (``file:``, ``http:``, ...): RFC 3986 section 3.1.
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def scene_file(scene: Path, uri: str, what: str) -> Path:
    """The file a scene's relative URI names, if it lies inside the scene's folder (after
    percent-decoding and symlink resolution); a one-line error otherwise."""
    from urllib.parse import unquote

    folder = scene.parent.resolve()
    refused = BrdfdbError(f"{shown(scene)}: {what} refers to {shown(uri[:200])!r}, outside the scene's "
                          "folder; brdfdb reads only files inside the scene's own folder (copy it there)")
    if _SCHEME.match(uri) or "\0" in uri:
        raise refused
    hits = []
    for text in dict.fromkeys((unquote(uri), uri)):  # the glTF URI decoded, and as written
        if "\0" in text or os.path.isabs(text):
            raise refused
        path = (scene.parent / text).resolve()
        if not path.is_relative_to(folder):
            raise refused
        if path.is_file():
            hits.append(path)
    if not hits:
        raise BrdfdbError(f"{shown(scene)}: {what} refers to {shown(uri[:200])!r}, which is not a file in "
                          "the scene's folder")
    return hits[0]


def _buffer_files(doc: Any, scene: Path) -> dict[int, Path]:
    """The file of every external buffer (index -> path), each inside the scene's folder."""
    files = {}
    for i, buffer in enumerate(doc.buffers):
        uri = buffer.uri
        if uri is not None and not uri.startswith("data:"):
            files[i] = scene_file(scene, uri, f"buffers[{i}].uri")
    return files


def _embed_buffers(doc: Any, scene: Path) -> None:
    """Every external buffer as a data URI, read only from inside the scene's folder."""
    import base64

    for i, path in _buffer_files(doc, scene).items():
        data = path.read_bytes()
        doc.buffers[i].uri = "data:application/octet-stream;base64," + base64.b64encode(data).decode("ascii")
