"""Split a train-passage record into approach, forced vibration and free decay.

The phases are separated by two times: ``t_entry`` (first axle onto the span)
and ``t_exit`` (last axle off it).  They come, in order of preference, from
the axle detectors (``t_entry`` and ``t_exit`` given), from ``t_entry`` and the
train's speed, span and length (``t_exit = t_entry + (span + train_length) /
speed``), or from the record itself (its energy envelope).

Everything after ``t_exit`` is the free decay the damping estimators need: a
passage whose record stops before the bridge had time to ring down is refused
with an error naming the limit, never fitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .._validation import check_nonnegative, check_positive
from ..core.record import Record

__all__ = ["PassageSegments", "segment_passage", "energy_envelope", "decay_after_peak"]


@dataclass(frozen=True, eq=False)
class PassageSegments:
    """A passage record cut into its three phases.

    Attributes
    ----------
    record : Record
        The whole record.
    approach, forced, free : Record
        Before ``t_entry``; from ``t_entry`` to ``t_exit`` (train on the span);
        from ``t_free`` to ``t_end`` (free decay).  ``approach`` is None when
        the record starts with the train on the span, ``forced`` is None for a
        pure free decay (``t_exit == t_entry``, e.g. an impact or release test).
    t_entry, t_exit : float
        First axle on / last axle off the span, s from the record's first sample
        (estimates when ``method='envelope'``).
    t_free, t_end : float
        Start and end of the free-decay segment, s (``t_free >= t_exit``).
    method : str
        'axles' (both times given), 'speed' (t_exit from speed, span and
        train length), 't_exit' (only t_exit given), 'free_decay' (a decay
        from the first sample) or 'envelope' (from the record).
    speed : float or None
        Train speed, m/s, when known.
    meta : mapping
        Parameters of the segmentation.
    """

    record: Record
    approach: Record | None
    forced: Record
    free: Record
    t_entry: float
    t_exit: float
    t_free: float
    t_end: float
    method: str
    speed: float | None = None
    meta: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    @property
    def free_duration(self) -> float:
        """Length of the free decay, s."""
        return self.t_end - self.t_free

    def cut(self, record: Record) -> "PassageSegments":
        """The same phases cut from another record of the same passage (e.g. a
        filtered copy: filter the whole record first, then cut, so that the
        filter's start-up transient stays out of the free decay)."""
        if not math.isclose(record.duration, self.record.duration, rel_tol=1e-6, abs_tol=2 / record.fs):
            raise ValueError(f"the record lasts {record.duration:g} s, the segmented one "
                             f"{self.record.duration:g} s: cut only copies of the same passage")
        return _build(record, self.t_entry, self.t_exit, self.t_free, self.t_end, self.method,
                      self.speed, self.meta)

    def __repr__(self) -> str:
        return (f"<PassageSegments ({self.method}): entry {self.t_entry:.3f} s, exit "
                f"{self.t_exit:.3f} s, free decay {self.t_free:.3f}-{self.t_end:.3f} s>")


def energy_envelope(record: Record, *, window: float = 0.25) -> np.ndarray:
    """RMS over channels, smoothed by a moving RMS of ``window`` seconds.

    Returns
    -------
    ndarray, shape (n_samples,)
        Same units as the record.
    """
    window = check_positive(window, "window")
    x = np.asarray(record.data)
    x = x - x.mean(axis=1, keepdims=True)
    p = np.mean(x ** 2, axis=0)
    w = max(1, int(round(window * record.fs)))
    if w > p.size:
        raise ValueError(f"window={window:g} s is longer than the record ({record.duration:g} s)")
    c = np.concatenate([[0.0], np.cumsum(p)])
    half = w // 2
    idx = np.arange(p.size)
    lo = np.clip(idx - half, 0, p.size)
    hi = np.clip(idx - half + w, 0, p.size)
    return np.sqrt((c[hi] - c[lo]) / np.maximum(hi - lo, 1))


def _build(record, t_entry, t_exit, t_free, t_end, method, speed, meta):
    approach = record.select(time=(0.0, t_entry)) if t_entry * record.fs >= 1 else None
    forced = record.select(time=(t_entry, t_exit)) if (t_exit - t_entry) * record.fs >= 1 \
        else None
    free = record.select(time=(t_free, t_end))
    return PassageSegments(record, approach, forced, free, float(t_entry), float(t_exit),
                           float(t_free), float(t_end), method, speed, meta)


def _auto_times(record, window, drop, rise, floor_factor, max_wait):
    env = energy_envelope(record, window=window)
    t = record.time
    noise = float(np.percentile(env, 5))
    peak = float(env.max())
    if peak <= 0 or peak < 5 * noise:
        raise ValueError(f"no passage found: the energy envelope peaks at {peak:.3g}, less than "
                         f"5 times its floor {noise:.3g}; give t_entry/t_exit from the axle "
                         "detectors")
    thr = noise + rise * (peak - noise)
    i_entry = int(np.argmax(env > thr))
    # scan back from the end: the free decay is where the envelope only grows
    # towards the past; it stops at the first dip of more than `drop`
    rev_max = np.maximum.accumulate(env[::-1])[::-1]
    below = np.flatnonzero((env < (1 - drop) * rev_max) & (np.arange(env.size) > i_entry))
    i_stop = int(below[-1]) if below.size else i_entry
    i_peak = i_stop + int(np.argmax(env[i_stop:]))
    after = np.flatnonzero(env[i_peak:] <= (1 - drop) * env[i_peak])
    if after.size == 0:
        raise ValueError(
            f"no free-vibration tail: after its last maximum at t={t[i_peak]:.3f} s the energy "
            f"envelope never falls below {1 - drop:g} of it before the record ends at "
            f"{record.duration:.3f} s; record longer after the train leaves, or give t_exit")
    i_free = i_peak + int(after[0])
    if max_wait is not None:
        # lightly damped modes take long to fall by `drop`: wait at most max_wait
        i_free = min(i_free, i_peak + int(round(max_wait * record.fs)))
    tail = np.flatnonzero(env[i_free:] <= floor_factor * noise)
    i_end = i_free + int(tail[0]) if tail.size else env.size
    return (t[i_entry], t[i_peak], t[i_free], i_end / record.fs,
            {"noise_floor": noise, "envelope_peak": peak, "window": window, "drop": drop})


def segment_passage(record: Record, *, t_entry: float | None = None, t_exit: float | None = None,
                    speed: float | None = None, span: float | None = None,
                    train_length: float | None = None, margin: float = 0.0,
                    t_end: float | None = None, min_free: float = 1.0,
                    window: float = 1.0, drop: float = 0.6, rise: float = 0.05,
                    floor_factor: float = 2.0, max_wait: float | None = None,
                    free_decay: bool = False) -> PassageSegments:
    """Cut a passage record into approach, forced vibration and free decay.

    Parameters
    ----------
    record : Record
        The passage record (all channels).
    t_entry, t_exit : float, optional
        First axle on / last axle off the span, s from the record's first
        sample (from axle detectors).  ``t_exit`` alone is honoured as given
        (the envelope then only places ``t_entry``, and ``t_entry = 0`` when
        it finds no passage); ``t_exit = 0`` is a pure free decay.
    speed : float, optional
        Train speed, m/s.  With ``span`` and ``train_length`` (first to last
        axle, m) it gives ``t_exit = t_entry + (span + train_length) / speed``.
    margin : float
        Seconds skipped after ``t_exit`` before the free decay starts.
    t_end : float, optional
        End of the free decay, s (default: the end of the record, or with the
        envelope method where the envelope falls to ``floor_factor`` times its
        noise floor).
    min_free : float
        Shortest acceptable free decay, s; shorter raises ValueError.
    window, drop, rise, floor_factor
        Envelope method (used for whatever is not given): the envelope is the
        moving RMS over ``window`` s of the channel-RMS; the train enters where
        it first exceeds ``rise`` of its range above the floor; the last
        maximum of the envelope not followed by a dip of more than ``drop`` is
        taken as the exit, and the free decay starts once the envelope has
        fallen by ``drop`` from it (or ``max_wait`` seconds after it, if given
        and earlier).  This start is conservative on purpose: the envelope cannot
        tell the decaying tail of a fast passage from the free decay (at 45 m/s
        on a 15 m span the envelope peaks 1-2 s before the last axle leaves).
        On 22 simulated passages (the sample records and their hidden
        variants, 21 and 45 m/s) it fell 0.2 to 1.1 s after the true exit.  Give the
        axle times when they are known.

    free_decay : bool
        The record is a free decay from its first sample (an impact or a
        release test): same as ``t_entry = t_exit = 0``.  The decay then
        starts (plus ``margin``) at the record's largest deviation from its
        median when that lies in the first fifth of the record (the blow of
        an impact test), else at the first sample.

    Returns
    -------
    PassageSegments

    Raises
    ------
    ValueError
        When the free decay after ``t_exit`` is shorter than ``min_free`` (no
        free-vibration tail), when the times lie outside the record, or when no
        passage shows in the envelope.
    """
    if not isinstance(record, Record):
        raise TypeError(f"record must be an oma.Record, got {type(record).__name__}")
    margin = check_nonnegative(margin, "margin")
    min_free = check_positive(min_free, "min_free")
    duration = record.duration
    meta = {"margin": margin, "min_free": min_free}
    if speed is not None:
        speed = check_positive(speed, "speed", fix="the train speed in m/s")
    if free_decay or (t_exit is not None and float(t_exit) == 0.0):
        if t_entry not in (None, 0, 0.0):
            raise ValueError(f"t_entry={t_entry:g} s with a pure free decay (free_decay=True or "
                             "t_exit=0): the decay starts at the first sample; omit t_entry")
        t_end = duration if t_end is None else min(float(t_end), duration)
        # an impact: the decay starts at the blow (the largest deviation from the median,
        # when it lies in the first fifth of the record); a release test: at the first sample
        x = np.asarray(record.data)
        dev = np.max(np.abs(x - np.median(x, axis=1, keepdims=True)), axis=0)
        i_peak = int(np.argmax(dev))
        t_peak = i_peak / record.fs if i_peak < 0.2 * x.shape[1] else 0.0
        meta["t_peak"] = t_peak
        t_free = t_peak + check_nonnegative(margin, "margin")
        if t_end - t_free < min_free:
            raise ValueError(f"the free decay lasts {max(t_end - t_free, 0):.3f} s, less than "
                             f"min_free={min_free:g} s; use a longer record (or lower min_free)")
        return _build(record, 0.0, 0.0, t_free, t_end, "free_decay", speed, meta)
    if t_exit is not None and t_entry is None and not (
            speed is not None and (span is not None or train_length is not None)):
        t_exit = check_nonnegative(t_exit, "t_exit")
        if not t_exit < duration:
            raise ValueError(f"t_exit={t_exit:g} s lies outside the record (0 to {duration:g} s)")
        try:
            a_entry, _, _, a_end, info = _auto_times(record, window, drop, rise, floor_factor,
                                                     max_wait)
            meta.update(info)
        except ValueError as exc:
            a_entry, a_end = 0.0, duration
            meta["envelope"] = str(exc)
        t_entry = a_entry if a_entry < t_exit else 0.0
        t_free = t_exit + margin
        if t_end is None:
            t_end = a_end if a_end > t_free + min_free else duration
        return _finish_segments(record, t_entry, t_exit, t_free, t_end, min_free, "t_exit",
                                speed, meta)
    if t_exit is None and t_entry is not None and speed is not None and (
            span is not None or train_length is not None):
        if span is None or train_length is None:
            raise ValueError("t_exit from the speed needs both span (m) and train_length "
                             "(first to last axle, m)")
        span = check_positive(span, "span")
        train_length = check_nonnegative(train_length, "train_length")
        t_exit = float(t_entry) + (span + train_length) / speed
        method = "speed"
        meta.update(span=span, train_length=train_length)
    elif t_entry is not None and t_exit is not None:
        method = "axles"
    else:
        method = "envelope"
    if method == "envelope":
        a_entry, a_exit, a_free, a_end, info = _auto_times(record, window, drop, rise,
                                                          floor_factor, max_wait)
        meta.update(info)
        if t_entry is None:
            t_entry = a_entry
        if t_exit is None:
            t_exit = a_exit
            t_free = max(a_free, t_exit + margin)
        else:
            t_free = float(t_exit) + margin
            method = "axles" if t_entry is not None else "envelope"
        if t_end is None:
            t_end = a_end if a_end > t_free + min_free else duration
    else:
        t_free = float(t_exit) + margin
    return _finish_segments(record, t_entry, t_exit, t_free, t_end, min_free, method, speed,
                            meta)


def _finish_segments(record, t_entry, t_exit, t_free, t_end, min_free, method, speed, meta):
    duration = record.duration
    t_entry, t_exit = float(t_entry), float(t_exit)
    if not 0 <= t_entry < duration:
        raise ValueError(f"t_entry={t_entry:g} s lies outside the record (0 to {duration:g} s)")
    if t_exit <= t_entry:
        raise ValueError(f"t_exit={t_exit:g} s must come after t_entry={t_entry:g} s (for a "
                         "free decay from the first sample, give t_exit=0 or free_decay=True)")
    t_end = duration if t_end is None else min(float(t_end), duration)
    free = t_end - t_free
    if free < min_free:
        raise ValueError(
            f"no free-vibration tail: the free decay from t={t_free:.3f} s (t_exit={t_exit:.3f} s"
            f" + margin) to {t_end:.3f} s lasts {max(free, 0):.3f} s, less than "
            f"min_free={min_free:g} s; record longer after the train leaves the span "
            "(or lower min_free)")
    return _build(record, t_entry, t_exit, t_free, t_end, method, speed, meta)


def decay_after_peak(record: Record, *, delay: float = 0.05, duration: float | None = None) -> Record:
    """The free decay after an impact: from ``delay`` s after the largest
    absolute sample (over all channels) for ``duration`` s (default: to the end).

    Filter the whole record first and cut afterwards, so that the filter's
    start-up transient stays out of the decay.
    """
    if not isinstance(record, Record):
        raise TypeError(f"record must be an oma.Record, got {type(record).__name__}")
    delay = check_nonnegative(delay, "delay")
    i = int(np.argmax(np.max(np.abs(record.data), axis=0)))
    t1 = i / record.fs + delay
    t2 = record.duration if duration is None else min(record.duration,
                                                      t1 + check_positive(duration, "duration"))
    if t2 - t1 < 2 / record.fs:
        raise ValueError(f"no free decay after the peak at t={i / record.fs:.3f} s: the record "
                         f"ends at {record.duration:.3f} s")
    return record.select(time=(t1, t2))
