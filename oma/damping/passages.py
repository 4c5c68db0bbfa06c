"""Damping of many train passages: segment, filter per mode band, fit, tabulate.

For each passage the free decay is found (:func:`oma.signal.segment_passage`),
the whole record is band-filtered around each mode (Chebyshev type II, zero
phase; filtering the whole record and cutting afterwards keeps the filter's
start-up transient out of the decay), and the free decay in each band is
fitted jointly over the channels.  :func:`damping_table` lists one row per
passage and mode, then the mean per mode, as field reports present it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from .._validation import check_option, check_positive, check_positive_int, check_range
from ..core.record import Record
from ..signal.filters import chebyshev
from ..signal.segment import PassageSegments, segment_passage
from .decrement import log_decrement
from .prony import matrix_pencil, prony

__all__ = ["PassageDamping", "auto_bands", "band_energy_fraction", "passage_damping",
           "electrical_lines", "LINE_FREQUENCIES",
           "damping_table", "METHODS"]

METHODS = ("prony", "matrix_pencil", "era", "log_decrement")


#: base frequencies of electrical lines, Hz: railway traction current (16.7 Hz) and mains
LINE_FREQUENCIES = (16.7, 50.0, 60.0)


def electrical_lines(fmax: float, base=LINE_FREQUENCIES) -> np.ndarray:
    """The harmonics of the line frequencies ``base`` up to ``fmax``, Hz.

    Mains (50, 60 Hz, and any base of 40 Hz or more): every harmonic ``k f``;
    traction current (16.7 Hz, any base below 40 Hz): its odd harmonics
    (16.7, 50.1, 83.5, ... Hz), the ones a railway supply carries.
    """
    out = []
    for f0 in base:
        f0 = float(f0)
        if f0 > 0:
            k = np.arange(1, int(fmax // f0) + 1)
            if f0 < 40.0:
                k = k[k % 2 == 1]
            out.extend(f0 * k)
    return np.unique(np.round(np.asarray(out, dtype=np.float64), 6))


def _line_tolerance(f):
    return np.maximum(0.15, 0.004 * np.asarray(f, dtype=np.float64))


def _spectrum(record: Record):
    x = np.asarray(record.data)
    x = x - x.mean(axis=1, keepdims=True)
    n = x.shape[1]
    nfft = int(2 ** np.ceil(np.log2(max(n, 256)) + 1))
    p = np.sum(np.abs(np.fft.rfft(x * np.hanning(n), nfft, axis=1)) ** 2, axis=0)
    return np.fft.rfftfreq(nfft, 1 / record.fs), p


def _welch(record: Record, nperseg: int):
    from scipy.signal import welch

    x = np.asarray(record.data)
    f, p = welch(x - x.mean(axis=1, keepdims=True), fs=record.fs,
                 nperseg=min(nperseg, x.shape[1]), axis=1)
    return f, p.sum(axis=0)


def band_energy_fraction(record: Record, band) -> float:
    """Fraction of the record's (mean-removed) power that lies in ``band`` (Hz)."""
    lo, hi = check_range(band, "band", low=0.0, high=record.fs / 2)
    f, p = _spectrum(record)
    tot = p.sum()
    if tot <= 0:
        return 0.0
    return float(p[(f >= lo) & (f <= hi)].sum() / tot)


def _present_before(before: Record, free: Record, freqs, *, ratio: float = 0.3,
                    prominence_db: float = 10.0):
    """For each frequency: the level before the train relative to the free decay's, when the
    frequency is a narrow peak of the pre-passage spectrum that reaches ``ratio`` of the free
    decay's power density (so the train did not excite it); else None."""
    n = int(min(before.n_samples, free.n_samples, 8 * free.fs))
    if n < 64:
        return [None] * len(freqs)
    head = free.select(time=(0.0, min(free.duration, 8.0))) if free.duration > 8.0 else free
    fb, pb = _welch(before, n)
    ff, pf = _welch(head, n)
    out = []
    floor = np.median(pb[1:]) if pb.size > 2 else 0.0
    for fc in freqs:
        i = int(np.argmin(np.abs(fb - fc)))
        sl = slice(max(i - 1, 0), i + 2)
        b, a = float(pb[sl].max()), float(pf[sl].max())
        is_peak = b > floor * 10 ** (prominence_db / 10)
        out.append(b / a if (a > 0 and is_peak and b >= ratio * a) else None)
    return out


