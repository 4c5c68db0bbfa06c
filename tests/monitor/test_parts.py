"""The pieces of oma.monitor on small known inputs (no cluster)."""

import datetime as dt

import numpy as np
import pandas as pd
import pytest
from scipy.stats import chi2

from oma.monitor.environment import fit_pca_model, fit_temperature_model
from oma.monitor.novelty import f_limit, fit_covariance, hotelling_t2, persistent_alarms
from oma.monitor.timebase import match_temperature, read_temperature, start_from_name
from oma.monitor.tracking import assign_modes, define_tracks, mac_nan
from oma.monitor.worker import remove_spikes


@pytest.mark.parametrize("name, expected", [
    ("2026-01-10T04-00.csv.gz", dt.datetime(2026, 1, 10, 4, 0)),
    ("site_2026-01-10_04-00-30.h5", dt.datetime(2026, 1, 10, 4, 0, 30)),
    ("20260110T0415.csv", dt.datetime(2026, 1, 10, 4, 15)),
    ("ambient.csv", None),
    ("2026-13-40T04-00.csv", None),
])
def test_start_from_name(name, expected):
    assert start_from_name(name) == expected


def _table(times, values):
    return pd.DataFrame({"time": pd.to_datetime(times), "temperature_degC": values})


def test_match_temperature_interpolates_and_never_uses_a_far_reading(tmp_path):
    p = tmp_path / "t.csv"
    pd.DataFrame({"time": ["2026-01-01T00:00:00Z", "2026-01-01T01:00:00Z",
                           "2026-01-01T02:00:00Z"],
                  "temperature_degC": [0.0, 2.0, 4.0]}).to_csv(p, index=False)
    table = read_temperature(p)
    starts = [dt.datetime(2026, 1, 1, 0, 30), dt.datetime(2026, 1, 1, 2, 0),
              dt.datetime(2026, 1, 1, 2, 40), dt.datetime(2026, 1, 1, 9, 0),
              dt.datetime(2025, 12, 31, 20, 0), None]
    got = match_temperature(starts, table)
    assert got[0] == pytest.approx(1.0)       # interpolated
    assert got[1] == pytest.approx(4.0)       # exact
    assert got[2] == pytest.approx(4.0)       # 40 min after the last: within the 1 h spacing
    assert np.isnan(got[3]) and np.isnan(got[4]) and np.isnan(got[5])  # far: no temperature


def test_read_temperature_names_the_missing_column(tmp_path):
    p = tmp_path / "t.csv"
    pd.DataFrame({"time": ["2026-01-01T00:00"], "temp": [1.0]}).to_csv(p, index=False)
    with pytest.raises(ValueError, match="temperature_degC"):
        read_temperature(p)


def test_persistence_single_outlier_is_no_alarm():
    v = np.array([1, 1, 50, 1, 1, 1, 1, np.nan, 30, 40, 1, 50, 60, 1.0])
    exceed, alarm = persistent_alarms(v, 10.0, k=3, m=4)
    assert exceed.sum() == 5
    # index 2 alone: no alarm; 8, 9, (10 below), 11: third of four -> alarm at 11 and 12
    assert np.flatnonzero(alarm).tolist() == [11, 12]


def test_hotelling_t2_full_and_missing_rows():
    rng = np.random.default_rng(1)
    cov = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.2], [0.0, 0.2, 0.5]])
    r = np.array([[1.0, -1.0, 0.5], [1.0, np.nan, 0.5], [np.nan, np.nan, 0.5]])
    t2 = hotelling_t2(r, np.zeros(3), cov)
    assert t2[0] == pytest.approx(r[0] @ np.linalg.solve(cov, r[0]))
    sub = np.array([1.0, 0.5])
    d = sub @ np.linalg.solve(cov[np.ix_([0, 2], [0, 2])], sub)
    assert t2[1] == pytest.approx(chi2.isf(chi2.sf(d, 2), 3))
    assert np.isnan(t2[2])  # one track of three: below half
    x = rng.multivariate_normal(np.zeros(3), cov, 4000)
    loc, c, n = fit_covariance(x)
    assert np.allclose(c, cov, atol=0.12) and n > 3900
    # the F limit is the 99 % point of new healthy T2 (within sampling)
    new = rng.multivariate_normal(np.zeros(3), cov, 20000)
    lim = f_limit(40, 3)
    loc40, c40, _ = fit_covariance(x[:40], robust=False)
    frac = np.mean(hotelling_t2(new, loc40, c40) > lim)
    assert 0.002 < frac < 0.04


