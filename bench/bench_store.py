"""Store read-back speed: a 1.46-million-direction RGB measurement (MERL grid) written and read."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from brdfdb.geometry import directions_to_angles
from brdfdb.grids import merl_directions, merl_solid_angle_weights
from brdfdb.measurement import Channels, Measurement, SourceInfo, mask_invalid
from brdfdb.store import Store


def merl_sized_measurement() -> Measurement:
    wi, wo = merl_directions()
    rng = np.random.default_rng(0)
    values, valid = mask_invalid(np.abs(rng.normal(0.2, 0.1, (wi.shape[0], 3))) * (wi[:, 2:3] > 0))
    return Measurement(name="merl_sized", angles=directions_to_angles(wi, wo), values=values, valid=valid,
                       channels=Channels.rgb(), source=SourceInfo("bench.binary", "merl"),
                       grid="merl", weights=merl_solid_angle_weights())


def main() -> None:
    m = merl_sized_measurement()
    with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "bench.sqlite") as store:
        t0 = time.perf_counter()
        store.ingest(m)
        t1 = time.perf_counter()
        reads = []
        for _ in range(3):
            start = time.perf_counter()
            back = store.load(m.name)
            reads.append(time.perf_counter() - start)
        size = (Path(tmp) / "bench.sqlite").stat().st_size
    assert np.array_equal(back.values, m.values)
    print(f"store: {m.n_samples:,} directions x 3 channels: ingest {t1 - t0:.2f} s, "
          f"read back {min(reads) * 1e3:.0f} ms (best of 3), file {size / 1e6:.0f} MB")


if __name__ == "__main__":
    main()
