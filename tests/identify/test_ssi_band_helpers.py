"""numpy Welch PSD and prominence peaks of oma.identify._common against scipy.signal.

The automatic settings of the state-space identifiers need a PSD and its
peaks; these twins give scipy's numbers without its half-second import.
"""

import numpy as np
import pytest

signal = pytest.importorskip("scipy.signal")

from oma.identify._common import peaks_by_prominence, welch_psd  # noqa: E402


@pytest.mark.parametrize("shape, nper", [((6, 20000), 2048), ((3, 5000), 512), ((2, 777), 64),
                                          ((1, 1000), 1000), ((2, 999), 99)])
@pytest.mark.parametrize("detrend", [False, "constant"])
def test_welch_psd_is_scipys(shape, nper, detrend):
    rng = np.random.default_rng(sum(shape) + nper)
    x = rng.standard_normal(shape) + 0.3
    f1, p1 = signal.welch(x, fs=256.0, nperseg=nper, axis=1, detrend=detrend)
    f2, p2 = welch_psd(x, 256.0, nper, detrend=detrend)
    assert np.array_equal(f1, f2)
    assert np.allclose(p2, p1, rtol=1e-12, atol=0)


def test_welch_psd_of_a_sine_holds_its_power():
    fs, n = 100.0, 40000
    t = np.arange(n) / fs
    x = np.sqrt(2) * np.sin(2 * np.pi * 12.5 * t)[None]       # power 1
    f, p = welch_psd(x, fs, 1000)
    assert f[np.argmax(p[0])] == pytest.approx(12.5)
    assert np.sum(p[0]) * (f[1] - f[0]) == pytest.approx(1.0, rel=1e-3)
    with pytest.raises(ValueError, match="nperseg"):
        welch_psd(x, fs, n + 1)


def test_peaks_by_prominence_are_scipys():
    rng = np.random.default_rng(3)
    for _ in range(300):
        x = np.round(rng.standard_normal(int(rng.integers(1, 200))), 1)   # flat runs too
        for prom in (0.0, 0.4, 3.0):
            assert np.array_equal(peaks_by_prominence(x, prom),
                                  signal.find_peaks(x, prominence=prom)[0]), (x, prom)
    x = np.array([0.0, 1.0, 1.0, 1.0, 0.0, 5.0, 2.0, 4.0, 0.0])
    assert peaks_by_prominence(x, 0.0).tolist() == [2, 5, 7]
    assert peaks_by_prominence(x, 2.0).tolist() == [5, 7]   # 4 stands 2 above 2
    assert peaks_by_prominence(x, 3.0).tolist() == [5]


def test_welch_psd_max_segments_averages_evenly_spread_segments():
    rng = np.random.default_rng(11)
    x = rng.standard_normal((2, 5 * 1024))                 # 9 half-overlapping segments of 1024
    f, p_all = welch_psd(x, 100.0, 1024)
    assert np.array_equal(welch_psd(x, 100.0, 1024, max_segments=9)[1], p_all)
    f3, p3 = welch_psd(x, 100.0, 1024, max_segments=3)     # segments 0, 4 and 8
    ref = np.mean([signal.welch(x[:, a:a + 1024], fs=100.0, nperseg=1024, axis=1,
                                detrend=False)[1] for a in (0, 4 * 512, 8 * 512)], axis=0)
    assert np.array_equal(f3, f)
    assert np.allclose(p3, ref, rtol=1e-12, atol=0)
