"""Values that would make a stored fit silently wrong (issue 11, "Stored data that is silently wrong").

* gross outliers (one 1e30 among 299 values of 0.3) are left out of the fit with a typed
  warning; the reference is analytic: data f = v over the hemisphere is Lambert's kd/pi with
  kd = pi v exactly (Lambert 1760), whatever outliers are injected;
* a fit whose model is not finite anywhere is a failure, never a stored success;
* every --bands string is a band within 0.5 nm of a finite request, or one line;
* one material whose page cannot be built does not stop ``report --all``.
"""

from __future__ import annotations

import json
import math
import sqlite3
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.cli.main import main
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import (
    BAND_TOL_NM,
    OUTLIER_MAX_SR,
    OUTLIER_MEDIAN_MULTIPLE,
    FitData,
    find_gross_outliers,
    prepare_data,
    select_channels,
)
from brdfdb.fit import FitOptions, fit
from brdfdb.jobs.fit_batch import run_batch
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.store import Store, schema
from tests.reliability.budget import examples

NO_MCMC = FitOptions(uncertainty=False)
SETTINGS = settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
N = 300
LEVEL = 0.2  # sr^-1; kd = pi * LEVEL fits it exactly


def _flat(n: int = N, channels: Channels | None = None, name: str = "flat",
          level: float = LEVEL) -> Measurement:
    g = np.random.default_rng(11)
    channels = channels or Channels.rgb()
    angles = np.column_stack([g.uniform(0, 1.2, n), np.zeros(n), g.uniform(0, 1.2, n), g.uniform(-3, 3, n)])
    values = np.full((n, len(channels)), level)
    return Measurement(name=name, angles=angles, values=values, valid=np.ones_like(values, dtype=bool),
                       channels=channels,
                       source=SourceInfo(f"{name}.csv", "csv", data=f"{name}.csv".encode()))


def _codes(result) -> list[str]:
    return [w.code for w in result.warnings]


# -- gross outliers -------------------------------------------------------------------------------

OUTLIER = st.one_of(st.floats(min_value=OUTLIER_MAX_SR * 1.01, max_value=1e300),
                    st.floats(min_value=-1e300, max_value=-OUTLIER_MAX_SR * 1.01),
                    st.sampled_from([1e30, 1e200, 1.7e308, LEVEL * OUTLIER_MEDIAN_MULTIPLE * 1.5]))


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, N - 1), st.integers(0, 2), OUTLIER), min_size=1, max_size=6))
def test_injected_outliers_are_left_out_and_named(outliers: list[tuple[int, int, float]]) -> None:
    m = _flat()
    for row, col, value in outliers:
        m.values[row, col] = value
    data = prepare_data(m)
    r = fit(data, "lambert", NO_MCMC)
    assert np.allclose(r.params["kd"], math.pi * LEVEL, rtol=1e-6), r.params
    assert "gross-outliers" in _codes(r)
    w = next(w for w in r.warnings if w.code == "gross-outliers")
    assert w.params["n_outliers"] == len({(row, col) for row, col, _ in outliers})
    assert f"{min(row for row, _, _ in outliers) + 1}" in w.params["samples"]


def test_issue_case_every_model_keeps_kd(tmp_path, capsys) -> None:
    """One 1e30 among 299 values of 0.3 (3 bands, --bands all): kd was 0 for every model."""
    m = _flat(channels=Channels.spectral([400, 410, 420]), name="spike", level=0.3)
    m.values[7, :] = 1e30
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(m)
    report = run_batch(path, ["spike"], ["lambert1760:default", "phong1975:classic", "blinn1977:classic",
                                         "cook_torrance1982:beckmann_schlick"],
                       FitOptions(uncertainty=False, bands="all"))
    assert not report.failures, report.failures
    with Store(path) as s:
        fits = s.fits("spike")
    assert len(fits) == 4
    for rec in fits:
        kd = rec.params["kd"]
        assert min(kd) > 0.5 * math.pi * 0.3, (rec.model, kd)  # the diffuse level is found
        assert any(w.code == "gross-outliers" and "sample 8" in w.text for w in rec.warnings)


@SETTINGS
@given(st.floats(min_value=1e-6, max_value=1.0), st.floats(min_value=0.0, max_value=9.0),
       st.integers(min_value=1, max_value=20))
def test_bright_real_peaks_are_not_outliers(floor: float, decades: float, n_peak: int) -> None:
    """A diffuse floor with a mirror-like peak up to 1e9 times brighter (real data reaches ~1e7):
    nothing is flagged, since the median is the floor and the peak stays under 1e10 times it."""
    y = np.full((200, 1), floor)
    y[:n_peak, 0] = min(floor * 10**decades, OUTLIER_MAX_SR)
    assert not find_gross_outliers(y, np.ones_like(y, dtype=bool)).any()


def test_real_measurements_have_no_gross_outliers(shared_data) -> None:
    """Every shared real file (Cornell ASTM, RGL): nothing flagged, peaks up to 2.4e6 x median."""
    from brdfdb.io import detect_format, read_bytes, reader

    files = sorted(p for p in shared_data.rglob("*") if p.suffix in (".astm", ".bsdf"))
    assert files
    for p in files:
        data = read_bytes(p)
        m = reader(detect_format(data, p.name)).read(data, p.name)
        assert not find_gross_outliers(m.values, m.valid).any(), p.name


def test_all_values_beyond_any_reflectance_is_one_line() -> None:
    m = _flat(level=1e200)
    with pytest.raises(BrdfdbError, match="gross outlier"):
        prepare_data(m)


# -- a fit not finite anywhere is a failure ------------------------------------------------------

