"""SQLite against PostgreSQL, side by side: fit records written (one transaction each, as a batch
saves them) and measurements read back (Cornell-sized, and one MERL-sized).

PostgreSQL runs in a throw-away local cluster (:mod:`brdfdb.store.pg_cluster`) on a unix socket
with the server's default durability (fsync and synchronous commit on), as SQLite keeps its own
(WAL, a sync at each commit): both figures are for durable writes on this machine's disk.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bench.bench_store import merl_sized_measurement
from brdfdb.fit import FitOptions, fit
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.store import open_store
from brdfdb.store.pg_cluster import ClusterUnavailableError, LocalCluster

#: Cornell-sized materials (1,672 samples, RGB), and the models each gets a fit record of.
N_MATERIALS = 200
MODELS = ("lambert1760:default", "phong1975:classic", "blinn1977:classic", "cook_torrance1982:beckmann")
SAMPLES = 1672


def material(name: str, seed: int) -> Measurement:
    """A Cornell-sized RGB measurement of random values (the store does not look at them)."""
    gen = np.random.default_rng(seed)
    angles = np.column_stack([gen.uniform(0, 1.4, SAMPLES), np.zeros(SAMPLES), gen.uniform(0, 1.4, SAMPLES),
                              gen.uniform(-np.pi, np.pi, SAMPLES)])
    values = gen.uniform(0, 2, (SAMPLES, 3))
    source = SourceInfo(f"{name}.csv", "csv", sha256=f"{seed:064x}")
    return Measurement(name=name, angles=angles, values=values, valid=np.ones_like(values, bool),
                       channels=Channels.rgb(), source=source)


def _records() -> list[tuple[Any, dict]]:
    """Real fit records (with their arrays), one per model, from a fit of one material."""
    m = material("bench", 10**6)
    out = []
    for key in MODELS:
        r = fit(m, key, FitOptions(uncertainty=False))
        out.append((r.to_record(), r.arrays()))
    return out


def _timed(op: Callable[[], None]) -> float:
    t = time.perf_counter()
    op()
    return time.perf_counter() - t


def run(location: str | Path, records: list[tuple[Any, dict]]) -> dict[str, float]:
    names = [f"m{i:03d}" for i in range(N_MATERIALS)]
    merl = merl_sized_measurement()
    with open_store(location) as s:
        ingest = _timed(lambda: [s.ingest(material(n, i)) for i, n in enumerate(names)])
        write = _timed(lambda: [s.save_fit(n, rec, arrays) for n in names for rec, arrays in records])
        read_fits = _timed(lambda: [s.fits(n) for n in names])
        read = _timed(lambda: [s.load(n) for n in names])
        s.ingest(merl)
        read_merl = min(_timed(lambda: s.load(merl.name)) for _ in range(3))
    n_fits = N_MATERIALS * len(records)
    return {"ingest (measurements/s)": N_MATERIALS / ingest, "fit records written (/s)": n_fits / write,
            "fit records read (/s)": n_fits / read_fits, "measurements read (/s)": N_MATERIALS / read,
            "MERL-sized read (ms)": read_merl * 1e3}


def main() -> None:
    records = _records()
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        results["sqlite"] = run(Path(tmp) / "bench.sqlite", records)
    try:
        cluster = LocalCluster(fsync=True)
    except ClusterUnavailableError as exc:
        print(f"backends: PostgreSQL skipped: {exc}")
        cluster = None
    if cluster is not None:
        try:
            results["postgresql"] = run(cluster.create_database("bench"), records)
        finally:
            cluster.remove()
    print(f"backends: {N_MATERIALS} materials x {SAMPLES:,} samples, {len(records)} fit records each "
          "(one transaction per record)")
    print(f"  {'':28}" + "".join(f"{b:>14}" for b in results))
    for figure in results["sqlite"]:
        print(f"  {figure:28}" + "".join(f"{r[figure]:14,.1f}" for r in results.values()))


if __name__ == "__main__":
    main()
