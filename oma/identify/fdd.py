"""Frequency domain decomposition (FDD, Brincker et al. 2001) and its enhanced form (EFDD).

FDD: the CSD matrix of the record (Welch) is decomposed by an SVD at every
line, ``G(f) = U(f) S(f) U(f)^H``; near a mode the first singular value is its
auto spectrum and the first singular vector its shape.  Peaks of ``s1`` are
picked automatically (prominence in dB and coherence of the singular vector
around the peak) or at user frequencies.

EFDD: around each peak the lines whose singular vector (the first or the
second) has a MAC of at least ``mac_threshold`` with the mode's reference vector
form the SDOF "bell"; where two close modes have similar power and the SVD
mixes their vectors, a line still belongs to the bell when the plane of its
first two vectors holds the reference (its value is then the reference's power
in that plane).  The reference starts as the peak singular vector (for the
second of two close modes: the direction of the peak's plane orthogonal to the
neighbour's shape) and is refined as the bell's dominant direction; it is the
mode shape.  The bell's inverse FFT is the mode's correlation function,
corrected for the Welch window (divided by the window's own correlation: the
Hann window would otherwise add apparent damping to slow decays).  Damping
comes from the logarithmic decrement of its extrema between 0.95 and 0.3 (the
first, shaped by the cut of the bell, and the noisy tail stay out), the damped
frequency from a linear fit of its zero crossings.

Weakly excited modes in the skirt of a strong one are picked as less prominent
peaks (3 dB) whose singular vector is coherent and new.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .._validation import check_fraction, check_positive, check_positive_int, check_range
from ..core import ModalSet, Record
from ..modal.criteria import mpc as _mpc
from ..signal.spectral import Spectrum, csd_matrix
from ._common import check_record, normalise_shapes, warn_user
from ._blas import single_blas_thread

__all__ = ["fdd", "efdd", "fdd_svd", "FDDResult", "pick_peaks", "FDD_MAX_DAMPING"]

#: FDD peaks with a half-power damping ratio at or above this are no resolved lightly
#: damped mode (identify classes them 'suspect'): the admissible limit of the stabilisation
FDD_MAX_DAMPING = 0.2


@dataclass(frozen=True, eq=False)
class FDDResult:
    """Singular values and vectors of a CSD matrix at every line.

    Attributes
    ----------
    frequency_hz : ndarray, shape (n_freq,)
    singular_values : ndarray, shape (n_freq, n_channels)
        Descending at each line, unit^2/Hz.
    singular_vectors : ndarray of complex, shape (n_freq, n_channels, n_channels)
        ``singular_vectors[f, :, k]`` is the k-th left singular vector at line f.
    channels : tuple of str
    meta : mapping
        Welch parameters.
    """

    frequency_hz: np.ndarray
    singular_values: np.ndarray
    singular_vectors: np.ndarray
    channels: tuple[str, ...]
    meta: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    def spectrum(self, k: int = 0) -> Spectrum:
        """The k-th singular value as a Spectrum (for plots behind a stabilisation diagram)."""
        return Spectrum(self.frequency_hz, self.singular_values[:, k], self.channels,
                        "singular_values", self.meta)


@single_blas_thread()
def fdd_svd(record: Record | Spectrum, *, nperseg: int | None = None,
            noverlap: int | None = None, window="hann") -> FDDResult:
    """SVD of the CSD matrix at every frequency line.

    Parameters
    ----------
    record : Record or Spectrum
        A record (the CSD matrix is estimated with :func:`oma.signal.csd_matrix`)
        or a CSD matrix Spectrum.
    nperseg, noverlap, window
        Welch parameters.

    Returns
    -------
    FDDResult
    """
    if isinstance(record, Spectrum):
        if record.kind != "csd":
            raise ValueError(f"fdd needs a CSD matrix spectrum, got kind={record.kind!r}")
        spec = record
    else:
        check_record(record, min_channels=2)
        if nperseg is None:
            nperseg = default_nperseg(record.n_samples, record.n_channels, 8)
        spec = csd_matrix(record, nperseg=nperseg, noverlap=noverlap, window=window)
    n_ch = spec.values.shape[1]
    if n_ch < 2:
        raise ValueError("FDD needs at least 2 channels (the shapes come from the singular "
                         "vectors of the CSD matrix); use a record with more channels")
    n_seg = int(spec.meta.get("n_segments", n_ch))
    if n_seg < n_ch:
        raise ValueError(f"the CSD matrix averages only {n_seg} Welch segments for {n_ch} "
                         f"channels: it is rank-deficient and every singular vector looks "
                         f"coherent; use nperseg <= "
                         f"{default_nperseg(int(spec.meta.get('n_samples', 0)), n_ch, 1)} "
                         "or a longer record")
    g = 0.5 * (spec.values + np.conj(np.swapaxes(spec.values, 1, 2)))
    u, s, _ = np.linalg.svd(g)
    return FDDResult(spec.frequency_hz, s, u, spec.channels, spec.meta)


def default_nperseg(n_samples: int, n_channels: int, divisor: int) -> int:
    """Power-of-two segment near n_samples / divisor (64 .. 32768) leaving at least
    n_channels + 2 half-overlapping Welch segments."""
    nperseg = 1 << int(np.clip(np.round(np.log2(max(n_samples, 64) / divisor)), 6, 15))
    while nperseg > 64 and 1 + (n_samples - nperseg) // (nperseg // 2) < n_channels + 2:
        nperseg //= 2
    return int(min(nperseg, n_samples))


def _vec_mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC between vector a (n,) and each column of b (n, m)."""
    num = np.abs(np.conj(a) @ b) ** 2
    den = np.real(np.vdot(a, a)) * np.sum(np.abs(b) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, 0.0)