def auto_bands(decay: Record, *, n_modes: int | None = None, fmin: float = 1.0,
               fmax: float | None = None, width: float = 0.25, min_snr_db: float = 15.0,
               min_prominence_db: float = 10.0, min_relative_db: float = 40.0,
               lines=LINE_FREQUENCIES, before: Record | None = None,
               notes: list | None = None,
               min_separation: float = 0.3) -> list[tuple[float, float]]:
    """Frequency bands around the spectral peaks of a free decay, one per mode.

    The power spectra of the channels (Hann window) are summed; a peak counts
    when it stands ``min_snr_db`` above the median level of the spectrum (the
    noise floor), ``min_prominence_db`` above its surroundings (which keeps
    the side lobes of a strong peak out) and no lower than ``min_relative_db``
    under the strongest peak.  A peak is no mode, and gets no band, when it
    sits on an electrical line (``lines`` and their harmonics, within
    max(0.15 Hz, 0.4 %)) or, with ``before``, when it is already a narrow
    peak of the pre-passage record as strong as in the free decay.  No band
    reaches over such a line: its edge stops halfway between the peak and the
    line, or just beyond the line when it is within 20 % of the peak.

    Parameters
    ----------
    decay : Record
        The free decay (all channels).
    n_modes : int, optional
        Keep the ``n_modes`` strongest peaks (default: every peak found).
    fmin, fmax : float
        Search range, Hz (default ``fmax = 0.8 fs / 2``).
    width : float
        Half-width of a band relative to its peak frequency; a band ends halfway
        to a neighbouring peak.
    min_snr_db, min_prominence_db, min_relative_db : float
        Peak thresholds, dB.
    lines : sequence of float
        Base frequencies of electrical lines, Hz (default 16.7, 50, 60; ``()``
        for none).
    before : Record, optional
        The record before the train arrived (same channels).
    notes : list, optional
        Receives one message per peak left out.
    min_separation : float
        Peaks closer than this, Hz, count as one (the stronger).

    Returns
    -------
    list of (low, high)
        Bands in Hz, by ascending frequency (empty when every peak was left out).
    """
    from scipy.signal import find_peaks

    fmax = 0.8 * decay.fs / 2 if fmax is None else check_positive(fmax, "fmax")
    fmin = check_positive(fmin, "fmin")
    notes = [] if notes is None else notes
    f, p = _spectrum(decay)
    sel = (f >= fmin) & (f <= fmax)
    if not sel.any() or p[sel].max() <= 0:
        raise ValueError(f"the free decay has no energy between fmin={fmin:g} and fmax={fmax:g} Hz")
    level = 10 * np.log10(np.maximum(p, p[sel].max() * 1e-30) / p[sel].max())
    floor = float(np.median(level[sel]))
    level = np.where(sel, level, level[sel].min())
    # peaks closer than min_separation are one (a line's or a short decay's spectral ripple)
    dist = max(1, int(round(min_separation / (f[1] - f[0]))))
    idx, _ = find_peaks(level, height=max(floor + min_snr_db, -abs(min_relative_db)),
                        prominence=min_prominence_db, distance=dist)
    if idx.size == 0:
        raise ValueError(f"no spectral peak stands {min_snr_db:g} dB above the noise floor of the "
                         f"free decay between {fmin:g} and {fmax:g} Hz; give the band explicitly")
    line_f = electrical_lines(decay.fs / 2, lines) if lines else np.zeros(0)
    keep, seen = [], []
    for i in idx:
        fc = f[i]
        if line_f.size:
            j = int(np.argmin(np.abs(line_f - fc)))
            if abs(line_f[j] - fc) <= _line_tolerance(line_f[j]):
                notes.append(f"peak at {fc:.2f} Hz skipped: on the electrical line "
                             f"{line_f[j]:.2f} Hz")
                seen.append(fc)
                continue
        keep.append(i)
    idx = np.asarray(keep, dtype=int)
    if before is not None and idx.size:
        rel = _present_before(before, decay, f[idx])
        for i, r in zip(idx, rel):
            if r is not None:
                notes.append(f"peak at {f[i]:.2f} Hz skipped: a narrow line already present "
                             f"before the train ({10 * np.log10(r):+.0f} dB against the free "
                             "decay), not excited by it")
        seen.extend(f[i] for i, r in zip(idx, rel) if r is not None)
        idx = np.asarray([i for i, r in zip(idx, rel) if r is None], dtype=int)
    if n_modes is not None and idx.size:
        n_modes = check_positive_int(n_modes, "n_modes")
        idx = idx[np.argsort(level[idx])[::-1][:n_modes]]
    fp = np.sort(f[idx])
    bands = []
    for i, fc in enumerate(fp):
        lo = fc * (1 - width)
        hi = fc * (1 + width)
        if i > 0:
            lo = max(lo, 0.5 * (fp[i - 1] + fc))
        if i < fp.size - 1:
            hi = min(hi, 0.5 * (fc + fp[i + 1]))
        # a line seen in the spectrum stays out of the band: the band edge (where the
        # type II filter reaches its stop-band attenuation) lies just beyond the line
        # (halfway to it when the line is further than a tenth of the peak frequency)
        lf = np.asarray(seen, dtype=np.float64)
        below, above = lf[lf < fc], lf[lf > fc]
        if below.size:
            lb = below.max()
            edge = 0.5 * (lb + fc) if fc - lb > 0.2 * fc else \
                lb + min(_line_tolerance(lb), 0.25 * (fc - lb))
            lo = max(lo, edge)
        if above.size:
            la = above.min()
            edge = 0.5 * (la + fc) if la - fc > 0.2 * fc else \
                la - min(_line_tolerance(la), 0.25 * (la - fc))
            hi = min(hi, edge)
        bands.append((float(max(lo, 0.5 * fmin)), float(min(hi, 0.95 * decay.fs / 2))))
    return bands


