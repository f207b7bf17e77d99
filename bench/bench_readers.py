"""Peak memory and time of each reader on a large file, in bytes per file byte.

Each file is read by ``brdfdb.io.read_measurement`` in a fresh Python process (Linux); the
figure is the growth of that process's peak resident set during the read (``VmHWM`` after the
read, reset through ``/proc/self/clear_refs`` just before it, minus ``VmRSS`` before it) over the
file's size, so it counts the file's bytes, the decoded text, every temporary and the
Measurement. Target for the text readers (ASTM, CSV): at most
:data:`TEXT_TARGET` (it was 31-79 before they parsed in blocks). The binary readers' output is a
fixed grid (MERL: 1,458,000 bins; RGL: the 129,600-sample native grid of a 0.66 MB file), so their
ratio says more about the grid than about the file.

Files: an ASTM file made of the rows of ``../shared/data/cornell_astm/cayman.astm`` repeated to
about :data:`TEXT_MB` MB, the same measurement written as CSV by brdfdb, a synthetic MERL file
a real RGL file, and UTIA files (raw and EXR) of a constant BRDF. Prints figures only;
``tests/reliability/test_input_limits.py`` asserts the target on smaller files. Run with
``python -m bench.bench_readers``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from brdfdb.io import gonio_csv, merl, read_measurement, utia

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
ASTM_SEED = DATA / "cornell_astm" / "cayman.astm"
RGL_FILE = DATA / "rgl_epfl" / "cc_ibiza_sunset_rgb.bsdf"

#: Size of the generated text files (the issue's figures were for 32 MB).
TEXT_MB = 32

#: Peak bytes per file byte the text readers must stay under.
TEXT_TARGET = 5.0

_CHILD = """
import json, sys, time
import brdfdb.io as bio

def status(key):
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key))

for fmt in bio.FORMATS:
    bio.reader(fmt)
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # resets the peak (VmHWM) to the current resident set
base = status("VmRSS:")
start = time.perf_counter()
m = bio.read_measurement(sys.argv[1])
seconds = time.perf_counter() - start
print(json.dumps({"growth": status("VmHWM:") - base, "seconds": seconds, "samples": m.n_samples}))
"""


def make_astm(path: Path, megabytes: int) -> None:
    """The seed file's rows repeated to about ``megabytes`` MB, NUM_POINTS updated."""
    lines = ASTM_SEED.read_text().splitlines()
    first = next(k for k, line in enumerate(lines) if line[:1].isdigit())
    rows = lines[first:] * (megabytes * (1 << 20) // ASTM_SEED.stat().st_size + 1)
    head = [f"NUM_POINTS {len(rows)}" if line.startswith("NUM_POINTS") else line for line in lines[:first]]
    path.write_text("\n".join(head + rows) + "\n")


def make_merl(path: Path) -> None:
    """A MERL file of random positive values (no real one is shared)."""
    rng = np.random.default_rng(0)
    raw = rng.uniform(0.0, 2.0, (3, merl.MERL_SIZE))
    path.write_bytes(merl._DIMS_BYTES + raw.astype("<f8").tobytes())


def measure(path: Path) -> dict:
    """Peak-RSS growth (bytes), seconds and samples of reading ``path`` in a fresh process."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True, text=True,
                         env=env, check=True, cwd=Path(__file__).resolve().parents[1])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    if not ASTM_SEED.is_file():
        print(f"bench_readers: {ASTM_SEED} not present, skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        files = {"astm": Path(tmp) / "big.astm", "csv": Path(tmp) / "big.csv",
                 "merl": Path(tmp) / "random.binary"}
        make_astm(files["astm"], TEXT_MB)
        files["csv"].write_bytes(gonio_csv.write(read_measurement(files["astm"])))
        make_merl(files["merl"])
        if RGL_FILE.is_file():
            files["rgl"] = RGL_FILE
        lambert = lambda wi, wo: np.full((len(wi), 3), 0.2)  # noqa: E731 (a UTIA file's values)
        for form, suffix in (("raw", "bin"), ("exr", "exr")):
            files[f"utia {form}"] = Path(tmp) / f"lambert.{suffix}"
            files[f"utia {form}"].write_bytes(utia.tabulate(lambert, form))
        for fmt, path in files.items():
            size = path.stat().st_size
            r = measure(path)
            ratio = r["growth"] / size
            target = f" (target <= {TEXT_TARGET:g})" if fmt in ("astm", "csv") else " (fixed output grid)"
            print(f"reader {fmt}: {size / 1e6:.1f} MB file, {r['samples']:,} samples: peak memory "
                  f"+{r['growth'] / 1e6:.0f} MB = {ratio:.1f} bytes per file byte{target}, "
                  f"{r['seconds']:.1f} s")


if __name__ == "__main__":
    main()
