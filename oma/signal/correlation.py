"""Output correlation functions of ambient records (NExT), in one pass or chunk by chunk.

The correlation at lag k between channel i and reference channel j is

    R_k[i, j] = 1 / (N - k) * sum_t (y_i[t + k] - mean_i) (y_j[t] - mean_j)

(the unbiased estimator; ``estimator='biased'`` divides by N).  These are the
Markov parameters of the stochastic system used by SSI-cov and ERA/NExT.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Iterable, Mapping, Sequence

import numpy as np

from .._threads import map_threads
from .._validation import check_finite, check_option, check_positive, check_positive_int
from ..core import Record

__all__ = ["Correlation", "correlation", "correlation_from_chunks", "resolve_ref_channels",
           "correlation_with_segments", "segment_sums", "sums_from_segments"]


@dataclass(frozen=True, eq=False)
class Correlation:
    """Correlation functions of a record with its reference channels.

    Attributes
    ----------
    values : ndarray, shape (n_lags, n_channels, n_refs)
        ``values[k, i, j]`` = E[y_i(t + k dt) y_ref_j(t)], in (channel unit)^2.
    fs : float
        Sampling rate of the record, Hz (lag k is at k / fs s).
    channels : tuple of str
        Names of the rows.
    ref_channels : tuple of str
        Names of the reference columns (a subset of ``channels``).
    n_samples : int
        Number of samples the estimate was made from.
    positions : ndarray, shape (n_channels, 3)
        Sensor positions of the rows, m (NaN where unknown).
    directions : tuple of str
        Measuring direction of each row.
    meta : mapping
        Provenance (estimator, record meta).
    """

    values: np.ndarray
    fs: float
    channels: tuple[str, ...]
    ref_channels: tuple[str, ...]
    n_samples: int
    positions: np.ndarray | None = None
    directions: tuple[str, ...] | None = None
    meta: Mapping = field(default_factory=dict)

    def __post_init__(self):
        v = np.ascontiguousarray(self.values, dtype=np.float64)
        if v.ndim != 3 or v.shape[1] != len(self.channels) or v.shape[2] != len(self.ref_channels):
            raise ValueError(f"Correlation values of shape {v.shape} do not match "
                             f"{len(self.channels)} channels x {len(self.ref_channels)} references")
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "ref_channels", tuple(self.ref_channels))
        pos = (np.full((len(self.channels), 3), np.nan) if self.positions is None
               else np.asarray(self.positions, dtype=np.float64).reshape(len(self.channels), 3))
        object.__setattr__(self, "positions", pos)
        dirs = ("z",) * len(self.channels) if self.directions is None else tuple(self.directions)
        object.__setattr__(self, "directions", dirs)
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    @property
    def n_lags(self) -> int:
        return self.values.shape[0]

    @property
    def max_lag(self) -> int:
        return self.values.shape[0] - 1

    @property
    def lags_s(self) -> np.ndarray:
        """Lag times, s, shape (n_lags,)."""
        return np.arange(self.n_lags) / self.fs

    @property
    def ref_index(self) -> np.ndarray:
        """Row index of each reference channel."""
        return np.array([self.channels.index(c) for c in self.ref_channels], dtype=np.int64)


def resolve_ref_channels(channels: Sequence[str], ref_channels) -> np.ndarray:
    """Row indices of ``ref_channels`` (names or integer indices; None: all)."""
    n = len(channels)
    if ref_channels is None:
        return np.arange(n, dtype=np.int64)
    if isinstance(ref_channels, (str, int, np.integer)):
        ref_channels = [ref_channels]
    rows = []
    for c in ref_channels:
        if isinstance(c, (int, np.integer)) and not isinstance(c, bool):
            if not 0 <= int(c) < n:
                raise ValueError(f"ref_channels index {c} out of range for {n} channels")
            rows.append(int(c))
        else:
            if c not in channels:
                raise ValueError(f"ref_channels: {c!r} is not a channel; channels are "
                                 f"{list(channels)}")
            rows.append(list(channels).index(c))
    if not rows:
        raise ValueError("ref_channels is empty; give at least one reference channel or None "
                         "for all channels")
    if len(set(rows)) != len(rows):
        raise ValueError(f"ref_channels={list(ref_channels)!r} repeats a channel")
    return np.array(rows, dtype=np.int64)


def correlation(record: Record, *, max_lag: int, ref_channels=None,
                estimator: str = "unbiased", method: str = "auto") -> Correlation:
    """Correlation functions of a record (Natural Excitation Technique).

    Parameters
    ----------
    record : Record
        Ambient record; the mean of each channel is removed.
    max_lag : int
        Largest lag, samples (the result has ``max_lag + 1`` lags).
    ref_channels : sequence of str or int, optional
        Reference channels (columns); default all channels.
    estimator : {'unbiased', 'biased'}
        Divide lag k by N - k (unbiased) or by N.
    method : {'auto', 'blocked', 'direct', 'fft'}
        'blocked' (default for records much longer than the lags) cuts the
        record into blocks of B >= max_lag + 1 samples and sums, in the
        frequency domain, the exact products of each zero-padded block with
        the block and its successor (one FFT pair per block, one inverse FFT
        per channel pair at the end): about N * n_channels * n_refs * 8 flops
        instead of 2 N n_channels n_refs (max_lag + 1).  'direct' sums lagged
        matrix products (BLAS), 'fft' one zero-padded FFT of the whole record.
        All give the same numbers to rounding.

    Returns
    -------
    Correlation
    """
    check_option(estimator, ("unbiased", "biased"), "estimator")
    check_option(method, ("auto", "direct", "blocked", "fft"), "method")
    max_lag = check_positive_int(max_lag, "max_lag")
    data, rows = _checked_data(record, max_lag, ref_channels)
    return _from_sums(record, rows, lagged_sums(data, rows, max_lag, method), estimator)


def correlation_with_segments(record: Record, *, max_lag: int, k: int, ref_channels=None):
    """:func:`correlation` (unbiased) and the lagged sums of the record's ``k`` segments,
    from one pass over the samples.

    The segments' sums (:func:`segment_sums`, each about its own mean) are what a
    delete-one-segment jackknife needs; the record's sums come from them
    (:func:`sums_from_segments`, the same to rounding).  Every segment must hold
    more than ``max_lag`` samples.

    Returns
    -------
    (Correlation, sums, counts)
        ``sums`` and ``counts`` as :func:`segment_sums` gives them.
    """
    max_lag = check_positive_int(max_lag, "max_lag")
    data, rows = _checked_data(record, max_lag, ref_channels)
    if data.shape[1] // int(k) <= max_lag:
        raise ValueError(f"k={k} segments of {data.shape[1]} samples hold fewer than "
                         f"max_lag + 1 = {max_lag + 1} samples each; use fewer segments")
    sums, counts, edges = segment_sums(data, rows, max_lag, int(k))
    full = sums_from_segments(data, rows, max_lag, edges, sums)
    return _from_sums(record, rows, full, "unbiased"), sums, counts


def _checked_data(record: Record, max_lag: int, ref_channels):
    """(float64 samples, reference rows) of a record long enough and finite for the lags."""
    data = np.asarray(record.data, dtype=np.float64)
    n = data.shape[1]
    if max_lag >= n:
        raise ValueError(f"max_lag={max_lag} needs more than {max_lag} samples, the record has "
                         f"{n}; use a longer record or fewer lags (smaller n_block_rows)")
    check_finite(data, "record.data", fix="remove or interpolate the NaN samples first "
                 "(e.g. record.select(time=...) to cut them out)")
    return data, resolve_ref_channels(record.channels, ref_channels)


def _from_sums(record: Record, rows: np.ndarray, sums: np.ndarray, estimator: str):
    """The Correlation of ``record`` from its lagged sums (divided by the pair counts)."""
    n = record.n_samples
    max_lag = sums.shape[0] - 1
    counts = n - np.arange(max_lag + 1) if estimator == "unbiased" else np.full(max_lag + 1, n)
    return Correlation(sums / counts[:, None, None], record.fs, record.channels,
                       tuple(record.channels[i] for i in rows), n, record.positions,
                       record.directions, {"estimator": estimator})


def lagged_sums(data: np.ndarray, rows: np.ndarray, max_lag: int,
                method: str = "auto") -> np.ndarray:
    """``sum_t y[:, t + k] y[rows, t]^T`` for k = 0 .. max_lag, y = data minus each row's mean.

    The sums behind :func:`correlation` (which divides them by the pair
    counts), for callers that hold plain arrays (e.g. the segments of a
    record); no checks: ``data`` is a finite float64 array (n_channels,
    n_samples) with ``n_samples > max_lag``, ``rows`` an int array.

    Returns
    -------
    ndarray, shape (max_lag + 1, n_channels, rows.size)
    """
    n = data.shape[1]
    mean = data.mean(axis=1, keepdims=True)
    if method == "auto":
        method = "blocked" if n >= 8 * max(max_lag + 1, 256) else "direct"
    if method == "blocked":       # the mean is removed in the padded copy (one copy, not two)
        return _lagged_sums_blocked(data, rows, max_lag, mean=mean)
    if method == "direct":
        y = data - mean
        return _lagged_sums_direct(y, y[rows], max_lag)
    return _lagged_sums_fft(data - mean, rows, max_lag)


def segment_sums(data: np.ndarray, rows: np.ndarray, max_lag: int, k: int):
    """Lagged-product sums of ``k`` consecutive segments, each with its own mean removed.

    The sums of :func:`lagged_sums` on each of the segments cut at
    ``edges = linspace(0, n, k + 1)`` (rounded down), and the pair counts of each
    lag: what a delete-one-segment jackknife needs, and (with
    :func:`sums_from_segments`) the sums of the whole record, so that one pass
    over the samples gives both.

    Returns
    -------
    sums : ndarray, shape (k, max_lag + 1, n_channels, rows.size)
    counts : ndarray, shape (k, max_lag + 1)
        Pairs of each lag inside each segment.
    edges : ndarray of int, shape (k + 1,)
    """
    n = data.shape[1]
    edges = np.linspace(0, n, k + 1).astype(int)
    spans = list(zip(edges[:-1], edges[1:]))
    # the segments are independent: two threads (oma._threads)
    sums = map_threads(lambda ab: lagged_sums(data[:, ab[0]:ab[1]], rows, max_lag), spans)
    counts = [(b - a) - np.arange(max_lag + 1) for a, b in spans]
    return np.array(sums), np.array(counts, dtype=float), edges


def sums_from_segments(data: np.ndarray, rows: np.ndarray, max_lag: int, edges: np.ndarray,
                       sums: np.ndarray) -> np.ndarray:
    """The lagged sums of the whole record (its mean removed) from those of its segments.

    ``lagged_sums(data, rows, max_lag)`` to rounding, from the output of
    :func:`segment_sums`: each segment's sums are moved from its own mean to the
    record's (with the sums of its first and last ``max_lag`` samples), and the
    pairs that straddle a segment boundary are added (``max_lag (max_lag + 1) / 2``
    products per boundary).  Every segment must hold more than ``max_lag`` samples.
    """
    n_ch = data.shape[0]
    mean = data.mean(axis=1)
    mr = mean[rows]
    lags = np.arange(max_lag + 1)
    out = np.zeros(sums.shape[1:])
    for j, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        seg = data[:, a:b]
        m_j = seg.mean(axis=1)
        d, dr = m_j - mean, m_j[rows] - mr
        # sums over the pairs' later samples and earlier samples, about the segment's mean:
        # minus those of the first (later: t + k >= a + k) and last k samples
        head = np.zeros((max_lag + 1, n_ch))
        head[1:] = np.cumsum(seg[:, :max_lag].T - m_j, axis=0)
        tail = np.zeros((max_lag + 1, rows.size))
        tail[1:] = np.cumsum((seg[rows, b - a - max_lag:][:, ::-1]).T - m_j[rows], axis=0)
        c = (b - a) - lags
        out += (sums[j] - head[:, :, None] * dr[None, None, :]
                - d[None, :, None] * tail[:, None, :]
                + c[:, None, None] * np.outer(d, dr)[None])
    for e in edges[1:-1]:       # only the samples next to a boundary, about the mean
        e = int(e)
        late = data[:, e:e + max_lag] - mean[:, None]
        early = data[rows, e - max_lag:e] - mr[:, None]
        for k in range(1, max_lag + 1):    # t in [e - k, e), t + k in [e, e + k)
            out[k] += late[:, :k] @ early[:, max_lag - k:].T
    return out


def _lagged_sums_direct(y: np.ndarray, yr: np.ndarray, max_lag: int) -> np.ndarray:
    n = y.shape[1]
    out = np.empty((max_lag + 1, y.shape[0], yr.shape[0]))
    for k in range(max_lag + 1):
        out[k] = y[:, k:] @ yr[:, :n - k].T
    return out


def _lagged_sums_blocked(y: np.ndarray, rows: np.ndarray, max_lag: int,
                         mean: np.ndarray | None = None) -> np.ndarray:
    """sum_t y[:, t + k] y[rows, t]^T for k = 0..max_lag, by blocks in the frequency domain.

    Block b holds samples [bB, (b+1)B).  The zero-padded block s_b (length 2B)
    against the 2B samples starting at bB, l_b, gives by circular correlation
    sum_{t in block b} y[t + k] y[t] exactly for 0 <= k <= B (no wrap-around).
    B is the smallest fast FFT length >= max(max_lag + 1, 64); the blocks are
    transformed in batches of about 2^17 samples (all channels), small enough
    to stay in the processor's cache (twice as fast as batches of 2^22).
    ``mean`` (n_channels x 1), when given, is subtracted from ``y`` on the way.
    """
    from numpy.fft import irfft, rfft

    from ._fftlen import fast_len

    n_ch, n = y.shape
    b = fast_len(max(max_lag + 1, 64))
    n_blocks = -(-n // b)
    padded = np.zeros((n_ch, (n_blocks + 1) * b))
    if mean is None:
        padded[:, :n] = y
    else:
        np.subtract(y, mean, out=padded[:, :n])
    out = np.zeros((b + 1, n_ch, rows.size), dtype=np.complex128)
    per = max(1, int(2 ** 17 // (n_ch * 2 * b)))     # blocks per batch
    for b0 in range(0, n_blocks, per):
        m = min(n_blocks, b0 + per) - b0
        seg = padded[:, b0 * b:(b0 + m + 1) * b].reshape(n_ch, m + 1, b)
        longs = np.concatenate([seg[:, :m], seg[:, 1:]], axis=2)          # (ch, m, 2B)
        fl = rfft(longs, axis=2)                                           # (ch, m, B+1)
        fs_ = rfft(seg[rows, :m], n=2 * b, axis=2)                         # (r, m, B+1)
        # sum over blocks of L_i(f) conj(S_j(f)), as a batched matrix product per line
        out += np.matmul(np.ascontiguousarray(fl.transpose(2, 0, 1)),
                         np.ascontiguousarray(fs_.transpose(2, 1, 0).conj()))
    cc = irfft(out, n=2 * b, axis=0)[:max_lag + 1]
    return np.ascontiguousarray(cc)


def _lagged_sums_fft(y: np.ndarray, rows: np.ndarray, max_lag: int) -> np.ndarray:
    from numpy.fft import irfft, rfft

    from ._fftlen import fast_len

    n = y.shape[1]
    nfft = fast_len(n + max_lag + 1)
    spec = rfft(y, n=nfft, axis=1)
    out = np.empty((max_lag + 1, y.shape[0], rows.size))
    for j, r in enumerate(rows):
        cc = irfft(spec * np.conj(spec[r]), n=nfft, axis=1)[:, :max_lag + 1]
        out[:, :, j] = cc.T
    return out


def correlation_from_chunks(chunks: Iterable[np.ndarray], *, fs: float, max_lag: int,
                            channels: Sequence[str] | None = None, ref_channels=None,
                            estimator: str = "unbiased", positions=None,
                            directions=None) -> Correlation:
    """Correlation functions accumulated over consecutive chunks of one long record.

    Only ``max_lag`` samples are carried from one chunk to the next, so a
    record of any length (e.g. 24 h read from an HDF5 dataset) is processed in
    the memory of one chunk.  The mean is removed exactly (the lagged sums are
    corrected with running sums), and the result equals :func:`correlation` on
    the concatenated record to rounding.

    Parameters
    ----------
    chunks : iterable of ndarray, each shape (n_channels, n_samples_chunk)
        Consecutive pieces of the record (any lengths).
    fs : float
        Sampling rate, Hz.
    max_lag : int
        Largest lag, samples.
    channels : sequence of str, optional
        Channel names (default ``ch0``, ``ch1``, ...).
    ref_channels : sequence of str or int, optional
        Reference channels; default all.
    estimator : {'unbiased', 'biased'}
    positions, directions : optional
        Carried into the result.

    Returns
    -------
    Correlation
    """
    check_option(estimator, ("unbiased", "biased"), "estimator")
    fs = check_positive(fs, "fs")
    max_lag = check_positive_int(max_lag, "max_lag")
    sums = None
    tail = None        # last max_lag samples seen so far
    head = None        # first max_lag samples of the record
    total = None       # sum of all samples
    n = 0
    rows = None
    for chunk in chunks:
        x = np.ascontiguousarray(chunk, dtype=np.float64)
        if x.ndim != 2:
            raise ValueError(f"each chunk must have shape (n_channels, n_samples), got {x.shape}")
        if x.shape[1] == 0:
            continue
        check_finite(x, f"chunk starting at sample {n}",
                     fix="remove or interpolate the NaN samples first")
        if sums is None:
            n_ch = x.shape[0]
            if channels is None:
                channels = [f"ch{i}" for i in range(n_ch)]
            channels = tuple(str(c) for c in channels)
            if len(channels) != n_ch:
                raise ValueError(f"{len(channels)} channel names for chunks of {n_ch} rows")
            rows = resolve_ref_channels(channels, ref_channels)
            sums = np.zeros((max_lag + 1, n_ch, rows.size))
            tail = np.zeros((n_ch, 0))
            head = np.zeros((n_ch, 0))
            total = np.zeros(n_ch)
        elif x.shape[0] != sums.shape[1]:
            raise ValueError(f"chunk at sample {n} has {x.shape[0]} rows, earlier chunks "
                             f"{sums.shape[1]}")
        z = np.concatenate([tail, x], axis=1)
        lt = tail.shape[1]
        m = x.shape[1]
        if z.shape[1] >= 8 * max(max_lag + 1, 256):
            # all pairs inside z, minus the pairs inside the carried tail (counted before)
            sums += _lagged_sums_blocked(z, rows, max_lag)
            for k in range(min(max_lag, lt - 1) + 1):
                sums[k] -= tail[:, k:] @ tail[rows, :lt - k].T
        else:
            zr = z[rows]
            for k in range(max_lag + 1):
                # times t in the new chunk (z index lt .. lt+m-1) paired with t - k >= 0
                t0 = max(lt, k)
                if t0 >= lt + m:
                    continue
                sums[k] += z[:, t0:lt + m] @ zr[:, t0 - k:lt + m - k].T
        if head.shape[1] < max_lag:
            head = np.concatenate([head, x[:, :max_lag - head.shape[1]]], axis=1)
        total += x.sum(axis=1)
        tail = z[:, -max_lag:] if z.shape[1] > max_lag else z
        tail = np.ascontiguousarray(tail)
        n += m
    if sums is None:
        raise ValueError("chunks is empty; give at least one chunk of samples")
    if max_lag >= n:
        raise ValueError(f"max_lag={max_lag} needs more than {max_lag} samples, the chunks "
                         f"hold {n}; use a longer record or fewer lags")
    mu = total / n
    mu_r = mu[rows]
    out = np.empty_like(sums)
    for k in range(max_lag + 1):
        cnt = n - k
        # sum over t = k..n-1 of y_t and over s = 0..n-1-k of y_s
        s_late = total - head[:, :k].sum(axis=1)
        s_early = total - tail[:, tail.shape[1] - k:].sum(axis=1) if k else total
        out[k] = (sums[k] - np.outer(s_late, mu_r) - np.outer(mu, s_early[rows])
                  + cnt * np.outer(mu, mu_r))
    counts = n - np.arange(max_lag + 1) if estimator == "unbiased" else np.full(max_lag + 1, n)
    out /= counts[:, None, None]
    return Correlation(out, fs, channels, tuple(channels[i] for i in rows), n, positions,
                       directions, {"estimator": estimator, "chunked": True})
