"""Options and output helpers shared by every command."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import click
from rich.console import Console, Group, RenderableType
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from brdfdb.errors import BrdfdbError
from brdfdb.sanitize import display_text, shorten

DEFAULT_STORE = "brdfdb.sqlite"
STORE_ENV = "BRDFDB_STORE"

#: Where the group-level ``brdfdb --store PATH CMD`` is kept (the root context's meta).
STORE_META = "brdfdb.store"

#: Wide enough for listings when output is not a terminal (pipes, files, CI logs) and $COLUMNS
#: does not say otherwise.
PIPE_WIDTH = 160

#: Indent of the fields under each row's heading in the list layout of a table too wide to print.
LIST_INDENT = 2

console = Console(highlight=False)
if not console.is_terminal and not os.environ.get("COLUMNS", "").isdigit():  # $COLUMNS is a choice: kept
    console = Console(highlight=False, width=PIPE_WIDTH)


def resolve_store_path(option: str | None) -> Path | str:
    """The command's --store, then ``brdfdb --store`` (before the command), $BRDFDB_STORE, ./brdfdb.sqlite.

    A ``postgresql://`` URL stays a string (a Path would fold its ``//``)."""
    from brdfdb.store.urls import is_url

    if not option:
        ctx = click.get_current_context(silent=True)
        given = ctx.find_root().meta.get(STORE_META) if ctx is not None else None
        option = given or os.environ.get(STORE_ENV) or DEFAULT_STORE
    return option if is_url(option) else Path(option)


def existing_store_path(option: str | None) -> Path | str:
    """:func:`resolve_store_path`, which must exist: only ``ingest`` creates a store (a database
    URL must reach a server and hold a store)."""
    path = resolve_store_path(option)
    if isinstance(path, str):
        from brdfdb.store import open_store

        open_store(path, read_only=True).close()  # "cannot connect ..." or "an empty database ..."
        return path
    if not path.exists():
        raise BrdfdbError(f"{path}: no such store (brdfdb ingest FILES --store {path} creates one; "
                          f"--store or ${STORE_ENV} chooses another)")
    return path


def store_option(func: Callable[..., Any]) -> Callable[..., Any]:
    """``--store PATH`` for a command."""
    return click.option(
        "--store", "store_path", type=click.Path(), default=None,  # a folder: the store's own one-line error
        help=f"SQLite store file or postgresql://USER@HOST/DB [default: brdfdb --store, else ${STORE_ENV}, "
             f"else ./{DEFAULT_STORE}]",
    )(func)


def stored_text(value: str, what: str) -> str:
    """``value`` from the command line, which must be text a store can hold (UTF-8).

    A command line is bytes; Python gives bytes that are not UTF-8 as lone surrogates, which
    SQLite cannot take (``UnicodeEncodeError`` at the query). A name or a key is refused here,
    in one line, before any store is opened.
    """
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raw = os.fsencode(value)
        bad = " ".join(f"0x{b:02x}" for b in dict.fromkeys(b for b in raw if b >= 0x80))
        raise BrdfdbError(f"{what} '{shorten(printable(value), 200)}' is not UTF-8 text (the command "
                          f"line gave the bytes {shorten(bad, 100)}); names in a store are UTF-8: "
                          "give it in UTF-8") from None
    return value


