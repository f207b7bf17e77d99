"""Nothing written or deleted outside the output folder the user named, never through a link.

Links (to a victim file, to a victim folder, dangling) are planted at every place a write of
``export``, ``export --scene`` and ``report`` goes; each run must leave the victim exactly as
it was and fail with one ``brdfdb:`` line naming the link. The reference is the file system
itself: the victim's bytes and listing before and after. A report rebuild keeps the user's
own files in ``materials/<name>/`` and removes only files brdfdb wrote there (its manifest).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.cli.main import main
from brdfdb.errors import BrdfdbError
from brdfdb.safeio import FILE_MODE, MANIFEST, OutputRoot, write_file
from brdfdb.store import Store
from tests.conftest import make_measurement
from tests.reliability.budget import examples
from tests.stores import add_material, one_material_store

KINDS = ("file", "folder", "dangling")
SECRET = b"victim: must stay exactly as it is\n"
#: Names a report writes in a material folder, used for the victim folder's own files so that a
#: write or a delete through a link to it would show.
FIGURE_NAMES = ("lobes.png", "coverage.png", "render-measured.png", "notes.txt")


@pytest.fixture(scope="module")
def store_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One small measurement with a hand-written Lambertian fit (exports need no refit)."""
    return one_material_store(tmp_path_factory.mktemp("paths") / "s.sqlite", 300)


class Victim:
    """A file and a folder outside the output, and a check that neither changed."""

    def __init__(self, base: Path) -> None:
        self.file = base / "victim.txt"
        self.folder = base / "victim-folder"
        self.folder.mkdir()
        self.file.write_bytes(SECRET)
        for name in FIGURE_NAMES:
            (self.folder / name).write_bytes(SECRET)
        self.before = self.state()

    def state(self) -> tuple:
        return (self.file.read_bytes(), sorted((p.name, p.read_bytes()) for p in self.folder.iterdir()))

    def plant(self, link: Path, kind: str) -> Path:
        link.parent.mkdir(parents=True, exist_ok=True)
        target = {"file": self.file, "folder": self.folder, "dangling": self.file.parent / "nowhere"}[kind]
        link.symlink_to(target, target_is_directory=kind == "folder")
        return link

    def untouched(self) -> bool:
        return self.state() == self.before and not (self.file.parent / "nowhere").exists()


@pytest.fixture
def victim(tmp_path: Path) -> Victim:
    return Victim(tmp_path)


def one_line_naming(err: str, link: Path) -> bool:
    lines = err.strip().splitlines()
    return len(lines) == 1 and lines[0].startswith("brdfdb: ") and str(link) in lines[0] \
        and "symbolic link" in lines[0]


# ---------------------------------------------------------------------------------------------
# The writer itself: every operation, a link at the target or in a folder on the way


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("where", ["target", "folder", "folder/sub"])
@pytest.mark.parametrize("op", ["write_text", "write_bytes", "staged", "mkdir", "remove"])
def test_root_refuses_a_link_anywhere_below_it(tmp_path: Path, victim: Victim, kind: str, where: str,
                                               op: str) -> None:
    root = OutputRoot(tmp_path / "out")
    link = root.path / ("victim.txt" if where == "target" else where.split("/")[0])
    if (where == "target" and kind == "folder") or (where != "target" and kind == "file"):
        kind = "dangling"  # a folder link as the file / a file link as a folder: same as dangling here
    victim.plant(link, kind)
    target = root.path / ("victim.txt" if where == "target" else f"{where}/victim.txt")
    with pytest.raises(BrdfdbError) as exc:
        if op == "write_text":
            root.write_text(target, "overwritten")
        elif op == "write_bytes":
            root.write_bytes(target, b"overwritten")
        elif op == "staged":
            with root.staged(target) as tmp:
                tmp.write_text("overwritten")
        elif op == "mkdir":
            root.mkdir(target)
        else:
            root.remove(target)
    assert one_line_naming(f"brdfdb: {exc.value}", link)
    assert victim.untouched() and link.is_symlink()


def test_old_temporary_name_is_not_followed(tmp_path: Path, victim: Victim) -> None:
    """The bug: ``out/.m.xml.tmp`` -> victim made ``-o out/m.xml`` overwrite the victim."""
    out = tmp_path / "out"
    link = victim.plant(out / ".m.xml.tmp", "file")
    write_file(out / "m.xml", "<bsdf/>\n")
    assert (out / "m.xml").read_text() == "<bsdf/>\n" and not (out / "m.xml").is_symlink()
    assert victim.untouched() and link.is_symlink()
    assert sorted(p.name for p in out.iterdir()) == [".m.xml.tmp", "m.xml"]  # no temporary left


def test_written_files_get_the_usual_mode(tmp_path: Path) -> None:
    """mkstemp makes 0600 files; an output is readable like one written with open()."""
    path = write_file(tmp_path / "a.json", "{}\n")
    assert path.stat().st_mode & 0o777 == FILE_MODE


