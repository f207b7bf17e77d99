"""The one exception family for user mistakes and bad files (see DESIGN.md, Errors).

The CLI prints ``brdfdb: <message>`` and exits 1 for any :class:`BrdfdbError`; any other
exception reaching the user is a bug.
"""

from __future__ import annotations


class BrdfdbError(Exception):
    """A user mistake or a bad input: the message is complete and fits on one line."""


class FormatError(BrdfdbError):
    """A file that does not parse, with the file and the place (line or byte offset)."""

    def __init__(self, source: str, where: str | None, message: str) -> None:
        self.source = source
        self.where = where
        self.detail = message
        place = f"{source}: {where}" if where else source
        super().__init__(f"{place}: {message}")


class StoreError(BrdfdbError):
    """The store cannot do what was asked (missing name, name clash, locked, full, read-only)."""


class NotFoundError(StoreError):
    """A name that is not in the store."""
