"""Output files written only where the user said, never through a link, never half-written.

Every writer of brdfdb (exports, scenes, the report site, conversions) goes through one
:class:`OutputRoot`: the folder the user named (``-o`` of ``report``/``export --scene``, or the
folder of an ``-o FILE``). Below it:

- a path is checked twice: lexically (built from the root, no ``..``) and after resolution
  (``Path.resolve`` lies inside the resolved root);
- a symbolic link anywhere below the root (a folder, the file itself, a dangling link) is
  refused with a one-line :class:`~brdfdb.errors.BrdfdbError` naming it: an output tree is
  brdfdb's own, and a link in it is either a mistake or a trap (``site/materials`` -> ``/home``);
- every file is written to a fresh temporary file created exclusively in its target folder
  (:func:`tempfile.mkstemp`: ``O_CREAT | O_EXCL | O_NOFOLLOW``, an unpredictable name) and then
  renamed over the target (:func:`os.replace` replaces a link, it never writes through one), so
  a reader sees the old file or the new one, never a part;
- a :class:`Manifest` in a folder lists the files brdfdb wrote there, so a rebuild removes only
  those (a user's ``notes.txt`` beside them survives).

The user-named root itself may be a link (the user chose it); nothing below it may be.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shutil
import stat
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path, PurePosixPath

from brdfdb.errors import BrdfdbError
from brdfdb.sanitize import display_text

#: File, in a folder brdfdb writes, that lists the files brdfdb wrote there (relative paths).
MANIFEST = ".brdfdb-files.json"
#: Longest path text put into an error line (a path can be thousands of characters).
MAX_SHOWN = 300


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


#: Mode of written files: what a plain ``open(path, "w")`` would give (mkstemp makes 0600).
FILE_MODE = 0o666 & ~_umask()


def shown(path: str | os.PathLike) -> str:
    """A path for an error line: printable, one line, bounded."""
    text = display_text(os.fspath(path))  # a byte that is not UTF-8 shown as \xff, like the CLI
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN] + "…"


def _link_error(link: Path) -> BrdfdbError:
    try:
        target = f" (to {shown(os.readlink(link))})"
    except OSError:
        target = ""
    return BrdfdbError(f"{shown(link)}: is a symbolic link{target}; brdfdb does not write through links in "
                       "an output folder; remove the link or choose another folder")


class OutputRoot:
    """The folder the user named for output, and the only place writes may go."""

    def __init__(self, root: str | os.PathLike, create: bool = True) -> None:
        self.path = Path(root)
        if os.path.exists(self.path) and not self.path.is_dir():
            raise BrdfdbError(f"{shown(self.path)}: is a file, not a folder; name a folder for the output")
        if create and not self.path.is_dir():
            try:
                self.path.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise BrdfdbError(f"{shown(self.path)}: cannot create the output folder: "
                                  f"{exc.strerror}") from None
        if not self.path.is_dir():
            what = "is not a folder" if self.path.exists() else "folder does not exist"
            raise BrdfdbError(f"{shown(self.path)}: {what}")
        self.real = self.path.resolve()

    # -- checks ----------------------------------------------------------------------------

    def _split(self, path: Path) -> tuple[Path, Path]:
        """(the root as spelled in ``path``, the rest): built from the root as named or resolved."""
        for base in (self.path, self.real):
            try:
                rel = path.relative_to(base)
            except ValueError:
                continue
            if not any(part in ("..", "") for part in rel.parts):
                return base, rel
        raise BrdfdbError(f"{shown(path)}: outside the output folder {shown(self.path)}")

    def check(self, path: str | os.PathLike) -> Path:
        """``path`` (built from the root) if it is inside the root and no part below it is a link."""
        path = Path(path)
        cur, rel = self._split(path)
        for part in rel.parts:
            cur = cur / part
            if os.path.islink(cur):
                raise _link_error(cur)
        if not path.resolve().is_relative_to(self.real):
            raise BrdfdbError(f"{shown(path)}: resolves outside the output folder {shown(self.path)}")
        return path

    def refuse_links(self, *paths: str | os.PathLike) -> None:
        """Check, before anything is written, the parts of the tree brdfdb will write: each path,
        and every entry below it when it is a folder (a link anywhere there is refused)."""
        for path in paths:
            path = self.check(path)
            if not os.path.isdir(path):
                continue
            for top, dirs, files in os.walk(path, followlinks=False):
                for name in sorted(dirs + files):
                    if os.path.islink(os.path.join(top, name)):
                        raise _link_error(Path(top, name))

    def mkdir(self, path: str | os.PathLike) -> Path:
        """Create ``path`` and its parents below the root, refusing a link or a file on the way."""
        path = self.check(path)
        cur, rel = self._split(path)
        for part in rel.parts:
            cur = cur / part
            try:
                os.mkdir(cur)
            except FileExistsError:
                pass
            except OSError as exc:
                raise BrdfdbError(f"{shown(cur)}: cannot create folder: {exc.strerror}") from None
            mode = os.lstat(cur).st_mode
            if stat.S_ISLNK(mode):  # planted between the check and now
                raise _link_error(cur)
            if not stat.S_ISDIR(mode):
                raise BrdfdbError(f"{shown(cur)}: is a file, not a folder; remove it or choose another "
                                  "folder")
        return path

    # -- writing -----------------------------------------------------------------------------

    def _temp(self, path: Path, suffix: str) -> tuple[int, Path]:
        folder = path.parent
        if not folder.is_dir():
            raise BrdfdbError(f"{shown(path)}: folder {shown(folder)} does not exist")
        try:
            fd, name = tempfile.mkstemp(dir=folder, prefix=f".{path.name[:60]}.", suffix=suffix)
        except OSError as exc:
            raise BrdfdbError(f"{shown(path)}: cannot write: {exc.strerror}") from None
        return fd, Path(name)

    def _install(self, tmp: Path, path: Path) -> None:
        """Rename the finished temporary file over ``path`` (never through a link or onto a folder)."""
        try:
            mode = os.lstat(path).st_mode
        except FileNotFoundError:
            mode = None
        try:
            if mode is not None and stat.S_ISLNK(mode):
                raise _link_error(path)
            if mode is not None and stat.S_ISDIR(mode):
                raise BrdfdbError(f"{shown(path)}: is a folder; give the output file's path")
            os.chmod(tmp, FILE_MODE)
            os.replace(tmp, path)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise BrdfdbError(f"{shown(path)}: cannot write: {exc.strerror}") from None
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def write_bytes(self, path: str | os.PathLike, data: bytes) -> Path:
        path = self.check(path)
        self._refuse_folder(path)
        fd, tmp = self._temp(path, ".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise BrdfdbError(f"{shown(path)}: cannot write: {exc.strerror}") from None
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        self._install(tmp, path)
        return path

    def write_text(self, path: str | os.PathLike, text: str) -> Path:
        return self.write_bytes(path, text.encode("utf-8"))

    @contextlib.contextmanager
    def staged(self, path: str | os.PathLike) -> Iterator[Path]:
        """A fresh temporary path (same suffix) for a library that writes by file name; renamed
        over ``path`` when the block ends without an error and the library wrote something."""
        path = self.check(path)
        self._refuse_folder(path)
        fd, tmp = self._temp(path, path.suffix)
        os.close(fd)
        try:
            yield tmp
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        try:
            st = os.lstat(tmp)
        except FileNotFoundError:
            st = None
        if st is None or st.st_size == 0 or not stat.S_ISREG(st.st_mode):
            tmp.unlink(missing_ok=True)
            raise BrdfdbError(f"{shown(path)}: nothing was written")
        self._install(tmp, path)

    def install(self, tmp: Path, path: str | os.PathLike) -> Path:
        """Move a file brdfdb wrote in a private staging folder (see :meth:`stage_folder`) to ``path``."""
        path = self.check(path)
        self._install(tmp, path)
        return path

    @contextlib.contextmanager
    def stage_folder(self, folder: str | os.PathLike) -> Iterator[Path]:
        """A private fresh folder (``mkdtemp``, mode 0700) inside ``folder`` for libraries that write
        many files by name; removed at the end (move what is kept out with :meth:`install`).

        While it lives this process holds an exclusive ``flock`` on it, which the kernel drops when
        the process ends however it ends: a later run tells a stage left by a killed run (no
        lock) from a live one (:func:`remove_stale_stages`). A SIGTERM handler removes the live
        stages of its process (:func:`remove_live_stages`).
        """
        folder = self.check(folder)
        stage = Path(tempfile.mkdtemp(dir=folder, prefix=STAGE_PREFIX))
        fd = os.open(stage, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
        fcntl.flock(fd, fcntl.LOCK_EX)
        _LIVE_STAGES.add(stage)
        try:
            yield stage
        finally:
            shutil.rmtree(stage, ignore_errors=True)
            _LIVE_STAGES.discard(stage)
            os.close(fd)

    def remove(self, path: str | os.PathLike) -> bool:
        """Delete a regular file below the root (never a link, never a folder); False if absent."""
        path = self.check(path)
        try:
            mode = os.lstat(path).st_mode
        except FileNotFoundError:
            return False
        if not stat.S_ISREG(mode):
            return False
        path.unlink()
        return True

    @staticmethod
    def _refuse_folder(path: Path) -> None:
        if path.is_dir():
            raise BrdfdbError(f"{shown(path)}: is a folder; give the output file's path")


# ---------------------------------------------------------------------------------------------
# Staging folders left by a run that was killed

#: Name prefix of the private staging folders (:meth:`OutputRoot.stage_folder`).
STAGE_PREFIX = ".brdfdb-stage-"
#: A stage younger than this is never removed by another run: between ``mkdtemp`` and the lock
#: its creator takes at once, it is unlocked (s).
STAGE_MIN_AGE_S = 5.0
#: A stage's name as ``mkdtemp`` makes it (8 random characters after the prefix).
_STAGE_NAME = re.compile(re.escape(STAGE_PREFIX) + r"[a-z0-9_]{8}")
#: The stages this process has open (removed by :func:`remove_live_stages` on SIGTERM).
_LIVE_STAGES: set[Path] = set()


def remove_live_stages() -> None:
    """Remove the staging folders this process has open (a SIGTERM handler's clean-up)."""
    for stage in list(_LIVE_STAGES):
        shutil.rmtree(stage, ignore_errors=True)
        _LIVE_STAGES.discard(stage)


def remove_stale_stages(root: OutputRoot, top: Path, now: float | None = None) -> list[Path]:
    """Remove the staging folders a killed run left below ``top`` (inside ``root``); returns them.

    Only brdfdb's own: a real folder (never a link, never through one) named as
    :meth:`OutputRoot.stage_folder` names them, owned by this user, older than
    :data:`STAGE_MIN_AGE_S`, and on which no process holds the lock its creator keeps while it
    lives (so never a live run's).
    """
    top = root.check(top)
    now = time.time() if now is None else now
    removed = []
    for folder, dirs, _ in os.walk(top, followlinks=False):
        for name in [d for d in dirs if _STAGE_NAME.fullmatch(d)]:
            dirs.remove(name)  # never looked into
            stage = Path(folder, name)
            if _stale(stage, now):
                removed.append(stage)
    return removed


def _stale(stage: Path, now: float) -> bool:
    """Whether ``stage`` was left by a process that ended; removed (under its lock) if so."""
    try:
        fd = os.open(stage, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError:  # a link, not a folder, or gone
        return False
    try:
        st = os.fstat(fd)
        if st.st_uid != os.getuid() or now - st.st_mtime < STAGE_MIN_AGE_S:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # its run is alive
            return False
        if os.path.samestat(st, os.lstat(stage)):  # still the folder opened (not swapped for a link)
            shutil.rmtree(stage, ignore_errors=True)  # removes links inside, never follows them
            return True
        return False
    finally:
        os.close(fd)


def for_file(path: str | os.PathLike) -> OutputRoot:
    """The root of a single output file (``-o out/m.xml``): its folder, which must exist."""
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        raise BrdfdbError(f"{shown(path)}: is a folder; give the output file's path")
    if not path.parent.is_dir():
        raise BrdfdbError(f"{shown(path)}: folder {shown(path.parent)} does not exist")
    return OutputRoot(path.parent, create=False)


def write_file(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write one output file whole, safely (see the module notes); the file's folder is the root."""
    root = for_file(path)
    target = root.path / Path(path).name
    if isinstance(data, str):
        return root.write_text(target, data)
    return root.write_bytes(target, data)


@contextlib.contextmanager
def staged_file(path: str | os.PathLike) -> Iterator[Path]:
    """:meth:`OutputRoot.staged` for one output file whose folder is the root."""
    root = for_file(path)
    with root.staged(root.path / Path(path).name) as tmp:
        yield tmp


# ---------------------------------------------------------------------------------------------
# What brdfdb wrote in a folder


def _valid_entry(entry: object) -> str | None:
    if not isinstance(entry, str) or not entry:
        return None
    p = PurePosixPath(entry)
    if p.is_absolute() or any(part in ("..", ".", "") for part in p.parts) or "\\" in entry:
        return None
    return p.as_posix()


class Manifest:
    """The files brdfdb wrote in ``folder`` (relative paths), kept in :data:`MANIFEST` there."""

    def __init__(self, root: OutputRoot, folder: Path) -> None:
        self.root = root
        self.folder = root.check(folder)
        self.old = self._read()
        self.new: set[str] = set()

    def _read(self) -> set[str]:
        path = self.root.check(self.folder / MANIFEST)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return set()
        except (OSError, ValueError):  # damaged: forget it (and delete nothing)
            return set()
        files = data.get("files") if isinstance(data, dict) else None
        return {e for e in map(_valid_entry, files if isinstance(files, list) else []) if e}

    def add(self, paths: Iterable[str | os.PathLike]) -> None:
        real = self.folder.resolve()
        for p in map(Path, paths):
            try:  # the folder as spelled (named or resolved): compare resolved folders
                rel = (p.parent.resolve() / p.name).relative_to(real).as_posix()
            except ValueError:
                continue  # not in this folder: not this manifest's to remove later
            if _valid_entry(rel):
                self.new.add(rel)

    def finish(self) -> list[Path]:
        """Remove the files of the previous run that this run did not write; save the new list."""
        removed = []
        for rel in sorted(self.old - self.new):
            path = self.folder / rel
            if self.root.remove(path):
                removed.append(path)
                with contextlib.suppress(OSError):  # a folder brdfdb made, now empty
                    if path.parent != self.folder and not os.listdir(path.parent):
                        os.rmdir(self.root.check(path.parent))
        self.root.write_text(self.folder / MANIFEST,
                             json.dumps({"written_by": "brdfdb", "files": sorted(self.new)}, indent=1) + "\n")
        return removed