def pick_peaks(res: FDDResult, *, freq_range=None, prominence_db: float = 10.0,
               mac_threshold: float = 0.8, min_lines: int = 2, n_modes: int | None = None,
               weak_prominence_db: float | None = None) -> np.ndarray:
    """Line indices of automatically picked modal peaks (see :func:`_pick`)."""
    return np.array([p for p, _ in _pick(res, freq_range=freq_range,
                                          prominence_db=prominence_db,
                                          mac_threshold=mac_threshold, min_lines=min_lines,
                                          n_modes=n_modes, weak_db=weak_prominence_db)],
                    dtype=np.int64)


def _pick(res, *, freq_range, prominence_db, mac_threshold, min_lines=2, n_modes=None,
          weak_db=None, weak_lines=4):
    """Line indices of automatically picked modal peaks of the first singular value.

    A peak must stand ``prominence_db`` above its surroundings (in
    10 log10 s1) and its singular vector must keep a MAC of at least
    ``mac_threshold`` over ``min_lines`` lines on each side (noise peaks have
    no coherent shape).  With ``n_modes``, the most prominent are kept.

    A coherent peak of the second singular value next to an s1 peak, with a
    shape unlike every s1 peak's, is a close mode.

    Returns
    -------
    list of (line, singular value index)
    """
    from scipy.signal import find_peaks

    f = res.frequency_hz
    s1 = res.singular_values[:, 0]
    lo, hi = (2 * (f[1] - f[0]), f[-1]) if freq_range is None else freq_range
    band = (f >= lo) & (f <= hi)
    if not band.any():
        raise ValueError(f"freq_range=({lo:g}, {hi:g}) Hz holds no spectral line (lines run "
                         f"{f[0]:g} .. {f[-1]:g} Hz); widen the band")
    db = 10 * np.log10(np.maximum(s1, np.max(s1) * 1e-30))
    total = np.sum(s1)
    if total <= 0 or np.sum(s1[band]) <= 1e-10 * total:
        raise ValueError(f"the band {lo:g} .. {hi:g} Hz holds no energy (below 1e-10 of the "
                         "total); choose a band where the record vibrates")
    peaks, props = find_peaks(db, prominence=prominence_db)
    ok = []
    for p, prom in zip(peaks, props["prominences"]):
        if not band[p]:
            continue
        u0 = res.singular_vectors[p, :, 0]
        lines = [p + d for d in range(-min_lines, min_lines + 1) if d and 0 <= p + d < f.size]
        if len(lines) < 2 * min_lines:
            continue
        macs = _vec_mac(u0, res.singular_vectors[lines, :, 0].T)
        if np.all(macs >= mac_threshold):
            ok.append((prom, p))
    # a weaker peak inside the bell of a stronger one (same shape all the way) is its skirt
    ok.sort(key=lambda t: -s1[t[1]])
    kept = []
    for prom, p in ok:
        inside = False
        for _, q in kept:
            lo_i, hi_i = min(p, q), max(p, q)
            u_q = res.singular_vectors[q, :, 0]
            macs = _vec_mac(u_q, res.singular_vectors[lo_i:hi_i + 1, :, 0].T)
            if np.all(macs >= mac_threshold):
                inside = True
                break
        if not inside:
            kept.append((prom, p))
    # weak modes in the skirt of a strong one: a less prominent s1 peak (>= weak_db) whose
    # vector is coherent over +-weak_lines lines and unlike every kept peak's shape
    if weak_db is not None and weak_db < prominence_db:
        peaks_w, props_w = find_peaks(db, prominence=weak_db)
        for p, prom in zip(peaks_w, props_w["prominences"]):
            if not band[p] or prom >= prominence_db or any(abs(p - q) <= weak_lines
                                                           for _, q in kept):
                continue
            lines = [p + d for d in range(-weak_lines, weak_lines + 1)
                     if d and 0 <= p + d < f.size]
            if len(lines) < 2 * weak_lines:
                continue
            u0 = res.singular_vectors[p, :, 0]
            if not np.all(_vec_mac(u0, res.singular_vectors[lines, :, 0].T) >= mac_threshold):
                continue
            if all(_vec_mac(u0, res.singular_vectors[[q], :, 0].T)[0] < 0.5 for _, q in kept):
                kept.append((prom, p))
    # close modes: coherent peaks of the second singular value with a new shape
    second = []
    if res.singular_values.shape[1] > 1:
        s2 = res.singular_values[:, 1]
        db2 = 10 * np.log10(np.maximum(s2, np.max(s1) * 1e-30))
        peaks2, props2 = find_peaks(db2, prominence=prominence_db)
        for p, prom in zip(peaks2, props2["prominences"]):
            # a strong, narrow s2 peak close under s1 (the second of two close modes)
            if not band[p] or db[p] - db2[p] > 10 or prom < 2 * prominence_db:
                continue
            near = [q for _, q in kept if abs(f[q] - f[p]) <= 0.1 * f[p]]
            if not near:
                continue  # s2 peaks are only used next to an s1 peak (close modes)
            # its vector is rotated by the estimation noise where the two modes have
            # similar power, so coherence is asked of the refined SDOF bell (first
            # two singular vectors, see _sdof_bell): a noise peak has no bell
            q_near = min(near, key=lambda q: abs(f[q] - f[p]))
            bell, u1, extent = _sdof_bell(res, p, 1, mac_threshold=mac_threshold, n_sv=2,
                                          bell_db=20.0,
                                          u_start=_close_mode_start(res, p, q_near))
            if min(extent.values()) < min_lines:
                continue
            if all(_vec_mac(u1, res.singular_vectors[[q], :, 0].T)[0] < 0.5 for _, q in kept):
                second.append((prom, p))
    out = [(prom, p, 0) for prom, p in kept] + [(prom, p, 1) for prom, p in second]
    if n_modes is not None:
        out = sorted(out, reverse=True)[:n_modes]
    return sorted((p, k) for _, p, k in out)


