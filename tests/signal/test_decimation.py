"""The spectral decimator of the identification path (numpy only).

- A tone in the pass band (below 0.8 x the new Nyquist frequency) comes out with its
  amplitude and phase (1e-6), a tone above the new Nyquist frequency is gone (1e-6).
- The samples are those of the plain formulation (transform of the padded record,
  gain, inverse transform at the full length, every q-th sample), to rounding.
"""

import numpy as np
import pytest

from oma.core import Record
from oma.signal._fftlen import fast_len
from oma.signal.decimation import decimate_fft, fft_lowpass_gain


def _plain(x, q):
    n = x.shape[1]
    pad = 40 * q
    ext = np.concatenate([2 * x[:, :1] - x[:, pad:0:-1], x,
                          2 * x[:, -1:] - x[:, -2:-pad - 2:-1]], axis=1)
    nfft = fast_len(ext.shape[1])
    assert nfft % q == 0
    spec = np.fft.rfft(ext, n=nfft, axis=1)
    spec *= fft_lowpass_gain(np.fft.rfftfreq(nfft, d=1.0), 0.5 / q)[None, :]
    return np.fft.irfft(spec, n=nfft, axis=1)[:, pad:pad + n:q]


@pytest.mark.parametrize("n, q", [(153600, 4), (10001, 3), (1234, 2), (20000, 5)])
def test_same_samples_as_the_plain_formulation(n, q):
    rng = np.random.default_rng(n + q)
    x = rng.standard_normal((3, n)).cumsum(axis=1)
    y = decimate_fft(Record(x, fs=100.0), q)
    ref = _plain(x, q)
    assert y.data.shape == ref.shape == (3, -(-n // q))
    assert np.abs(y.data - ref).max() <= 1e-12 * np.abs(ref).max()
    assert y.fs == pytest.approx(100.0 / q)


@pytest.mark.parametrize("q", [2, 4, 7])
def test_pass_band_kept_and_alias_band_removed(q):
    fs, n = 256.0, 40000
    t = np.arange(n) / fs
    f_in = 0.7 * fs / (2 * q)               # in the pass band
    f_out = 1.3 * fs / (2 * q)              # above the new Nyquist frequency
    x = np.vstack([np.sin(2 * np.pi * f_in * t + 0.3), np.sin(2 * np.pi * f_out * t)])
    y = decimate_fft(Record(x, fs=fs), q)
    tq = t[::q]
    mid = slice(200, -200)                  # away from the ends
    assert np.abs(y.data[0] - np.sin(2 * np.pi * f_in * tq + 0.3))[mid].max() < 1e-6
    assert np.abs(y.data[1])[mid].max() < 1e-6


def test_too_short_and_q_one():
    r = Record(np.zeros((1, 100)), fs=10.0)
    assert decimate_fft(r, 1) is r
    with pytest.raises(ValueError, match="too few to decimate"):
        decimate_fft(r, 4)