@dataclass(frozen=True, eq=False)
class PassageDamping:
    """What the damping of one passage rests on.

    Attributes
    ----------
    segments : PassageSegments or None
        The phases of the raw record (None when the segmentation failed).
    bands : list of (float, float)
        The band of each fit, Hz (one entry per estimate).
    estimates : list of DampingEstimate
        One fit per band (and per method with ``method='all'``), each with
        its quality flag and uncertainty.
    decays : list of Record
        The band-filtered free decay each fit was made on.
    name : str
        File or label of the passage.
    speed : float or None
        m/s.
    peak_acceleration : float
        Largest ``abs(value - offset)`` of the raw record over the channels used, in
        the record's units (m/s^2); the offset of each channel is the mean
        before the train (or the median of the whole record without an
        approach), so that a sensor's DC offset (gravity of a MEMS sensor) is
        not counted.
    notes : list of str
        What was skipped or left out, and why (bands, channels).
    error : str or None
        Why the passage gave no damping at all (``estimates`` is then empty).
    excluded : tuple of str
        Channels left out of the fits (flagged by :meth:`Record.quality`).
    """

    segments: PassageSegments | None
    bands: list
    estimates: list
    decays: list
    name: str = ""
    speed: float | None = None
    peak_acceleration: float = float("nan")
    meta: Mapping = field(default_factory=dict)
    notes: tuple = ()
    error: str | None = None
    excluded: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))
        object.__setattr__(self, "notes", tuple(self.notes))
        object.__setattr__(self, "excluded", tuple(self.excluded))

    @property
    def ok(self) -> bool:
        """True when at least one band was fitted."""
        return self.error is None and bool(self.estimates)

    def to_dataframe(self):
        """One row per fitted mode (and method), or one row with ``error`` when none."""
        import pandas as pd

        seg = self.segments
        t_free = seg.t_free if seg is not None else np.nan
        t_end = seg.t_end if seg is not None else np.nan
        common = {"file": self.name, "speed": self.speed,
                  "peak_acceleration": self.peak_acceleration}
        notes = "; ".join(self.notes)
        excluded = ",".join(self.excluded)
        rows = []
        starts = list(self.meta.get("t_fit", [])) or [t_free] * len(self.bands)
        spreads = list(self.meta.get("method_spread", [])) or [np.nan] * len(self.bands)
        for band, est, t_fit, spread in zip(self.bands, self.estimates, starts, spreads):
            for k in range(est.n_components):
                c = int(np.argmax(est.amplitude[:, k]))
                rows.append({**common,
                             "frequency_hz": float(est.frequency_hz[k]),
                             "damping_ratio": float(est.damping_ratio[k]),
                             "frequency_std": float(est.frequency_std[k]),
                             "damping_std": float(est.damping_std[k]),
                             "quality": est.quality, "reasons": "; ".join(est.reasons),
                             "method": est.method, "method_spread": spread,
                             "band_low": band[0], "band_high": band[1],
                             "channel": est.channels[c], "amplitude": float(est.amplitude[c, k]),
                             "residual": est.residual, "n_fits": est.meta.get("n_fits", 1),
                             "uncertainty": est.meta.get("uncertainty", "none"),
                             "t_free": t_free, "t_fit": t_fit, "t_end": t_end,
                             "excluded_channels": excluded, "notes": notes, "error": ""})
        if not rows:
            rows.append({**common, "frequency_hz": np.nan, "damping_ratio": np.nan,
                         "frequency_std": np.nan, "damping_std": np.nan, "quality": "bad",
                         "reasons": self.error or notes or "no band was fitted",
                         "method": self.meta.get("method", ""), "method_spread": np.nan,
                         "band_low": np.nan, "band_high": np.nan, "channel": "",
                         "amplitude": np.nan, "residual": np.nan, "n_fits": 0,
                         "uncertainty": "none",
                         "t_free": t_free, "t_fit": np.nan, "t_end": t_end,
                         "excluded_channels": excluded, "notes": notes,
                         "error": self.error or notes or "no band was fitted"})
        df = pd.DataFrame(rows)
        df = df.sort_values("frequency_hz", kind="stable").reset_index(drop=True)
        return df


