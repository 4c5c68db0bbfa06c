"""EFDD pieces with closed-form answers: the Welch window correction and the decay fit."""

import importlib

import numpy as np
import pytest
from scipy.signal import get_window

F = importlib.import_module("oma.identify.fdd")


def _welch_expectation(f0, zeta, fs, nperseg):
    """Expected Hann-Welch PSD of an SDOF correlation exp(-zeta w t) cos(wd t): the
    correlation times the window's own correlation, Fourier transformed."""
    w0 = 2 * np.pi * f0
    wd = w0 * np.sqrt(1 - zeta ** 2)
    tau = np.arange(nperseg) / fs
    r = np.exp(-zeta * w0 * tau) * np.cos(wd * tau)
    w = get_window("hann", nperseg)
    wc = np.correlate(w, w, mode="full")[nperseg - 1:]
    wc = wc / wc[0]
    rw = r * wc
    two_sided = np.concatenate([rw, [0.0], rw[:0:-1]])      # symmetric, length 2 nperseg
    psd = np.fft.rfft(two_sided).real
    return psd[::2][: nperseg // 2 + 1], rw


@pytest.mark.parametrize("f0, zeta, raw_bias", [(4.0, 0.006, 0.05), (11.7, 0.009, 0.0)])
def test_window_correction_removes_the_apparent_damping(f0, zeta, raw_bias):
    fs, nperseg = 80.0, 4096
    psd, rw = _welch_expectation(f0, zeta, fs, nperseg)
    r, dt = F._bell_to_correlation(psd, fs, "hann", nperseg)
    z_corr, fd = F._decay_fit(r, dt, 0.95, 0.3, f0)
    z_raw, _ = F._decay_fit(rw / rw[0], 1 / fs, 0.95, 0.3, f0)
    assert abs(z_corr / zeta - 1) < 0.02
    assert abs(fd / (f0 * np.sqrt(1 - zeta ** 2)) - 1) < 1e-4
    # without the correction the Hann window adds damping to the slow decay of the
    # lightly damped 4 Hz mode (51 s segments: +12 % of zeta), hardly to the 11.7 Hz one
    assert z_raw >= zeta * (1 + raw_bias)


def test_decay_fit_of_a_clean_cosine():
    fs, f0, zeta = 200.0, 3.0, 0.02
    t = np.arange(int(20 * fs)) / fs
    wd = 2 * np.pi * f0 * np.sqrt(1 - zeta ** 2)
    r = np.exp(-zeta * 2 * np.pi * f0 * t) * np.cos(wd * t)
    z, fd = F._decay_fit(r, 1 / fs, 0.95, 0.3, f0)
    assert abs(z / zeta - 1) < 0.01
    assert abs(fd / (wd / 2 / np.pi) - 1) < 1e-4


def test_close_mode_start_is_orthogonal_to_the_neighbour():
    """In the plane of two (complex) vectors, the start vector of the second close mode
    has no component along the neighbour's shape."""
    rng = np.random.default_rng(5)
    n = 6
    a = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    q, _ = np.linalg.qr(np.stack([a, b], axis=1))
    mix = q @ np.array([[0.8, 0.6], [-0.6j, 0.8j]])          # rotated basis of the plane
    u = np.zeros((2, n, n), complex)
    u[0, :, :2] = mix
    u[1, :, 0] = q[:, 0]                                        # the neighbour: first vector
    res = F.FDDResult(np.array([1.0, 1.1]), np.ones((2, n)), u, tuple("abcdef"))
    x = F._close_mode_start(res, 0, 1)
    assert abs(np.vdot(q[:, 0], x)) < 1e-12
    assert abs(np.linalg.norm(x) - 1) < 1e-12
    assert abs(abs(np.vdot(q[:, 1], x)) - 1) < 1e-12        # it is the other direction


def test_narrow_bell_looked_for_at_longer_segments():
    """A short record (2 min at 80 Hz) of lightly damped modes (zeta 0.3 %): at the default
    1024-sample segments the 4 Hz bell has too few coherent lines; EFDD looks for it
    again at 2048 samples (7 segments for 5 channels remain) and keeps it, without a
    warning.  All five modes within 0.2 %."""
    import sys
    import warnings
    from pathlib import Path

    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reference"))
    from identify_systems import chain5

    from oma.core import Record
    from oma.identify import efdd

    y, truth = chain5(fs=80.0, seed=3, duration=120.0, zeta=0.003)
    rec = Record(y, fs=80.0, channels=truth.channels)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        ms = efdd(rec)
    assert ms.n_modes == 5
    assert np.allclose(ms.frequency_hz, truth.frequency_hz, rtol=0.002)
    assert ms.meta["nperseg_used"][0] == 2048 and ms.meta["nperseg"] == 1024
    assert ms.select([0]).meta["nperseg_used"] == [2048]
