"""Report build time: 10 materials x 4 fitted models (the issue's budget is 60 s on this machine).

The 7 real measurements of ../shared/data (3 of them again under other names, to make 10), each
fitted with 4 models (no uncertainty: fitting is not what is timed), then ``build_report`` timed.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path

from brdfdb.fit import FitOptions, fit
from brdfdb.io import read_measurement
from brdfdb.store import Store

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
MODELS = ("lambert1760:default", "phong1975:normalized", "blinn1977:classic", "blinn1977:normalized")
N_MATERIALS = 10


def _materials() -> list:
    files = sorted(SHARED.glob("*/*.astm")) + sorted(SHARED.glob("*/*.bsdf"))
    ms = [read_measurement(f) for f in files]
    extra = [dataclasses.replace(m, name=f"{m.name}_copy", source=dataclasses.replace(
        m.source, sha256=f"{m.source.sha256[:-4]}beef")) for m in ms[: N_MATERIALS - len(ms)]]
    return (ms + extra)[:N_MATERIALS]


def main() -> None:
    from brdfdb.jobs.report import build_report

    if not SHARED.is_dir():
        print(f"bench_report: {SHARED} not present; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        store_path = Path(tmp) / "bench.sqlite"
        t0 = time.perf_counter()
        with Store(store_path) as store:
            for m in _materials():
                store.ingest(m)
                for key in MODELS:
                    r = fit(m, key, FitOptions(uncertainty=False, seed=0))
                    store.save_fit(m.name, r.to_record(), r.arrays())
        t_fit = time.perf_counter() - t0
        with Store(store_path, read_only=True) as store:
            names = store.names()
            t0 = time.perf_counter()
            result = build_report(store.path, names, Path(tmp) / "site")
            t_report = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in (Path(tmp) / "site").rglob("*") if p.is_file())
        print(f"report: {len(result.pages)} materials x {len(MODELS)} models built in {t_report:.1f} s "
              f"({os.cpu_count()} cores; budget 60 s); site {size / 1e6:.1f} MB; "
              f"(fitting them took {t_fit:.1f} s, not counted)")


if __name__ == "__main__":
    main()
