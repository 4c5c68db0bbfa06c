"""The result every free-decay fit returns: :class:`DampingEstimate`."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..core.record import Record

__all__ = ["DampingEstimate", "as_decay", "QUALITIES"]

#: quality flags of a fit, best first ('unrated' when not assessed)
QUALITIES = ("good", "uncertain", "bad", "unrated")


@dataclass(frozen=True, eq=False)
class DampingEstimate:
    """Damped sinusoids fitted to a free decay.

    The model of channel ``c`` is, with ``t`` in seconds from the first sample of
    the fitted segment::

        x_c(t) = sum_k amplitude[c, k] * exp(-zeta_k * omega_k * t)
                 * cos(omega_k * sqrt(1 - zeta_k**2) * t + phase[c, k])

    with ``omega_k = 2 pi frequency_hz[k]``.

    Attributes
    ----------
    frequency_hz : ndarray, shape (n_components,)
        Undamped natural frequency of each component, Hz, ascending.
    damping_ratio : ndarray, shape (n_components,)
        Damping ratio (fraction of critical, 0.02 = 2 %).
    amplitude : ndarray, shape (n_channels, n_components)
        Initial amplitude of each component at each channel, in the units of
        the record (m/s^2 for accelerations), >= 0.
    phase : ndarray, shape (n_channels, n_components)
        Initial phase, rad.
    channels : tuple of str
        Channel of each amplitude row.
    method : str
        'prony', 'matrix_pencil', 'log_decrement', 'era', ...
    residual : float
        Relative RMS residual of the fit, ``||x - x_fit|| / ||x||`` over all
        channels (0 = perfect).
    fs : float
        Sampling rate of the fitted segment, Hz.
    n_samples : int
        Length of the fitted segment.
    t_start : float
        Start of the fitted segment in the time of the record it was cut from, s.
    meta : mapping
        Parameters of the fit (order, band, variant, rejected poles, ...).
    quality : {'unrated', 'good', 'uncertain', 'bad'}
        How far the fit can be trusted (see :func:`oma.damping.rate_fit`).
    reasons : tuple of str
        Why the fit is not ``good`` (plain words with the numbers).
    frequency_std, damping_std : ndarray, shape (n_components,)
        Standard deviation of each component's frequency (Hz) and damping
        ratio; NaN when not estimated.  ``meta['uncertainty']`` says from what.
    """

    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    channels: tuple[str, ...]
    method: str
    residual: float
    fs: float
    n_samples: int
    t_start: float = 0.0
    meta: Mapping = field(default_factory=dict)
    quality: str = "unrated"
    reasons: tuple = ()
    frequency_std: np.ndarray | None = None
    damping_std: np.ndarray | None = None

    def __post_init__(self):
        f = np.atleast_1d(np.asarray(self.frequency_hz, dtype=np.float64))
        z = np.atleast_1d(np.asarray(self.damping_ratio, dtype=np.float64))
        if f.shape != z.shape or f.ndim != 1:
            raise ValueError(f"DampingEstimate: frequency_hz {f.shape} and damping_ratio "
                             f"{z.shape} must be 1-D of equal length")
        a = np.asarray(self.amplitude, dtype=np.float64).reshape(-1, f.size) if f.size else \
            np.zeros((len(self.channels), 0))
        p = np.asarray(self.phase, dtype=np.float64).reshape(a.shape)
        if a.shape[0] != len(self.channels):
            raise ValueError(f"DampingEstimate: {a.shape[0]} amplitude rows for "
                             f"{len(self.channels)} channels")
        order = np.argsort(f, kind="stable")
        for name, v in (("frequency_hz", f[order]), ("damping_ratio", z[order]),
                        ("amplitude", a[:, order]), ("phase", p[:, order])):
            v = np.ascontiguousarray(v)
            v.flags.writeable = False
            object.__setattr__(self, name, v)
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "residual", float(self.residual))
        object.__setattr__(self, "fs", float(self.fs))
        object.__setattr__(self, "n_samples", int(self.n_samples))
        object.__setattr__(self, "t_start", float(self.t_start))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))
        if self.quality not in QUALITIES:
            raise ValueError(f"quality={self.quality!r} must be one of {QUALITIES}")
        object.__setattr__(self, "reasons", tuple(str(r) for r in self.reasons))
        for name in ("frequency_std", "damping_std"):
            v = getattr(self, name)
            v = np.full(f.size, np.nan) if v is None else \
                np.broadcast_to(np.asarray(v, dtype=np.float64), f.shape)[order].copy()
            v.flags.writeable = False
            object.__setattr__(self, name, v)

    def with_quality(self, quality: str, reasons=(), *, frequency_std=None, damping_std=None,
                     **meta) -> "DampingEstimate":
        """The same fit with a quality flag, its reasons, standard deviations and more meta.

        ``frequency_std`` and ``damping_std`` are given in the component order
        of this estimate (ascending frequency).
        """
        import dataclasses

        fs_ = self.frequency_std if frequency_std is None else frequency_std
        zs_ = self.damping_std if damping_std is None else damping_std
        return dataclasses.replace(self, quality=quality, reasons=tuple(reasons),
                                   frequency_std=fs_, damping_std=zs_,
                                   meta={**dict(self.meta), **meta})

    # ---------------------------------------------------------------- derived
    @property
    def f_hz(self) -> np.ndarray:
        """Alias of :attr:`frequency_hz`."""
        return self.frequency_hz

    @property
    def n_components(self) -> int:
        return int(self.frequency_hz.size)

    @property
    def damped_frequency_hz(self) -> np.ndarray:
        """f * sqrt(1 - zeta^2), Hz."""
        return self.frequency_hz * np.sqrt(np.clip(1 - self.damping_ratio ** 2, 0, None))

    @property
    def poles(self) -> np.ndarray:
        """Continuous-time poles -zeta omega + i omega_d, rad/s."""
        w = 2 * np.pi * self.frequency_hz
        return -self.damping_ratio * w + 1j * w * np.sqrt(np.clip(1 - self.damping_ratio ** 2, 0, None))

    @property
    def duration(self) -> float:
        return self.n_samples / self.fs

    def model(self, t=None) -> np.ndarray:
        """The fitted decay at times ``t`` (s from the segment start), shape (n_channels, n_t).

        Default ``t``: the samples of the fitted segment.
        """
        if t is None:
            t = np.arange(self.n_samples) / self.fs
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros((len(self.channels), t.size))
        for k in range(self.n_components):
            s = self.poles[k]
            env = np.exp(s.real * t)
            out += self.amplitude[:, k, None] * env * np.cos(s.imag * t + self.phase[:, k, None])
        return out

    def select(self, index) -> "DampingEstimate":
        """Keep some components (index array, slice or boolean mask)."""
        idx = np.arange(self.n_components)[index]
        return DampingEstimate(self.frequency_hz[idx], self.damping_ratio[idx],
                               self.amplitude[:, idx], self.phase[:, idx], self.channels,
                               self.method, self.residual, self.fs, self.n_samples, self.t_start,
                               self.meta, self.quality, self.reasons, self.frequency_std[idx],
                               self.damping_std[idx])

    def to_dataframe(self):
        """One row per component: frequency_hz, damping_ratio, and the amplitude,
        phase and channel of the channel where the component is largest."""
        import pandas as pd

        rows = []
        for k in range(self.n_components):
            c = int(np.argmax(self.amplitude[:, k])) if self.amplitude.size else 0
            rows.append({"mode": k + 1, "frequency_hz": self.frequency_hz[k],
                         "damping_ratio": self.damping_ratio[k],
                         "amplitude": self.amplitude[c, k] if self.amplitude.size else np.nan,
                         "phase": self.phase[c, k] if self.phase.size else np.nan,
                         "channel": self.channels[c] if self.channels else "",
                         "method": self.method, "residual": self.residual,
                         "frequency_std": self.frequency_std[k],
                         "damping_std": self.damping_std[k], "quality": self.quality,
                         "reasons": "; ".join(self.reasons)})
        return pd.DataFrame(rows, columns=["mode", "frequency_hz", "damping_ratio", "amplitude",
                                           "phase", "channel", "method", "residual",
                                           "frequency_std", "damping_std", "quality",
                                           "reasons"])

    def __repr__(self) -> str:
        parts = ", ".join(f"{f:.3f} Hz / {100 * z:.2f} %"
                          for f, z in zip(self.frequency_hz, self.damping_ratio))
        return (f"<DampingEstimate {self.method}: {self.n_components} component(s) [{parts}], "
                f"residual {self.residual:.3g}, {len(self.channels)} channel(s), "
                f"{self.quality}>")


#: a second name used by some callers
DecayFit = DampingEstimate


def as_decay(decay, fs=None, channels=None):
    """(data (n_ch, n) float64, fs, channel names, t_start) from a Record or an array."""
    if isinstance(decay, Record):
        rec = decay if channels is None else decay.select(channels)
        if fs is not None and not np.isclose(float(fs), rec.fs):
            raise ValueError(f"fs={fs!r} disagrees with the record's fs={rec.fs:g} Hz; omit fs")
        t0 = rec.t0 if isinstance(rec.t0, (int, float)) else 0.0
        data = np.array(rec.data, dtype=np.float64)
        names = rec.channels
        fs = rec.fs
    else:
        if fs is None:
            raise ValueError("fs is needed when the decay is a plain array (sampling rate in Hz)")
        data = np.array(decay, dtype=np.float64)
        if data.ndim == 1:
            data = data[None, :]
        if data.ndim != 2:
            raise ValueError(f"decay must have shape (n_samples,) or (n_channels, n_samples), "
                             f"got {data.shape}")
        names = tuple(channels) if channels is not None else \
            tuple(f"ch{i}" for i in range(data.shape[0]))
        if len(names) != data.shape[0]:
            raise ValueError(f"{len(names)} channel names for {data.shape[0]} rows of data")
        fs = float(fs)
        t0 = 0.0
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs={fs!r} must be finite and > 0 Hz")
    bad = ~np.isfinite(data)
    if bad.any():
        c, i = np.argwhere(bad)[0]
        raise ValueError(f"the decay has {int(bad.sum())} non-finite samples (first in channel "
                         f"{names[c]!r} at sample {i}); clean or cut the record first")
    return data, float(fs), tuple(names), float(t0 or 0.0)