def _fit(method, decay, band, n_modes, options):
    if method == "prony":
        return prony(decay, band=band, n_modes=n_modes, **options)
    if method == "matrix_pencil":
        return matrix_pencil(decay, band=band, n_modes=n_modes, **options)
    if method == "era":
        from .era import era_decay

        return era_decay(decay, band=band, n_modes=n_modes, **options)
    if n_modes not in (None, 1):
        raise ValueError(f"method='log_decrement' fits one mode per band, got n_modes={n_modes}")
    return log_decrement(decay, band=band, **options)


def _offsets(record: Record, seg: PassageSegments | None) -> np.ndarray:
    x = np.asarray(record.data)
    if seg is not None and seg.approach is not None and seg.approach.duration >= 0.5:
        return np.asarray(seg.approach.data).mean(axis=1)
    return np.median(x, axis=1)


def passage_damping(passage, *, band=None, n_modes: int | None = None, method: str = "prony",
                    t_entry: float | None = None, t_exit: float | None = None,
                    speed: float | None = None, span: float | None = None,
                    train_length: float | None = None, margin: float = 0.0,
                    free_decay: bool = False,
                    filter_order: int = 6, filter_rs: float = 40.0, min_free: float = 1.0,
                    min_band_energy: float = 1e-4, name: str | None = None,
                    start_check="auto", start_step: float = 0.25, start_steps: int = 4,
                    modes=None, lines=LINE_FREQUENCIES, exclude_flagged: bool = True,
                    uncertainty: bool = True, disagreement: float = 0.30,
                    on_error: str = "raise", **fit_options) -> PassageDamping:
    """Damping of the modes in the free decay of one passage, each fit rated.

    Parameters
    ----------
    passage : Record or PassageSegments
        The passage record (segmented here with the time options) or its
        segments.
    band : (float, float), optional
        One band, Hz, holding ``n_modes`` modes (default 1), fitted jointly.
        Default: a band around each spectral peak of the free decay
        (:func:`auto_bands`, the ``n_modes`` strongest when given), one mode
        each; peaks on electrical lines or already present before the train
        get no band, and a band whose fit fails or gives zeta < 0.05 % is
        skipped with a note.
    n_modes : int, optional
    method : {'prony', 'matrix_pencil', 'era', 'log_decrement', 'all'}
        'all' fits every band with every method; where the methods' damping
        ratios spread by more than ``disagreement`` (range over median) each
        fit of the band not already 'bad' is downgraded to 'uncertain'.
    t_entry, t_exit, speed, span, train_length, margin, min_free, free_decay
        See :func:`oma.signal.segment_passage` (``t_exit=0`` or
        ``free_decay=True``: a pure free decay from the first sample).
    filter_order, filter_rs
        Chebyshev type II band-pass applied to the whole record before the
        free decay is cut: order and stop-band attenuation, dB.
    min_band_energy : float
        A band holding less than this fraction of the free decay's power has
        no mode to fit.
    name : str, optional
        Label for the table (default ``record.meta['file']`` if set).
    start_check : 'auto' or bool
        Guard against forced vibration left at the start of the free decay: the
        fit is repeated from starts ``start_step`` s apart (at most
        ``start_steps`` later) until two consecutive starts agree (damping
        within 10 %, frequency within 0.5 %); the earlier of the two is kept, or
        the latest start when none agree.  'auto' does this when the free
        decay was found from the envelope or is a pure free decay.  The start
        used is the ``t_fit`` column of the table.
    modes : ModalSet or sequence of float, optional
        Identified modes: a fit further than 3 % from all of them is 'uncertain'.
    lines : sequence of float
        Electrical line frequencies kept out of the automatic bands (with harmonics).
    exclude_flagged : bool
        Leave channels flagged by :meth:`Record.quality` (dead, clipped,
        spikes, ...) out of the fits, with a note.
    uncertainty : bool
        Refit from later starts and on single channels for the standard
        deviations (see :func:`oma.damping.rate_fit`).
    on_error : {'raise', 'record'}
        'record': a passage that gives no damping returns a PassageDamping
        with ``error`` set (and no estimates) instead of raising.
    **fit_options
        Passed to the fit (e.g. ``refine=True``, ``extra=8``).

    Returns
    -------
    PassageDamping
    """
    on_error = check_option(on_error, ("raise", "record"), "on_error")
    method = check_option(method, METHODS + ("all",), "method")
    label = name
    try:
        return _passage_damping(passage, band, n_modes, method, t_entry, t_exit, speed, span,
                                train_length, margin, free_decay, filter_order, filter_rs,
                                min_free, min_band_energy, name, start_check, start_step,
                                start_steps, modes, lines, exclude_flagged, uncertainty,
                                disagreement, fit_options)
    except (ValueError, KeyError, np.linalg.LinAlgError) as exc:
        if on_error == "raise":
            raise
        rec = passage.record if isinstance(passage, PassageSegments) else passage
        if label is None and isinstance(rec, Record):
            label = str(rec.meta.get("file", rec.meta.get("name", "")))
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        return PassageDamping(passage if isinstance(passage, PassageSegments) else None,
                              [], [], [], label or "", speed, float("nan"),
                              {"method": method}, (), str(msg))


