"""pbrt-v4 export: scene-file material statements (pbrt-v4 "File Format", Materials).

``conductor`` takes ``roughness`` and ``remaproughness``; with ``remaproughness false`` the
roughness *is* the Trowbridge-Reitz (GGX) alpha (with the default ``true`` pbrt-v4 takes
alpha = sqrt(roughness), ``TrowbridgeReitzDistribution::RoughnessToAlpha``). pbrt-v4 has no
Beckmann distribution, so a Beckmann fit arrives here as a refitted GGX lobe, and its masking
is the height-correlated Smith G = 1 / (1 + Lambda(wi) + Lambda(wo)), which the error
reported in the file accounts for. ``conductor`` has no specular weight, so ks enters as the
``amount`` of a ``mix`` material (pbrt-v4 ``MixMaterial``: amount 0 is the first material, 1
the second, chosen stochastically per intersection, so the expected BSDF is the blend):

* diffuse fit: ``diffuse`` (``reflectance`` kd);
* specular fit with ks = 1: ``conductor`` alone (a dielectric's Fresnel as eta = ior, k = 0:
  reflection only, as for the opaque measured sample; pbrt's ``dielectric`` would transmit);
* otherwise ``mix`` of ``diffuse`` (reflectance kd / (1 - a)) and that ``conductor``, a = ks
  (grey; per-channel ks is approximated by its mean and the approximation stated).

``coateddiffuse`` (a stochastic layered BSDF whose diffuse part is not kd / pi) is not written,
for the same reason Mitsuba's ``roughplastic`` is not.

Anisotropy: ``conductor`` takes ``uroughness`` and ``vroughness`` (``TrowbridgeReitzDistribution``
alpha_x, alpha_y with ``remaproughness false``), alpha_x along the shading frame's x, which pbrt-v4
builds from the shape's ``dpdu``; no material parameter turns it. The lobe is written with its
rotation r in [0, pi/2) (a quarter turn swaps the two, exact); a rotation left over must reach
pbrt through the shape, so the file states it and gives the statements of a sample quad
(``bilinearmesh``, dpdu along its object +x) under ``Rotate <r in degrees> 0 0 1``, as comments
(an Include of the file adds no geometry).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from brdfdb.export.convert import schlick_as_conductor
from brdfdb.export.files import comment_safe, note_written_name, write_text
from brdfdb.export.lobe import Lobe, shape_rotation
from brdfdb.export.material import ExportMaterial
from brdfdb.export.refine import Space, lobe_space
from brdfdb.export.targets import Target
from brdfdb.sanitize import REPLACEMENT

#: ks within this of 1 in every channel needs no mix (the conductor alone).
UNIT_KS_TOL = 1e-6


def realise(lobe: Lobe) -> tuple[Lobe, list[str], list[str]]:
    """What pbrt-v4 evaluates for a GGX lobe: grey ks, height-correlated masking."""
    approx: list[str] = []
    if lobe.form != "diffuse" and lobe.fresnel in ("schlick", "none"):
        lobe, note = schlick_as_conductor(lobe)
        approx.append(note)
    lobe = replace(lobe, masking="height_correlated").canonical()
    if lobe.form == "diffuse":
        return lobe, approx, ["written as pbrt-v4 'diffuse'"]
    approx.append("separable Smith masking of the fit evaluated by pbrt-v4 as height-correlated Smith")
    ks = np.asarray(lobe.ks)
    a = float(min(ks.mean(), 1.0))
    if np.ptp(ks) > UNIT_KS_TOL or ks.max() > 1.0:
        approx.append(f"per-channel ks ({', '.join(f'{v:.4g}' for v in ks)}) written as the grey mix "
                      f"amount {a:.4g}")
    reflect = np.asarray(lobe.kd) / max(1.0 - a, 1e-12) if a < 1.0 else np.zeros(lobe.channels)
    if reflect.max() > 1.0 or (a >= 1.0 and lobe.has_diffuse):
        approx.append("diffuse reflectance kd / (1 - amount) clamped to 1 (pbrt-v4 clamps reflectance)")
    reflect = np.clip(reflect, 0.0, 1.0)
    lobe = replace(lobe, ks=(a,) * lobe.channels, kd=tuple(float(v) for v in (1.0 - a) * reflect))
    single = a >= 1.0 - UNIT_KS_TOL and not lobe.has_diffuse
    note = "written as pbrt-v4 'conductor'" if single else \
        "written as pbrt-v4 'mix' of 'diffuse' and 'conductor' (amount = ks)"
    return lobe, approx, [note]


#: What the stated error evaluates: this module's re-implementation of pbrt-v4's materials.
REFERENCE = "pbrt-v4's diffuse/conductor/mix (height-correlated Smith GGX)"


def own(lobe: Lobe) -> list[tuple[Lobe, list[str]]]:
    return [(lobe, [])]


def space(lobe: Lobe) -> Space:
    """Diffuse reflectance, the grey mix amount, alpha and eta, k: what pbrt-v4's ``mix`` takes."""
    return lobe_space(lobe, grey_ks=True)


def form_note(lobe: Lobe) -> str:
    single = lobe.ks[0] >= 1.0 - UNIT_KS_TOL and not lobe.has_diffuse
    if lobe.form == "diffuse":
        return "written as pbrt-v4 'diffuse'"
    note = "written as pbrt-v4 'conductor'" if single else \
        "written as pbrt-v4 'mix' of 'diffuse' and 'conductor' (amount = ks)"
    lobe = lobe.canonical()
    if not lobe.isotropic:
        au, av = lobe.alphas
        note += f"; anisotropic: uroughness {au:.6g} along the shape's dpdu, vroughness {av:.6g}"
        if shape_rotation(lobe):
            note += f", the tangent turned by {np.degrees(lobe.rotation):.6g} deg (see the comment below)"
    return note