def _peak_lines(res, frequencies, freq_range, prominence_db, n_modes, mac_threshold,
                weak_db=None):
    f = res.frequency_hz
    if frequencies is None:
        peaks = _pick(res, freq_range=freq_range, prominence_db=prominence_db,
                      n_modes=n_modes, mac_threshold=mac_threshold, weak_db=weak_db)
        if not peaks:
            raise ValueError("no modal peak found in the singular values (prominence "
                             f"{prominence_db:g} dB, coherent shape); lower prominence_db, give "
                             "frequencies=[...] or use a longer record")
        return peaks
    out = []
    s1 = res.singular_values[:, 0]
    for target in np.atleast_1d(np.asarray(frequencies, dtype=float)):
        if not (np.isfinite(target) and f[0] < target < f[-1]):
            raise ValueError(f"frequency {target!r} Hz is outside the spectrum "
                             f"({f[0]:g} .. {f[-1]:g} Hz)")
        # local maximum of s1 within +-2 % of the requested frequency
        win = np.flatnonzero(np.abs(f - target) <= max(0.02 * target, 1.5 * (f[1] - f[0])))
        out.append((int(win[np.argmax(s1[win])]), 0))
    return out


def _refine_peak(f, s1, p):
    """Peak frequency: centroid of the half-power bell of s1 (smoothed over 5 lines).

    A noisy Welch estimate makes the highest line wander over a broad peak;
    the centroid of the lines above half power averages that out.
    """
    sm = np.convolve(s1, np.ones(5) / 5, mode="same")
    half = sm[p] / 2
    i = p
    while i > 0 and sm[i - 1] > half:
        i -= 1
    j = p
    while j < sm.size - 1 and sm[j + 1] > half:
        j += 1
    if j - i < 2:
        if 0 < p < f.size - 1:
            y0, y1, y2 = np.log(s1[p - 1:p + 2])
            den = y0 - 2 * y1 + y2
            if den < 0:
                return f[p] + 0.5 * (y0 - y2) / den * (f[1] - f[0])
        return f[p]
    w = s1[i:j + 1] - half
    w = np.clip(w, 0, None)
    return float(np.sum(w * f[i:j + 1]) / np.sum(w)) if w.sum() > 0 else f[p]


