"""A small store of real measurements with real fits, and the report built from it (once per session)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.fit import FitOptions, fit
from brdfdb.io import read_measurement
from brdfdb.records import FitRecord, FitWarning
from brdfdb.store import Store
from tests.conftest import SHARED_DATA

#: One spectral scattered measurement and one RGB one on the RGL native grid.
FILES = ("cornell_astm/garnet_red.astm", "rgl_epfl/paper_white_rgb.bsdf")
MODELS = ("lambert1760:default", "blinn1977:classic")


def _with_posterior(record: FitRecord, arrays: dict, rng: np.random.Generator) -> None:
    """Give a fit posterior numbers, as the sampler would, so intervals and corner plots show."""
    est = record.estimates
    chain = np.stack([e.value + 0.01 * (1 + abs(e.value)) * rng.standard_normal((60, 8)) for e in est]
                     + [rng.standard_normal((60, 8))], axis=-1).astype(np.float32)
    for k, e in enumerate(est):
        q = np.percentile(chain[..., k], [2.5, 16, 50, 84, 97.5])
        e.percentiles = {"2.5": float(q[0]), "16": float(q[1]), "50": float(q[2]), "84": float(q[3]),
                         "97.5": float(q[4])}
        e.tau, e.ess = 12.0, 40.0
    est[-1].percentiles = {"2.5": est[-1].lower, "16": 1.0, "50": 10.0, "84": 1e5,
                           "97.5": est[-1].upper}  # the exponent: deliberately unresolved
    record.mcmc = {"walkers": 8, "steps": 60, "acceptance": 0.4, "converged": False}
    # a sentence of an older record (no code)
    record.warnings = [*record.warnings,
                       FitWarning.from_dict("chain shorter than 50 autocorrelation times: not converged")]
    arrays["chain"] = chain


@pytest.fixture(scope="session")
def report_store(tmp_path_factory) -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"{SHARED_DATA} is not present")
    path = tmp_path_factory.mktemp("store") / "brdfdb.sqlite"
    rng = np.random.default_rng(5)
    with Store(path) as store:
        for rel in FILES:
            m = read_measurement(SHARED_DATA / rel, "auto", None)
            store.ingest(m)
            for key in MODELS:
                result = fit(m, key, FitOptions(uncertainty=False, seed=1))
                record, arrays = result.to_record(), result.arrays()
                if key.startswith("blinn"):
                    _with_posterior(record, arrays, rng)
                store.save_fit(m.name, record, arrays)
    return path


def _site_of(store_path: Path, out: Path) -> Path:
    """The report of every material of a store, built into ``out``."""
    from brdfdb.jobs.report import build_report

    with Store(store_path, read_only=True) as store:
        build_report(store.path, store.names(), out)
    return out


@pytest.fixture(scope="session")
def built_site(report_store: Path, tmp_path_factory) -> Path:
    return _site_of(report_store, tmp_path_factory.mktemp("site"))


#: Fits of the anisotropic material: the model its data came from, and an isotropic one beside it.
ANISO_MODELS = ("heitz2014:ggx_schlick", "lambert1760:default")


@pytest.fixture(scope="session")
def aniso_store(tmp_path_factory) -> Path:
    """A store holding one anisotropic measurement of known truth (tests/reports/aniso_data.py),
    fitted with the anisotropic model it came from and with Lambert."""
    from tests.reports.aniso_data import anisotropic_measurement

    path = tmp_path_factory.mktemp("aniso-store") / "brdfdb.sqlite"
    m = anisotropic_measurement()
    with Store(path) as store:
        store.ingest(m)
        for key in ANISO_MODELS:
            result = fit(m, key, FitOptions(uncertainty=False, seed=1))
            store.save_fit(m.name, result.to_record(), result.arrays())
    return path


@pytest.fixture(scope="session")
def aniso_site(aniso_store: Path, tmp_path_factory) -> Path:
    return _site_of(aniso_store, tmp_path_factory.mktemp("aniso-site"))
