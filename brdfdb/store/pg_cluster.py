"""A throw-away local PostgreSQL cluster, for the tests and the benchmarks.

``initdb`` in a temporary folder, ``pg_ctl start`` on a private unix-socket folder with no TCP
listener, databases created on demand, everything removed on :meth:`LocalCluster.stop`. initdb
refuses to run as root, so as root the cluster runs as the ``postgres`` user (Debian's package
creates it) with the folder given to it; the cluster's superuser is named after the user
running brdfdb, so that ``postgresql:///DB?host=SOCKET_DIR`` needs no user name.
"""

from __future__ import annotations

import contextlib
import getpass
import glob
import os
import pwd
import shutil
import subprocess
import tempfile
import urllib.parse
from pathlib import Path

#: Where Debian's packages put the server binaries (not on PATH).
DEBIAN_BIN_GLOB = "/usr/lib/postgresql/*/bin"


class ClusterUnavailableError(Exception):
    """No server can be started here (the message says why, in one line)."""


def find_bin_dir() -> Path:
    """The folder with initdb and pg_ctl: on PATH, else Debian's newest."""
    found = shutil.which("initdb")
    if found and shutil.which("pg_ctl"):
        return Path(os.path.realpath(found)).parent
    for folder in sorted(glob.glob(DEBIAN_BIN_GLOB), reverse=True):
        if (Path(folder) / "initdb").exists() and (Path(folder) / "pg_ctl").exists():
            return Path(folder)
    raise ClusterUnavailableError("PostgreSQL server binaries (initdb, pg_ctl) not found: install Debian's "
                             "postgresql package, or set BRDFDB_TEST_POSTGRES to a server URL")


class LocalCluster:
    """A running cluster; ``url(db)`` is a database's URL, :meth:`create_database` makes one."""

    def __init__(self, fsync: bool = True) -> None:
        self.bin = find_bin_dir()
        self.runas = self._server_user()
        self.superuser = getpass.getuser()
        self.root = Path(tempfile.mkdtemp(prefix="brdfdb-pg-"))
        self.data, self.socket_dir = self.root / "data", self.root / "socket"
        self.log = self.root / "server.log"
        self.socket_dir.mkdir()
        if self.runas is not None:
            os.chown(self.root, self.runas.pw_uid, self.runas.pw_gid)
            os.chown(self.socket_dir, self.runas.pw_uid, self.runas.pw_gid)
        self.fsync = fsync
        self._initdb()
        self.start()

    @staticmethod
    def _server_user() -> pwd.struct_passwd | None:
        if os.geteuid() != 0:
            return None
        try:
            return pwd.getpwnam("postgres")
        except KeyError:
            raise ClusterUnavailableError("running as root and there is no postgres user to run the server "
                                     "as (initdb refuses root)") from None

    def _run(self, *args: str) -> subprocess.CompletedProcess:
        cmd = [str(self.bin / args[0]), *args[1:]]
        if self.runas is not None:
            cmd = ["runuser", "-u", self.runas.pw_name, "--", *cmd]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
            raise ClusterUnavailableError(f"{args[0]} failed: {tail[0]}")
        return done

    def _initdb(self) -> None:
        self._run("initdb", "-D", str(self.data), "-U", self.superuser, "-A", "trust", "-E", "UTF8",
                  "--no-sync", "--locale=C")

    def start(self) -> None:
        settings = f"-k {self.socket_dir} -c listen_addresses='' -c max_connections=100"
        if not self.fsync:
            settings += " -c fsync=off -c synchronous_commit=off -c full_page_writes=off"
        self._run("pg_ctl", "-D", str(self.data), "-l", str(self.log), "-o", settings, "-w", "start")

    def stop(self, mode: str = "fast") -> None:
        """Stop the server (``fast``: connections ended, transactions rolled back; a clean stop)."""
        self._run("pg_ctl", "-D", str(self.data), "-m", mode, "-w", "stop")

    def url(self, database: str) -> str:
        return f"postgresql:///{database}?host={urllib.parse.quote(str(self.socket_dir), safe='/')}"

    def create_database(self, name: str) -> str:
        import psycopg

        with psycopg.connect(self.url("postgres"), autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)

    def remove(self) -> None:
        """Stop the server at once and remove its folder."""
        with contextlib.suppress(ClusterUnavailableError):  # stopped already
            self.stop("immediate")
        shutil.rmtree(self.root, ignore_errors=True)