def text_callback(what: str) -> Callable[[click.Context, click.Parameter, Any], Any]:
    """A click callback that checks an argument or option (one value or several) with
    :func:`stored_text`."""
    def check(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
        for v in value if isinstance(value, tuple) else (value,):
            if isinstance(v, str):
                stored_text(v, what)
        return value
    return check


def json_option(func: Callable[..., Any]) -> Callable[..., Any]:
    return click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")(func)


def print_json(obj: Any) -> None:
    click.echo(json.dumps(obj, indent=2, default=str))


def printable(text: object) -> str:
    """Text with control characters (terminal escape sequences) and bidirectional overrides shown
    as escapes (``\\x1b``, ``\\u202e``), never sent (:func:`brdfdb.sanitize.display_text`)."""
    return display_text(text)


def safe_text(text: object) -> str:
    """User data for rich output: :func:`printable`, and rich markup shown literally (``[red]``)."""
    return escape(printable(text))


# --- tables that never cut a cell -------------------------------------------------------------
#
# rich squeezes a table that is wider than the terminal by cutting its widest columns, below
# the longest word if need be ("1,458," for 1,458,000, a name one letter wide). print_table
# gives every column at least its longest word and lets cells wrap between words; when even
# that is too wide, each row is printed as a heading and its fields instead (list layout).


def print_table(table: Table, out: Console | None = None) -> None:
    """Print ``table`` so that no word or number in it is cut, at the console's width."""
    out = out or console
    out.print(layout_table(table, out.width))


def layout_table(table: Table, width: int) -> RenderableType:
    """``table`` with column widths that keep every word whole, or its list layout."""
    cells = [[_text(c) for c in col.cells] for col in table.columns]
    heads = [_text(col.header) if table.show_header else Text() for col in table.columns]
    lows = [max((_longest_word(t) for t in (h, *cs)), default=0) for h, cs in zip(heads, cells, strict=True)]
    highs = [max((_longest_line(t) for t in (h, *cs)), default=0) for h, cs in zip(heads, cells, strict=True)]
    # borders and padding as rich itself counts them (no public API gives them)
    room = width - table._extra_width - sum(table._get_padding_width(i) for i in range(len(cells)))
    if sum(highs) <= room:
        return table
    if sum(lows) > room:
        return list_layout(table, width)
    widths = _narrowed(highs, lows, room)
    for col, w in zip(table.columns, widths, strict=True):
        col.width, col.no_wrap, col.overflow = w, False, "fold"
    if any(_longest_line(c) > w for cs, w in zip(cells, widths, strict=True) for c in cs):
        table.show_lines = True  # rows of several lines: a rule between rows shows which go together
    return table


def _narrowed(highs: list[int], lows: list[int], room: int) -> list[int]:
    """Column widths summing to ``room``: the widest column gives a cell at a time, first down to
    half its width (two lines), then down to its longest word."""
    widths = list(highs)
    for floors in ([max(lo, -(-hi // 2)) for lo, hi in zip(lows, highs, strict=True)], lows):
        while sum(widths) > room:
            narrowable = [k for k in range(len(widths)) if widths[k] > floors[k]]
            if not narrowable:
                break
            widths[max(narrowable, key=lambda k: widths[k])] -= 1
    return widths


def list_layout(table: Table, width: int) -> RenderableType:
    """Each row as its first cell (bold), then ``header: value`` fields packed onto lines.

    Fields are indented under their heading. In a table that names a group once (first cell
    empty in the rows that follow, e.g. a material and its fits), the second cell heads each row
    under its group.
    """
    heads = [_text(col.header).plain for col in table.columns]
    rows = list(zip(*([_text(c) for c in col.cells] for col in table.columns), strict=True))
    grouped = len(heads) > 2 and any(not row[0].plain for row in rows)
    parts: list[RenderableType] = []
    if table.title:
        parts.append(_text(table.title).copy())
    for row in rows:
        if not table.show_header:  # a field/value table: one field a line
            parts.append(_indented(Text.assemble(row[0], ": ", *_joined(row[1:])), 1, width))
            continue
        titles = row[:2] if grouped else row[:1]
        if titles[0].plain.isdigit():  # a bare number (an id) says what it counts: "fit 21"
            titles = (Text(f"{heads[0]} {titles[0].plain}"), *titles[1:])
        for depth, title in enumerate(titles):
            if title.plain:
                parts.append(_indented(_bold(title), depth, width))
        fields = [Text.assemble((f"{h}: ", "dim"), c)
                  for h, c in zip(heads[len(titles):], row[len(titles):], strict=True) if c.plain]
        depth = len(titles)
        parts += [_indented(line, depth, width) for line in _pack(fields, width - depth * LIST_INDENT)]
    if table.caption:
        parts.append(_text(table.caption).copy())
    return Group(*parts)


def _indented(line: Text, depth: int, width: int) -> Text:
    """``line`` wrapped between words to fit ``width`` after an indent of ``depth`` steps (no
    trailing spaces, so that copied text is the text)."""
    pad = " " * (depth * LIST_INDENT)
    wrapped = line.wrap(console, max(width - len(pad), 1), overflow="fold")
    out = Text()
    for k, piece in enumerate(wrapped):
        piece.rstrip()
        out.append_text(Text("\n" if k else "") + Text(pad) + piece)
    return out


def _bold(t: Text) -> Text:
    t = t.copy()
    t.stylize("bold")
    return t


def _pack(fields: list[Text], width: int, sep: str = "   ") -> list[Text]:
    """Whole fields on lines of at most ``width`` cells (a longer field gets a line of its own)."""
    lines: list[Text] = []
    for f in fields:
        if lines and lines[-1].cell_len + len(sep) + f.cell_len <= width:
            lines[-1].append(sep)
            lines[-1].append_text(f)
        else:
            lines.append(f.copy())
    return lines


def _joined(texts: Iterable[Text]) -> list[Text]:
    out: list[Text] = []
    for t in texts:
        out += [Text(" "), t] if out else [t]
    return out


def _text(cell: object) -> Text:
    if isinstance(cell, Text):
        return cell
    if isinstance(cell, str):
        return Text.from_markup(cell)
    return Text(str(cell))


def _longest_word(t: Text) -> int:
    return max((Text(w).cell_len for w in t.plain.split()), default=0)


def _longest_line(t: Text) -> int:
    return max((Text(line).cell_len for line in t.plain.splitlines()), default=0)