#: pbrt-v4's string escapes (src/pbrt/parser.cpp, ``decodeEscaped``): \b \f \n \r \t \\ \' \"; any
#: other character after a backslash is an error, and a raw line feed ends the file's string
#: with "unterminated string".
ESCAPES = {"\b": "\\b", "\f": "\\f", "\n": "\\n", "\r": "\\r", "\t": "\\t", "\\": "\\\\", '"': '\\"'}


def _unwritable(ch: str) -> bool:
    """A control character pbrt-v4 has no escape for (C0, DEL, C1), or a lone surrogate."""
    c = ord(ch)
    return ch not in ESCAPES and (c < 0x20 or 0x7F <= c <= 0x9F or 0xD800 <= c <= 0xDFFF)


def written_name(name: str) -> str:
    """The name pbrt-v4 reads back from :func:`quote` of ``name``."""
    return "".join(REPLACEMENT if _unwritable(ch) else ch for ch in name)


def quote(text: str) -> str:
    """A pbrt-v4 string literal that its tokenizer reads back as :func:`written_name` of ``text``.

    Quotes, backslashes, line breaks, tabs, backspace and form feed are escaped; other control
    characters have no escape and would be raw bytes in a text file, so they are replaced by
    U+FFFD (the material's notes say so).
    """
    return '"' + "".join(ESCAPES.get(ch, ch) for ch in written_name(text)) + '"'


def _rgb(values: tuple[float, ...] | np.ndarray) -> str:
    v = [float(x) for x in np.atleast_1d(values)]
    v = v * 3 if len(v) == 1 else v
    return "[ " + " ".join(repr(x) for x in v) + " ]"


def _conductor_params(lobe: Lobe) -> list[str]:
    eta, k = ((lobe.ior,), (0.0,)) if lobe.fresnel == "dielectric" else (lobe.eta, lobe.k)
    lobe = lobe.canonical()
    if lobe.isotropic:
        rough = [f'"float roughness" [ {float(lobe.alpha)!r} ]']
    else:
        au, av = lobe.alphas
        rough = [f'"float uroughness" [ {float(au)!r} ]', f'"float vroughness" [ {float(av)!r} ]']
    return [*rough, '"bool remaproughness" [ false ]', f'"rgb eta" {_rgb(eta)}', f'"rgb k" {_rgb(k)}']


def rotation_comment(mat: ExportMaterial, literal: str) -> str:
    """Comment lines stating the tangent's turn and a sample quad that applies it."""
    deg = float(np.degrees(shape_rotation(mat.lobe)))
    if not deg:
        return ""
    return (f"# tangent rotation: {deg!r} deg about the normal (counter-clockwise seen from the normal); "
            "pbrt-v4 takes uroughness along the shape's dpdu, so turn the shape's parametrisation, e.g. "
            "this sample quad (dpdu along its object +x):\n"
            "#   AttributeBegin\n"
            f"#     Rotate {deg!r} 0 0 1\n"
            f"#     NamedMaterial {literal}\n"
            '#     Shape "bilinearmesh" "point3 P" [ -1 -1 0  1 -1 0  -1 1 0  1 1 0 ] '
            '"point2 uv" [ 0 0  1 0  0 1  1 1 ]\n'
            "#   AttributeEnd\n")


def _named(name: str, kind: str, params: list[str]) -> str:
    body = "".join(f"\n    {p}" for p in params)
    return f'MakeNamedMaterial {quote(name)}\n    "string type" [ "{kind}" ]{body}\n'


def statements(mat: ExportMaterial, name: str | None = None) -> str:
    """MakeNamedMaterial statements defining ``name`` (default: the material's name)."""
    name = name or mat.name
    lobe = mat.lobe
    if lobe.form == "diffuse":
        return _named(name, "diffuse", [f'"rgb reflectance" {_rgb(lobe.kd)}'])
    a = float(lobe.ks[0])
    if a >= 1.0 - UNIT_KS_TOL and not lobe.has_diffuse:
        return _named(name, "conductor", _conductor_params(lobe))
    reflect = np.asarray(lobe.kd) / (1.0 - a) if a < 1.0 else np.zeros(lobe.channels)
    parts = [_named(f"{name}.diffuse", "diffuse", [f'"rgb reflectance" {_rgb(reflect)}']),
             _named(f"{name}.specular", "conductor", _conductor_params(lobe)),
             _named(name, "mix", [f'"string materials" [ {quote(f"{name}.diffuse")} '
                                  f'{quote(f"{name}.specular")} ]', f'"float amount" [ {a!r} ]'])]
    return "".join(parts)


def to_text(mat: ExportMaterial) -> str:
    note_written_name(mat, written_name(mat.name), "pbrt", "pbrt-v4 strings have no escape for this "
                      "control character, so it was replaced by U+FFFD")
    body = statements(mat)  # before the header: it may add a note
    head = "".join(f"# {comment_safe(line)}\n" for line in mat.summary_lines())
    literal = quote(mat.name)
    use = literal if comment_safe(literal) == literal else \
        "with the name of the last MakeNamedMaterial below (a comment cannot show it)"
    turn = rotation_comment(mat, literal if comment_safe(literal) == literal else '"<name>"')
    return f"{head}# use: Include this file, then NamedMaterial {use}\n{turn}{body}"


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    return [write_text(path, to_text(mat))]


TARGET = Target(
    name="pbrt", title="pbrt-v4", suffixes=(".pbrt",), distributions=("ggx",), pbr=False, reference=REFERENCE,
    realise=realise, own=own, form_note=form_note, write=write, space=space, anisotropic=True)
