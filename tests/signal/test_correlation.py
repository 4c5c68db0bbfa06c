import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reference"))
import identify_kernels as ref  # noqa: E402

from oma.core import Record  # noqa: E402
from oma.signal import correlation, correlation_from_chunks  # noqa: E402


@pytest.fixture(scope="module")
def rec():
    rng = np.random.default_rng(0)
    y = rng.standard_normal((3, 3000)).cumsum(axis=1) * 0.01 + rng.standard_normal((3, 3000)) + 5
    return Record(y, fs=20.0, channels=["a", "b", "c"])


@pytest.mark.parametrize("method", ["direct", "blocked", "fft"])
def test_matches_plain_double_loop(rec, method):
    c = correlation(rec, max_lag=25, ref_channels=["c", "a"], method=method)
    expected = ref.correlation_direct(rec.data, [2, 0], 25)
    assert c.values.shape == (26, 3, 2)
    assert np.allclose(c.values, expected, rtol=1e-10, atol=1e-12)
    assert c.ref_channels == ("c", "a")


def test_biased_estimator(rec):
    c = correlation(rec, max_lag=10, estimator="biased")
    expected = ref.correlation_direct(rec.data, [0, 1, 2], 10, unbiased=False)
    assert np.allclose(c.values, expected)


def test_lag0_is_covariance(rec):
    c = correlation(rec, max_lag=3)
    assert np.allclose(c.values[0], np.cov(rec.data, bias=True))


@pytest.mark.parametrize("sizes", [[3000], [1000, 1000, 1000], [7, 993, 1500, 500], [40] * 75])
def test_chunked_equals_one_pass(rec, sizes):
    edges = np.cumsum([0] + sizes)
    chunks = (rec.data[:, a:b] for a, b in zip(edges[:-1], edges[1:]))
    c = correlation_from_chunks(chunks, fs=rec.fs, max_lag=30, channels=rec.channels,
                                ref_channels=["b"])
    one = correlation(rec, max_lag=30, ref_channels=["b"])
    assert c.n_samples == 3000
    assert np.allclose(c.values, one.values, rtol=1e-9, atol=1e-12)


def test_white_noise_correlation_vanishes_off_lag0():
    rng = np.random.default_rng(1)
    c = correlation(Record(rng.standard_normal((2, 200000)), fs=1.0), max_lag=5)
    assert np.allclose(c.values[0], np.eye(2), atol=0.01)
    assert np.all(np.abs(c.values[1:]) < 0.01)


def test_errors(rec):
    with pytest.raises(ValueError, match="max_lag=5000 needs more than 5000 samples"):
        correlation(rec, max_lag=5000)
    with pytest.raises(ValueError, match="'x' is not a channel"):
        correlation(rec, max_lag=5, ref_channels=["x"])
    with pytest.raises(ValueError, match="chunks is empty"):
        correlation_from_chunks([], fs=10.0, max_lag=3)
    bad = rec.data.copy()
    bad[0, 10] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        correlation(rec.with_data(bad), max_lag=5)


def test_blocked_long_lags_and_ragged_end():
    rng = np.random.default_rng(3)
    y = rng.standard_normal((2, 5 * 300 + 17))
    rec = Record(y, fs=1.0)
    a = correlation(rec, max_lag=299, method="blocked").values
    b = ref.correlation_direct(y, [0, 1], 299)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("sizes", [[20000, 20000], [5000, 13, 20000, 4987]])
def test_chunked_blocked_path_equals_one_pass(sizes):
    rng = np.random.default_rng(4)
    y = rng.standard_normal((3, sum(sizes))) + 2.0
    edges = np.cumsum([0] + sizes)
    chunks = [y[:, a:b] for a, b in zip(edges[:-1], edges[1:])]
    c = correlation_from_chunks(chunks, fs=1.0, max_lag=40, ref_channels=[0, 2])
    one = correlation(Record(y, fs=1.0), max_lag=40, ref_channels=[0, 2], method="direct")
    assert np.allclose(c.values, one.values, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("n, n_ch, rows, max_lag, k", [(5000, 4, [0, 2], 20, 8),
                                                       (38400, 6, [0, 1, 2, 3, 4, 5], 41, 8),
                                                       (1000, 3, [1], 7, 5),
                                                       (20001, 12, [0, 3, 5], 47, 4)])
def test_record_sums_from_the_segments_sums(n, n_ch, rows, max_lag, k):
    """One pass for SSI-cov and its jackknife: the segments' sums (each about its own
    mean) give the record's (about its mean), boundary pairs included, to rounding."""
    from oma.signal.correlation import lagged_sums, segment_sums, sums_from_segments

    rng = np.random.default_rng(n + k)
    y = (rng.standard_normal((n_ch, n)).cumsum(axis=1) * 0.01       # drift: segment means differ
         + rng.standard_normal((n_ch, 1)) * 5 + rng.standard_normal((n_ch, n)))
    rows = np.array(rows)
    sums, counts, edges = segment_sums(y, rows, max_lag, k)
    assert sums.shape == (k, max_lag + 1, n_ch, rows.size)
    assert np.array_equal(counts.sum(axis=0) + (k - 1) * np.arange(max_lag + 1),
                          n - np.arange(max_lag + 1))
    for j in range(k):
        seg = y[:, edges[j]:edges[j + 1]]
        assert np.allclose(sums[j], lagged_sums(seg, rows, max_lag), rtol=0, atol=1e-9)
    full = lagged_sums(y, rows, max_lag)
    got = sums_from_segments(y, rows, max_lag, edges, sums)
    assert np.abs(got - full).max() <= 1e-12 * np.abs(full).max()


def test_correlation_with_segments_is_the_correlation(rec):
    from oma.signal.correlation import correlation_with_segments, segment_sums

    corr, sums, counts = correlation_with_segments(rec, max_lag=30, k=8, ref_channels=["a"])
    ref = correlation(rec, max_lag=30, ref_channels=["a"])
    assert corr.ref_channels == ref.ref_channels and corr.n_samples == ref.n_samples
    assert np.abs(corr.values - ref.values).max() <= 1e-12 * np.abs(ref.values).max()
    s2, c2, _ = segment_sums(np.asarray(rec.data), np.array([0]), 30, 8)
    assert np.array_equal(sums, s2) and np.array_equal(counts, c2)
    with pytest.raises(ValueError, match="fewer segments"):
        correlation_with_segments(rec, max_lag=30, k=200)
