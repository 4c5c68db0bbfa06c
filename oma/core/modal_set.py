"""ModalSet: physical modes (frequency, damping, shape) with their provenance."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

__all__ = ["ModalSet", "mac_matrix", "QUALITY_CLASSES"]

#: Quality classes of an identified mode ('' = not assessed).
QUALITY_CLASSES = ("certain", "uncertain", "suspect", "")


def mac_matrix(phi_a: np.ndarray, phi_b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of two shape matrices.

    Parameters
    ----------
    phi_a : ndarray, shape (n_dof, n_a)
    phi_b : ndarray, shape (n_dof, n_b)

    Returns
    -------
    ndarray, shape (n_a, n_b)
        ``|a^H b|^2 / ((a^H a)(b^H b))``, in [0, 1].
    """
    a = np.asarray(phi_a, dtype=np.complex128)
    b = np.asarray(phi_b, dtype=np.complex128)
    if a.ndim == 1:
        a = a[:, None]
    if b.ndim == 1:
        b = b[:, None]
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"shapes have {a.shape[0]} and {b.shape[0]} rows; MAC needs the same DOFs")
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, num / den, 0.0)
    return out.real


@dataclass(frozen=True, eq=False)
class ModalSet:
    """Identified (or analytical) modes of a structure.

    Attributes
    ----------
    frequency_hz : ndarray, shape (n_modes,)
        Undamped natural frequencies, Hz, sorted ascending.
    damping_ratio : ndarray, shape (n_modes,)
        Viscous damping ratios (0.02 = 2 %).
    shapes : ndarray of complex, shape (n_channels, n_modes)
        Mode shapes at the channels; normalised so that the largest component
        of each is real and +1, unless ``modal_mass`` says otherwise.
    channels : tuple of str
        Names of the shape rows.
    positions : ndarray, shape (n_channels, 3)
        Sensor positions, m (NaN where unknown).
    directions : tuple of str
        Measuring direction per channel.
    frequency_std, damping_std : ndarray, shape (n_modes,)
        Standard deviations over the poles that make each mode (NaN if unknown).
    n_poles : ndarray of int, shape (n_modes,)
        Number of stable poles behind each mode (0 if not from a stabilisation diagram).
    modal_mass : ndarray, shape (n_modes,) or None
        Modal mass of each shape as stored, kg, when known.
    mpc : ndarray, shape (n_modes,)
        Modal phase collinearity of each shape, in [0, 1] (1: a real, normal
        mode; NaN if unknown).
    mpd : ndarray, shape (n_modes,)
        Mean phase deviation of each shape from its best straight line in the
        complex plane, degrees (0: a real mode; NaN if unknown).
    quality : tuple of str, one per mode
        ``'certain'`` (stable over a wide range of model orders and record
        segments), ``'uncertain'`` (found by only some orders / segments, or
        with a large spread) or ``'suspect'`` (an estimate known to be
        unreliable, e.g. a shape of low MPC); ``''`` when not assessed.
        ``meta['quality_reasons']`` (one text per mode) says why, and
        ``meta['damping_quality']`` classes the damping on its own (e.g.
        'suspect' for FDD's half-power damping), when the identifier gives
        them; :meth:`to_dict` writes both into each mode ('quality_reason',
        'damping_quality').
    method : str
        The identification method or 'analytical'.
    meta : mapping
        Provenance: parameters, record name, and anything else.
    """

    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    shapes: np.ndarray
    channels: tuple[str, ...]
    positions: np.ndarray | None = None
    directions: tuple[str, ...] | None = None
    frequency_std: np.ndarray | None = None
    damping_std: np.ndarray | None = None
    n_poles: np.ndarray | None = None
    modal_mass: np.ndarray | None = None
    method: str = ""
    meta: Mapping = field(default_factory=dict)
    mpc: np.ndarray | None = None
    mpd: np.ndarray | None = None
    quality: tuple[str, ...] | None = None

    def __post_init__(self):
        f = np.atleast_1d(np.asarray(self.frequency_hz, dtype=np.float64))
        n = f.size
        z = np.atleast_1d(np.asarray(self.damping_ratio, dtype=np.float64))
        shapes = np.asarray(self.shapes, dtype=np.complex128)
        if shapes.ndim == 1:
            shapes = shapes[:, None] if n == 1 else shapes.reshape(-1, n)
        channels = tuple(str(c) for c in self.channels)
        if z.size != n or shapes.shape[1] != n:
            raise ValueError(f"ModalSet: {n} frequencies, {z.size} damping ratios, shapes "
                             f"{shapes.shape} do not agree")
        if shapes.shape[0] != len(channels):
            raise ValueError(f"ModalSet: {len(channels)} channels for shapes of {shapes.shape[0]} rows")
        if np.any(f <= 0) or not np.all(np.isfinite(f)):
            raise ValueError(f"ModalSet: frequencies must be finite and > 0 Hz, got {f.tolist()}")

        def opt(v, dtype=np.float64, fill=np.nan):
            if v is None:
                return np.full(n, fill, dtype=dtype)
            v = np.atleast_1d(np.asarray(v, dtype=dtype))
            if v.size != n:
                raise ValueError(f"ModalSet: per-mode array of {v.size} values for {n} modes")
            return v

        pos = (np.full((len(channels), 3), np.nan) if self.positions is None
               else np.asarray(self.positions, dtype=np.float64).reshape(len(channels), 3))
        dirs = tuple(self.directions) if self.directions is not None else ("z",) * len(channels)
        if self.quality is None:
            qual = ("",) * n
        else:
            qual = (self.quality,) * n if isinstance(self.quality, str) else \
                tuple(str(q) for q in self.quality)
            if len(qual) != n:
                raise ValueError(f"ModalSet: {len(qual)} quality classes for {n} modes")
            bad = [q for q in qual if q not in QUALITY_CLASSES]
            if bad:
                raise ValueError(f"ModalSet: quality {bad[0]!r} is not one of "
                                 f"{list(QUALITY_CLASSES)}")
        order = np.argsort(f, kind="stable")
        mm = None if self.modal_mass is None else opt(self.modal_mass)[order]
        for name, value in (("frequency_hz", f[order]), ("damping_ratio", z[order]),
                            ("shapes", shapes[:, order]), ("channels", channels),
                            ("positions", pos), ("directions", dirs),
                            ("frequency_std", opt(self.frequency_std)[order]),
                            ("damping_std", opt(self.damping_std)[order]),
                            ("n_poles", opt(self.n_poles, np.int64, 0)[order]),
                            ("modal_mass", mm),
                            ("meta", MappingProxyType(
                                _per_mode_meta(self.meta, order, n)
                                if np.any(order != np.arange(n)) else dict(self.meta))),
                            ("mpc", opt(self.mpc)[order]), ("mpd", opt(self.mpd)[order]),
                            ("quality", tuple(qual[i] for i in order))):
            object.__setattr__(self, name, value)

    # ---------------------------------------------------------------- basics
    @property
    def n_modes(self) -> int:
        return self.frequency_hz.size

    def __len__(self) -> int:
        return self.n_modes

    def certain(self) -> "ModalSet":
        """The modes whose quality is ``'certain'`` (or not assessed)."""
        return self.select(np.array([q in ("certain", "") for q in self.quality], dtype=bool))

    @property
    def omega(self) -> np.ndarray:
        """Angular natural frequencies, rad/s."""
        return 2 * np.pi * self.frequency_hz

    def select(self, modes) -> "ModalSet":
        """A new ModalSet with the modes at the given indices or boolean mask."""
        idx = np.arange(self.n_modes)[np.asarray(modes)]
        return self._replace_modes(idx)

    def select_channels(self, channels) -> "ModalSet":
        """A new ModalSet with the shape rows of ``channels`` only."""
        rows = []
        for c in channels:
            if c not in self.channels:
                raise KeyError(f"channel {c!r} not in modal set; channels are {list(self.channels)}")
            rows.append(self.channels.index(c))
        return ModalSet(self.frequency_hz, self.damping_ratio, self.shapes[rows],
                        [self.channels[r] for r in rows], self.positions[rows],
                        [self.directions[r] for r in rows], self.frequency_std,
                        self.damping_std, self.n_poles, self.modal_mass, self.method, self.meta,
                        self.mpc, self.mpd, self.quality)

    def _replace_modes(self, idx) -> "ModalSet":
        return ModalSet(self.frequency_hz[idx], self.damping_ratio[idx], self.shapes[:, idx],
                        self.channels, self.positions, self.directions, self.frequency_std[idx],
                        self.damping_std[idx], self.n_poles[idx],
                        None if self.modal_mass is None else self.modal_mass[idx],
                        self.method, _per_mode_meta(self.meta, idx, self.n_modes),
                        self.mpc[idx], self.mpd[idx], tuple(self.quality[i] for i in idx))

    def with_(self, **changes) -> "ModalSet":
        """A new ModalSet with some fields replaced (e.g. ``damping_ratio=...``)."""
        kw = {k: getattr(self, k) for k in ("frequency_hz", "damping_ratio", "shapes", "channels",
                                            "positions", "directions", "frequency_std",
                                            "damping_std", "n_poles", "modal_mass", "method",
                                            "meta", "mpc", "mpd", "quality")}
        kw.update(changes)
        return ModalSet(**kw)

    def mac(self, other: "ModalSet | np.ndarray") -> np.ndarray:
        """MAC matrix (n_modes x n_other) with another set on the common channels."""
        if isinstance(other, ModalSet):
            common = [c for c in self.channels if c in other.channels]
            if not common:
                raise ValueError("the two modal sets share no channel")
            a = self.shapes[[self.channels.index(c) for c in common]]
            b = other.shapes[[other.channels.index(c) for c in common]]
            return mac_matrix(a, b)
        return mac_matrix(self.shapes, other)

    def __repr__(self) -> str:
        rows = [f"<oma.ModalSet: {self.n_modes} modes at {len(self.channels)} channels, "
                f"method={self.method!r}>"]
        for i in range(self.n_modes):
            fs_, zs = self.frequency_std[i], self.damping_std[i]
            rows.append(f"  {i + 1:2d}: {self.frequency_hz[i]:9.4f} Hz"
                        + (f" +- {fs_:.4f}" if np.isfinite(fs_) else "")
                        + f"  zeta={100 * self.damping_ratio[i]:6.3f} %"
                        + (f" +- {100 * zs:.3f}" if np.isfinite(zs) else "")
                        + (f"  {self.quality[i]}" if self.quality[i] else ""))
        return "\n".join(rows)

    # ----------------------------------------------------------- persistence
    def to_dict(self) -> dict:
        """A JSON-ready dict (shapes split into real and imaginary parts)."""
        modes = []
        for i in range(self.n_modes):
            m = {"frequency_hz": float(self.frequency_hz[i]),
                 "damping_ratio": float(self.damping_ratio[i]),
                 "shape": {c: float(self.shapes[j, i].real) for j, c in enumerate(self.channels)},
                 "shape_imag": {c: float(self.shapes[j, i].imag)
                                for j, c in enumerate(self.channels)},
                 "frequency_std": _num(self.frequency_std[i]),
                 "damping_std": _num(self.damping_std[i]),
                 "n_poles": int(self.n_poles[i]),
                 "mpc": _num(self.mpc[i]), "mpd": _num(self.mpd[i]),
                 "quality": self.quality[i]}
            for key, name in (("quality_reasons", "quality_reason"),
                              ("damping_quality", "damping_quality")):
                v = self.meta.get(key)
                if isinstance(v, (list, tuple)) and len(v) == self.n_modes:
                    m[name] = str(v[i] or "")
            if self.modal_mass is not None:
                m["modal_mass"] = float(self.modal_mass[i])
            modes.append(m)
        return {"method": self.method, "channels": list(self.channels),
                "positions": [[_num(v) for v in p] for p in self.positions],
                "directions": list(self.directions), "modes": modes,
                "meta": _jsonable(dict(self.meta))}

    @classmethod
    def from_dict(cls, d: Mapping) -> "ModalSet":
        modes = d["modes"]
        channels = d.get("channels") or (list(modes[0]["shape"]) if modes else [])
        shapes = np.array([[m["shape"][c] + 1j * m.get("shape_imag", {}).get(c, 0.0)
                            for m in modes] for c in channels], dtype=np.complex128)
        shapes = shapes.reshape(len(channels), len(modes))
        pos = d.get("positions")
        mm = [m.get("modal_mass") for m in modes]
        return cls([m["frequency_hz"] for m in modes], [m["damping_ratio"] for m in modes],
                   shapes, channels,
                   None if pos is None else np.array(pos, dtype=float),
                   d.get("directions"),
                   [_nan(m.get("frequency_std")) for m in modes],
                   [_nan(m.get("damping_std")) for m in modes],
                   [m.get("n_poles", 0) for m in modes],
                   None if any(v is None for v in mm) or not mm else mm,
                   d.get("method", ""), d.get("meta", {}),
                   [_nan(m.get("mpc")) for m in modes], [_nan(m.get("mpd")) for m in modes],
                   [m.get("quality") or "" for m in modes])

    def save(self, path) -> Path:
        """Write as JSON (``.json``) or HDF5 (``.h5``/``.hdf5``)."""
        path = Path(path)
        if path.suffix.lower() in (".h5", ".hdf5"):
            import h5py

            with h5py.File(path, "w") as f:
                f.attrs["oma_type"] = "ModalSet"
                f.attrs["json"] = json.dumps(self.to_dict())
                f["frequency_hz"] = self.frequency_hz
                f["damping_ratio"] = self.damping_ratio
                f["shapes"] = self.shapes
        else:
            path.write_text(json.dumps(self.to_dict(), indent=2))
        return path

    @classmethod
    def load(cls, path) -> "ModalSet":
        """Read a ModalSet written by :meth:`save` (JSON or HDF5)."""
        path = Path(path)
        if path.suffix.lower() in (".h5", ".hdf5"):
            import h5py

            with h5py.File(path, "r") as f:
                if f.attrs.get("oma_type") != "ModalSet":
                    raise ValueError(f"{path}: not a ModalSet file written by oma")
                d = json.loads(f.attrs["json"])
        else:
            d = json.loads(path.read_text())
        return cls.from_dict(d)


#: meta keys that hold one value per mode (cut and reordered with the modes)
PER_MODE_META = ("mpc", "quality_reasons", "order_range", "jackknife_found",
                 "frequency_std_jackknife", "damping_std_jackknife", "bell_lines",
                 "damping_quality", "nperseg_used", "peak_lines")


def _per_mode_meta(meta, idx, n):
    """``meta`` with its per-mode lists ('mpc', 'quality_reasons', ...) cut to ``idx``."""
    out = dict(meta)
    for k in PER_MODE_META:
        v = out.get(k)
        if isinstance(v, (list, tuple)) and len(v) == n:
            out[k] = [v[i] for i in np.atleast_1d(idx)]
    return out


def _num(v):
    v = float(v)
    return None if not np.isfinite(v) else v


def _nan(v):
    return np.nan if v is None else float(v)


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return _num(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    return str(obj)
