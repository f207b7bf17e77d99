"""Fixtures shared by every test folder."""

from __future__ import annotations

import os
import signal
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.store.urls import is_url
from tests.store.backends import pg_cluster, pg_server, pg_state, pg_url, store_location  # noqa: F401 (fixtures)

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


def pytest_configure(config: pytest.Config) -> None:
    """Ctrl-C reaches the commands the tests start, however pytest itself was started: a shell
    starts a background job (``make test &``) with SIGINT ignored, every child inherits that, and
    the Ctrl-C tests (tests/fit/test_interrupt.py, tests/jobs/test_dask_interrupt.py) would find
    their SIGINT ignored."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test run sees the same numbers."""
    return np.random.default_rng(20261213)


@pytest.fixture
def shared_data() -> Path:
    """The real measurements beside the checkout (../shared/data)."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI"):  # CI has shared/ beside the clone: its absence is a failure there
            pytest.fail(f"{SHARED_DATA} is not present")
        pytest.skip(f"{SHARED_DATA} is not present")
    return SHARED_DATA


def make_measurement(n: int = 500, channels: Channels | None = None, name: str = "synthetic",
                     seed: int = 1, data: bytes | None = None) -> Measurement:
    """A small random but valid measurement, for store and CLI tests that need no reader.

    ``data``: the source bytes it was "read" from; without them the store identifies it by its
    samples. Either way the store derives its sha256 (no test states one)."""
    gen = np.random.default_rng(seed)
    channels = channels or Channels.rgb()
    angles = np.column_stack([gen.uniform(0, 1.4, n), np.zeros(n), gen.uniform(0, 1.4, n),
                              gen.uniform(-np.pi, np.pi, n)])
    values = gen.uniform(0, 2, (n, len(channels)))
    valid = gen.random((n, len(channels))) > 0.05
    values[~valid] = 0.0
    source = SourceInfo(file_name=f"{name}.csv", format="csv", data=data)
    return Measurement(name=name, angles=angles, values=values, valid=valid, channels=channels,
                       source=source, metadata={"SAMPLE_NAME": name, "NOTE": "made by a test"})


def store_state(path: Path | str) -> list:
    """Every row of every table: the whole observable state of a store file (or database URL)."""
    if is_url(path):
        return pg_state(str(path))
    conn = sqlite3.connect(path)
    tables = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table' ORDER BY name")]
    state = [(t, sorted(conn.execute(f"SELECT * FROM {t}").fetchall())) for t in tables]
    conn.close()
    return state
