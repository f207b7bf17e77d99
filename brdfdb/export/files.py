"""Writing exported files: whole files never through a link, names a target cannot hold, safe comments."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from brdfdb.export.material import ExportMaterial


def write_text(path: Path, text: str) -> Path:
    """Write an output file whole, never through a link (:func:`brdfdb.safeio.write_file`)."""
    from brdfdb.safeio import write_file

    return write_file(path, text)


def note_written_name(mat: ExportMaterial, written: str, target: str, rule: str) -> None:
    """State in the material's notes (so in the file and on screen) that ``target`` could not
    hold its name as it is, and what was written instead (once, however often it is written)."""
    if written == mat.name:
        return
    note = f"the name {mat.name!r} is written as {written!r}: {rule}"
    if note not in mat.notes:
        mat.notes.append(note)


def comment_safe(text: str) -> str:
    """Text that is safe inside an XML/USD/pbrt comment (no '--', no line breaks, printable)."""
    clean = "".join(ch if ch.isprintable() else " " for ch in text)
    while "--" in clean:
        clean = clean.replace("--", "- -")
    return clean
