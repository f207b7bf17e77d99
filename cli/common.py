"""Options and output helpers shared by every command."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.markup import escape

DEFAULT_STORE = "brdfdb.sqlite"
STORE_ENV = "BRDFDB_STORE"

#: Wide enough for listings when output is not a terminal (pipes, files, CI logs).
PIPE_WIDTH = 160

console = Console(highlight=False)
if not console.is_terminal:
    console = Console(highlight=False, width=PIPE_WIDTH)


def resolve_store_path(option: str | None) -> Path:
    """--store PATH, then $BRDFDB_STORE, then ./brdfdb.sqlite."""
    return Path(option or os.environ.get(STORE_ENV) or DEFAULT_STORE)


def store_option(func: Callable[..., Any]) -> Callable[..., Any]:
    """``--store PATH`` for a command."""
    return click.option(
        "--store", "store_path", type=click.Path(dir_okay=False), default=None,
        help=f"SQLite store file [default: ${STORE_ENV}, else ./{DEFAULT_STORE}]",
    )(func)


def json_option(func: Callable[..., Any]) -> Callable[..., Any]:
    return click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")(func)


def print_json(obj: Any) -> None:
    click.echo(json.dumps(obj, indent=2, default=str))


def printable(text: object) -> str:
    """Text with control characters (terminal escape sequences) shown as \\xNN, never sent."""
    return "".join(ch if ch.isprintable() or ch == " " else f"\\x{ord(ch):02x}" for ch in str(text))


def safe_text(text: object) -> str:
    """User data for rich output: :func:`printable`, and rich markup shown literally (``[red]``)."""
    return escape(printable(text))
