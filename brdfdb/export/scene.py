"""Fill database materials into a scene: only those it references, each as simple as allowed.

A scene refers to a stored measurement by name (or by the first 8 or more hex digits of its
sha256) with the prefix ``brdfdb:``:

* Mitsuba 3 XML: a placeholder ``<bsdf type="..." id="brdfdb:NAME"/>`` (replaced in place)
  and/or ``<ref id="brdfdb:NAME"/>`` (a definition is inserted at the top of the scene when
  the scene has none). Relative ``filename`` values are rewritten as absolute paths of the
  input's folder, so meshes and textures still load from the output folder.
* glTF 2.0 (``.gltf``/``.glb``): a material whose ``name`` is ``brdfdb:NAME`` (or whose
  ``extras.brdfdb`` is ``NAME``) is replaced in place, index kept, so meshes keep pointing at it.
  External buffers are embedded as data URIs, so the written ``.gltf`` stands alone.

For each referenced material the candidates are the closed-form Lambertian
(:func:`~brdfdb.export.material.diffuse_fit`) and the export of its best stored fit; the
simplest one is written whose error exceeds the best candidate's by at most ``tolerance``
times the data's weighted RMS of f cos(theta_i) (so 5 % means "costs at most 5 % of the
signal"): a matte material becomes a plain ``diffuse``, not a microfacet blend. Nothing the
scene does not reference is written. The input is never modified; the scene goes to
``DIR/<its file name>`` and one JSON record per material (provenance and errors) to
``DIR/materials/<safe name>.json``, every name through :mod:`brdfdb.sanitize`.
"""

from __future__ import annotations

import copy
import difflib
import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brdfdb.errors import BrdfdbError
from brdfdb.export import json_export, mitsuba
from brdfdb.export.material import ExportMaterial, Samples, build, diffuse_fit, finish, lobe_from_params
from brdfdb.sanitize import safe_filename, safe_join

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
        hits = [s["name"] for s in store.summaries() if str(s["sha256"]).startswith(low)]
        if len(hits) == 1:
            return hits[0]
    close = difflib.get_close_matches(ref, names, n=3, cutoff=0.3) or names[:3]
    hint = f"; closest: {', '.join(close)}" if close else "; the store is empty"
    raise BrdfdbError(f"{source}: material reference {PREFIX}{ref} is not in the store{hint}")


def simplest_material(store: Any, name: str, target: str, tolerance: float, seed: int = 0) -> ExportMaterial:
    """The simplest candidate within ``tolerance`` (see the module notes)."""
    m = store.load(name)
    samples = Samples(m)
    record = diffuse_fit(samples)
    mapped = lobe_from_params(record["model"], record["params"], len(record["params"]["kd"]))
    assert mapped is not None
    diffuse = finish(m, record, target, mapped[0], ["closed-form Lambertian (the simplest candidate)"], None,
                     samples)
    candidates = [diffuse]
    records = store.fits(name)
    if records:
        candidates.append(build(m, records, target, seed=seed, samples=samples))
    best = min(c.error for c in candidates)
    for cand in candidates:
        if cand.error - best <= tolerance * samples.rms:
            cand.notes.append(f"simplest of {len(candidates)} candidates within tolerance {tolerance:.3g} "
                              f"of the data RMS (best error {best:.6g})")
            return cand
    return candidates[-1]  # not reached: the best candidate is always within tolerance


def fill_scene(store: Any, scene: str | Path, out_dir: str | Path, tolerance: float = DEFAULT_TOLERANCE,
               seed: int = 0) -> SceneResult:
    """Write the scene with its referenced materials filled in (Mitsuba XML or glTF)."""
    scene = Path(scene)
    if not scene.is_file():
        raise BrdfdbError(f"{scene}: no such scene file")
    kind = {".xml": "mitsuba", ".gltf": "gltf", ".glb": "gltf"}.get(scene.suffix.lower())
    if kind is None:
        raise BrdfdbError(f"{scene}: unknown scene format; expected Mitsuba .xml or glTF .gltf/.glb")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = safe_join(out_dir, safe_filename(scene.stem, ext=scene.suffix.lower()))
    if out.resolve() == scene.resolve():
        raise BrdfdbError(f"{scene}: the output would overwrite the input scene; choose another folder")
    filler = _fill_mitsuba if kind == "mitsuba" else _fill_gltf
    result = filler(store, scene, out, tolerance, seed)
    result.records = _write_records(out_dir, result.materials)
    return result


