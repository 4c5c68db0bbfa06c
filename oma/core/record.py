"""The Record: simultaneously sampled channels with their units and sensor positions."""

from __future__ import annotations

import datetime as _dt
import math
from types import MappingProxyType
from typing import Iterable, Mapping, Sequence

import numpy as np

from .quality import QualityReport, assess_quality

__all__ = ["Record", "join"]

_DIRECTIONS = ("x", "y", "z", "")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a


class Record:
    """Channels sampled together at one rate: the value every reader returns.

    A Record is immutable: processing returns a new Record (:meth:`with_data`,
    :meth:`select`) with the same metadata.  Simulated and measured signals use
    the same class, so they can be compared channel by channel.

    Parameters
    ----------
    data : array_like, shape (n_channels, n_samples)
        Values in SI units (m/s^2 for accelerations).  A 1-D array is one channel.
    fs : float
        Sampling rate, Hz (> 0).
    channels : sequence of str, optional
        Unique channel names; default ``'ch0'``, ``'ch1'``, ...
    units : str or sequence of str, optional
        SI unit of each channel, default ``'m/s^2'``.  Readers convert to SI
        before building the Record.
    positions : array_like, shape (n_channels, 3), optional
        Sensor positions, m: x along the span from the entry abutment, y
        transverse (left positive looking along x+), z vertical (up).  Unknown
        coordinates are NaN.
    directions : str or sequence of str, optional
        Measuring direction of each channel: 'x', 'y', 'z' or '' (unknown).
        Default 'z'.
    t0 : datetime.datetime or float, optional
        Absolute start time of the first sample (a datetime), or an offset in
        seconds; None when unknown.
    meta : mapping, optional
        Carried along, never interpreted.
    provenance : sequence of mapping, optional
        Processing steps applied so far (filters, decimation, ...), oldest first.
    copy : bool, optional
        Default True: ``data`` is copied.  False takes over a C-contiguous
        float64 array without a copy (readers of large files); the caller must
        not change it afterwards.

    Examples
    --------
    >>> import numpy as np
    >>> rec = Record(np.zeros((2, 100)), fs=100.0, channels=["A1", "A2"])
    >>> rec.n_channels, rec.n_samples, rec.duration
    (2, 100, 1.0)
    """

    __slots__ = ("_data", "_fs", "_channels", "_units", "_positions", "_directions", "_t0",
                 "_meta", "_provenance", "_quality")

    def __init__(self, data, fs, channels=None, *, units=None, positions=None, directions=None,
                 t0=None, meta: Mapping | None = None, provenance: Sequence[Mapping] = (),
                 copy: bool = True):
        if not copy and isinstance(data, np.ndarray) and data.dtype == np.float64 \
                and data.flags.c_contiguous:
            arr = data  # taken over as it is: the caller gives it up
        else:
            arr = np.array(data, dtype=np.float64, copy=True)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2:
            raise ValueError(f"data must have shape (n_channels, n_samples), got shape {arr.shape}")
        n_ch = arr.shape[0]
        try:
            fs = float(fs)
        except (TypeError, ValueError):
            raise TypeError(f"fs={fs!r} must be a number (sampling rate in Hz)") from None
        if not math.isfinite(fs) or fs <= 0:
            raise ValueError(f"fs={fs!r} must be a finite sampling rate > 0 Hz")
        if channels is None:
            channels = [f"ch{i}" for i in range(n_ch)]
        elif isinstance(channels, str):
            channels = [channels]
        channels = tuple(str(c) for c in channels)
        if len(channels) != n_ch:
            raise ValueError(f"{len(channels)} channel names for {n_ch} rows of data")
        seen = set()
        for c in channels:
            if not c:
                raise ValueError("channel names must be non-empty strings")
            if c in seen:
                raise ValueError(f"duplicate channel name {c!r}; channel names must be unique "
                                 "(rename one of them)")
            seen.add(c)
        self._data = _readonly(arr)
        self._fs = fs
        self._channels = channels
        self._units = self._per_channel(units, "m/s^2", "units")
        dirs = self._per_channel(directions, "z", "directions")
        for c, d in zip(channels, dirs):
            if d not in _DIRECTIONS:
                raise ValueError(f"direction {d!r} of channel {c!r} must be one of 'x', 'y', 'z', ''")
        self._directions = dirs
        if positions is None:
            pos = np.full((n_ch, 3), np.nan)
        else:
            pos = np.array(positions, dtype=np.float64)
            if pos.shape != (n_ch, 3):
                raise ValueError(f"positions must have shape ({n_ch}, 3), got {pos.shape}")
        self._positions = _readonly(pos)
        if t0 is not None and not isinstance(t0, (_dt.datetime, float, int)):
            raise TypeError(f"t0={t0!r} must be a datetime, a number of seconds or None")
        self._t0 = t0
        self._meta = MappingProxyType(dict(meta or {}))
        self._provenance = tuple(MappingProxyType(dict(p)) for p in provenance)
        self._quality = None

    def _per_channel(self, value, default, name) -> tuple[str, ...]:
        n = len(self._channels)
        if value is None:
            return (default,) * n
        if isinstance(value, str):
            return (value,) * n
        value = tuple(str(v) for v in value)
        if len(value) != n:
            raise ValueError(f"{name} has {len(value)} entries for {n} channels")
        return value

    # ------------------------------------------------------------------ fields
    @property
    def data(self) -> np.ndarray:
        """Read-only float64 array, shape (n_channels, n_samples)."""
        return self._data

    @property
    def fs(self) -> float:
        """Sampling rate, Hz."""
        return self._fs

    @property
    def dt(self) -> float:
        """Sampling interval, s."""
        return 1.0 / self._fs

    @property
    def channels(self) -> tuple[str, ...]:
        return self._channels

    @property
    def units(self) -> tuple[str, ...]:
        return self._units

    @property
    def positions(self) -> np.ndarray:
        """Sensor positions, m, shape (n_channels, 3); NaN where unknown."""
        return self._positions

    @property
    def directions(self) -> tuple[str, ...]:
        return self._directions

    @property
    def t0(self):
        return self._t0

    @property
    def meta(self) -> Mapping:
        return self._meta

    @property
    def provenance(self) -> tuple[Mapping, ...]:
        return self._provenance

    @property
    def n_channels(self) -> int:
        return self._data.shape[0]

    @property
    def n_samples(self) -> int:
        return self._data.shape[1]

    @property
    def duration(self) -> float:
        """n_samples / fs, s."""
        return self.n_samples / self._fs

    @property
    def time(self) -> np.ndarray:
        """Time of each sample from the first one, s."""
        return np.arange(self.n_samples) / self._fs

    @property
    def shape(self) -> tuple[int, int]:
        return self._data.shape

    def quality(self) -> QualityReport:
        """Dead, clipped and NaN channels (computed once, then cached)."""
        if self._quality is None:
            self._quality = assess_quality(self._data, self._channels)
        return self._quality

    # --------------------------------------------------------------- building
    def _replace(self, copy: bool = True, **changes) -> "Record":
        kw = dict(data=self._data, fs=self._fs, channels=self._channels, units=self._units,
                  positions=self._positions, directions=self._directions, t0=self._t0,
                  meta=self._meta, provenance=self._provenance, copy=copy)
        kw.update(changes)
        data = kw.pop("data")
        fs = kw.pop("fs")
        return Record(data, fs, **kw)

    def with_data(self, data, *, fs: float | None = None, step: Mapping | None = None,
                  units=None, copy: bool = True) -> "Record":
        """New Record with new values and the same channels and metadata.

        Parameters
        ----------
        data : array_like, shape (n_channels, m)
            The new values (the number of samples may change, e.g. after decimation).
        fs : float, optional
            New sampling rate, Hz (default: unchanged).
        step : mapping, optional
            A description of the processing step, appended to :attr:`provenance`.
        units : sequence of str, optional
            New units (default unchanged).
        copy : bool
            False takes a C-contiguous float64 ``data`` over as it is (the caller
            gives it up; as :class:`Record`'s ``copy``), no copy of the samples.
        """
        data = np.asarray(data, dtype=np.float64)
        if data.ndim == 1 and self.n_channels == 1:
            data = data[None, :]
        if data.ndim != 2 or data.shape[0] != self.n_channels:
            raise ValueError(f"data must have shape ({self.n_channels}, n_samples), got {data.shape}")
        prov = self._provenance + ((step,) if step else ())
        changes = dict(data=data, fs=self._fs if fs is None else fs, provenance=prov)
        if units is not None:
            changes["units"] = units
        return self._replace(copy=copy, **changes)

    def with_meta(self, **meta) -> "Record":
        """New Record whose meta dict is updated with ``meta``."""
        return self._replace(meta={**self._meta, **meta})

    def with_positions(self, positions=None, directions=None) -> "Record":
        """New Record with new sensor positions and/or directions."""
        return self._replace(positions=self._positions if positions is None else positions,
                             directions=self._directions if directions is None else directions)

    def with_layout(self, layout) -> "Record":
        """Merge a sensor layout (see :class:`oma.core.SensorLayout`) into this record.

        Channels named in the layout get its position and direction; the others
        keep theirs.  A layout that names none of the channels is a ValueError.
        """
        pos = np.array(self._positions)
        dirs = list(self._directions)
        units = list(self._units)
        if not any(layout.get(name) is not None for name in self._channels):
            raise ValueError(f"the sensor layout matches no channel of the record: it names "
                             f"{list(layout.names)[:12]}, the record's channels are "
                             f"{list(self._channels)[:12]}; rename the sensors or the channels")
        for i, name in enumerate(self._channels):
            sensor = layout.get(name)
            if sensor is None:
                continue
            pos[i] = sensor.position
            if sensor.direction is not None:
                dirs[i] = sensor.direction
        return self._replace(positions=pos, directions=dirs, units=units)

    def rename(self, mapping: Mapping[str, str]) -> "Record":
        """New Record with channels renamed by ``mapping`` (old -> new)."""
        for old in mapping:
            if old not in self._channels:
                raise KeyError(f"channel {old!r} not in record; channels are {list(self._channels)}")
        return self._replace(channels=[mapping.get(c, c) for c in self._channels])

    # --------------------------------------------------------------- selecting
    def index(self, channel: str) -> int:
        """Row of ``channel``; KeyError listing the channels when it is absent."""
        try:
            return self._channels.index(channel)
        except ValueError:
            raise KeyError(f"channel {channel!r} not in record; channels are "
                           f"{list(self._channels)}") from None

    def channel(self, name: str) -> np.ndarray:
        """The samples of one channel (read-only)."""
        return self._data[self.index(name)]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channel(name)

    def __contains__(self, name) -> bool:
        return name in self._channels

    def select(self, channels: Iterable[str] | str | None = None, *,
               time: tuple[float, float] | None = None) -> "Record":
        """A new Record restricted to some channels and/or a time window.

        Parameters
        ----------
        channels : str or sequence of str, optional
            Channel names, in the order wanted.
        time : (float, float), optional
            ``(t_start, t_end)`` in seconds from the first sample; samples with
            ``t_start <= t < t_end`` are kept.  ``t0`` is moved to the new start
            (a datetime by the offset; an offset in s, taken as 0 when it was
            unknown, so that the time axes of the pieces continue), and a
            ``select`` step with the window and its first sample is added to
            :attr:`provenance`.
        """
        rows = slice(None)
        kw = {}
        if channels is not None:
            if isinstance(channels, str):
                channels = [channels]
            rows = [self.index(c) for c in channels]
            kw.update(channels=[self._channels[r] for r in rows],
                      units=[self._units[r] for r in rows],
                      directions=[self._directions[r] for r in rows],
                      positions=self._positions[rows])
        cols = slice(None)
        if time is not None:
            t1, t2 = (float(t) for t in time)
            if not t1 < t2:
                raise ValueError(f"time={time!r} must be (t_start, t_end) with t_start < t_end")
            i1 = max(0, int(math.ceil(t1 * self._fs - 1e-9)))
            i2 = min(self.n_samples, int(math.ceil(t2 * self._fs - 1e-9)))
            if i2 <= i1:
                raise ValueError(f"time={time!r} selects no samples of a record of "
                                 f"{self.duration:g} s")
            cols = slice(i1, i2)
            if isinstance(self._t0, _dt.datetime):
                kw["t0"] = self._t0 + _dt.timedelta(seconds=i1 / self._fs)
            else:  # an offset in s, from 0 when the start was unknown: time axes continue
                kw["t0"] = (0.0 if self._t0 is None else float(self._t0)) + i1 / self._fs
            kw["provenance"] = self._provenance + ({
                "step": "select", "time": [t1, t2], "first_sample": i1,
                "n_samples": i2 - i1, "t_start": i1 / self._fs},)
        data = self._data[rows][:, cols] if isinstance(rows, list) else self._data[:, cols]
        return self._replace(data=data, **kw)

    # ------------------------------------------------------------- comparing
    def equals(self, other: "Record", *, rtol: float = 1e-12, atol: float = 0.0,
               check_meta: bool = False) -> bool:
        """True when data (within tolerance), fs, channels, units, positions and
        directions agree."""
        if not isinstance(other, Record) or self.shape != other.shape:
            return False
        if self._channels != other._channels or self._units != other._units:
            return False
        if self._directions != other._directions:
            return False
        if not math.isclose(self._fs, other._fs, rel_tol=1e-9):
            return False
        if not np.allclose(self._positions, other._positions, equal_nan=True):
            return False
        if not np.allclose(self._data, other._data, rtol=rtol, atol=atol, equal_nan=True):
            return False
        return not check_meta or dict(self._meta) == dict(other._meta)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Record):
            return NotImplemented
        return self.equals(other, rtol=0.0, atol=0.0)

    __hash__ = None

    def __repr__(self) -> str:
        lines = [f"<oma.Record: {self.n_channels} channels x {self.n_samples} samples, "
                 f"fs={self._fs:g} Hz, {self.duration:.6g} s>"]
        for i, c in enumerate(self._channels[:12]):
            p = self._positions[i]
            pos = "" if np.isnan(p).all() else f" at ({p[0]:g}, {p[1]:g}, {p[2]:g}) m"
            lines.append(f"  {c} [{self._units[i]}] {self._directions[i]}{pos}")
        if self.n_channels > 12:
            lines.append(f"  ... {self.n_channels - 12} more")
        return "\n".join(lines)

    # ------------------------------------------------------------- dataframes
    def to_dataframe(self):
        """A pandas DataFrame: index ``time`` (s), one column per channel.

        fs, units, positions and directions go to ``DataFrame.attrs``.
        """
        import pandas as pd

        df = pd.DataFrame(self._data.T.copy(), columns=list(self._channels),
                          index=pd.Index(self.time, name="time"))
        df.attrs.update(fs=self._fs, units=list(self._units), directions=list(self._directions),
                        positions=self._positions.tolist())
        return df

    @classmethod
    def from_dataframe(cls, df, *, fs: float | None = None, units=None, **kwargs) -> "Record":
        """Build a Record from a DataFrame with one column per channel.

        ``fs`` defaults to ``df.attrs['fs']``, else to the spacing of a numeric
        index (which must be uniform).
        """
        attrs = dict(getattr(df, "attrs", {}) or {})
        if fs is None:
            fs = attrs.get("fs")
        if fs is None:
            t = np.asarray(df.index, dtype=np.float64)
            if t.size < 2:
                raise ValueError("fs is needed: the DataFrame index has fewer than two samples")
            d = np.diff(t)
            if not np.allclose(d, d[0], rtol=1e-6, atol=0):
                raise ValueError("fs is needed: the DataFrame index is not uniformly spaced")
            fs = 1.0 / d.mean()
        kwargs.setdefault("positions", attrs.get("positions"))
        kwargs.setdefault("directions", attrs.get("directions"))
        return cls(df.to_numpy(dtype=np.float64).T, fs, channels=[str(c) for c in df.columns],
                   units=units if units is not None else attrs.get("units"), **kwargs)


