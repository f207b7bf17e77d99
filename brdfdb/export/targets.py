"""Export targets: what each declares about itself, and the one registry of them.

Each target module (``mitsuba``, ``pbrt``, ``gltf``, ``materialx``, ``usd``, ``json_export``)
ends with ``TARGET = Target(...)``: its name, file suffixes, the microfacet distributions it
can express, whether it expresses anisotropy (alpha_u, alpha_v, a tangent rotation), whether it
is a metallic-roughness (PBR) target, the BRDF its stated error is
evaluated with, and the functions that realise a lobe, give what it evaluates, search its own
parameters, decide the kind, describe the form written, write a file and, optionally, fill a
scene. Adding a target is one new module and one line in :data:`TARGETS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from brdfdb.errors import BrdfdbError
from brdfdb.export.kind import decide_kind
from brdfdb.export.lobe import Lobe
from brdfdb.registry import ModuleRegistry

if TYPE_CHECKING:
    from brdfdb.export.material import ExportMaterial
    from brdfdb.export.refine import Space
    from brdfdb.safeio import OutputRoot

#: target name -> its module in brdfdb.export (the registry: one line per target).
TARGETS = ModuleRegistry("brdfdb.export", {
    "mitsuba": "mitsuba", "pbrt": "pbrt", "gltf": "gltf", "materialx": "materialx", "usd": "usd",
    "json": "json_export",
}, "export target")
#: Every Fresnel form a lobe can have (:class:`~brdfdb.export.lobe.Lobe`).
FRESNELS = ("conductor", "dielectric", "schlick", "none")


@dataclass(frozen=True)
class SceneFill:
    """A target's scene format: ``references(scene)`` lists its ``brdfdb:`` references in order;
    ``fill(scene, out, materials, root)`` writes the filled scene (a SceneResult)."""

    suffixes: tuple[str, ...]  # scene files of this format, lower case
    references: Callable[[Path], list[str]]
    fill: Callable[[Path, Path, dict[str, ExportMaterial], OutputRoot], Any]


@dataclass(frozen=True)
class Target:
    """One export target's declaration (module notes)."""

    name: str
    title: str  # how users know it ("Mitsuba", "glTF")
    suffixes: tuple[str, ...]  # files it writes; the first is its default
    distributions: tuple[str, ...]  # microfacet distributions it expresses
    pbr: bool  # a metallic-roughness parameter set (glTF 2.0 style): Schlick is its only Fresnel
    reference: str  # the BRDF its stated error is evaluated with
    realise: Callable[[Lobe], tuple[Lobe, list[str], list[str]]]  # -> (lobe, approximations, notes)
    own: Callable[[Lobe], list[tuple[Any, list[str]]]]  # what it evaluates, each start with its notes
    form_note: Callable[[Any], str]  # the form written, in words
    write: Callable[[ExportMaterial, Path], list[Path]]
    space: Callable[[Any], Space] | None = None  # its own parameters, fitted when a mapping is not exact
    kind: Callable[[Any], tuple[str, str]] = decide_kind  # conductor/dielectric/diffuse, and why
    scene: SceneFill | None = None
    anisotropic: bool = False  # it expresses alpha_u != alpha_v and a tangent rotation


    @property
    def fresnels(self) -> tuple[str, ...]:
        """The Fresnel forms it takes from a lobe as they are (``realise`` converts Schlick where
        the renderer has none; a metallic-roughness target has only Schlick)."""
        return ("schlick",) if self.pbr else FRESNELS

    def expresses(self, lobe: Lobe) -> bool:
        """Whether it takes the lobe as it is: its distribution, Fresnel form and anisotropy."""
        if lobe.form == "diffuse":
            return True
        shape = lobe.isotropic or self.anisotropic
        return shape and lobe.distribution in self.distributions and lobe.fresnel in self.fresnels


def get_target(name: str) -> Target:
    """The declaration of a registered target (its module is imported on first use)."""
    target: Target = TARGETS.load(name).TARGET
    return target


def all_targets() -> list[Target]:
    """Every registered target, in registry order."""
    return [get_target(name) for name in TARGETS]


def scene_target(scene: Path) -> Target:
    """The target whose scene format a scene file is in (by its suffix)."""
    fillers = [t for t in all_targets() if t.scene is not None]
    for target in fillers:
        assert target.scene is not None
        if scene.suffix.lower() in target.scene.suffixes:
            return target
    known = " or ".join(f"{t.title} {'/'.join(t.scene.suffixes)}" for t in fillers if t.scene is not None)
    raise BrdfdbError(f"{scene}: unknown scene format; expected {known}")