def _passage_damping(passage, band, n_modes, method, t_entry, t_exit, speed, span,
                     train_length, margin, free_decay, filter_order, filter_rs, min_free,
                     min_band_energy, name, start_check, start_step, start_steps, modes, lines,
                     exclude_flagged, uncertainty, disagreement, fit_options):
    if isinstance(passage, PassageSegments):
        seg = passage
    elif isinstance(passage, Record):
        seg = None
    else:
        raise TypeError(f"passage must be a Record or PassageSegments, got "
                        f"{type(passage).__name__}")
    record = seg.record if seg is not None else passage
    notes, excluded, spike_kept = [], [], []
    if exclude_flagged:
        q = record.quality()
        flagged = [c for c in q.channels() if c in record.channels]
        kinds = {}
        for fl in q:
            kinds.setdefault(fl.channel, set()).add(fl.kind)
        if flagged and all(c in flagged for c in record.channels):
            # spikes alone are isolated samples: rather than nothing, fit those channels
            spiky = [c for c in flagged if kinds.get(c) == {"spike"}]
            if spiky:
                notes.append("every channel is flagged; kept those flagged only for spikes: "
                             + ", ".join(spiky))
                spike_kept.extend(spiky)
                flagged = [c for c in flagged if c not in spiky]
        if flagged:
            kept = [c for c in record.channels if c not in flagged]
            if not kept:
                raise ValueError(f"every channel is flagged by the record's quality check "
                                 f"({'; '.join(str(f) for f in q)}); nothing to fit (repair "
                                 "the record, or keep the flagged channels)")
            notes.append("left out of the fits: " + ", ".join(
                f"{c} ({', '.join(sorted(kinds.get(c, {'flagged'})))})" for c in flagged))
            excluded = flagged
            record = record.select(channels=kept)
            if seg is not None:
                seg = seg.cut(record)
    units = list(record.units)
    if len(set(units)) > 1:
        # one fit, one physical quantity: accelerations when there are any
        acc = [c for c, u in zip(record.channels, units) if u in ("m/s^2", "m/s2", "g")]
        if not acc:
            common = max(set(units), key=units.count)
            acc = [c for c, u in zip(record.channels, units) if u == common]
        other = [c for c in record.channels if c not in acc]
        notes.append("channels in other units than the fitted ones left out: "
                     + ", ".join(f"{c} ({u})" for c, u in zip(record.channels, units)
                                 if c in other))
        excluded = list(excluded) + other
        record = record.select(channels=acc)
        if seg is not None:
            seg = seg.cut(record)
    if seg is None:
        seg = segment_passage(record, t_entry=t_entry, t_exit=t_exit, speed=speed, span=span,
                              train_length=train_length, margin=margin, min_free=min_free,
                              free_decay=free_decay)
    free_raw = seg.free
    auto = band is None
    if not auto:
        bands = [check_range(band, "band", low=0.0, high=record.fs / 2)]
        per_band = n_modes if n_modes is not None else 1
    else:
        bands = auto_bands(free_raw, n_modes=n_modes, lines=lines, before=seg.approach,
                           notes=notes)
        per_band = 1
        if not bands:
            raise ValueError("no band left for a fit: " + "; ".join(notes))
    if start_check == "auto":
        check = seg.method in ("envelope", "free_decay")
    else:
        check = bool(start_check)
    methods = METHODS if method == "all" else (method,)
    if method == "all" and per_band > 1:
        methods = tuple(m for m in methods if m != "log_decrement")
        notes.append(f"log_decrement left out: it fits one mode per band, not {per_band}")
    out_bands, estimates, decays, fit_starts, spreads = [], [], [], [], []
    for b in bands:
        frac = band_energy_fraction(free_raw, b)
        where = f"band {b[0]:.2f}-{b[1]:.2f} Hz"
        if frac < min_band_energy:
            msg = (f"band=({b[0]:g}, {b[1]:g}) Hz holds {frac:.2e} of the free decay's "
                   f"power, below min_band_energy={min_band_energy:g}: there is no "
                   "mode to fit there; choose a band around a spectral peak")
            if not auto:
                raise ValueError(msg)
            notes.append(f"{where} skipped: {msg}")
            continue
        filt = chebyshev(record, btype="bandpass", cutoff=b, order=filter_order, kind=2,
                         rs=filter_rs)
        got = []
        for m in methods:
            try:
                est, decay, t_fit = _stable_fit(m, filt, seg, b, per_band, dict(fit_options),
                                                check, start_step, start_steps, min_free)
            except ValueError as exc:
                if not auto and len(methods) == 1:
                    raise
                notes.append(f"{where} ({m}) skipped: {exc}")
                continue
            if auto and np.any(est.damping_ratio < 5e-4):
                notes.append(f"{where} ({m}) skipped: zeta = "
                             f"{100 * float(est.damping_ratio.min()):.3g} % at "
                             f"{float(est.frequency_hz[0]):.2f} Hz, below 0.05 %: an "
                             "electrical line or a machine, not a structural mode")
                continue
            later, single = [], []
            if uncertainty:
                from .trust import fit_spread

                def refit(r, m=m):
                    return _fit(m, r, b, per_band, dict(fit_options))
                later, single = fit_spread(refit, filt, t_fit, seg.t_end, est,
                                           step=start_step, min_duration=min_free)
            from .trust import rate_fit

            est = rate_fit(est, decay, modes=modes, later=later, single=single,
                           require_spread=uncertainty)
            if spike_kept and est.quality == "good":
                est = est.with_quality("uncertain", (f"fitted on channels the quality check "
                                                     f"flags for spikes ({', '.join(spike_kept)})",))
            got.append((est, decay, t_fit))
        spread = np.nan
        if len(got) > 1:
            z = np.array([e.damping_ratio[0] for e, _, _ in got])
            if z.size >= 2:
                spread = float((z.max() - z.min()) / np.median(z))
                if spread > disagreement:
                    text = ", ".join(f"{e.method} {100 * e.damping_ratio[0]:.2f} %"
                                     for e, _, _ in got)
                    got = [(e.with_quality("bad" if e.quality == "bad" else "uncertain",
                                           e.reasons + (f"the methods disagree ({text}): "
                                                        f"spread {100 * spread:.0f} % > "
                                                        f"{100 * disagreement:.0f} %",)),
                            d, t) for e, d, t in got]
        for e, d, t in got:
            out_bands.append(b)
            estimates.append(e)
            decays.append(d)
            fit_starts.append(t)
            spreads.append(spread)
    if not estimates:
        raise ValueError("no band gave a fit: " + "; ".join(notes))
    label = name if name is not None else str(record.meta.get("file", record.meta.get("name", "")))
    spd = seg.speed if seg.speed is not None else speed
    if spd is None and "speed" in record.meta:
        spd = float(record.meta["speed"])
    off = _offsets(record, seg)
    peak = float(np.max(np.abs(np.asarray(record.data) - off[:, None])))
    return PassageDamping(seg, out_bands, estimates, decays, label, spd, peak,
                          {"method": method, "filter_order": filter_order,
                           "filter_rs": filter_rs, "t_fit": fit_starts, "start_check": check,
                           "method_spread": spreads, "offsets": off.tolist()},
                          notes, None, excluded)


