"""Settings of the state-space identifiers read from the record itself.

- :func:`clean_record`: channels that cannot carry a mode (dead, flat, clipped,
  from :meth:`Record.quality`) are left out, isolated spikes are detected by a
  robust MAD test and replaced by the straight line between their neighbours,
  and a linear drift is removed from the channels where it exceeds 5 % of
  their rms over the record (the mean is removed by every identifier).
- :func:`record_band`: the band that holds the record's vibration energy, and
  its lowest spectral peak, from the channel-normalised average PSD.
- :func:`block_rows_for`: block rows from the lowest frequency of interest and
  the sampling rate, raised when the model orders need more.
- :func:`select_ref_channels`: reference channels for many channels (the
  highest responses).
"""

from __future__ import annotations

import numpy as np

from .._stats import median, unique
from .._threads import map_threads, rows_apply
from ..core import Record
from ._common import default_block_rows

__all__ = ["clean_record", "record_band", "block_rows_for", "find_spikes", "clipped_level",
           "select_ref_channels", "lowest_frequency_of_interest"]

#: robust z-score (|x - median| / (1.4826 MAD)) above which a sample is a spike candidate
SPIKE_Z = 15.0
#: longest run of candidate samples that still counts as a spike (longer runs are events)
SPIKE_MAX_RUN = 3