def _half_power_damping(f, s1, p):
    half = s1[p] / 2
    i = p
    while i > 0 and s1[i] > half:
        i -= 1
    j = p
    while j < s1.size - 1 and s1[j] > half:
        j += 1
    if i == 0 or j == s1.size - 1:
        return np.nan
    fl = np.interp(half, [s1[i], s1[i + 1]], [f[i], f[i + 1]])
    fr = np.interp(half, [s1[j], s1[j - 1]], [f[j], f[j - 1]])
    return (fr - fl) / (2 * f[p])


def _modal_set(freqs, zetas, shapes, res, method, meta, record):
    shapes = normalise_shapes(np.array(shapes).T.reshape(len(res.channels), len(freqs)))
    positions = getattr(record, "positions", None)
    directions = getattr(record, "directions", None)
    meta = {**meta, "mpc": _mpc(shapes).tolist(), **dict(res.meta)}
    return ModalSet(np.array(freqs), np.array(zetas), shapes, res.channels, positions,
                    directions, method=method, meta=meta)


def fdd(record: Record | Spectrum, *, nperseg: int | None = None, noverlap: int | None = None,
        window="hann", frequencies=None, freq_range=None, prominence_db: float = 10.0,
        n_modes: int | None = None, mac_threshold: float = 0.8,
        weak_prominence_db: float | None = 3.0) -> ModalSet:
    """Modes by frequency domain decomposition (peak picking on the first singular value).

    Parameters
    ----------
    record : Record or Spectrum
        Ambient record with at least 2 channels, or its CSD matrix.
    nperseg, noverlap, window
        Welch parameters (see :func:`oma.signal.csd_matrix`).
    frequencies : sequence of float, optional
        Pick the peaks nearest to these frequencies, Hz (the highest line within
        2 %; its frequency stays within those 2 % when the half-power bell runs
        into a stronger neighbour).
    freq_range : (float, float), optional
        Band for automatic peak picking, Hz.
    prominence_db : float
        Least prominence of an automatic peak, dB of s1.
    n_modes : int, optional
        Keep only the most prominent peaks.
    mac_threshold : float
        MAC coherence of the singular vector around a peak.
    weak_prominence_db : float or None
        A weaker s1 peak (at least this prominent, dB) is a mode too when its
        singular vector is coherent over +-4 lines and unlike the shape of every
        prominent peak (MAC < 0.5): a weakly excited mode in the skirt of a
        strong one.  None: prominent peaks only.

    Returns
    -------
    ModalSet
        Frequencies refined by parabolic interpolation of log s1; damping by
        the half-power bandwidth of s1 (rough, biased by the window: use
        :func:`efdd` for damping; :func:`oma.identify.identify` classes a
        peak of half-power damping ``FDD_MAX_DAMPING`` (20 %) or more 'suspect');
        shapes are the first singular vectors (for the
        second of two close modes, the refined direction of its SDOF bell).
    """
    freq_range = None if freq_range is None else check_range(freq_range, "freq_range", low=0.0)
    prominence_db = check_positive(prominence_db, "prominence_db")
    mac_threshold = check_fraction(mac_threshold, "mac_threshold", closed_right=True)
    res = fdd_svd(record, nperseg=nperseg, noverlap=noverlap, window=window)
    peaks = _peak_lines(res, frequencies, freq_range, prominence_db, n_modes, mac_threshold,
                        weak_prominence_db)
    f = res.frequency_hz
    freqs = [_refine_peak(f, res.singular_values[:, k], p) for p, k in peaks]
    if frequencies is not None:
        # a requested line on the skirt of a stronger neighbour: the half-power centroid
        # runs into the neighbour; the line itself (within +-2 %) is the estimate then
        df = f[1] - f[0]
        freqs = [fr if abs(fr - f[p]) <= max(0.02 * f[p], 1.5 * df) else float(f[p])
                 for fr, (p, _) in zip(freqs, peaks)]
    zetas = [_half_power_damping(f, res.singular_values[:, k], p) for p, k in peaks]
    zetas = [z if np.isfinite(z) else 0.0 for z in zetas]
    shapes = []
    for p, k in peaks:
        near = [q for q, kq in peaks if kq == 0 and abs(f[q] - f[p]) <= 0.1 * f[p]]
        if k == 1 and near:
            # the second of two close modes: its vector at the peak mixes both shapes;
            # the refined SDOF bell's direction does not (see efdd)
            start = _close_mode_start(res, p, min(near, key=lambda q: abs(f[q] - f[p])))
            shapes.append(_sdof_bell(res, p, 1, mac_threshold=mac_threshold, n_sv=2,
                                     bell_db=20.0, u_start=start)[1])
        else:
            shapes.append(res.singular_vectors[p, :, k])
    return _modal_set(freqs, zetas, shapes, res, "fdd",
                      {"peak_lines": [int(p) for p, _ in peaks],
                       "singular_value_index": [int(k) for _, k in peaks]}, record)