def test_a_check_after_resolution(tmp_path: Path) -> None:
    root = OutputRoot(tmp_path / "out")
    for bad in (tmp_path / "elsewhere.txt", root.path / ".." / "x.txt", Path("/etc/passwd")):
        with pytest.raises(BrdfdbError, match="outside the output folder"):
            root.write_text(bad, "x")
    assert not (tmp_path / "elsewhere.txt").exists() and not (tmp_path / "x.txt").exists()


# ---------------------------------------------------------------------------------------------
# export -o FILE, every target

TARGET_FILES = {"mitsuba": "m.xml", "pbrt": "m.pbrt", "gltf": "m.gltf", "materialx": "m.mtlx",
                "usd": "m.usda", "json": "m.json"}
TARGET_FILES_GLB = {**TARGET_FILES, "glb": "m.glb"}


def _export(store_path: Path, target: str, out: Path) -> int:
    return main(["export", "mat", "--to", "gltf" if target == "glb" else target, "-o", str(out),
                 "--force", "--store", str(store_path)])


@pytest.mark.parametrize("kind", ["file", "dangling"])
@pytest.mark.parametrize("target", sorted(TARGET_FILES_GLB))
def test_export_refuses_a_link_as_its_output(store_path: Path, tmp_path: Path, victim: Victim, capsys,
                                             target: str, kind: str) -> None:
    link = victim.plant(tmp_path / "out" / TARGET_FILES_GLB[target], kind)
    assert _export(store_path, target, link) == 1
    assert one_line_naming(capsys.readouterr().err, link)
    assert victim.untouched()


@pytest.mark.parametrize("target", sorted(TARGET_FILES_GLB))
def test_export_writes_a_fresh_file_beside_planted_links(store_path: Path, tmp_path: Path, victim: Victim,
                                                         target: str) -> None:
    """Links at every name the old writer (and libraries' habits) would use for a temporary."""
    out = tmp_path / "out"
    name = TARGET_FILES_GLB[target]
    for k, planted in enumerate((f".{name}.tmp", f"{name}.tmp", f".{name}", f"{name}~")):
        victim.plant(out / planted, KINDS[k % 3])
    assert _export(store_path, target, out / name) == 0
    written = out / name
    assert written.is_file() and not written.is_symlink() and written.stat().st_size > 0
    assert victim.untouched()
    assert len(list(out.iterdir())) == 5  # the file and the four links: no temporary left behind


@pytest.mark.parametrize("kind", KINDS)
def test_convert_refuses_a_link_as_its_output(store_path: Path, tmp_path: Path, victim: Victim, capsys,
                                              kind: str) -> None:
    link = victim.plant(tmp_path / "out" / "m.csv", kind)
    assert main(["convert", "mat", "--to", "csv", "-o", str(link), "--store", str(store_path)]) == 1
    assert one_line_naming(capsys.readouterr().err, link)
    assert victim.untouched()


# ---------------------------------------------------------------------------------------------
# export --scene DIR

SCENE_XML = '<scene version="3.0.0"><shape type="sphere"><ref id="brdfdb:mat"/></shape></scene>'


@pytest.mark.parametrize("place,kind", [("materials", "folder"), ("materials", "dangling"),
                                        ("materials", "file"), ("materials/mat.json", "file"),
                                        ("materials/mat.json", "dangling"), ("scene.xml", "file"),
                                        ("scene.xml", "dangling"), ("materials/deeper", "folder")])
def test_scene_fill_refuses_links_in_its_output(store_path: Path, tmp_path: Path, victim: Victim, capsys,
                                                place: str, kind: str) -> None:
    scene = tmp_path / "in" / "scene.xml"
    scene.parent.mkdir()
    scene.write_text(SCENE_XML)
    out = tmp_path / "out"
    if place == "materials/deeper":
        (out / "materials").mkdir(parents=True)
    link = victim.plant(out / place, kind)
    code = main(["export", "--scene", str(scene), "-o", str(out), "--store", str(store_path), "--force"])
    assert code == 1
    assert one_line_naming(capsys.readouterr().err, link)
    assert victim.untouched()


def test_scene_fill_writes_inside_its_folder(store_path: Path, tmp_path: Path, victim: Victim,
                                             monkeypatch) -> None:
    scene = tmp_path / "in" / "scene.xml"
    scene.parent.mkdir()
    scene.write_text(SCENE_XML)
    out = tmp_path / "out"
    victim.plant(out / ".scene.xml.tmp", "file")
    monkeypatch.chdir(tmp_path)  # a relative output folder
    code = main(["export", "--scene", str(scene), "-o", "out", "--store", str(store_path), "--force"])
    assert code == 0
    assert (out / "scene.xml").is_file() and (out / "materials" / "mat.json").is_file()
    assert victim.untouched()


# ---------------------------------------------------------------------------------------------
# report -o SITE

