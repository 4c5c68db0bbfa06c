"""Logarithmic decrement of a single-mode free decay (peaks or Hilbert envelope).

The classical estimate: a single damped sinusoid loses the same fraction of
amplitude every cycle, ``delta = ln(x_k / x_{k+1})``, and
``zeta = delta / sqrt(4 pi^2 + delta^2)``.  It is only right when the decay
holds one mode: with two close modes the envelope beats and the decrement
measures neither (see the tests), which is why :func:`oma.damping.prony` exists.
"""

from __future__ import annotations

import numpy as np
from scipy import signal as _sig

from .._validation import check_fraction, check_option, check_range
from ._result import DampingEstimate, as_decay
from .prony import fit_amplitudes

__all__ = ["log_decrement", "hilbert_envelope"]


def hilbert_envelope(x, *, trim: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Envelope ``abs(x + i H(x))`` and unwrapped instantaneous phase of a 1-D signal.

    ``trim`` (fraction of the length) is set to NaN at each end, where the
    Hilbert transform of a finite record is distorted.
    """
    x = np.asarray(x, dtype=np.float64)
    z = _sig.hilbert(x - x.mean())
    env = np.abs(z)
    ph = np.unwrap(np.angle(z))
    if trim:
        k = int(round(trim * x.size))
        if k:
            env = env.copy()
            env[:k] = np.nan
            env[-k:] = np.nan
    return env, ph


def _dominant_frequency(x, fs):
    n = int(2 ** np.ceil(np.log2(max(x.size, 256)) + 2))
    spec = np.abs(np.fft.rfft(x - x.mean(), n))
    spec[0] = 0
    return np.fft.rfftfreq(n, 1 / fs)[int(np.argmax(spec))]


def log_decrement(decay, *, fs: float | None = None, channel=None, method: str = "peaks",
                  band=None, min_ratio: float = 0.05, trim: float = 0.1) -> DampingEstimate:
    """Damping ratio of a single-mode decay from its logarithmic decrement.

    Parameters
    ----------
    decay : Record or array_like
        A free decay, band-filtered around one mode (e.g. with
        :func:`oma.signal.chebyshev`).
    fs : float, optional
        Hz, for a plain array.
    channel : str, optional
        Channel of a Record to use; default the one with the largest RMS.
    method : {'peaks', 'hilbert'}
        'peaks': straight line through ln(positive peaks) against time;
        'hilbert': straight line through the log of the Hilbert envelope (the
        instantaneous phase gives the frequency).
    band : (float, float), optional
        Expected band of the mode, Hz; a dominant frequency outside it is an error.
    min_ratio : float
        Peaks / envelope values below this fraction of the largest are left out
        (the noise floor).
    trim : float
        For 'hilbert': fraction of the record dropped at each end.

    Returns
    -------
    DampingEstimate
        One component, ``method='log_decrement'`` (``meta['variant']`` is the
        method), fitted on the one channel.
    """
    method = check_option(method, ("peaks", "hilbert"), "method")
    min_ratio = check_fraction(min_ratio, "min_ratio")
    data, fs, names, t0 = as_decay(decay, fs)
    if channel is None:
        c = int(np.argmax(np.sqrt(np.mean(data ** 2, axis=1))))
    else:
        c = names.index(channel) if channel in names else None
        if c is None:
            raise KeyError(f"channel {channel!r} not in the decay; channels are {list(names)}")
    x = data[c] - data[c].mean()
    if not np.any(x):
        raise ValueError(f"channel {names[c]!r} of the decay is constant: no vibration")
    f0 = _dominant_frequency(x, fs)
    if band is not None:
        lo, hi = check_range(band, "band", low=0.0, high=fs / 2)
        if not lo <= f0 <= hi:
            raise ValueError(f"the dominant frequency {f0:.3g} Hz of the decay lies outside "
                             f"band=({lo:g}, {hi:g}) Hz; filter the decay around the mode first")
    t = np.arange(x.size) / fs
    if method == "peaks":
        dist = max(1, int(0.6 * fs / max(f0, 1e-9)))
        pk, _ = _sig.find_peaks(x, distance=dist)
        pk = pk[x[pk] > 0]
        if pk.size:
            first = int(np.argmax(x[pk]))
            pk = pk[first:]
            keep = x[pk] >= min_ratio * x[pk[0]]
            # stop at the first peak under the noise floor
            stop = np.argmin(keep) if not keep.all() else keep.size
            pk = pk[:stop]
        if pk.size < 3:
            raise ValueError(f"the decay has {pk.size} usable peaks above {min_ratio:g} of the "
                             "largest; the log decrement needs at least 3 (a longer or less "
                             "noisy decay)")
        tp = t[pk]
        slope, _ = np.polyfit(tp, np.log(x[pk]), 1)
        fd = (pk.size - 1) / (tp[-1] - tp[0])
        sigma = -slope
        n_used = int(pk.size)
    else:
        env, ph = hilbert_envelope(x, trim=trim)
        ok = np.isfinite(env)
        ok &= env >= min_ratio * np.nanmax(env)
        # from the envelope's maximum to the first drop under the floor
        idx = np.flatnonzero(ok)
        if idx.size < 10:
            raise ValueError("the Hilbert envelope has fewer than 10 samples above "
                             f"min_ratio={min_ratio:g} of its maximum; use a longer decay")
        i0 = int(np.nanargmax(np.where(ok, env, np.nan)))
        run = idx[idx >= i0]
        gaps = np.flatnonzero(np.diff(run) > 1)
        run = run[: gaps[0] + 1] if gaps.size else run
        if run.size < max(10, int(2 * fs / max(f0, 1e-9))):
            raise ValueError("the Hilbert envelope decays over less than two periods above "
                             f"min_ratio={min_ratio:g}; use a longer decay")
        slope, _ = np.polyfit(t[run], np.log(env[run]), 1)
        fd = np.polyfit(t[run], ph[run], 1)[0] / (2 * np.pi)
        sigma = -slope
        n_used = int(run.size)
    if sigma <= 0:
        raise ValueError(f"the decay's amplitude does not decrease (decay rate {sigma:.3g} 1/s): "
                         "the segment is not a free decay")
    delta = sigma / fd
    zeta = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    fn = fd / np.sqrt(1 - zeta ** 2)
    s = np.array([-zeta * 2 * np.pi * fn + 1j * 2 * np.pi * fd])
    amp, phase, fitted = fit_amplitudes(x[None, :], fs, s)
    res = float(np.linalg.norm(x - fitted[0]) / np.linalg.norm(x))
    return DampingEstimate([fn], [zeta], amp, phase, (names[c],), "log_decrement", res, fs,
                           x.size, t0, {"variant": method, "n_used": n_used,
                                        "log_decrement": float(delta)})
