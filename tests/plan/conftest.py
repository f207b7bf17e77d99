"""A small store with a fitted material (posterior included), made once per test run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.io import gonio_csv
from brdfdb.models import get_model
from tests.directions import random_directions

#: Ground truth of the test material: a Cook-Torrance paint (Beckmann D, Schlick F).
TRUTH = {"kd": [0.2, 0.1, 0.05], "ks": [0.6, 0.6, 0.6], "m": 0.25, "F0": [0.05, 0.05, 0.05]}


def write_material(path: Path, n: int = 40, seed: int = 3) -> Path:
    """A goniometer CSV of the truth at n random pairs, 2% noise, as a lab would export it."""
    rng = np.random.default_rng(seed)
    wi, wo = random_directions(n, rng)
    m = synthetic_measurement(get_model("cook-torrance"), TRUTH, wi, wo, 0.002, rng, name="paint",
                              rel_sigma=0.02)
    m.values = np.maximum(m.values, 0.0)
    path.write_bytes(gonio_csv.write(m))
    return path


@pytest.fixture(scope="session")
def fitted_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """paint.csv ingested and fitted with Cook-Torrance and Lambert (emcee posterior, 2 s each),
    and a Lambert fit without uncertainty on a second material."""
    root = tmp_path_factory.mktemp("plan")
    store = root / "s.sqlite"
    src = write_material(root / "paint.csv")
    assert main(["ingest", "--store", str(store), str(src)]) == 0
    assert main(["fit", "--store", str(store), "paint", "--models", "cook-torrance,lambert",
                 "--mcmc-time", "2"]) == 0
    bare = write_material(root / "bare.csv", n=20, seed=4)
    assert main(["ingest", "--store", str(store), str(bare)]) == 0
    assert main(["fit", "--store", str(store), "bare", "--models", "lambert", "--no-uncertainty"]) == 0
    return store