REPORT_PLACES = [("assets", "folder"), ("assets", "dangling"), ("assets/report.css", "file"),
                 ("assets/vtk-viewer.js", "dangling"), ("materials", "folder"), ("materials", "dangling"),
                 ("materials/mat", "folder"), ("materials/mat.html", "file"),
                 ("materials/mat/lobes.png", "file"), ("materials/mat/render-measured.exr", "dangling"),
                 ("materials/mat/export", "folder"), ("materials/mat/.brdfdb-files.json", "file"),
                 ("index.html", "file"), ("index.html", "dangling")]


@pytest.mark.parametrize("place,kind", REPORT_PLACES)
def test_report_refuses_links_in_its_site(store_path: Path, tmp_path: Path, victim: Victim, capsys,
                                          place: str, kind: str) -> None:
    out = tmp_path / "site"
    link = victim.plant(out / place, kind)
    assert main(["report", "mat", "-o", str(out), "--jobs", "1", "--store", str(store_path)]) == 1
    assert one_line_naming(capsys.readouterr().err, link)
    assert victim.untouched()
    assert not (out / "index.html").is_file() or place.startswith("index")  # refused before any work


def test_report_rebuild_keeps_the_users_files(tmp_path: Path, monkeypatch) -> None:
    """The bug: a rebuild deleted every file in materials/<name>/, the user's notes too.

    First a report of ``mat`` with a fit (figures of the fit), then one of the same name without
    fits: the fit's figures of the first run go, the user's files stay. The site is named by a
    relative path that is itself a link (the user's choice, allowed: only links below it are
    refused)."""
    with_fit, without = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    for path, fits in ((with_fit, True), (without, False)):
        with Store(path) as s:
            if fits:
                add_material(s, "mat", 300)
            else:
                s.ingest(make_measurement(300, name="mat"))
    site = tmp_path / "site"
    (tmp_path / "real-site").mkdir()
    site.symlink_to("real-site", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    assert main(["report", "mat", "-o", "site", "--jobs", "1", "--store", str(with_fit)]) == 0
    folder = site / "materials" / "mat"
    first = json.loads((folder / MANIFEST).read_text())["files"]
    fit_figures = {"render-1.png", "diff-1.exr", "convergence.png"}
    assert fit_figures <= set(first)
    assert set(first) == {p.name for p in folder.iterdir()} - {MANIFEST}  # exactly what it wrote
    (folder / "notes.txt").write_text("my notes\n")
    (folder / "README.md").write_text("# mine\n")
    (folder / "mine").mkdir()
    (folder / "mine" / "keep.png").write_bytes(b"not brdfdb's")
    assert main(["report", "mat", "-o", "site", "--jobs", "1", "--store", str(without)]) == 0
    left = {p.name for p in folder.iterdir()}
    assert {"notes.txt", "README.md", "mine", "lobes.png", "render-measured.png"} <= left
    assert not fit_figures & left  # the first run's own files that this run did not write
    assert (folder / "mine" / "keep.png").read_bytes() == b"not brdfdb's"
    assert (folder / "notes.txt").read_text() == "my notes\n"
    second = json.loads((folder / MANIFEST).read_text())["files"]
    assert "notes.txt" not in second and set(second) == left - {"notes.txt", "README.md", "mine", MANIFEST}
    assert not [n for n in os.listdir(folder) if n.startswith(".brdfdb-stage")]


# ---------------------------------------------------------------------------------------------
# Random trees: any path, links planted at random places on the way

PARTS = ["a", "b", "..", ".", "materials", "x.png", ".x.png.tmp"]


@settings(max_examples=examples(200), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(parts=st.lists(st.sampled_from(PARTS), min_size=1, max_size=4),
       links=st.lists(st.tuples(st.integers(0, 3), st.sampled_from(KINDS)), max_size=3))
def test_random_paths_and_links(tmp_path_factory: pytest.TempPathFactory, parts: list[str],
                                links: list[tuple[int, str]]) -> None:
    base = tmp_path_factory.mktemp("random")
    victim = Victim(base)
    root = OutputRoot(base / "out")
    planted = []
    for depth, kind in links:  # a link at the depth-th component of the path, if that is a plain name
        sub = parts[:depth + 1]
        if len(sub) == depth + 1 and all(p not in ("..", ".") for p in sub):
            link = root.path.joinpath(*sub)
            if not os.path.lexists(link) and not any(os.path.islink(q) for q in link.parents):
                planted.append(victim.plant(link, kind))
    target = root.path.joinpath(*parts)
    try:
        root.mkdir(target.parent) if target.parent != root.path else None
        root.write_text(target, "written")
    except BrdfdbError as exc:
        assert "\n" not in str(exc)
    else:
        assert not planted or all(not str(target).startswith(str(p)) for p in planted)
        assert target.resolve().is_relative_to(root.real) and target.read_text() == "written"
    assert victim.untouched()
    assert all(p.is_symlink() for p in planted)
