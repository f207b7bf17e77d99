"""MaterialX export: ``standard_surface`` and ``open_pbr_surface`` materials, validated by MaterialX.

Autodesk Standard Surface (MaterialX ``ND_standard_surface_surfaceshader``) and OpenPBR
Surface 1.x (``ND_open_pbr_surface_surfaceshader``): ``specular_roughness`` r gives alpha = r^2
(GGX), so r = sqrt(alpha); dielectrics use ``specular_IOR`` / ``specular_ior`` with
``specular``/``specular_weight`` and ``specular_color``; metals ``metalness`` /
``base_metalness`` 1 with ``base_color`` the reflectance at normal incidence (both shading
models use an F82-style edge tint for metals; white edge tint here). The parameters come from
the glTF metallic-roughness set (:class:`~brdfdb.export.gltf_brdf.PbrParams`) fitted to the
measurement through the glTF 2.0 reference BRDF. Standard Surface and OpenPBR layer their
dielectric specular over the diffuse base with energy compensation, which is not evaluated
here (MaterialX ships shader generators, not a CPU evaluation), so the stated error is that of
the glTF BRDF of the same parameters, and each file says so. One document holds both
materials, ``<name>_standard_surface`` and ``<name>_open_pbr``.

Anisotropy (an anisotropic glTF set: alpha_t along the direction at ``anisotropy_rotation`` from
the tangent, alpha_b across it, :mod:`brdfdb.export.gltf_brdf`), each shading model by its own
mapping, so that both reach the same alpha_t and alpha_b:

* OpenPBR 1.0 (specification, "Specular": roughness anisotropy; MaterialX
  ``NG_open_pbr_anisotropy``): alpha_t = r^2 sqrt(2 / (1 + (1 - a)^2)), alpha_b = (1 - a) alpha_t,
  so ``specular_roughness_anisotropy`` a = 1 - alpha_b / alpha_t and ``specular_roughness``
  r = ((alpha_t^2 + alpha_b^2) / 2)^(1/4). OpenPBR has no rotation input: its ``geometry_tangent``
  is connected to the world tangent turned about the world normal by the rotation
  (``rotate3d``, degrees, right-handed, then ``normalize``), as Standard Surface's own graph does.
* Standard Surface (MaterialX ``mx_roughness_anisotropy``): alpha_x = r^2 / sqrt(1 - a),
  alpha_y = r^2 sqrt(1 - a) (a clamped to 0.98), so ``specular_anisotropy`` a = 1 - alpha_b / alpha_t,
  ``specular_roughness`` r = (alpha_t alpha_b)^(1/4), and ``specular_rotation`` the rotation in turns
  (its graph turns the tangent by ``specular_rotation`` x 360 degrees about the normal).
"""

from __future__ import annotations

import functools
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import MaterialX as mx  # noqa: N813 (the package's documented alias)
import numpy as np

from brdfdb.export import gltf
from brdfdb.export.files import comment_safe, note_written_name, write_text
from brdfdb.export.gltf import extras
from brdfdb.export.gltf_brdf import PbrParams
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial
from brdfdb.export.targets import Target
from brdfdb.sanitize import xml_text

realise, own, space, kind = gltf.realise, gltf.own, gltf.space, gltf.kind
#: What the stated error evaluates (see the module notes: not Standard Surface's own layering).
REFERENCE = "the glTF 2.0 reference BRDF of the same parameters (Standard Surface/OpenPBR not evaluated)"


def form_note(p: PbrParams) -> str:
    return ("written as MaterialX standard_surface and open_pbr_surface from glTF-style metallic-roughness "
            "parameters; the stated error is the glTF 2.0 BRDF's of these parameters, which these layered "
            "shading models approximate (their energy-compensated layering is not evaluated)")


def _color(v: tuple[float, float, float]) -> mx.Color3:
    return mx.Color3(*(float(x) for x in v))


#: Standard Surface clamps its anisotropy here (``mx_roughness_anisotropy``).
STANDARD_ANISOTROPY_MAX = 0.98


def open_pbr_anisotropy(at: float, ab: float) -> tuple[float, float]:
    """(specular_roughness, specular_roughness_anisotropy) of OpenPBR 1.0 giving alpha_t, alpha_b."""
    return float(((at * at + ab * ab) / 2.0) ** 0.25), float(1.0 - ab / at)


def standard_surface_anisotropy(at: float, ab: float) -> tuple[float, float]:
    """(specular_roughness, specular_anisotropy) of Standard Surface giving alpha_t, alpha_b."""
    return float((at * ab) ** 0.25), float(min(1.0 - ab / at, STANDARD_ANISOTROPY_MAX))


def _rotated_tangent(doc: mx.Document, base: str, degrees: float) -> mx.Node:
    """The world tangent turned about the world normal by ``degrees`` (OpenPBR's geometry_tangent)."""
    tangent = doc.addNode("tangent", f"{base}_tangent", "vector3")
    tangent.setInputValue("space", "world")
    normal = doc.addNode("normal", f"{base}_normal", "vector3")
    normal.setInputValue("space", "world")
    turned = doc.addNode("rotate3d", f"{base}_tangent_rotated", "vector3")
    turned.setConnectedNode("in", tangent)
    turned.setInputValue("amount", float(degrees))
    turned.setConnectedNode("axis", normal)
    unit = doc.addNode("normalize", f"{base}_tangent_rotated_unit", "vector3")
    unit.setConnectedNode("in", turned)
    return unit


