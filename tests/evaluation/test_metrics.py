"""Metrics (formulas checked by hand on tiny data) and what the fit data keeps."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import METRICS, Scales, get_metric, metric_error
from brdfdb.geometry import directions_to_angles, spherical_to_vector
from brdfdb.grids import MERL_SIZE
from brdfdb.measurement import Channels, Measurement, SourceInfo

COS = np.array([1.0, 0.5])
Y = np.array([[2.0], [4.0]])
G = np.array([[1.0], [1.0]])
W = np.ones((2, 1))


def _err(name: str, w: np.ndarray = W) -> float:
    scales = Scales(float(np.sqrt(np.mean(Y**2))), 1.0)
    return metric_error(METRICS[name], G, Y, COS, w, scales)


def test_l2_is_cosine_weighted_rms() -> None:
    # residuals (1-2)*1 = -1 and (1-4)*0.5 = -1.5: sqrt((1 + 2.25) / 2)
    assert _err("l2") == pytest.approx(np.sqrt(3.25 / 2))


def test_log_metric_of_low_et_al() -> None:
    r = [np.log(2) - np.log(3), np.log(1.5) - np.log(3)]
    assert _err("log") == pytest.approx(np.sqrt(np.mean(np.square(r))))


def test_cube_root_metric() -> None:
    r = [1 - 2 ** (1 / 3), 0.5 ** (1 / 3) - 2 ** (1 / 3)]
    assert _err("cbrt") == pytest.approx(np.sqrt(np.mean(np.square(r))))


def test_relative_rms() -> None:
    assert _err("rel") == pytest.approx(np.sqrt((1 + 9) / (4 + 16)))


def test_masked_entry_never_counts() -> None:
    w = np.array([[1.0], [0.0]])
    assert _err("l2", w) == pytest.approx(1.0)


def test_unknown_metric_is_a_user_error() -> None:
    with pytest.raises(BrdfdbError, match="known metrics"):
        get_metric("l3")


def _measurement(theta_deg: list[float], grid: str = "scattered", n_ch: int = 1) -> Measurement:
    t = np.radians(theta_deg)
    wi = spherical_to_vector(t, np.zeros_like(t))
    wo = spherical_to_vector(t, np.full_like(t, np.pi))
    values = np.ones((t.size, n_ch))
    ch = Channels.spectral([550.0 + 10 * i for i in range(n_ch)]) if n_ch > 1 else Channels(names=("v",))
    return Measurement("m", directions_to_angles(wi, wo), values, np.ones_like(values, bool), ch,
                       SourceInfo("m.txt", "test"), grid=grid)


def test_angle_cut_keeps_rounded_80_degree_rows() -> None:
    d = prepare_data(_measurement([10.0, 79.99998, 80.0000002, 80.01, 85.0]))
    assert d.n == 3 and d.n_angle_cut == 2


def test_bands_select_one_wavelength_and_reject_missing_ones() -> None:
    m = _measurement([10.0, 20.0], n_ch=3)
    d = prepare_data(m, bands="560")
    assert d.channels == ("560nm",) and d.bands_nm == (560.0,)
    assert prepare_data(m, bands="all").n_channels == 3
    with pytest.raises(BrdfdbError, match="no band at 600"):
        prepare_data(m, bands="600")


def test_scattered_samples_have_unit_weight_and_merl_solid_angle() -> None:
    assert prepare_data(_measurement([10.0, 20.0])).weighting == "unit"
    rng = np.random.default_rng(0)
    angles = np.column_stack([rng.uniform(0, 1.3, MERL_SIZE), np.zeros(MERL_SIZE),
                              rng.uniform(0, 1.3, MERL_SIZE), np.zeros(MERL_SIZE)])
    vals = np.ones((MERL_SIZE, 1))
    m = Measurement("merl", angles, vals, np.ones_like(vals, bool), Channels(names=("v",)),
                    SourceInfo("x.binary", "merl"), grid="merl")
    d = prepare_data(m)
    assert d.weighting == "solid-angle" and np.ptp(d.w) > 1.0
    assert d.w.mean() == pytest.approx(1.0)


# --- negative values (e.g. out-of-gamut RGB): linear metrics use them, log and cbrt leave them out

Y_NEG = np.array([[2.0], [4.0], [-0.5]])
G_NEG = np.array([[1.0], [1.0], [0.2]])
COS_NEG = np.array([1.0, 0.5, 1.0])


def _err_neg(name: str) -> float:
    scales = Scales(float(np.sqrt(np.mean(Y_NEG**2))), 1.0)
    return metric_error(METRICS[name], G_NEG, Y_NEG, COS_NEG, np.ones((3, 1)), scales)


def test_linear_metrics_use_negative_values() -> None:
    # by hand: residuals -1, -1.5, 0.7 (l2); -1, -3, 0.7 over rms^2 sum 4 + 16 + 0.25 (rel)
    assert _err_neg("l2") == pytest.approx(np.sqrt((1 + 2.25 + 0.49) / 3))
    assert _err_neg("rel") == pytest.approx(np.sqrt((1 + 9 + 0.49) / 20.25))


def test_log_and_cbrt_leave_negative_values_out() -> None:
    # the negative entry is dropped: the same errors as the two-sample hand checks above
    assert _err_neg("log") == pytest.approx(_err("log"))
    assert _err_neg("cbrt") == pytest.approx(_err("cbrt"))


def _negative_measurement() -> Measurement:
    m = _measurement([10.0, 20.0, 30.0, 40.0])
    m.values[1, 0] = -0.25
    return m


def test_fit_data_keeps_negatives_and_counts_what_each_metric_leaves_out() -> None:
    d = prepare_data(_negative_measurement())
    assert d.y[1, 0] == -0.25 and d.valid[1, 0] and d.n_negative == 1
    assert d.n_unusable(METRICS["l2"]) == 0 and d.n_unusable(METRICS["rel"]) == 0
    assert d.n_unusable(METRICS["log"]) == 1 and d.n_unusable(METRICS["cbrt"]) == 1
    assert d.wv_norm_of(METRICS["log"])[1, 0] == 0.0 and d.wv_norm_of(METRICS["l2"])[1, 0] > 0.0
    assert d.metric_arrays(METRICS["cbrt"])[2][1, 0] == 0.0


@pytest.mark.parametrize(("metric", "left_out"), [("l2", 0), ("log", 1)])
def test_fit_record_counts_and_warns_about_negative_values(metric: str, left_out: int) -> None:
    from brdfdb.fit import FitOptions, fit

    r = fit(_negative_measurement(), "lambert1760:default", FitOptions(metric=metric, uncertainty=False))
    rec = r.to_record()
    assert rec.n_negative == 1 and rec.n_metric_masked == left_out
    text = [w.text for w in r.warnings if w.code == "negative-values"]
    assert len(text) == 1 and "1 of 4 valid values" in text[0]
    assert ("leave them out" in text[0]) and (("cannot use them" in text[0]) == bool(left_out))
    # every metric's error skips exactly the entries it cannot use: the log error is the one of
    # the three non-negative samples
    kd = r.params["kd"][0]
    cos = np.cos(np.radians([10.0, 30.0, 40.0]))
    logs = np.log1p(kd / np.pi * cos) - np.log1p(cos)
    assert r.errors["log"] == pytest.approx(np.sqrt(np.mean(logs**2)), rel=1e-9)


def test_a_metric_that_can_use_no_value_is_a_user_error() -> None:
    from brdfdb.fit import FitOptions, fit

    m = _measurement([10.0, 20.0])
    m.values[:] = -0.1
    with pytest.raises(BrdfdbError, match="every valid value is negative; the cbrt metric"):
        fit(m, "lambert1760:default", FitOptions(metric="cbrt", uncertainty=False))
    assert fit(m, "lambert1760:default", FitOptions(uncertainty=False)).params["kd"] == [0.0]