def find_spikes(x: np.ndarray, *, z: float = SPIKE_Z, max_run: int = SPIKE_MAX_RUN) -> np.ndarray:
    """Indices of isolated spikes in one channel.

    A sample is a spike when its robust z-score ``|x - median| / (1.4826
    MAD)`` (median and MAD of every k-th sample of a long channel, see
    :data:`oma.core.quality.ROBUST_SCALE_SAMPLES`) exceeds ``z`` (15 by default: a Gaussian sample does so with
    probability 1e-50) and it belongs to a run of at most ``max_run`` such
    samples (a longer run is an event, e.g. an impact, not a spike).  At most
    0.1 % of the samples are reported; beyond that the channel is impulsive,
    not spiky, and nothing is reported.

    Returns
    -------
    ndarray of int
    """
    from ..core.quality import ROBUST_SCALE_SAMPLES

    x = np.asarray(x, dtype=float)
    sub = x[::max(1, x.size // ROBUST_SCALE_SAMPLES)]      # the scale of a long channel
    med = median(sub)
    mad = 1.4826 * median(np.abs(sub - med))
    if not np.isfinite(mad) or mad <= 0:
        return np.zeros(0, dtype=np.int64)
    cand = (x > med + z * mad) | (x < med - z * mad)     # |x - med| > z mad, no copy of x
    n_cand = int(np.count_nonzero(cand))
    if n_cand == 0 or n_cand > max(3, 1e-3 * x.size):
        return np.zeros(0, dtype=np.int64)
    padded = np.concatenate(([0], cand.astype(np.int8), [0]))
    d = np.diff(padded)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    keep = [np.arange(a, b) for a, b in zip(starts, ends) if b - a <= max_run]
    return np.concatenate(keep).astype(np.int64) if keep else np.zeros(0, dtype=np.int64)


def clipped_level(x: np.ndarray, *, run: int = 5, fraction: float = 1e-3) -> str:
    """A description when ``x`` sits at its own maximum or minimum for ``run`` or more
    consecutive samples, or at least ``fraction`` of the samples (and ``run``) sit
    exactly there (a sound signal reaches its extreme once); else ''."""
    x = np.asarray(x, dtype=float)
    if x.size < 2 * run:
        return ""
    for side, level in (("max", x.max()), ("min", x.min())):
        at = x == level
        k = int(np.count_nonzero(at))
        if k < run:
            continue
        padded = np.concatenate(([0], at.astype(np.int8), [0]))
        d = np.diff(padded)
        longest = int((np.flatnonzero(d == -1) - np.flatnonzero(d == 1)).max())
        if longest >= run or k >= fraction * x.size:
            return f"clipped: {k} samples at the {side} {level:g}, longest flat run {longest}"
    return ""


def _std(x: np.ndarray) -> np.ndarray:
    return x.std(axis=1)


def clean_record(record: Record, *, min_channels: int = 1) -> tuple[Record, dict]:
    """The record the identifiers should see, and what was changed.

    Parameters
    ----------
    record : Record
    min_channels : int
        Fewest sound channels the method needs; fewer raise ValueError naming
        the flagged channels.

    Returns
    -------
    (Record, dict)
        The cleaned record and ``{'excluded_channels': {name: reason},
        'spikes': {name: [sample indices]}, 'detrended': [names]}``.

    Notes
    -----
    Flagged channels: those :meth:`Record.quality` flags dead, flat or
    clipped, those whose standard deviation is below 1e-6 of the median
    channel's (numerically dead), and those :func:`clipped_level` finds at
    their own extreme for a run of samples.  Spikes flagged by
    :meth:`Record.quality` (kind 'spike') are replaced as well.  Spikes: see
    :func:`find_spikes`; each is replaced by the line between the samples
    around it, so it adds no broadband energy to the correlations or spectra.
    """
    data = np.asarray(record.data, dtype=float)
    excluded: dict[str, str] = {}
    for flag in record.quality():
        if flag.kind in ("dead", "clipped", "flat") and flag.channel not in excluded:
            excluded[flag.channel] = f"{flag.kind}: {flag.detail}"
    std = rows_apply(_std, data)
    finite = np.isfinite(std)
    ref = median(std[finite & (std > 0)]) if np.any(finite & (std > 0)) else 0.0
    check = []
    for r, (name, sd) in enumerate(zip(record.channels, std)):
        if name in excluded or not np.isfinite(sd):
            continue
        if ref > 0 and sd < 1e-6 * ref:
            excluded[name] = f"dead: standard deviation {sd:.3g}, 1e-6 of the median channel's"
            continue
        check.append(r)
    # the channels' tests are independent: two threads (oma._threads)
    for r, why in zip(check, map_threads(lambda r: clipped_level(data[r]), check)):
        if why:
            excluded[record.channels[r]] = why
    keep = [c for c in record.channels if c not in excluded]
    if len(keep) < min_channels:
        raise ValueError(f"only {len(keep)} sound channel(s) remain for a method that needs "
                         f"{min_channels}; left out: "
                         + "; ".join(f"{k} ({v})" for k, v in excluded.items())
                         + ". Repair or replace those channels")
    rec = record.select(keep) if excluded else record
    data = np.asarray(rec.data, dtype=float)
    own = False            # the samples are copied when a spike or a drift changes them

    def writable():
        nonlocal data, own
        if not own:
            data, own = np.array(data), True
        return data

    spikes: dict[str, list[int]] = {}
    detrended: list[str] = []
    if np.isfinite(np.sum(data)) or np.all(np.isfinite(data)):   # the sum: one fast pass
        n = data.shape[1]
        flagged = {}
        for flag in record.quality():
            if flag.kind == "spike" and getattr(flag, "samples", ()):
                flagged.setdefault(flag.channel, set()).update(int(v) for v in flag.samples)
        found = map_threads(lambda r: find_spikes(data[r]), range(rec.n_channels))
        kept_std = std[[record.channels.index(c) for c in rec.channels]]
        for r, name in enumerate(rec.channels):
            idx = unique(np.concatenate((found[r],
                                         np.array(sorted(flagged.get(name, ())), dtype=np.int64))))
            idx = idx[(idx >= 0) & (idx < n)].astype(np.int64)
            if idx.size == 0:
                continue
            spikes[name] = idx.tolist()
            good = np.ones(n, dtype=bool)
            good[idx] = False
            writable()[r, idx] = np.interp(idx, np.flatnonzero(good), data[r, good])
        t = np.arange(n, dtype=float)
        tc = t - t.mean()
        # sum((x - mean) tc) without a demeaned copy of the record
        slope = (data @ tc - data.mean(axis=1) * tc.sum()) / np.dot(tc, tc)
        # a drift over the record of more than 5 % of the channel's rms is removed; smaller
        # ones are left (the identifiers remove the mean), so a clean record is unchanged
        now_std = rows_apply(_std, data) if spikes else kept_std
        drift = np.abs(slope) * n > 0.05 * now_std
        if drift.any():
            writable()[drift] -= slope[drift, None] * tc[None, :]
            detrended = [rec.channels[r] for r in np.flatnonzero(drift)]
    # the samples are the cleaning's own copy, or the record's (immutable): not copied again
    rec = rec.with_data(data, step={"step": "identify: clean", "excluded": list(excluded),
                                    "spikes": {k: len(v) for k, v in spikes.items()},
                                    "detrended": detrended}, copy=False)
    return rec, {"excluded_channels": excluded, "spikes": spikes, "detrended": detrended}


#: most Welch segments :func:`record_band` averages (evenly spread over a long record; a
#: 10-minute record at 256 Hz has 36)
BAND_SEGMENTS = 64


def record_band(record: Record) -> dict:
    """Band holding the vibration energy of a record, and its lowest spectral peak.

    The PSD of every channel (Welch, Hann, segments of the largest power of
    two up to an eighth of the record and 8192 samples, at most
    :data:`BAND_SEGMENTS` of them evenly spread over the record) is normalised by the
    channel's power and averaged over channels.  The noise floor is the
    median of that average above 0.75 x Nyquist; ``f_high`` is the
    frequency below which 99.9 % of the power more than 10 x that floor lies;
    ``f_peak`` is the lowest peak at least 3 dB prominent and within 30 dB of
    the largest, above 4 frequency lines.

    Returns
    -------
    dict
        ``{'f_low_peak': Hz or None, 'f_high': Hz, 'nperseg': int}``.
    """
    from ._common import peaks_by_prominence, welch_psd

    data = np.asarray(record.data, dtype=float)
    n = data.shape[1]
    nper = int(min(8192, 2 ** np.floor(np.log2(max(n // 8, 64)))))
    nper = min(nper, n)
    # about each channel's mean (only the segments used are shifted, not the record)
    f, p = welch_psd(data, record.fs, nper, detrend=False, max_segments=BAND_SEGMENTS,
                     center=data.mean(axis=1))
    tot = p.sum(axis=1, keepdims=True)
    p = p / np.where(tot > 0, tot, 1.0)
    a = p.mean(axis=0)
    upper = f > 0.75 * f[-1]
    floor = median(a[upper]) if upper.any() else 0.0
    ex = np.maximum(a - 10 * floor, 0.0)
    if ex.sum() > 0:
        c = np.cumsum(ex) / ex.sum()
        f_high = float(f[min(np.searchsorted(c, 0.999), f.size - 1)])
    else:
        f_high = float(f[-1])
    la = 10 * np.log10(a + 1e-300)
    lo_line = 4 * record.fs / nper
    pk = peaks_by_prominence(la, 3.0)
    pk = pk[(f[pk] > lo_line) & (la[pk] >= la[f > lo_line].max() - 30.0)] if pk.size else pk
    return {"f_low_peak": float(f[pk[0]]) if pk.size else None, "f_high": f_high,
            "nperseg": nper}


def lowest_frequency_of_interest(record: Record, freq_range=None) -> float | None:
    """The lowest frequency the block rows must span, Hz: the band's lower edge when
    ``freq_range`` is given (and above 0), else 0.8 x the record's lowest spectral peak
    (:func:`record_band`), or None when the record has no clear peak.

    :func:`oma.identify.identify` uses it; a streamed record gives the same block
    rows when its first chunk (several minutes) is passed here and the result to
    :func:`oma.identify._common.lags_needed` (``fs``, ``f_low``, ``n_samples``).
    """
    if freq_range is not None and float(freq_range[0]) > 0:
        return float(freq_range[0])
    peak = record_band(record)["f_low_peak"]
    return None if peak is None else 0.8 * float(peak)


#: above this many channels identify picks reference channels itself (at 24 channels all
#: of them as references made each of the jackknife's 8 replicates a 576 x 576 decomposition)
AUTO_REFS_ABOVE = 16
#: how many it picks
AUTO_REFS = 8


def select_ref_channels(record: Record, n: int = AUTO_REFS) -> list[str]:
    """The ``n`` channels with the highest response (standard deviation), in record order.

    The references are the columns of the Hankel matrix: with a fixed number
    of them the decomposition grows linearly with the number of channels (its
    rows) instead of with its square.  Channels of one unit are compared; with
    mixed units each unit keeps at least one reference.
    """
    std = rows_apply(_std, np.asarray(record.data, dtype=float))
    units = list(record.units)
    order = list(np.argsort(-std, kind="stable"))
    pick = []
    for u in dict.fromkeys(units):            # one per unit first
        best = next(k for k in order if units[k] == u)
        pick.append(best)
    for k in order:
        if len(pick) >= n:
            break
        if k not in pick:
            pick.append(k)
    return [record.channels[k] for k in sorted(pick[:max(n, len(set(units)))])]


def block_rows_for(fs: float, f_low: float | None, max_order: int, n_refs: int,
                   n_channels: int, n_samples: int, *, periods: float = 2.0,
                   max_columns: int = 600) -> tuple[int, str]:
    """Block rows for SSI-cov / ERA from the lowest frequency of interest.

    ``i = ceil(periods / 2 * fs / f_low)``: the 2i - 1 correlation lags span
    ``periods`` periods of ``f_low``, raised to what ``max_order`` needs
    (:func:`~oma.identify._common.default_block_rows`) and capped so that the
    Hankel matrix has at most ``max_columns`` columns (unless the orders need
    more) and the record holds 10 x the lags.

    Returns
    -------
    (int, str)
        The block rows and the rule that set them.
    """
    base = default_block_rows(max_order, n_refs, n_channels)
    if f_low is None or not np.isfinite(f_low) or f_low <= 0:
        return base, f"the model orders (max {max_order})"
    want = int(np.ceil(0.5 * periods * fs / f_low))
    cap = max(base, max_columns // max(n_refs, 1), 10)
    cap = min(cap, max(base, (n_samples // 10 + 1) // 2))
    i = int(min(max(base, want), cap))
    if i == base and base >= want:
        why = f"the model orders (max {max_order}); {want} rows span {periods:g} periods of {f_low:.3g} Hz"
    elif i == want:
        why = f"{periods:g} periods of the lowest frequency {f_low:.3g} Hz at {fs:g} Hz"
    else:
        why = (f"capped at {i} (Hankel size / record length); {want} rows would span "
               f"{periods:g} periods of {f_low:.3g} Hz")
    return i, why