def _write_records(out_dir: Path, materials: dict[str, ExportMaterial]) -> list[Path]:
    folder = out_dir / "materials"
    folder.mkdir(exist_ok=True)
    taken: set[str] = set()
    paths = []
    for mat in materials.values():
        path = safe_join(folder, safe_filename(mat.name, taken, ".json"))
        path.write_text(json.dumps(json_export.to_json(mat), indent=2, allow_nan=False, default=str) + "\n")
        paths.append(path)
    return paths


def _materials(store: Any, refs: list[str], source: Path, target: str, tolerance: float,
               seed: int) -> dict[str, ExportMaterial]:
    names = {ref: resolve_reference(store, ref, source) for ref in dict.fromkeys(refs)}
    return {ref: simplest_material(store, name, target, tolerance, seed) for ref, name in names.items()}


# ---------------------------------------------------------------------------------------------
# Mitsuba 3 XML


def _parse_xml(path: Path) -> ET.ElementTree:
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        return ET.parse(path, parser=parser)
    except ET.ParseError as exc:
        raise BrdfdbError(f"{path}: not well-formed XML ({exc})") from None


def _fill_mitsuba(store: Any, scene: Path, out: Path, tolerance: float, seed: int) -> SceneResult:
    tree = _parse_xml(scene)
    root = tree.getroot()
    parents = {child: parent for parent in root.iter() for child in parent}
    refs = [el.get("id", "")[len(PREFIX):] for el in root.iter() if el.get("id", "").startswith(PREFIX)]
    mats = _materials(store, refs, scene, "mitsuba", tolerance, seed)
    defined = set()
    for el in list(root.iter()):
        obj_id = el.get("id", "")
        if el.tag != "ref" and obj_id.startswith(PREFIX):
            parent = parents[el]
            i = list(parent).index(el)
            parent.remove(el)
            _insert(parent, i, mats[obj_id[len(PREFIX):]], obj_id)
            defined.add(obj_id)
    for pos, ref in enumerate(r for r in mats if PREFIX + r not in defined):
        _insert(root, pos, mats[ref], PREFIX + ref)
    _absolute_filenames(root, scene.parent)
    ET.indent(root)
    out.write_text(ET.tostring(root, encoding="unicode") + "\n", encoding="utf-8")
    return SceneResult(out, materials=mats)


def _insert(parent: ET.Element, index: int, mat: ExportMaterial, obj_id: str) -> None:
    for k, el in enumerate([*mitsuba.comments(mat), mitsuba.bsdf_element(mat, obj_id)]):
        parent.insert(index + k, el)


def _absolute_filenames(root: ET.Element, base: Path) -> None:
    for el in root.iter("string"):
        value = el.get("value", "")
        if el.get("name") == "filename" and value and not Path(value).is_absolute():
            el.set("value", str((base / value).resolve()))


# ---------------------------------------------------------------------------------------------
# glTF 2.0


def _gltf_reference(material: Any) -> str | None:
    name = material.name or ""
    if name.startswith(PREFIX):
        return name[len(PREFIX):]
    extra = (material.extras or {}).get("brdfdb") if isinstance(material.extras, dict) else None
    return extra if isinstance(extra, str) else None


def _fill_gltf(store: Any, scene: Path, out: Path, tolerance: float, seed: int) -> SceneResult:
    import pygltflib

    from brdfdb.export import gltf

    try:
        doc = pygltflib.GLTF2().load(str(scene))
    except Exception as exc:  # pygltflib raises assorted errors for a bad file
        raise BrdfdbError(f"{scene}: not a readable glTF file ({exc})") from None
    doc = copy.deepcopy(doc)
    refs = [r for r in (_gltf_reference(m) for m in doc.materials) if r is not None]
    mats = _materials(store, refs, scene, "gltf", tolerance, seed)
    used = set(doc.extensionsUsed or [])
    for i, material in enumerate(doc.materials):
        ref = _gltf_reference(material)
        if ref is not None:
            doc.materials[i], exts = gltf.gltf_material(mats[ref], name=material.name)
            used.update(exts)
    doc.extensionsUsed = sorted(used)
    if out.suffix == ".glb":
        doc.save_binary(str(out))
    else:
        doc.convert_buffers(pygltflib.BufferFormat.DATAURI)
        out.write_text(doc.gltf_to_json() + "\n", encoding="utf-8")
    return SceneResult(out, materials=mats)
