"""PoleSet: identified system poles over model orders (before mode selection)."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

__all__ = ["PoleSet"]


@dataclass(frozen=True, eq=False)
class PoleSet:
    """Continuous-time poles with their mode shapes and model orders.

    One canonical form is stored; frequency and damping are derived.

    Attributes
    ----------
    poles : ndarray of complex, shape (n_poles,)
        Continuous-time eigenvalues lambda, rad/s (one of each conjugate pair,
        Im > 0).
    shapes : ndarray of complex, shape (n_channels, n_poles)
        Mode shape of each pole at the channels.
    orders : ndarray of int, shape (n_poles,)
        Model order that produced each pole.
    channels : tuple of str
        Channel names of the shape rows.
    method : str
        'era', 'ssi-cov', 'ssi-data', ...
    indicators : mapping of str to ndarray, shape (n_poles,)
        Per-pole quality numbers (e.g. 'emac', 'mpc', 'stable' class codes).
    meta : mapping
        Parameters of the run.
    """

    poles: np.ndarray
    shapes: np.ndarray
    orders: np.ndarray
    channels: tuple[str, ...]
    method: str = ""
    indicators: Mapping[str, np.ndarray] = field(default_factory=dict)
    meta: Mapping = field(default_factory=dict)

    def __post_init__(self):
        poles = np.asarray(self.poles, dtype=np.complex128).ravel()
        shapes = np.asarray(self.shapes, dtype=np.complex128)
        if shapes.ndim == 1:
            shapes = shapes.reshape(-1, poles.size)
        orders = np.asarray(self.orders, dtype=np.int64).ravel()
        if shapes.shape[1] != poles.size or orders.size != poles.size:
            raise ValueError(f"PoleSet: {poles.size} poles, shapes {shapes.shape}, "
                             f"{orders.size} orders do not agree")
        if len(self.channels) != shapes.shape[0]:
            raise ValueError(f"PoleSet: {len(self.channels)} channels for shapes of "
                             f"{shapes.shape[0]} rows")
        ind = {}
        for k, v in dict(self.indicators).items():
            v = np.asarray(v)
            if v.shape[0] != poles.size:
                raise ValueError(f"PoleSet indicator {k!r} has {v.shape[0]} values for "
                                 f"{poles.size} poles")
            ind[k] = v
        object.__setattr__(self, "poles", poles)
        object.__setattr__(self, "shapes", shapes)
        object.__setattr__(self, "orders", orders)
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "indicators", MappingProxyType(ind))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    @property
    def frequency_hz(self) -> np.ndarray:
        """Undamped natural frequency ``abs(lambda) / (2 pi)``, Hz."""
        return np.abs(self.poles) / (2 * np.pi)

    @property
    def damped_frequency_hz(self) -> np.ndarray:
        """Damped frequency Im(lambda) / 2 pi, Hz."""
        return np.abs(self.poles.imag) / (2 * np.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        """Damping ratio ``-Re(lambda) / abs(lambda)``."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return -self.poles.real / np.abs(self.poles)

    def __len__(self) -> int:
        return self.poles.size

    def select(self, mask) -> "PoleSet":
        """A new PoleSet with the poles where ``mask`` is True (or at the given indices)."""
        mask = np.asarray(mask)
        return PoleSet(self.poles[mask], self.shapes[:, mask], self.orders[mask], self.channels,
                       self.method, {k: v[mask] for k, v in self.indicators.items()}, self.meta)

    def with_indicators(self, **indicators) -> "PoleSet":
        return PoleSet(self.poles, self.shapes, self.orders, self.channels, self.method,
                       {**self.indicators, **indicators}, self.meta)