def test_temperature_model_finds_the_kink_and_slopes():
    rng = np.random.default_rng(3)
    t = rng.uniform(-8, 12, 120)
    f1 = 2.0 * (1 - 0.0015 * t - 0.012 * np.minimum(t, 0.0))
    f2 = 5.0 * (1 - 0.0010 * t - 0.006 * np.minimum(t, 0.0))
    y = np.column_stack([f1, f2]) * (1 + 0.001 * rng.standard_normal((120, 2)))
    m = fit_temperature_model(t, y)
    assert m.breakpoint_degC == pytest.approx(0.0, abs=0.6)
    pred = m.predict(np.array([-5.0, 0.0, 10.0]))
    exact = np.array([[2.0 * (1 + 0.0075 + 0.06), 5.0 * (1 + 0.005 + 0.03)],
                      [2.0, 5.0], [2.0 * 0.985, 5.0 * 0.99]])
    assert np.allclose(pred, exact, rtol=2e-3)
    # a straight line stays a straight line
    lin = fit_temperature_model(t, 3.0 * (1 - 0.002 * t[:, None])
                                * (1 + 0.001 * rng.standard_normal((120, 1))))
    assert lin.breakpoint_degC is None


def test_pca_model_explains_a_common_factor():
    rng = np.random.default_rng(4)
    e = rng.standard_normal(200)
    y = np.column_stack([2 + 0.02 * e, 3 + 0.02 * e, 6 + 0.03 * e]) + 0.001 * rng.standard_normal((200, 3))
    m = fit_pca_model(y)
    assert m.n_environment == 1
    rec = m.reconstruct(y)
    assert np.max(np.abs(rec / y - 1)) < 0.002
    shifted = y[:5] * np.array([0.98, 1.0, 1.0])  # one mode alone drops 2 %
    assert np.all(np.sum(m.minor_scores(shifted) ** 2, axis=1) > 50)


def _shapes():
    return np.array([[1, 1, 1, 1], [1, -1, 1, -1], [1, 0, -1, 0]], dtype=complex)


def test_tracks_and_assignment_with_missed_and_extra_modes():
    rng = np.random.default_rng(5)
    base = np.array([2.0, 3.0, 6.0])
    freqs, shapes, idx = [], [], []
    for r in range(20):
        drift = 1 + 0.03 * np.sin(r / 3)
        for k in range(3):
            if r % 7 == 3 and k == 1:
                continue  # a missed mode
            freqs.append(base[k] * drift)
            shapes.append(_shapes()[k] + 0.03 * rng.standard_normal(4))
            idx.append(r)
        if r % 5 == 0:  # a spurious mode
            freqs.append(4.4)
            shapes.append(rng.standard_normal(4) + 0j)
            idx.append(r)
    tr = define_tracks(np.array(freqs), np.array(shapes), np.array(idx), 20, "abcd")
    assert tr.n_tracks == 3
    assert np.allclose(tr.frequency_hz, base, rtol=0.03)
    # a record in another order with one extra mode and track 2 missing
    f = np.array([6.05, 4.4, 2.01])
    s = np.array([_shapes()[2], [1, 2, -3, 0.5], _shapes()[0]])
    track, mac = assign_modes(f, s, tr)
    assert track.tolist() == [3, 0, 1]
    assert mac[0] > 0.99 and np.isnan(mac[1])
    # a shape with a left-out channel still matches on the others
    s2 = _shapes()[1].copy()
    s2[2] = np.nan
    assert mac_nan(s2, _shapes()[1]) == pytest.approx(1.0)


def test_remove_spikes_replaces_only_isolated_samples():
    rng = np.random.default_rng(6)
    x = rng.standard_normal((2, 2000))
    x[0, 500] = 200.0
    x[1, 100:150] = 50.0  # a long event is not a spike
    y, fixed = remove_spikes(x)
    assert fixed == {0: 1}
    assert abs(y[0, 500]) < 5 and np.all(y[1, 100:150] == 50.0)
    assert np.array_equal(y[0, :500], x[0, :500])


def test_record_start_from_t0_else_the_file_name():
    from oma.core import Record
    from oma.monitor.timebase import record_start

    aware = dt.datetime(2026, 1, 10, 5, 0, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    rec = Record(np.zeros((2, 10)), 10.0, t0=aware)
    assert record_start(rec, "x/2020-01-01T00-00.csv") == (dt.datetime(2026, 1, 10, 4, 0), "t0")
    rec = Record(np.zeros((2, 10)), 10.0, t0=3.0)  # an offset, not a time: the name decides
    assert record_start(rec, "x/2026-01-10T04-00.csv.gz") == (dt.datetime(2026, 1, 10, 4), "file name")
    assert record_start(rec, "x/ambient.csv") == (None, "")
