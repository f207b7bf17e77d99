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


@pytest.mark.parametrize("data", [b"the bytes", None])
def test_a_stated_sha256_that_differs_is_refused_and_nothing_stored(store, data) -> None:
    store.ingest(make_measurement(name="kept", seed=9))
    before = store_state(store.path)
    m = make_measurement(name="a", data=data)
    m = replace(m, source=replace(m.source, sha256="ab" * 32))
    with pytest.raises(StoreError, match=r"a\.csv: the stated sha256 abababab.* is not the sha256 of its"):
        store.ingest(m)
    assert store_state(store.path) == before


def test_a_stated_sha256_that_is_right_is_kept(store) -> None:
    data = b"the bytes"
    m = make_measurement(name="a", data=data)
    store.ingest(replace(m, source=replace(m.source, sha256=hashlib.sha256(data).hexdigest())))
    assert store.load("a").source.sha256 == hashlib.sha256(data).hexdigest()