def _window_correlation(window, nperseg, n_lags):
    from scipy.signal import get_window

    from scipy.signal import fftconvolve

    w = get_window(window, nperseg)
    c = fftconvolve(w, w[::-1], mode="full")[nperseg - 1:]
    c = c / c[0]
    out = np.zeros(n_lags)
    m = min(n_lags, c.size)
    out[:m] = c[:m]
    return out


def _bell_to_correlation(bell, fs, window, nperseg, pad=8):
    n_time = pad * 2 * (bell.size - 1)
    r = np.fft.irfft(bell, n=n_time) * n_time
    r = r[: n_time // 2]
    dt = 1.0 / (fs * pad)
    # window correlation at the padded time resolution (lags k / fs at the original rate)
    lag_samples = np.arange(r.size) / pad
    wc = np.interp(lag_samples, np.arange(nperseg), _window_correlation(window, nperseg, nperseg))
    valid = wc > 0.5
    r = np.where(valid, r / np.where(valid, wc, 1.0), 0.0)
    n_valid = int(np.argmin(valid)) if not valid.all() else r.size
    return r[:n_valid] / r[0], dt


def _decay_fit(r, dt, upper, lower, f_peak):
    """Damping (log decrement) and damped frequency (zero crossings) of a decaying cosine."""
    sign = np.sign(r)
    cross = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    # drop crossings closer than a quarter period to the previous one (noise wiggles)
    min_gap = 0.25 / (f_peak * dt)
    kept = []
    for c in cross:
        if not kept or c - kept[-1] >= min_gap:
            kept.append(c)
    cross = np.array(kept, dtype=np.int64)
    if cross.size < 4:
        return np.nan, np.nan
    t_cross = (cross - r[cross] / (r[cross + 1] - r[cross])) * dt
    ext_idx = [cross[k] + np.argmax(np.abs(r[cross[k]:cross[k + 1] + 1]))
               for k in range(cross.size - 1)]
    ext = np.abs(r[ext_idx])
    # the contiguous run of extrema from the first one below `upper` to the last one
    # before the envelope first drops below `lower` (later extrema are noise)
    below = np.flatnonzero(ext < lower)
    stop = int(below[0]) if below.size else ext.size
    use = np.flatnonzero(ext[:stop] <= upper)
    if use.size < 3:
        use = np.arange(min(stop, ext.size))
    if use.size < 3:
        return np.nan, np.nan
    # consecutive extrema are half a period apart: ln|r_k| = c - k * delta / 2
    k = np.arange(ext.size)[use]
    slope = np.polyfit(k, np.log(ext[use]), 1)[0]
    delta = -2 * slope
    zeta = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    last = min(use[-1] + 2, t_cross.size)
    first = use[0]
    kk = np.arange(first, last)
    half_period = np.polyfit(kk, t_cross[first:last], 1)[0]
    fd = 1.0 / (2 * half_period)
    return zeta, fd



def _close_mode_start(res, p, neighbour):
    """Start vector of the second of two close modes at line p.

    Where the two modes have similar power the first two singular vectors at p
    are mixtures of both shapes; the plane they span holds both.  The start is
    the direction of that plane orthogonal to the neighbouring mode's shape
    (the first singular vector at its own peak, line ``neighbour``).
    """
    plane = res.singular_vectors[p, :, :2]
    v = res.singular_vectors[neighbour, :, 0]
    c = np.conj(v) @ plane                       # (2,) components of v in the plane
    x = plane @ np.array([c[1], -c[0]])          # v^H x = c0 c1 - c1 c0 = 0
    nx = np.linalg.norm(x)
    return res.singular_vectors[p, :, 1] if nx == 0 else x / nx


def _walk_bell(res, p, k0, u0, *, mac_threshold, n_sv, floor):
    """One pass of the SDOF bell around line p for reference vector u0.

    At each line the singular vector (of the first ``n_sv``) with the highest
    MAC with ``u0`` is taken when that MAC reaches ``mac_threshold``: its
    singular value belongs to the bell.  Where two close modes have singular
    values of the same size, the SVD rotates their vectors inside the plane
    they span (estimation noise decides), and no single vector matches; the
    mode is then still in the bell when the plane holds ``u0`` (the sum of the
    MACs reaches the threshold), with the power of ``u0`` in that plane,
    ``sum_k s_k MAC_k``.

    Returns (bell, vectors, extent): bell values (0 outside), the matched
    vector per line (None where the plane was used), lines on each side.
    """
    f = res.frequency_hz
    bell = np.zeros(f.size)
    vecs, gaps = {}, {}
    bell[p] = res.singular_values[p, k0]
    s_p = res.singular_values[p]
    gaps[p] = float(np.min(np.abs(s_p[k0] - np.delete(s_p, k0))) / s_p[k0])
    vecs[p] = res.singular_vectors[p, :, k0]
    extent = {}
    for step in (-1, 1):
        j = p + step
        while 0 < j < f.size - 1:
            u = res.singular_vectors[j, :, :n_sv]
            sv = res.singular_values[j, :n_sv]
            macs = _vec_mac(u0, u)
            k = int(np.argmax(macs))
            if macs[k] >= mac_threshold:
                val, vec = sv[k], u[:, k]
                # how well-defined that vector is: the relative gap of its singular
                # value to the neighbouring ones (a vector whose value is close to
                # another's is rotated by the estimation noise)
                s_all = res.singular_values[j]
                others = np.delete(s_all, k)
                gaps[j] = float(np.min(np.abs(s_all[k] - others)) / s_all[k]) if others.size else 1.0
            elif n_sv >= 2 and np.sum(macs) >= mac_threshold:
                val, vec = float(np.sum(sv * macs)), None  # no shape information of its own
            else:
                break
            if val < floor:
                break
            bell[j] = val
            vecs[j] = vec
            j += step
        extent[step] = abs(j - p) - 1
    return bell, vecs, gaps, extent


def _sdof_bell(res, p, k0, *, mac_threshold, n_sv, bell_db, n_refine=2, u_start=None):
    """SDOF bell of the mode peaking at line p (singular value k0) and its shape.

    The reference vector starts as the peak singular vector; it is then
    refined ``n_refine`` times as the dominant direction of the bell (the
    matched vectors weighted by their singular values), and the bell walked
    again with it: at a close mode the peak vector is a mixture, the bell's
    dominant direction much less so.
    """
    u0 = res.singular_vectors[p, :, k0] if u_start is None else u_start
    floor = res.singular_values[p, k0] * 10 ** (-bell_db / 10)
    for it in range(n_refine + 1):
        bell, vecs, gaps, extent = _walk_bell(res, p, k0, u0, mac_threshold=mac_threshold,
                                        n_sv=n_sv, floor=floor)
        # dominant direction of the matched vectors, weighted by power and by how
        # well each is defined (squared relative gap of its singular value to the
        # others: where two close modes have equal power their vectors mix)
        a = np.zeros((u0.size, u0.size), dtype=complex)
        for j, v in vecs.items():
            if v is None:
                continue
            v = v / np.linalg.norm(v)
            a += bell[j] * gaps[j] ** 2 * np.outer(v, np.conj(v))
        w, e = np.linalg.eigh(a)
        u_new = e[:, -1]
        if it == n_refine or _vec_mac(u0, u_new[:, None])[0] > 1 - 1e-9:
            break
        u0 = u_new
    return bell, u_new, extent


def efdd(record: Record | Spectrum, *, nperseg: int | None = None,
         noverlap: int | None = None, window="hann", frequencies=None, freq_range=None,
         prominence_db: float = 10.0, n_modes: int | None = None, mac_threshold: float = 0.8,
         n_sv: int = 2, correlation_range=(0.95, 0.3), bell_db: float = 20.0,
         symmetric_bell: bool = True, min_bell_lines: int = 7,
         n_refine: int = 2, weak_prominence_db: float | None = 3.0) -> ModalSet:
    """Modes by enhanced frequency domain decomposition.

    Parameters
    ----------
    record : Record or Spectrum
        Ambient record (>= 2 channels) or its CSD matrix.
    nperseg, noverlap, window
        Welch parameters; EFDD wants fine lines: default nperseg is
        about n_samples / 12 rounded to a power of two, halved until at least
        n_channels + 2 segments are averaged.
    frequencies, freq_range, prominence_db, n_modes, weak_prominence_db
        Peak selection as in :func:`fdd`.
    mac_threshold : float
        Lines whose singular vector (or, between close modes, the plane of the
        first two) has at least this MAC with the mode's reference vector
        belong to the SDOF bell (default 0.8).
    n_sv : int
        Number of singular vectors searched at each line (2 lets a close
        mode's bell continue where it is second).
    bell_db : float
        The bell also stops where the singular value falls this many dB below
        the peak (keeps the noise floor out of the correlation function).
    symmetric_bell : bool
        Take the frequency from the bell cut to the same number of lines on
        both sides of the peak (the narrower side decides), so that a one-sided
        cut by a neighbouring mode does not shift it; the damping always comes
        from the whole bell.
    min_bell_lines : int
        Automatically picked peaks whose bell holds fewer lines are looked for
        again at twice, four times ... the segment length when ``nperseg`` was
        not given (while n_channels + 2 segments remain; a lightly damped mode
        of a short record), else dropped with a warning (too short a bell
        gives no usable decay).
    correlation_range : (float, float)
        Extrema of the normalised correlation function between these levels
        enter the log-decrement and zero-crossing fits (default 0.95 .. 0.3:
        the first extrema, shaped by the cut of the bell, and the tail near
        the noise floor stay out).
    n_refine : int
        Refinements of the bell's reference vector (the bell's dominant
        direction, see Notes); the refined vector is the mode shape.

    Notes
    -----
    Accuracy measured on the test systems (10 min, SNR 10, 16 realisations
    each; rms of the relative error): 5-DOF chain frequency 0.05-0.13 %,
    damping 4-10 % (17 % for the lightly damped first mode); FE beam with two
    modes 3 % apart: both resolved in every realisation, frequency 0.05-0.10 %,
    damping 5-8 % (30 % for the first mode), MAC >= 0.993.  The frequency of a
    correlation-function fit is about twice as scattered as SSI-cov's on the
    same records, so single realisations exceed 0.2 % now and then (up to
    0.28 % seen).

    Returns
    -------
    ModalSet
        Method 'efdd'; ``meta['bell_lines']`` gives the number of lines in each
        bell, ``meta['nperseg_used']`` the segment length of each mode.
    """
    mac_threshold = check_fraction(mac_threshold, "mac_threshold", closed_right=True)
    n_sv = check_positive_int(n_sv, "n_sv")
    min_bell_lines = check_positive_int(min_bell_lines, "min_bell_lines", minimum=3)
    upper, lower = (float(v) for v in correlation_range)
    if not 0 < lower < upper <= 1:
        raise ValueError(f"correlation_range={correlation_range!r} must be (upper, lower) with "
                         "1 >= upper > lower > 0")
    freq_range = None if freq_range is None else check_range(freq_range, "freq_range", low=0.0)
    auto_nperseg = nperseg is None and isinstance(record, Record)
    if auto_nperseg:
        nperseg = default_nperseg(record.n_samples, record.n_channels, 12)
    res = fdd_svd(record, nperseg=nperseg, noverlap=noverlap, window=window)
    peaks = _peak_lines(res, frequencies, freq_range, prominence_db, n_modes, mac_threshold,
                        weak_prominence_db)
    f = res.frequency_hz
    fs = float(res.meta.get("fs", 2 * f[-1]))
    nseg = int(res.meta.get("nperseg", 2 * (f.size - 1)))
    win = res.meta.get("window", "hann")
    n_sv = min(n_sv, res.singular_values.shape[1])
    freqs, zetas, shapes, widths, kept_lines, narrow = [], [], [], [], [], []
    for p, k0 in peaks:
        start = None
        if k0 == 1:
            near = [q for q, k in peaks if k == 0 and abs(f[q] - f[p]) <= 0.1 * f[p]]
            if near:
                start = _close_mode_start(res, p, min(near, key=lambda q: abs(f[q] - f[p])))
        bell, u0, extent = _sdof_bell(res, p, k0, mac_threshold=mac_threshold, n_sv=n_sv,
                                      bell_db=bell_db, n_refine=n_refine, u_start=start)
        sym = bell.copy()
        if symmetric_bell:
            # the same number of lines on both sides for the frequency: a one-sided
            # cut shifts the bell's centre and with it the zero crossings (the
            # damping keeps the whole bell: more lines, less bias)
            w = min(extent[-1], extent[1])
            sym[:max(p - w, 0)] = 0.0
            sym[p + w + 1:] = 0.0
        count = int(np.count_nonzero(bell))
        if count < min_bell_lines and frequencies is None:
            narrow.append((float(f[p]), count))
            continue
        if count < 3:
            raise ValueError(f"the SDOF bell at {f[p]:.4g} Hz has only {count} line(s) with MAC >= "
                             f"{mac_threshold:g}; use a longer segment (nperseg, now {nseg}) or "
                             "a lower mac_threshold")
        r, dt = _bell_to_correlation(bell, fs, win, nseg)
        zeta, fd = _decay_fit(r, dt, upper, lower, f[p])
        if symmetric_bell and np.count_nonzero(sym) >= 3:
            r_sym, _ = _bell_to_correlation(sym, fs, win, nseg)
            fd_sym = _decay_fit(r_sym, dt, upper, lower, f[p])[1]
            if np.isfinite(fd_sym):
                fd = fd_sym
        if (not np.isfinite(zeta) or not np.isfinite(fd) or zeta <= 0) and frequencies is None:
            warnings.warn(f"EFDD: dropped the peak at {f[p]:.4g} Hz: no decay could be fitted to "
                          "its correlation function", stacklevel=2)
            continue
        if not np.isfinite(zeta) or not np.isfinite(fd) or zeta <= 0:
            raise ValueError(f"EFDD could not fit a decay at {f[p]:.4g} Hz (too few cycles in the "
                             f"bell's correlation function); use a longer segment (nperseg, now "
                             f"{nseg}) or fdd()")
        freqs.append(fd / np.sqrt(1 - zeta ** 2))
        kept_lines.append(int(p))
        zetas.append(zeta)
        shapes.append(u0)
        widths.append(count)
    used = [nseg] * len(freqs)
    if narrow and auto_nperseg:
        # the nperseg was chosen here: look for each too-narrow bell at longer segments
        # (fewer averages, finer lines), as long as n_channels + 2 segments remain
        opts = dict(window=window, freq_range=freq_range, prominence_db=prominence_db,
                    mac_threshold=mac_threshold, n_sv=n_sv, correlation_range=correlation_range,
                    bell_db=bell_db, symmetric_bell=symmetric_bell,
                    min_bell_lines=min_bell_lines, n_refine=n_refine,
                    weak_prominence_db=weak_prominence_db)
        longer = 2 * nseg
        while narrow and longer <= record.n_samples and \
                1 + (record.n_samples - longer) // (longer // 2) >= record.n_channels + 2:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    more = efdd(record, nperseg=longer, **opts)
            except ValueError:
                more = None
            still = []
            for fp, count in narrow:
                j = (-1 if more is None or more.n_modes == 0
                     else int(np.argmin(np.abs(more.frequency_hz - fp))))
                if j < 0 or abs(more.frequency_hz[j] / fp - 1) > 0.02 or any(
                        abs(v / more.frequency_hz[j] - 1) <= 0.02 for v in freqs):
                    still.append((fp, count))
                    continue
                freqs.append(float(more.frequency_hz[j]))
                zetas.append(float(more.damping_ratio[j]))
                shapes.append(more.shapes[:, j])
                widths.append(int(more.meta["bell_lines"][j]))
                kept_lines.append(int(more.meta["peak_lines"][j]))
                used.append(int(more.meta.get("nperseg_used", [longer] * more.n_modes)[j]))
            narrow = still
            longer *= 2
    for fp, count in narrow:
        warnings.warn(f"EFDD: dropped the peak at {fp:.4g} Hz: its SDOF bell has only "
                      f"{count} line(s) with MAC >= {mac_threshold:g} (a longer nperseg, "
                      f"now {nseg}, or frequencies=[...] may recover it)", stacklevel=2)
    if not freqs:
        raise ValueError("EFDD kept no peak (every SDOF bell too narrow or without a decay); "
                         "use a longer nperseg or fdd()")
    order = np.argsort(freqs, kind="stable")
    pick = (lambda v: [v[i] for i in order])
    return _modal_set(pick(freqs), pick(zetas), pick(shapes), res, "efdd",
                      {"peak_lines": pick(kept_lines), "bell_lines": pick(widths),
                       "nperseg_used": pick(used), "mac_threshold": mac_threshold}, record)
