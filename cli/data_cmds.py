"""Commands on the store's measurements: ingest, ls, show, rm, convert."""

from __future__ import annotations

import click


def register(group: click.Group) -> None:
    """Add this module's commands to the group."""
