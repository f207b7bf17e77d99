"""Small stores for the CLI and process tests: measurements made by ``make_measurement``, each
with a hand-written Lambertian fit, so that ``export`` and ``report`` need no refit."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from brdfdb.store import Store
from tests.conftest import make_measurement


def lambert_fit() -> dict[str, Any]:
    """A fit record of Lambert at kd = 0.5 in R, G and B (a new dict each time)."""
    return {"model": "lambert1760:default", "metric": "l2", "error": 0.5, "errors": {"l2": 0.5},
            "params": {"kd": [0.5, 0.5, 0.5]}, "channels": ["R", "G", "B"], "bands": None,
            "max_theta_deg": 80.0, "warnings": []}


def add_material(store: Store, name: str, n: int, seed: int = 1) -> None:
    """Ingest ``make_measurement(n, name, seed)`` and save its Lambertian fit."""
    store.ingest(make_measurement(n, name=name, seed=seed))
    store.save_fit(name, lambert_fit(), {"trace": np.zeros((1, 3))})


def one_material_store(path: Path, n: int, name: str = "mat") -> Path:
    """A store at ``path`` holding one material with its Lambertian fit."""
    with Store(path) as s:
        add_material(s, name, n)
    return path
