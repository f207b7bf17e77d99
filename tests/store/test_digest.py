"""The store derives each measurement's sha256 itself: of the source bytes, else of the samples."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import pytest

from brdfdb.errors import StoreError
from brdfdb.store import Store
from brdfdb.store.digest import sample_sha256
from tests.conftest import make_measurement, store_state


@pytest.fixture
def store(tmp_path):
    with Store(tmp_path / "s.sqlite") as s:
        yield s


def test_sha256_of_the_source_bytes(store) -> None:
    data = b"a file as read"
    store.ingest(make_measurement(name="a", data=data))
    assert store.load("a").source.sha256 == hashlib.sha256(data).hexdigest()


def test_without_bytes_the_samples_identify_it(store) -> None:
    m = make_measurement(name="a", seed=3)
    store.ingest(m)
    assert store.load("a").source.sha256 == sample_sha256(m)
    assert store.ingest(make_measurement(name="b", seed=3)).status == "duplicate"
    assert store.ingest(make_measurement(name="c", seed=4)).status == "added"


def test_samples_digest_sees_every_array_and_the_channels() -> None:
    m = make_measurement(seed=3)
    base = sample_sha256(m)
    values = m.values.copy()
    values[0, 0] += 1e-12
    assert sample_sha256(replace(m, values=values)) != base
    valid = m.valid.copy()
    valid[0, 0] = not valid[0, 0]
    assert sample_sha256(replace(m, valid=valid)) != base
    assert sample_sha256(replace(m, name="other")) == base  # the name is not the data


def test_a_stated_sha256_that_differs_from_the_bytes_is_refused_and_nothing_stored(store) -> None:
    store.ingest(make_measurement(name="kept", seed=9))
    before = store_state(store.path)
    m = make_measurement(name="a", data=b"the bytes")
    m = replace(m, source=replace(m.source, sha256="ab" * 32))
    with pytest.raises(StoreError, match=r"a\.csv: the stated sha256 abab.* is not the sha256 of its bytes"):
        store.ingest(m)
    assert store_state(store.path) == before


def test_a_measurement_loaded_from_a_store_keeps_its_identity(store, tmp_path) -> None:
    """Loaded, it carries its file's sha256 but not the bytes: another store keeps that sha256,
    so the same file ingested there later is a duplicate of it."""
    data = b"a file as read"
    store.ingest(make_measurement(name="a", data=data))
    loaded = store.load("a")
    assert loaded.source.data is None
    with Store(tmp_path / "other.sqlite") as other:
        assert other.ingest(loaded).status == "added"
        assert other.load("a").source.sha256 == hashlib.sha256(data).hexdigest()
        assert other.ingest(make_measurement(name="b", data=data)).status == "duplicate"


def test_a_stated_sha256_that_is_right_is_kept(store) -> None:
    data = b"the bytes"
    m = make_measurement(name="a", data=data)
    store.ingest(replace(m, source=replace(m.source, sha256=hashlib.sha256(data).hexdigest())))
    assert store.load("a").source.sha256 == hashlib.sha256(data).hexdigest()
