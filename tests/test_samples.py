"""The sample generator is deterministic and its files read back as the ground truth says."""

from __future__ import annotations

import hashlib
import json
import runpy

import numpy as np

from brdfdb.io import read_measurement
from tests.conftest import REPO

SAMPLES = REPO / "samples"


def test_generator_reproduces_the_committed_files(tmp_path):
    generate = runpy.run_path(str(SAMPLES / "generate.py"))
    generate["main"](["-o", str(tmp_path)])
    truth = json.loads((tmp_path / "ground_truth.json").read_text())
    committed = json.loads((SAMPLES / "ground_truth.json").read_text())
    assert truth == committed
    for name, entry in truth.items():
        assert hashlib.sha256((tmp_path / name).read_bytes()).hexdigest() == entry["sha256"]
        m = read_measurement(tmp_path / name)
        assert m.n_samples == entry["samples"] and m.channels.describe() == entry["channels"]
        assert np.isfinite(m.values).all() and (m.values >= 0).all()