def _agree(a, b, tol_z=0.10, tol_f=0.005) -> bool:
    if a.n_components != b.n_components:
        return False
    return bool(np.all(np.abs(a.damping_ratio / b.damping_ratio - 1) < tol_z)
                and np.all(np.abs(a.frequency_hz / b.frequency_hz - 1) < tol_f))


def _stable_fit(method, filt, seg, band, n_modes, options, check, step, n_steps, min_free):
    """Fit the band's free decay; with ``check``, move the start until the fit is stable.

    A decay that starts at the beginning of the record starts after the band filter's
    settling time instead (1.5 / bandwidth s): the zero-phase filter's start-up
    transient would otherwise be fitted as part of the decay.
    """
    settle = 1.5 / (band[1] - band[0])
    t_start = max(seg.t_free, settle) if seg.t_free < settle else seg.t_free
    if seg.t_end - t_start < min_free:
        t_start = seg.t_free
    first = seg.cut(filt).free if t_start == seg.t_free else \
        filt.select(time=(t_start, seg.t_end))
    est = _fit(method, first, band, n_modes, dict(options))
    if not check:
        return est, first, t_start
    fits = [(est, first, t_start)]
    for k in range(1, int(n_steps) + 1):
        t0 = t_start + k * float(step)
        if seg.t_end - t0 < min_free:
            break
        dec = filt.select(time=(t0, seg.t_end))
        try:
            e = _fit(method, dec, band, n_modes, dict(options))
        except ValueError:
            break                      # the mode has died out: keep what we have
        fits.append((e, dec, t0))
        if _agree(fits[-2][0], e):
            return fits[-2]
    return fits[-1]