@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the overflow is the point of the case
def test_not_finite_fit_is_refused() -> None:
    """Values of 1e200 (past the outlier check: FitData made directly) square to inf in l2."""
    data = prepare_data(_flat())
    data = FitData(**{**{k: getattr(data, k) for k in data.__dataclass_fields__ if k != "_cache"},
                      "y": np.full_like(data.y, 1e200)})
    with pytest.raises(BrdfdbError, match="no usable fit"):
        fit(data, "phong", NO_MCMC)


def test_batch_counts_unfittable_values_as_failed_and_saves_nothing(tmp_path) -> None:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(_flat(level=1e200, name="huge"))
        s.ingest(_flat(name="fine"))
    report = run_batch(path, ["huge", "fine"], ["lambert1760:default", "phong1975:classic"], NO_MCMC)
    assert report.failed_materials == ["huge"] and len(report.failures) == 2
    with Store(path) as s:
        assert s.fits("huge") == [] and len(s.fits("fine")) == 2
        assert all(math.isfinite(f.error) and f.error < 1e-6 for f in s.fits("fine"))


# -- --bands -------------------------------------------------------------------------------------

WAVELENGTHS = (400.0, 410.0, 420.0, 555.5)
BAND_ITEM = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "infinity", "1e400", "-400", "0", "", " ", "400", "400nm",
                     " 410 nm", "555", "555.5", "556", "420.4", "420.6", "0x190", "4e2", "all", "nm"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=6),
)


def _expected(text: str) -> list[int] | None:
    """The rule, independently: each item a finite positive number in nm within BAND_TOL_NM of a
    stored band, no band twice; None when the text must be refused."""
    cols = []
    for item in text.split(","):
        try:
            want = float(item.strip().lower().removesuffix("nm").strip())
        except ValueError:
            return None
        if not (math.isfinite(want) and want > 0):
            return None
        dist = [abs(w - want) for w in WAVELENGTHS]
        if min(dist) > BAND_TOL_NM:
            return None
        cols.append(dist.index(min(dist)))
    return cols if len(set(cols)) == len(cols) else None


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(BAND_ITEM, min_size=1, max_size=4).map(",".join))
def test_bands_strings(text: str) -> None:
    from brdfdb.jobs.fit_batch import _check_bands

    if text.strip().lower() == "all":
        return
    m = _flat(n=20, channels=Channels.spectral(WAVELENGTHS))
    summary = SimpleNamespace(wavelengths_nm=tuple(WAVELENGTHS), channel_names=m.channels.names)
    want = _expected(text)
    if want is None:
        for call in (lambda: select_channels(m, text), lambda: _check_bands("flat", summary, text)):
            with pytest.raises(BrdfdbError) as exc:
                call()
            assert "\n" not in str(exc.value)
    else:
        _check_bands("flat", summary, text)
        _, bands = select_channels(m, text)
        assert bands == tuple(WAVELENGTHS[k] for k in sorted(want))


@pytest.mark.parametrize("option", [["--bands", "nan"], ["--bands", "inf"], ["--bands", "400,400"],
                                    ["--tolerance", "nan", "--select"]])
def test_fit_options_are_one_line(tmp_path, capsys, option: list[str]) -> None:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(_flat(channels=Channels.spectral([400, 410, 420])))
    code = main(["fit", "--store", str(path), "flat", "--models", "lambert", "--no-uncertainty", *option])
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("brdfdb: ") and err.count("\n") == 1, err
    with Store(path) as s:
        assert s.fits("flat") == []


# -- one bad material never stops a report ------------------------------------------------------

def test_report_all_writes_the_index_and_names_the_bad_material(tmp_path, capsys) -> None:
    """A store written before wavelengths were checked (0-2 nm, patched in as an old brdfdb wrote
    it): its page fails with one line, the index and the good page are written."""
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(_flat(n=60, name="good"))
        s.ingest(_flat(n=60, name="old", channels=Channels.spectral([400, 410, 420])))
    con = sqlite3.connect(path)
    with con:
        con.execute("UPDATE measurements SET wavelengths_nm = ? WHERE name = 'old'", (json.dumps([0, 1, 2]),))
        # as the v5 migration would have stamped that old row: its checksum is of what it holds
        schema.stamp_row(con, con.execute("SELECT id FROM measurements WHERE name = 'old'").fetchone()[0])
    con.close()
    out = tmp_path / "site"
    code = main(["report", "--store", str(path), "--all", "-o", str(out), "--jobs", "1"])
    captured = capsys.readouterr()
    assert code == 1
    assert (out / "index.html").is_file() and "good" in (out / "index.html").read_text(encoding="utf-8")
    # one failed page: its reason is the one error line, which says the rest was written
    assert captured.err.startswith("brdfdb: old: no page: wavelength 0 nm is outside")
    assert "the index and the other pages are written" in captured.err and captured.err.count("\n") == 1
    assert "Traceback" not in captured.out + captured.err


def test_fit_all_fits_the_others_when_one_material_cannot_be_fitted(tmp_path, capsys) -> None:
    """A single-band spectrum (allowed, but no colour) in the store: `fit --all` stopped at it."""
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(_flat(n=60, name="rgb"))
        s.ingest(_flat(n=60, name="one_band", channels=Channels.spectral([550])))
    code = main(["fit", "--store", str(path), "--all", "--models", "lambert", "--no-uncertainty"])
    captured = capsys.readouterr()
    assert code == 1 and captured.err.startswith("brdfdb: 1 fit(s) of 1 material(s) failed (one_band)")
    assert "one_band: failed: one_band: 1 spectral band(s)" in " ".join(captured.out.split())
    with Store(path) as s:
        assert len(s.fits("rgb")) == 1 and s.fits("one_band") == []
