"""Mitsuba 3 export: a BSDF as XML (standard library) or as the equivalent ``mi.load_dict`` dict.

Plugins (Mitsuba 3 documentation, "BSDFs"): ``diffuse`` (``reflectance``: f = R / pi),
``roughconductor`` (``distribution`` beckmann|ggx, ``alpha``, ``eta``, ``k``,
``specular_reflectance``; Beckmann ``alpha`` is the RMS slope m, masking the rational Smith G1;
GGX masking the exact Smith G1; ``material="none"`` gives F = 1) and ``blendbsdf``
(``weight`` w: f = (1 - w) f_bsdf0 + w f_bsdf1). Mitsuba's ``eval`` returns f cos(theta_o).

Forms written (stated in the file):

* diffuse: ``diffuse`` with reflectance kd;
* specular: ``roughconductor`` with ``specular_reflectance`` ks and the fit's eta/k; a
  dielectric's Fresnel is the conductor Fresnel with k = 0 (the same formula for a real index);
* blend: ``blendbsdf`` of ``diffuse`` (reflectance kd / (1 - w)) and ``roughconductor``
  (specular_reflectance ks / w), w = max ks / (max ks + max kd), which keeps both reflectances
  at most 1 whenever max kd + max ks <= 1. This is exact; ``roughplastic`` is not written for a
  fit with a diffuse term because its diffuse layer includes the coating's internal scattering
  and is not kd / pi (TOOLCHAIN.md).

Anisotropy (Mitsuba 3 ``roughconductor``: ``alpha_u``, ``alpha_v``; ``roughdielectric`` takes them
too, ``roughplastic`` only ``alpha``): alpha_u is the roughness along the shading frame's tangent
``s``, which Mitsuba builds from the shape's parametrisation (``dp_du``); no BSDF parameter turns
it. So the lobe is written with its rotation r in [0, pi/2) (a quarter turn is alpha_u and alpha_v
swapped, exact), and a rotation left over (r > 0) reaches Mitsuba through the shape: a second
file, ``<stem>_sample.xml``, holds a ``rectangle`` with ``to_world`` turned by r about its normal
(``<rotate z="1" angle="r in degrees"/>``), whose ``dp_du`` is then the lobe's u axis. A scene's
own shape needs the same turn of its uv tangent about the normal (stated in the file).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from brdfdb.export.convert import schlick_as_conductor
from brdfdb.export.files import comment_safe, note_written_name, write_text
from brdfdb.export.lobe import Lobe, shape_rotation
from brdfdb.export.material import ExportMaterial
from brdfdb.export.refine import Space, lobe_space
from brdfdb.export.scene import fill_mitsuba, mitsuba_references
from brdfdb.export.targets import SceneFill, Target
from brdfdb.sanitize import xml_text

#: Mitsuba scene-description version written in the files.
XML_VERSION = "3.0.0"
#: Plugin types written as ``<texture>`` elements.
TEXTURES = ("srgb",)


def realise(lobe: Lobe) -> tuple[Lobe, list[str], list[str]]:
    """Mitsuba expresses every lobe exactly, except Schlick Fresnel (no such roughconductor)."""
    approx: list[str] = []
    if lobe.fresnel == "schlick":
        lobe, note = schlick_as_conductor(lobe)
        approx.append(note)
    lobe = replace(lobe, masking="separable").canonical()
    return lobe, approx, [_form_note(lobe)]


#: What the stated error evaluates (this module's own re-implementation, checked against
#: Mitsuba's ``bsdf.eval`` in tests/export/test_mitsuba.py).
REFERENCE = "Mitsuba 3's diffuse/roughconductor/blendbsdf (separable Smith masking)"


def own(lobe: Lobe) -> list[tuple[Lobe, list[str]]]:
    """Mitsuba evaluates the realised lobe itself."""
    return [(lobe, [])]


def space(lobe: Lobe) -> Space:
    """kd, ks (per channel), alpha and a conductor's eta, k: what ``blendbsdf`` of ``diffuse`` and
    ``roughconductor`` takes."""
    return lobe_space(lobe, grey_ks=False)


def form_note(lobe: Lobe) -> str:
    note = _form_note(lobe)
    lobe = lobe.canonical()
    if lobe.isotropic or lobe.form == "diffuse":
        return note
    au, av = lobe.alphas
    note += f"; anisotropic: alpha_u {au:.6g} along the shape's dp_du, alpha_v {av:.6g}"
    if shape_rotation(lobe):
        note += (f", the tangent turned by {np.degrees(lobe.rotation):.6g} deg about the normal: on the "
                 "sample shape written beside this file (<stem>_sample.xml), or apply <rotate z=\"1\" "
                 f"angle=\"{np.degrees(lobe.rotation):.6g}\"/> to the uv tangent of the scene's shape")
    return note


def _form_note(lobe: Lobe) -> str:
    if lobe.form == "blend" and max(lobe.kd) + max(lobe.ks) > 1.0:
        return ("written as Mitsuba 'blendbsdf' of 'diffuse' and 'roughconductor'; max kd + max ks > 1, "
                "so the scaled reflectances above 1 are unbounded 'srgb' textures (exact in RGB variants)")
    return {
        "diffuse": "written as Mitsuba 'diffuse' (exact)",
        "specular": "written as Mitsuba 'roughconductor' (exact)",
        "blend": "written as Mitsuba 'blendbsdf' of 'diffuse' and 'roughconductor' with reflectances "
                 "scaled for the blend weight (exact; 'roughplastic' would not be kd/pi)",
    }[lobe.form]


def _rgb(values: tuple[float, ...] | np.ndarray) -> dict[str, Any]:
    v = [float(x) for x in np.atleast_1d(values)]
    return {"type": "rgb", "value": v * 3 if len(v) == 1 else v}


def _reflectance(values: tuple[float, ...] | np.ndarray) -> dict[str, Any]:
    """An RGB reflectance; above 1 (a blend's scaled kd or ks) as an unbounded ``srgb`` texture,
    because Mitsuba refuses an ``rgb`` reflectance outside [0, 1]."""
    rgb = _rgb(values)
    if max(rgb["value"]) <= 1.0:
        return rgb
    return {"type": "srgb", "color": rgb["value"], "unbounded": True}


def _conductor(lobe: Lobe, scale: float = 1.0) -> dict[str, Any]:
    lobe = lobe.canonical()
    d: dict[str, Any] = {"type": "roughconductor", "distribution": lobe.distribution}
    if lobe.isotropic:
        d["alpha"] = float(lobe.alpha)
    else:
        d["alpha_u"], d["alpha_v"] = (float(a) for a in lobe.alphas)
    d["specular_reflectance"] = _reflectance(np.asarray(lobe.ks) * scale)
    if lobe.fresnel == "none":
        d["material"] = "none"
    elif lobe.fresnel == "dielectric":
        d.update(eta=_rgb((lobe.ior,)), k=_rgb((0.0,)))
    else:
        d.update(eta=_rgb(lobe.eta), k=_rgb(lobe.k))
    return d


def blend_weight(lobe: Lobe) -> float:
    """w = max ks / (max ks + max kd): the weight of the specular BSDF in the blend."""
    ks, kd = max(lobe.ks), max(lobe.kd)
    return float(ks / (ks + kd))


def bsdf_dict(mat: ExportMaterial | Lobe) -> dict[str, Any]:
    """The ``mi.load_dict`` dictionary of the material's BSDF."""
    lobe = mat.lobe if isinstance(mat, ExportMaterial) else mat
    if lobe.form == "diffuse":
        return {"type": "diffuse", "reflectance": _reflectance(lobe.kd)}
    if lobe.form == "specular":
        return _conductor(lobe)
    w = blend_weight(lobe)
    return {"type": "blendbsdf", "weight": w,
            "bsdf_0": {"type": "diffuse", "reflectance": _reflectance(np.asarray(lobe.kd) / (1.0 - w))},
            "bsdf_1": _conductor(lobe, 1.0 / w)}


def _fmt(x: float) -> str:
    return repr(float(x))


def attribute_text(text: str) -> str:
    """``text`` as a Mitsuba 3 XML attribute value means it (ElementTree escapes the markup).

    Mitsuba's parser (src/core/parser.cpp, ``substitute_parameters``) replaces ``$name`` in every
    attribute with a load-time parameter and fails on an undefined one; a ``$`` preceded by a
    backslash is kept as a literal ``$`` (the backslash removed). So each ``$`` is written as
    ``\\$``; nothing else in an attribute is special to Mitsuba. Characters XML 1.0 cannot hold
    at all are replaced first (:func:`brdfdb.sanitize.xml_text`).
    """
    return xml_text(text).replace("$", "\\$")


def material_id(mat: ExportMaterial) -> str:
    """The attribute text of the material's ``id``; what XML cannot hold is stated in its notes."""
    written = xml_text(mat.name)
    note_written_name(mat, written, "mitsuba", "XML 1.0 cannot hold control characters (other than tab "
                      "and line breaks), so each was replaced by U+FFFD; use this id in a <ref>")
    return attribute_text(mat.name)


def dict_to_element(d: dict[str, Any], tag: str = "bsdf", obj_id: str | None = None) -> ET.Element:
    """A Mitsuba XML element from a load_dict dictionary (rgb, float, string, bool, nested objects)."""
    el = ET.Element(tag, {"type": d["type"]})
    if obj_id is not None:
        el.set("id", obj_id)
    for key, value in d.items():
        if key in ("type", "id"):
            continue
        if isinstance(value, dict) and value.get("type") == "rgb":
            ET.SubElement(el, "rgb", name=key, value=", ".join(_fmt(v) for v in value["value"]))
        elif isinstance(value, list):
            ET.SubElement(el, "rgb", name=key, value=", ".join(_fmt(v) for v in value))
        elif isinstance(value, dict) and value["type"] in TEXTURES:
            child = dict_to_element(value, "texture")
            child.set("name", key)
            el.append(child)
        elif isinstance(value, dict):
            el.append(dict_to_element(value, "bsdf"))  # nested BSDFs: order is what counts
        elif isinstance(value, bool):
            ET.SubElement(el, "boolean", name=key, value=str(value).lower())
        elif isinstance(value, int | float):
            ET.SubElement(el, "float", name=key, value=_fmt(value))
        else:
            ET.SubElement(el, "string", name=key, value=attribute_text(str(value)))
    return el


def bsdf_element(mat: ExportMaterial, obj_id: str | None = None) -> ET.Element:
    """The BSDF element with ``id`` the material's name, or ``obj_id`` (attribute text as it
    stands in a scene file, already in Mitsuba's own escaping)."""
    return dict_to_element(bsdf_dict(mat), "bsdf", obj_id if obj_id is not None else material_id(mat))


def comments(mat: ExportMaterial) -> list[ET.Element]:
    return [ET.Comment(" " + comment_safe(line) + " ") for line in mat.summary_lines()]


def to_xml(mat: ExportMaterial) -> str:
    """A standalone Mitsuba 3 file whose root is the BSDF (``mi.load_file`` returns the BSDF)."""
    root = bsdf_element(mat)
    root.set("version", XML_VERSION)
    for i, c in enumerate(comments(mat)):
        root.insert(i, c)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def to_python(mat: ExportMaterial) -> str:
    """Python source defining ``BSDF``, the dict for ``mi.load_dict`` (and ``sample_scene(mi)``, the
    scene of the turned sample shape, when the tangent needs a turn: a function, because Mitsuba's
    transforms exist only once a variant is set)."""
    import pprint

    head = "".join(f"# {comment_safe(line)}\n" for line in mat.summary_lines())
    text = f"{head}BSDF = {pprint.pformat(bsdf_dict(mat), sort_dicts=False)}\n"
    deg = float(np.degrees(shape_rotation(mat.lobe)))
    if deg:
        text += (f"\n\ndef sample_scene(mi):\n    \"\"\"The sample rectangle, its tangent dp_du turned by "
                 f"{deg!r} deg about its normal.\"\"\"\n    return {{\"type\": \"scene\", \"sample\": "
                 f"{{\"type\": \"{SAMPLE_SHAPE}\", \"bsdf\": BSDF,\n        \"to_world\": "
                 f"mi.ScalarTransform4f().rotate([0.0, 0.0, 1.0], {deg!r})}}}}\n")
    return text


#: The sample shape: Mitsuba's ``rectangle`` (z = 0, [-1, 1]^2, normal +z, dp_du along +x).
SAMPLE_SHAPE = "rectangle"


def sample_xml(mat: ExportMaterial) -> str:
    """The sample scene as XML: ``<rotate z="1" angle=...>`` is a right-handed turn about +z."""
    deg = float(np.degrees(shape_rotation(mat.lobe)))
    scene = ET.Element("scene", {"version": XML_VERSION})
    for c in comments(mat):
        scene.append(c)
    scene.append(ET.Comment(f" the sample shape: its tangent dp_du turned by {deg!r} deg about the normal "
                            "is the lobe's u axis (Mitsuba takes the anisotropy's frame from dp_du) "))
    shape = ET.SubElement(scene, "shape", {"type": SAMPLE_SHAPE, "id": "sample"})
    transform = ET.SubElement(shape, "transform", {"name": "to_world"})
    ET.SubElement(transform, "rotate", {"z": "1", "angle": _fmt(deg)})
    shape.append(bsdf_element(mat))
    ET.indent(scene)
    return ET.tostring(scene, encoding="unicode") + "\n"


def sample_path(path: Path) -> Path:
    """Where the sample scene of an export to ``path`` goes: ``<stem>_sample.xml`` beside it."""
    return path.with_name(f"{path.stem}_sample.xml")


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    """XML, or a Python dict when the path ends in ``.py``; the turned sample shape beside an XML
    file when the lobe's tangent needs a turn."""
    if path.suffix == ".py":
        return [write_text(path, to_python(mat))]
    paths = [write_text(path, to_xml(mat))]
    if shape_rotation(mat.lobe):
        paths.append(write_text(sample_path(path), sample_xml(mat)))
    return paths


TARGET = Target(
    name="mitsuba", title="Mitsuba", suffixes=(".xml", ".py"), distributions=("beckmann", "ggx"), pbr=False,
    reference=REFERENCE, realise=realise, own=own, form_note=form_note, write=write, space=space,
    scene=SceneFill((".xml",), mitsuba_references, fill_mitsuba), anisotropic=True)