def _number_modes(freqs: np.ndarray, tol: float = 0.08) -> np.ndarray:
    """Mode number (1, 2, ...) by grouping frequencies closer than ``tol`` (relative)."""
    order = np.argsort(freqs)
    num = np.zeros(freqs.size, dtype=int)
    k = 0
    prev = None
    for i in order:
        if prev is None or freqs[i] > prev * (1 + tol):
            k += 1
        num[i] = k
        prev = freqs[i]
    return num


def damping_table(passages: Sequence, *, names: Sequence[str] | None = None,
                  speeds: Sequence[float] | None = None, with_mean: bool = True,
                  mode_tolerance: float = 0.08, passage_options: Sequence | None = None,
                  on_error: str = "record", **options):
    """Damping per passage and mode, plus the mean per mode.

    Parameters
    ----------
    passages : sequence of Record, PassageSegments, PassageDamping or path
        Records and segments are analysed with :func:`passage_damping` and
        ``options``; a path is read with :func:`oma.io.read` first (its name
        labels the rows).
    names, speeds : sequence, optional
        Label (file) and speed (m/s) of each passage, overriding what the
        records carry.
    with_mean : bool
        Append one row per mode (and method) with ``passage='mean'``: the mean
        frequency and damping over the passages whose fit is not 'bad', with
        their standard deviations (``frequency_std``, ``damping_std``) and the
        count ``n``; its ``quality`` is 'good' when every fit averaged is, else
        'uncertain' (and 'bad' when only bad fits exist, which are then averaged).
    mode_tolerance : float
        Estimates of different passages whose frequencies differ by less than
        this fraction are the same mode.
    passage_options : sequence of dict, optional
        Options of each passage (e.g. its ``t_entry``, ``speed``,
        ``train_length``), over ``options``.
    on_error : {'record', 'raise'}
        'record' (default): a passage that fails (unreadable, no free decay,
        no band fitted) gives one row with ``quality='bad'`` and the message
        in ``error``, and the other passages keep their damping.
    **options
        Passed to :func:`passage_damping` (band, n_modes, method, ...).

    Returns
    -------
    pandas.DataFrame
        Columns ``file, passage, speed, peak_acceleration, mode, frequency_hz,
        damping_ratio, method, frequency_std, damping_std, quality, reasons,
        error`` and more (band_low, band_high, channel, residual, t_free,
        t_fit, t_end, n_fits, uncertainty (what the standard deviations come from),
        method_spread, excluded_channels, notes, n).
    """
    import pandas as pd

    on_error = check_option(on_error, ("record", "raise"), "on_error")
    frames = []
    for i, p in enumerate(passages):
        kw = dict(options)
        if passage_options is not None:
            kw.update(passage_options[i] or {})
        if names is not None:
            kw["name"] = names[i]
        if speeds is not None and not isinstance(p, PassageDamping):
            kw["speed"] = speeds[i]
        try:
            if isinstance(p, (str, os.PathLike)):
                from ..io import read

                kw.setdefault("name", str(p))
                p = read(p)
            if isinstance(p, PassageDamping):
                res = p
            else:
                kw["on_error"] = on_error if on_error == "raise" else "record"
                res = passage_damping(p, **kw)
        except Exception as exc:                     # noqa: BLE001 - one passage, one row
            if on_error == "raise":
                raise
            res = PassageDamping(None, [], [], [], str(kw.get("name", p)), kw.get("speed"),
                                 float("nan"), {"method": kw.get("method", "prony")}, (),
                                 f"{type(exc).__name__}: {exc}")
        df = res.to_dataframe()
        if names is not None:
            df["file"] = names[i]
        if speeds is not None:
            df["speed"] = speeds[i]
        df.insert(1, "passage", i + 1)
        frames.append(df)
    if not frames:
        raise ValueError("damping_table needs at least one passage")
    table = pd.concat(frames, ignore_index=True)
    freqs = table["frequency_hz"].to_numpy(dtype=float)
    num = np.zeros(freqs.size, dtype=float)
    fin = np.isfinite(freqs)
    if fin.any():
        num[fin] = _number_modes(freqs[fin], mode_tolerance)
    num[~fin] = np.nan
    table.insert(4, "mode", pd.array(np.where(fin, num, 0).astype(int), dtype="Int64"))
    table.loc[~fin, "mode"] = pd.NA
    cols = ["file", "passage", "speed", "peak_acceleration", "mode", "frequency_hz",
            "damping_ratio", "method", "frequency_std", "damping_std", "quality", "reasons",
            "error"]
    table = table[cols + [c for c in table.columns if c not in cols]]
    table = table.sort_values(["passage", "mode"], kind="stable").reset_index(drop=True)
    if with_mean:
        fitted = table[table["mode"].notna()]
        rows = []
        for (mode, meth), g in fitted.groupby(["mode", "method"], sort=True):
            use = g[g["quality"] != "bad"]
            q = "good" if len(use) and (use["quality"] == "good").all() else "uncertain"
            if not len(use):
                use, q = g, "bad"
            rows.append({"file": "mean", "passage": "mean", "speed": np.nan,
                         "peak_acceleration": np.nan, "mode": mode,
                         "frequency_hz": use["frequency_hz"].mean(),
                         "damping_ratio": use["damping_ratio"].mean(), "method": meth,
                         "frequency_std": use["frequency_hz"].std(ddof=1),
                         "damping_std": use["damping_ratio"].std(ddof=1), "quality": q,
                         "reasons": "" if q == "good" else
                         f"{len(g) - len(use) if q != 'bad' else len(g)} bad and "
                         f"{int((use['quality'] == 'uncertain').sum())} uncertain fit(s)",
                         "error": "", "n": len(use)})
        if rows:
            mean = pd.DataFrame(rows)
            table = pd.concat([table.astype({"passage": object}), mean], ignore_index=True)
    table.attrs["results"] = None  # results are not carried: DataFrame attrs must stay light
    return table
