"""The long fuzz run (``make fuzz``): many mutated inputs per reader, figures for docs/reliability.md.

    python -m tests.reliability.fuzz_long [--inputs N] [--seed S] [--formats astm,csv,rgl,merl]

Prints, per reader, the inputs tried, how many read as valid measurements, how many were refused
with a BrdfdbError, the distinct kinds of error, the largest allocation against its budget and
the crashes (any other outcome), as a Markdown table. Crashing inputs are saved under
``fuzz-crashes/`` for reproduction. Exit status 1 if anything crashed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from tests.conftest import SHARED_DATA
from tests.reliability import fuzzing

CRASH_DIR = Path("fuzz-crashes")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--inputs", type=int, default=50_000, help="mutated inputs per reader")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--formats", default="astm,csv,rgl,merl")
    args = parser.parse_args(argv)
    targets = fuzzing.targets(SHARED_DATA)
    rows, crashed = [], 0
    for fmt in args.formats.split(","):
        saved: list[Path] = []

        def keep(data: bytes, crash: str, fmt: str = fmt, saved: list[Path] = saved) -> None:
            CRASH_DIR.mkdir(exist_ok=True)
            path = CRASH_DIR / f"{fmt}-{len(saved)}.bin"
            path.write_bytes(data)
            saved.append(path)
            print(f"{fmt}: CRASH {crash} (input saved as {path})", file=sys.stderr)

        t0 = time.perf_counter()
        with fuzzing.coarse_rgl_grid(), np.errstate(all="ignore"):
            tally = fuzzing.fuzz(targets[fmt], args.inputs, args.seed, keep=keep)
        seconds = time.perf_counter() - t0
        crashed += len(tally.crashes)
        rows.append(f"| {fmt} | {tally.inputs:,} | {tally.valid:,} | {tally.refused:,} | {len(tally.errors)} "
                    f"| {tally.peak_ratio:.2f} | {len(tally.crashes)} | {seconds:.0f} s |")
        print(f"{fmt}: done in {seconds:.0f} s", file=sys.stderr)
    print(f"Seed {args.seed}, {args.inputs:,} mutated inputs per reader:\n")
    print("| reader | inputs | valid | refused (BrdfdbError) | distinct errors | peak memory / budget "
          "| crashes | time |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    print("\n".join(rows))
    return 1 if crashed else 0


if __name__ == "__main__":
    sys.exit(main())
