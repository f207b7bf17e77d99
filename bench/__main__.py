"""Run every ``bench/bench_*.py`` module's ``main()`` in turn, or only those named on argv.

Usage: ``python -m bench`` or ``python -m bench models`` (same as ``bench_models``).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path


def available() -> list[str]:
    """Benchmark module names, sorted."""
    return sorted(p.stem for p in Path(__file__).parent.glob("bench_*.py"))


def main(argv: list[str]) -> int:
    names = available()
    chosen = [a if a.startswith("bench_") else f"bench_{a}" for a in argv] or names
    unknown = [c for c in chosen if c not in names]
    if unknown:
        print(f"bench: unknown benchmark {unknown[0]!r}; known: {', '.join(names)}", file=sys.stderr)
        return 1
    for name in chosen:
        print(f"== {name}")
        importlib.import_module(f"bench.{name}").main()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
