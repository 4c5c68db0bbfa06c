"""Decimation by a spectral anti-alias filter, in numpy alone.

:func:`decimate_fft` is the decimator of the identification path
(:func:`oma.identify.identify`): zero phase, flat to 0.8 x the new Nyquist
frequency, nothing above the new Nyquist frequency, and no :mod:`scipy.signal`
import (most of a second of start-up in a fresh process).
:func:`oma.signal.decimate` (Chebyshev IIR, scipy) remains for the filters.
"""

from __future__ import annotations

import numpy as np

from .._threads import map_threads
from .._validation import check_positive_int
from ..core.record import Record
from ._fftlen import fast_len

__all__ = ["decimate_fft", "fft_lowpass_gain"]

#: the gain is 1 up to this fraction of the new Nyquist frequency, then falls as a
#: raised cosine to 0 at the new Nyquist frequency
PASS_FRACTION = 0.8


def fft_lowpass_gain(f: np.ndarray, f_nyq_new: float) -> np.ndarray:
    """Gain of the anti-alias filter of :func:`decimate_fft` at frequencies ``f``, Hz.

    1 up to ``PASS_FRACTION * f_nyq_new``, a raised cosine down to 0 at
    ``f_nyq_new``, 0 above: the samples kept cannot alias (nothing is left
    above the new Nyquist frequency) and the band identify decimates to
    (at most 0.8 x the new Nyquist) passes unchanged in amplitude and phase.
    """
    f = np.abs(np.asarray(f, dtype=float))
    lo = PASS_FRACTION * f_nyq_new
    g = np.zeros_like(f)
    g[f <= lo] = 1.0
    mid = (f > lo) & (f < f_nyq_new)
    g[mid] = 0.5 * (1.0 + np.cos(np.pi * (f[mid] - lo) / (f_nyq_new - lo)))
    return g


def decimate_fft(record: Record, q: int) -> Record:
    """Downsample by an integer factor after a zero-phase spectral low-pass.

    Each channel is extended at both ends by its odd reflection (as
    :func:`scipy.signal.filtfilt` pads), transformed, multiplied by
    :func:`fft_lowpass_gain` and transformed back; every ``q``-th sample of the
    middle part is kept.  The gain is real, so the filter has no phase; the
    reflection keeps the circular transform from wrapping one end onto the
    other.

    Parameters
    ----------
    record : Record
    q : int
        Decimation factor (>= 1); the new rate is ``fs / q``.

    Returns
    -------
    Record
        At ``fs / q``, with a provenance step ``{'step': 'decimate', 'q': q,
        'fs_before': fs, 'filter': 'spectral'}``.

    Raises
    ------
    ValueError
        When the record has fewer than ``30 q`` samples.
    """
    if not isinstance(record, Record):
        raise TypeError(f"record must be an oma.Record, got {type(record).__name__}")
    q = check_positive_int(q, "q")
    if q == 1:
        return record
    n = record.n_samples
    if n < 30 * q:
        raise ValueError(f"the record has {n} samples, too few to decimate by q={q} (need at "
                         f"least {30 * q})")
    x = np.asarray(record.data, dtype=float)
    # the filter's impulse response falls to ~1e-6 within a few periods of the taper's width
    # (0.2 x the new Nyquist): 40 q samples of reflection hold it (a multiple of q, so that
    # the samples kept are every q-th of the transform)
    pad = int(min((n - 1) // q * q, 40 * q))
    length = n + 2 * pad
    nfft = fast_len(length)
    if nfft % q:
        nfft = q * fast_len(-(-length // q))
    m = nfft // q
    # nothing is left above the new Nyquist frequency: every q-th sample of the filtered
    # signal is the inverse transform of the first m // 2 + 1 lines at length m, over q
    gain = fft_lowpass_gain(np.fft.rfftfreq(nfft, d=1.0)[:m // 2 + 1], 0.5 / q) / q
    y = np.empty((x.shape[0], (n + q - 1) // q))

    def one(c):                          # a channel at a time: its arrays stay in cache
        xc = x[c]
        ext = np.concatenate([2 * xc[:1] - xc[pad:0:-1], xc, 2 * xc[-1:] - xc[-2:-pad - 2:-1]])
        spec = np.fft.rfft(ext, n=nfft)[:m // 2 + 1]
        spec *= gain
        y[c] = np.fft.irfft(spec, n=m)[pad // q:pad // q + y.shape[1]]

    map_threads(one, range(x.shape[0]))  # the channels on two threads (oma._threads)
    return record.with_data(y, fs=record.fs / q, copy=False,
                            step={"step": "decimate", "q": q, "fs_before": record.fs,
                                  "filter": "spectral"})
