"""Database URLs of the store (``postgresql://USER[:PASSWORD]@HOST[:PORT]/DB[?host=/socket/dir]``)
and what is shown of them: never the password."""

from __future__ import annotations

import re
import urllib.parse

URL_SCHEMES = ("postgresql://", "postgres://")

#: The password part of a database URL anywhere in a text.
_URL_PASSWORD = re.compile(r"(postgres(?:ql)?://[^:/@\s]*):[^@\s]*@")


def is_url(location: object) -> bool:
    """Whether a --store value names a PostgreSQL database (else it is an SQLite file's path)."""
    return isinstance(location, str) and location.startswith(URL_SCHEMES)


def shown(url: str) -> str:
    """The URL without its password (in the user part or a ``password=`` parameter)."""
    parts = urllib.parse.urlsplit(url)
    netloc = parts.netloc
    if parts.password is not None:
        user, _, host = netloc.rpartition("@")
        netloc = f"{user.split(':', 1)[0]}@{host}"
    query = urllib.parse.urlencode([(k, v) for k, v in urllib.parse.parse_qsl(parts.query)
                                    if k.lower() != "password"], safe="/")
    # urlunsplit would drop the "//" of an empty host (postgresql:///db?host=/socket)
    return f"{parts.scheme}://{netloc}{parts.path}" + (f"?{query}" if query else "")


def password(url: str) -> str | None:
    parts = urllib.parse.urlsplit(url)
    if parts.password is not None:
        return urllib.parse.unquote(parts.password)
    return dict(urllib.parse.parse_qsl(parts.query)).get("password")


def redact_passwords(text: str) -> str:
    """``text`` with the password of any database URL in it removed (a message's last guard)."""
    return _URL_PASSWORD.sub(r"\1@", text)