def _anisotropy(doc: mx.Document, ss: mx.Node, op: mx.Node, p: PbrParams, base: str) -> None:
    """Both shading models' anisotropy inputs for an anisotropic glTF set (module notes)."""
    at, ab = p.alphas()
    turns = float(np.mod(p.anisotropy_rotation / (2.0 * np.pi), 1.0))
    r, a = standard_surface_anisotropy(at, ab)
    for key, value in (("specular_roughness", r), ("specular_anisotropy", a), ("specular_rotation", turns)):
        ss.setInputValue(key, value)
    r, a = open_pbr_anisotropy(at, ab)
    op.setInputValue("specular_roughness", r)
    op.setInputValue("specular_roughness_anisotropy", a)
    op.setConnectedNode("geometry_tangent", _rotated_tangent(doc, base, float(np.degrees(turns * 2 * np.pi))))


def add_materials(doc: mx.Document, mat: ExportMaterial, name: str | None = None) -> list[str]:
    """Add both surface shaders and their materials to ``doc``; returns the material names."""
    p = mat.pbr
    assert p is not None
    base = mx.createValidName(name or mat.name)
    info = json.dumps(extras(mat), default=str)  # ASCII: every control character as a \\u escape
    ss = doc.addNode("standard_surface", f"{base}_standard_surface_shader", "surfaceshader")
    for key, value in (("base", 1.0), ("base_color", _color(p.base_color)), ("metalness", p.metallic),
                       ("specular", p.specular), ("specular_color", _color(p.specular_color)),
                       ("specular_roughness", p.roughness), ("specular_IOR", p.ior)):
        ss.setInputValue(key, value if isinstance(value, mx.Color3) else float(value))
    op = doc.addNode("open_pbr_surface", f"{base}_open_pbr_shader", "surfaceshader")
    for key, value in (("base_weight", 1.0), ("base_color", _color(p.base_color)),
                       ("base_metalness", p.metallic), ("specular_weight", p.specular),
                       ("specular_color", _color(p.specular_color)), ("specular_roughness", p.roughness),
                       ("specular_ior", p.ior)):
        op.setInputValue(key, value if isinstance(value, mx.Color3) else float(value))
    if p.anisotropic:
        _anisotropy(doc, ss, op, p, base)
    names = []
    for shader, suffix in ((ss, "standard_surface"), (op, "open_pbr")):
        m = doc.addMaterialNode(f"{base}_{suffix}", shader)
        m.setDocString(comment_safe(" | ".join(mat.summary_lines())))
        m.setAttribute("brdfdb", info)
        names.append(m.getName())
    return names


def to_document(mat: ExportMaterial) -> mx.Document:
    doc = mx.createDocument()
    for line in mat.summary_lines():
        doc.addChildOfCategory("comment").setDocString(" " + comment_safe(line) + " ")
    add_materials(doc, mat)
    return doc


@functools.cache
def _libraries() -> mx.Document:
    """MaterialX's standard libraries, loaded once per process (never modified: imported by copy)."""
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    return lib


def validate(doc: mx.Document) -> None:
    """Validate against the standard libraries (raises ValueError with MaterialX's message)."""
    checked = mx.createDocument()
    checked.copyContentFrom(doc)
    checked.importLibrary(_libraries())
    ok, message = checked.validate()
    if not ok:
        raise ValueError(f"MaterialX validation failed: {message}")


def to_xml(doc: mx.Document) -> str:
    """The document as well-formed XML 1.0.

    MaterialX's own writer (``writeToXmlString``, pugixml) leaves ``<`` unescaped in attribute
    values and writes control characters as ``&#01;``, neither of which XML 1.0 allows, so a
    name with ``<`` in a ``doc`` attribute made a file that strict XML parsers refuse. This
    writes the same elements and attributes, in the same order, through ElementTree, which
    escapes markup in attributes; characters XML 1.0 cannot hold are replaced
    (:func:`brdfdb.sanitize.xml_text`). MaterialX reads the result back as an equal document
    (tests/reliability/test_export_escaping.py).
    """
    root = ET.Element(doc.getCategory(), {k: xml_text(doc.getAttribute(k)) for k in doc.getAttributeNames()})
    _add_children(root, doc)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _add_children(parent: ET.Element, element: mx.Element) -> None:
    for child in element.getChildren():
        if child.getCategory() == "comment":
            parent.append(ET.Comment(comment_safe(child.getDocString())))
            continue
        attrs = {"name": xml_text(child.getName())}
        attrs.update((k, xml_text(child.getAttribute(k))) for k in child.getAttributeNames())
        _add_children(ET.SubElement(parent, child.getCategory(), attrs), child)


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    note_written_name(mat, mx.createValidName(mat.name), "materialx",
                      "MaterialX element names hold only letters, digits and '_' (the full name is in "
                      "each material's brdfdb attribute)")
    doc = to_document(mat)
    validate(doc)
    return [write_text(path, to_xml(doc))]


TARGET = Target(
    name="materialx", title="MaterialX", suffixes=(".mtlx",), distributions=gltf.TARGET.distributions,
    pbr=True, reference=REFERENCE, realise=realise, own=own, form_note=form_note, write=write, space=space,
    kind=kind, anisotropic=True)

__all__ = ["TARGET", "Lobe", "add_materials", "realise", "to_document", "validate", "write"]
