"""A store of the seven shared measurements with hand-written fit records (no fitting needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb import io as bio
from brdfdb.store import Store

RGB = ["R", "G", "B"]

#: Fit records as the fitter writes them (model, metric, params, channels); errors are
#: recomputed by the exporter, so the values only need to be plausible.
FITS: dict[str, list[dict]] = {
    "cayman": [{"model": "walter2007:beckmann_dielectric",
                "params": {"kd": [0.0, 0.04, 0.064], "ks": [0.5, 0.52, 0.53], "m": 0.0059, "eta": 1.06}}],
    "garnet_red": [{"model": "walter2007:ggx_conductor",
                    "params": {"kd": [0.08, 0.01, 0.01], "ks": [0.9, 0.9, 0.9], "m": 0.06,
                               "eta": [1.5, 1.5, 1.5], "kappa": [0.0, 0.0, 0.0]}}],
    "acryl_blue": [{"model": "blinn1977:normalized",
                    "params": {"kd": [0.02, 0.05, 0.2], "ks": [0.1] * 3, "n": 400.0}}],
    "paper_white_rgb": [{"model": "lambert1760:default", "params": {"kd": [0.8, 0.8, 0.78]}},
                        {"model": "walter2007:beckmann_conductor",
                         "params": {"kd": [0.75, 0.75, 0.73], "ks": [0.2] * 3, "m": 0.5, "eta": [1.5] * 3,
                                    "kappa": [0.0] * 3}}],
    "vch_golden_yellow_rgb": [{"model": "walter2007:beckmann_conductor",
                               "params": {"kd": [0.02, 0.015, 0.02], "ks": [0.74, 0.5, 0.6], "m": 0.1,
                                          "eta": [0.3, 0.6, 1.2], "kappa": [3.0, 2.5, 2.0]}},
                              {"model": "walter2007:ggx_conductor", "error": 0.1275,  # a real fit's result
                               "params": {"kd": [0.0207, 0.0150, 0.0228], "ks": [0.742, 0.495, 0.612],
                                          "m": 0.108, "eta": [9.35, 7.77, 0.912],
                                          "kappa": [0.0005, 0.0005, 0.16]}},
                              {"model": "walter2007:ggx_schlick",
                               "params": {"kd": [0.0] * 3, "ks": [1.0] * 3, "m": 0.1,
                                          "F0": [0.9, 0.6, 0.1]}}],
    "cc_ibiza_sunset_rgb": [],
    "colodur_napoli_4f_rgb": [{"model": "lambert1760:default", "params": {"kd": [0.5, 0.4, 0.3]}}],
}


def record(model: str, params: dict, error: float = 0.5) -> dict:
    return {"model": model, "metric": "l2", "error": error, "errors": {"l2": error}, "params": params,
            "channels": RGB, "bands": None, "max_theta_deg": 80.0, "warnings": []}


@pytest.fixture(scope="session")
def store_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tests.conftest import SHARED_DATA

    if not SHARED_DATA.is_dir():
        pytest.skip(f"{SHARED_DATA} is not present")
    path = tmp_path_factory.mktemp("export-store") / "brdfdb.sqlite"
    with Store(path) as store:
        for f in sorted(SHARED_DATA.glob("*/*")):
            if f.suffix in (".astm", ".bsdf"):
                store.ingest(bio.read_measurement(f))
        for name, fits in FITS.items():
            for fit in fits:
                rec = record(fit["model"], fit["params"], fit.get("error", 0.5))
                store.save_fit(name, rec, {"trace": np.zeros((1, 3))})
    return path


@pytest.fixture
def store(store_path: Path):
    with Store(store_path, read_only=True) as s:
        yield s