def join(records: Sequence[Record], *, tolerance_samples: int = 0) -> Record:
    """Join the channels of simultaneous records (e.g. one file per logger).

    The records must share fs and the number of samples (within
    ``tolerance_samples``: longer ones are cut to the shortest); channel names
    must be unique across records.
    """
    records = list(records)
    if not records:
        raise ValueError("join needs at least one record")
    fs = records[0].fs
    for r in records[1:]:
        if not math.isclose(r.fs, fs, rel_tol=1e-9):
            raise ValueError(f"cannot join records sampled at {fs:g} Hz and {r.fs:g} Hz; "
                             "resample one of them first")
    n = min(r.n_samples for r in records)
    longest = max(r.n_samples for r in records)
    if longest - n > tolerance_samples:
        raise ValueError(f"records to join have {n} to {longest} samples; pass "
                         f"tolerance_samples>={longest - n} to cut them to the shortest")
    t0s = [r.t0 for r in records if r.t0 is not None]
    return Record(np.vstack([r.data[:, :n] for r in records]), fs,
                  channels=[c for r in records for c in r.channels],
                  units=[u for r in records for u in r.units],
                  positions=np.vstack([r.positions for r in records]),
                  directions=[d for r in records for d in r.directions],
                  t0=t0s[0] if t0s else None,
                  meta={"joined": [dict(r.meta) for r in records]})
