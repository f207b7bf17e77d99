"""The plan file through the project's own goniometer CSV reader, and a filled one read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.io import gonio_csv
from brdfdb.plan.candidates import hemisphere_grid
from brdfdb.plan.plan_csv import read_batch, write_plan
from brdfdb.plan.planner import plan
from tests.plan.test_planner import posterior_of


def filled(text: str, values: np.ndarray) -> str:
    """The plan text with its value columns (after the 4 angles) set to ``values`` (K, C)."""
    out, k = [], 0
    for line in text.splitlines():
        if line.startswith("#") or line.startswith("theta"):
            out.append(line)
            continue
        f = line.split(",")
        f[4:4 + values.shape[1]] = [repr(float(v)) for v in values[k]]
        out.append(",".join(f))
        k += 1
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def planned(fitted_store: Path):
    m, post = posterior_of(fitted_store, "paint", "cook-torrance")
    p = plan(post, hemisphere_grid(80.0, 30.0, theta_step_deg=10.0), 5)
    return m, p, write_plan(p, m, "paint")


def test_round_trip_through_the_reader(planned) -> None:
    m, p, data = planned
    back = gonio_csv.read(data, "next.csv")
    assert back.channels == m.channels  # the predicted_* columns are annotations, not channels
    assert np.allclose(back.angles, p.chosen.angles, rtol=0, atol=1e-12)
    assert not back.valid.any()  # nothing measured yet: every value reads as nan (masked)
    assert back.metadata["plan_material"] == "paint"
    assert back.metadata["plan_objective"] == "params"
    # the annotations hold the predictions, to the digits written
    rows = [r.split(",") for r in data.decode().splitlines() if r[:1].isdigit()]
    pred = np.array([[float(r[7]), float(r[10]), float(r[13])] for r in rows])
    assert np.allclose(pred, p.predicted, rtol=1e-11)


def test_filled_plan_reads_as_a_batch(planned, tmp_path: Path) -> None:
    m, p, data = planned
    path = tmp_path / "filled.csv"
    path.write_text(filled(data.decode(), p.predicted))
    batch = read_batch(path, m)
    assert batch.n_samples == 5 and batch.valid.all()
    assert np.allclose(batch.values, p.predicted, rtol=1e-15)


def test_unfilled_rows_are_refused_with_their_line(planned, tmp_path: Path) -> None:
    m, p, data = planned
    values = p.predicted.copy()
    values[2] = np.nan
    path = tmp_path / "partly.csv"
    path.write_text(filled(data.decode(), values))
    header = next(i for i, line in enumerate(data.decode().splitlines(), 1) if line.startswith("theta"))
    with pytest.raises(BrdfdbError, match=f"partly.csv: line {header + 3}: no measured value in R,G,B"):
        read_batch(path, m)


def test_other_channels_are_refused(planned, tmp_path: Path) -> None:
    m, p, data = planned
    text = filled(data.decode(), p.predicted).replace("phi_o_deg,R,G,B", "phi_o_deg,X,Y,Z")
    path = tmp_path / "xyz.csv"
    path.write_text(text)
    with pytest.raises(BrdfdbError, match=r"xyz\.csv: the header: channels X,Y,Z are not those of paint"):
        read_batch(path, m)


def test_a_name_with_a_line_break_stays_in_its_comment(planned) -> None:
    m, p, _ = planned
    data = write_plan(p, m, "pa\nint\r,1,2,3")
    back = gonio_csv.read(data, "next.csv")
    assert back.n_samples == 5  # no row injected through the comment
    assert back.metadata["plan_material"] == "pa int ,1,2,3"


@pytest.fixture(scope="module")
def spectral_paint():
    """A 31-band Lambert material (kd rising from 0.1 at 400 nm to 0.7 at 700 nm), 60 pairs, 1% noise."""
    from brdfdb.fit.synthetic import synthetic_measurement
    from brdfdb.measurement import Channels
    from brdfdb.models import get_model
    from tests.directions import random_directions

    rng = np.random.default_rng(11)
    wi, wo = random_directions(60, rng)
    wl = [400.0 + 10.0 * k for k in range(31)]
    kd = np.linspace(0.1, 0.7, 31)
    return synthetic_measurement(get_model("lambert"), {"kd": kd}, wi, wo, 0.0, rng, name="spectral",
                                 channels=Channels.spectral(wl), rel_sigma=0.01)


def _plan_text(m, bands: str | None) -> str:
    from brdfdb.evaluation.data import prepare_data
    from brdfdb.fit import FitOptions, fit
    from brdfdb.plan.posterior import read_posterior

    r = fit(m, "lambert", FitOptions(bands=bands, max_time_s=1.0))
    post = read_posterior(m.name, {**r.to_record().to_json(), "id": None}, r.arrays(),
                          prepare_data(m, bands).scales())
    return write_plan(plan(post, hemisphere_grid(60.0, 60.0, theta_step_deg=20.0), 2), m, m.name).decode()


def _columns_line(text: str) -> str | None:
    return next((line for line in text.splitlines() if line.startswith("# plan_columns:")), None)


def test_same_channels_need_no_column_note(planned) -> None:
    assert _columns_line(planned[2].decode()) is None  # RGB measured, RGB fitted


def test_a_spectral_measurement_fitted_in_rgb_says_what_its_columns_are(spectral_paint) -> None:
    text = _plan_text(spectral_paint, None)
    head = next(line for line in text.splitlines() if line.startswith("theta"))
    # the lab writes bands; the predictions are the fit's R, G, B (no band can be predicted from them)
    assert "400nm" in head and "700nm" in head and "predicted_R" in head and "predicted_400nm" not in head
    note = _columns_line(text)
    assert note is not None
    assert "400nm" in note and "R,G,B" in note and "not bands" in note and "D65" in note
    back = gonio_csv.read(text.encode(), "next.csv")
    assert back.channels == spectral_paint.channels and "plan_columns" in back.metadata


def test_a_band_fit_names_the_bands_predicted(spectral_paint) -> None:
    text = _plan_text(spectral_paint, "550")
    assert "predicted_550nm" in text
    note = _columns_line(text)
    assert note is not None and "fitted channels 550nm only" in note and "none for 400nm" in note
