"""pbrt-v4 text read back: the tests' check of what brdfdb's pbrt export wrote.

Tokens as pbrt-v4's scene-file tokenizer splits them (quoted strings with its escapes, brackets,
bare words, ``#`` comments skipped) and ``MakeNamedMaterial`` statements as a dict. Written for
the tests (the export never reads pbrt); the independent check is ``test_pbrt_grammar.py``.
"""

from __future__ import annotations

from brdfdb.export.pbrt import ESCAPES


def tokenize(text: str) -> list[str]:
    """pbrt-v4 tokens: quoted strings (decoded, kept with quotes), brackets, bare words; # comments
    skipped."""
    out: list[str] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch.isspace():
            i += 1
        elif ch == "#":
            while i < n and text[i] != "\n":
                i += 1
        elif ch == '"':
            value, i = _string(text, i + 1)
            out.append(f'"{value}"')
        elif ch in "[]":
            out.append(ch)
            i += 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in '[]"#':
                j += 1
            out.append(text[i:j])
            i = j
    return out


_DECODE = {v[1]: k for k, v in ESCAPES.items()} | {"'": "'"}


def _string(text: str, i: int) -> tuple[str, int]:
    """The decoded string starting after the opening quote at ``i - 1``, and the index after it."""
    out = []
    while True:
        ch = text[i]  # IndexError at the end: an unterminated string
        if ch == '"':
            return "".join(out), i + 1
        if ch == "\n":
            raise ValueError("unterminated string (a line feed inside quotes)")
        if ch == "\\":
            i += 1
            ch = _DECODE[text[i]]  # KeyError: an escape pbrt-v4 refuses
        out.append(ch)
        i += 1


def parse_named_materials(text: str) -> dict[str, dict[str, object]]:
    """``MakeNamedMaterial`` statements -> {name: {"type": ..., "<param name>": value(s)}}."""
    toks = tokenize(text)
    out: dict[str, dict[str, object]] = {}
    i = 0
    while i < len(toks):
        if toks[i] != "MakeNamedMaterial":
            raise ValueError(f"unexpected token {toks[i]!r}")
        name, params, i = toks[i + 1][1:-1], {}, i + 2
        while i < len(toks) and toks[i].startswith('"'):
            ptype, pname = toks[i].strip('"').split()
            values, i = _values(toks, i + 1)
            params[pname] = [_convert(ptype, v) for v in values]
        ptypes = params.pop("type")
        out[name] = {"type": ptypes[0], **params}
    return out


def _values(toks: list[str], i: int) -> tuple[list[str], int]:
    if toks[i] != "[":
        return [toks[i]], i + 1
    j = toks.index("]", i)
    return toks[i + 1:j], j + 1


def _convert(ptype: str, token: str) -> object:
    if ptype in ("float", "rgb", "integer"):
        return float(token)
    if ptype == "bool":
        return token.strip('"') == "true"
    return token[1:-1] if token.startswith('"') else token
