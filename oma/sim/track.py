"""Track: vertical irregularity profiles, load spreading, local defects at an approach.

Conventions: ``x`` in m along the track in the bridge's frame (0 at the entry
abutment, the span from 0 to L; approaches at x < 0 and x > L).  A profile ``r(x)``
is the **elevation** of the rail top relative to its nominal line, m, positive up:
a dip is negative.  The wheel of a strongly coupled vehicle follows the bridge
plus ``r`` under it.

irregularity_psd      one-sided PSD of the German (low / high interference) and FRA 1-6 spectra
irregularity_profile  a random profile sampled from those spectra (seeded)
TrackProfile          a sampled profile r(x): evaluate, slope, add, scale
read_profile          a measured profile from a CSV file (columns x, r)
dip                   a smooth cosine dip at a position
HangingSleepers       sleepers with gaps under them at an approach: load-dependent profile
load_spread           axle-load distribution over sleepers (25/50/25 %) or a BOEF kernel
LoadSpread            that distribution as a value (offsets, weights, description)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .._validation import check_option, check_positive, check_positive_int, check_range

__all__ = [
    "IRREGULARITY_KINDS",
    "irregularity_psd",
    "irregularity_profile",
    "TrackProfile",
    "read_profile",
    "dip",
    "HangingSleepers",
    "SoftSupport",
    "rail_on_sleepers",
    "rail_sag",
    "load_spread",
    "LoadSpread",
    "SPREAD_KINDS",
    "RAIL_EI_UIC60",
]

#: bending stiffness of one UIC 60 rail, N m^2 (E = 210 GPa, I = 30.55e-6 m^4)
RAIL_EI_UIC60 = 210e9 * 30.55e-6

# German high-speed spectra (vertical): S = A Oc^2 / ((O^2 + Or^2)(O^2 + Oc^2)), m^2/(rad/m)
_GERMAN = {"german_low": 4.032e-7, "german_high": 1.080e-6}
_GERMAN_OC, _GERMAN_OR = 0.8246, 0.0206
# FRA (vertical): S = k A Oc^2 / (O^2 (O^2 + Oc^2)) cm^2/(rad/m)
_FRA_K, _FRA_OC = 0.25, 0.8245
_FRA_AV = {f"fra{i + 1}": a for i, a in enumerate((1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339))}

IRREGULARITY_KINDS = tuple(_GERMAN) + tuple(_FRA_AV)

_trapz = getattr(np, "trapezoid", None) or np.trapz


def irregularity_psd(omega, kind: str = "german_low") -> np.ndarray:
    """One-sided PSD of vertical track irregularity, m^2 / (rad/m).

    Parameters
    ----------
    omega : array_like
        Spatial angular frequency Omega = 2 pi / wavelength, rad/m, > 0.
    kind : {'german_low', 'german_high', 'fra1', ..., 'fra6'}
        German high-speed spectrum with low or high interference; FRA class 1
        (worst) to 6 (best).

    Returns
    -------
    ndarray
        ``S(Omega)`` with ``integral S dOmega`` = variance of r.

    Notes
    -----
    German: ``S = A_v Oc^2 / ((O^2 + Or^2)(O^2 + Oc^2))``, ``Oc = 0.8246``,
    ``Or = 0.0206`` rad/m, ``A_v = 4.032e-7`` (low) or ``1.080e-6`` m rad (high).
    FRA: ``S = k A_v Oc^2 / (O^2 (O^2 + Oc^2))`` cm^2/(rad/m) with ``k = 0.25``,
    ``Oc = 0.8245`` rad/m and ``A_v`` = 1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339
    cm^2 rad/m for classes 1..6, converted here to m^2/(rad/m).  Over wavelengths
    0.5-80 m the German spectra give RMS 2.074 mm (low) and 3.394 mm (high).
    """
    check_option(kind, IRREGULARITY_KINDS, "kind")
    om = np.asarray(omega, dtype=float)
    if np.any(~np.isfinite(om)) or np.any(om <= 0):
        raise ValueError("omega must be finite and > 0 (rad/m); the spectra diverge at 0")
    o2 = om * om
    if kind in _GERMAN:
        return _GERMAN[kind] * _GERMAN_OC ** 2 / ((o2 + _GERMAN_OR ** 2) * (o2 + _GERMAN_OC ** 2))
    return 1e-4 * _FRA_K * _FRA_AV[kind] * _FRA_OC ** 2 / (o2 * (o2 + _FRA_OC ** 2))


# --------------------------------------------------------------------------- profiles

@dataclass(frozen=True, eq=False)
class TrackProfile:
    """A vertical profile r(x) sampled at increasing x (m), elevation positive up (m).

    Linear interpolation between samples; 0 outside ``[x[0], x[-1]]``.

    Parameters
    ----------
    x : array_like, shape (n,)
        Strictly increasing positions, m.
    r : array_like, shape (n,)
        Elevation, m.
    meta : dict, optional
        Provenance (kind, seed, ...), carried, not interpreted.
    """

    x: np.ndarray
    r: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        x = np.array(self.x, dtype=float).ravel()
        r = np.array(self.r, dtype=float).ravel()
        if x.size < 2 or x.size != r.size:
            raise ValueError(
                f"TrackProfile needs x and r of equal length >= 2, got {x.size} and {r.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(r))):
            raise ValueError("TrackProfile x and r must be finite; remove NaN / inf samples")
        if np.any(np.diff(x) <= 0):
            i = int(np.argmax(np.diff(x) <= 0))
            raise ValueError(
                f"TrackProfile x must be strictly increasing; x[{i}]={x[i]!r} >= x[{i + 1}]={x[i + 1]!r}")
        x.setflags(write=False)
        r.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "meta", dict(self.meta or {}))

    def __call__(self, xq) -> np.ndarray:
        """Elevation at ``xq`` (m), 0 outside the sampled range."""
        return np.interp(np.asarray(xq, dtype=float), self.x, self.r, left=0.0, right=0.0)

    def slope(self, xq) -> np.ndarray:
        """dr/dx at ``xq``: the slope of the linear interpolant (of the segment holding xq; 0 outside)."""
        xq = np.asarray(xq, dtype=float)
        seg = np.diff(self.r) / np.diff(self.x)
        i = np.clip(np.searchsorted(self.x, xq, side="right") - 1, 0, seg.size - 1)
        out = seg[i]
        return np.where((xq < self.x[0]) | (xq > self.x[-1]), 0.0, out)

    def __add__(self, other: "TrackProfile") -> "TrackProfile":
        if other is None or (isinstance(other, (int, float)) and other == 0):
            return self
        if not isinstance(other, TrackProfile):
            return NotImplemented
        xu = np.union1d(self.x, other.x)
        return TrackProfile(xu, self(xu) + other(xu), {"sum_of": [self.meta, other.meta]})

    __radd__ = __add__

    def scaled(self, s: float) -> "TrackProfile":
        """The profile times ``s``."""
        s = float(s)
        if not math.isfinite(s):
            raise ValueError(f"scale s={s!r} must be finite")
        return TrackProfile(self.x, self.r * s, {**self.meta, "scale": self.meta.get("scale", 1.0) * s})

    def shifted(self, dx: float) -> "TrackProfile":
        """The profile moved by ``dx`` m along the track."""
        return TrackProfile(self.x + float(dx), self.r, dict(self.meta))

    @property
    def rms(self) -> float:
        """Root mean square of r over the sampled range (trapezoidal), m."""
        L = self.x[-1] - self.x[0]
        return float(np.sqrt(_trapz(self.r ** 2, self.x) / L))

    @classmethod
    def zero(cls, start: float = 0.0, stop: float = 1.0) -> "TrackProfile":
        """A flat profile (r = 0) over ``[start, stop]``."""
        return cls(np.array([start, stop], float), np.zeros(2))


def irregularity_profile(length: float, *, kind: str = "german_low", dx: float = 0.05,
                         seed: int | None = 0, wavelengths=(0.5, 80.0),
                         start: float = 0.0) -> TrackProfile:
    """A random vertical irregularity profile from a standard spectrum.

    ``r(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k)`` over the
    frequencies ``Omega_k = k dOmega`` between ``2 pi / longest`` and
    ``2 pi / shortest`` wavelength, phases uniform on (0, 2 pi).  Its variance is
    ``sum S dOmega``, the integral of the one-sided PSD over the band.  The sum is
    evaluated by an inverse FFT on a grid at least twice the profile length and 64
    longest wavelengths (``dOmega = 2 pi / (n dx)``), so the profile does not repeat
    within its length and the sum matches the integral of S to about 0.3 %.

    Parameters
    ----------
    length : float
        m, > 0; the profile covers ``[start, start + length]``.
    kind : str, optional
        See :func:`irregularity_psd`.
    dx : float, optional
        Sample spacing, m (default 0.05; at most a quarter of the shortest wavelength).
    seed : int or None, optional
        Seed of ``np.random.default_rng``.
    wavelengths : (float, float), optional
        Shortest and longest wavelength kept, m (default 0.5-80 m).
    start : float, optional
        Position of the first sample, m (negative to cover the approach).

    Returns
    -------
    TrackProfile
        With ``meta`` holding kind, seed, wavelengths and the RMS of the sum (m).

    Examples
    --------
    >>> p = irregularity_profile(500.0, kind="german_low", seed=1)
    >>> round(p.meta["rms_theoretical"] * 1e3, 2)  # mm, 0.5-80 m band (2.074 integrated)
    2.08
    """
    length = check_positive(length, "length", fix="give the profile length in m")
    dx = check_positive(dx, "dx")
    check_option(kind, IRREGULARITY_KINDS, "kind")
    lo, hi = check_range(wavelengths, "wavelengths", low=0.0)
    if lo <= 0:
        raise ValueError(f"wavelengths={wavelengths!r} must be > 0 m")
    if dx > lo / 4:
        raise ValueError(
            f"dx={dx} m is too coarse for the shortest wavelength {lo} m; use dx <= {lo / 4:g} m")
    rng = np.random.default_rng(seed)
    n_x = int(round(length / dx)) + 1
    # fine frequency grid: the long wavelengths carry most of the variance
    n = 1 << int(math.ceil(math.log2(max(2 * n_x, 64 * hi / dx, 64))))
    d_om = 2 * np.pi / (n * dx)
    k = np.arange(n // 2 + 1)
    om = k * d_om
    band = (om >= 2 * np.pi / hi) & (om <= 2 * np.pi / lo)
    amp = np.zeros(k.size)
    amp[band] = np.sqrt(2.0 * irregularity_psd(om[band], kind) * d_om)
    phase = rng.uniform(0.0, 2 * np.pi, k.size)
    # r_m = sum_k amp_k cos(2 pi k m / n + phi_k) = Re(n * ifft(amp e^{i phi}))
    c = np.zeros(n, complex)
    c[: k.size] = amp * np.exp(1j * phase)
    r = (np.fft.ifft(c).real * n)[:n_x]
    x = float(start) + dx * np.arange(n_x)
    rms = float(np.sqrt(np.sum(amp ** 2) / 2))
    return TrackProfile(x, r, {"kind": kind, "seed": seed, "wavelengths": (lo, hi),
                               "rms_theoretical": rms, "d_omega": d_om})


def read_profile(path) -> TrackProfile:
    """A measured profile from a CSV file with columns ``x`` (m) and ``r`` (m).

    A header row (``x,r``) is optional; lines starting with ``#`` are comments.

    Raises
    ------
    oma.io.ReadError
        For a missing or malformed file (a ValueError naming the file and the line).
    """
    from ..io import ReadError  # lazy: io is a lower layer, but keep sim import light

    p = Path(path)
    if not p.is_file():
        raise ReadError("track profile file not found; check the path", p)
    rows = []
    with p.open(encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            parts = [t.strip() for t in s.replace(";", ",").split(",")]
            if len(parts) < 2:
                raise ReadError(f"line {lineno}: expected two columns x, r; got {s!r}", p)
            try:
                rows.append((float(parts[0]), float(parts[1])))
            except ValueError:
                if not rows and parts[0].lower() == "x":
                    continue  # header
                raise ReadError(f"line {lineno}: {s!r} is not two numbers x, r (m)", p) from None
    if len(rows) < 2:
        raise ReadError("track profile needs at least two rows x, r", p)
    a = np.array(rows)
    try:
        return TrackProfile(a[:, 0], a[:, 1], {"source": str(p)})
    except ValueError as exc:
        raise ReadError(str(exc), p) from None


def dip(position: float, depth: float, length: float, *, dx: float = 0.01) -> TrackProfile:
    """A smooth cosine dip centred at ``position``.

    ``r(x) = -depth / 2 * (1 + cos(2 pi (x - position) / length))`` for
    ``|x - position| <= length / 2``, else 0: value and slope are continuous, the
    deepest point ``-depth`` lies at ``position``.

    Parameters
    ----------
    position : float
        Centre of the dip, m.
    depth : float
        m, > 0 for a dip (a negative value makes a hump).
    length : float
        Total length of the dip, m, > 0.
    dx : float, optional
        Sample spacing, m.
    """
    length = check_positive(length, "length", fix="give the dip length in m")
    dx = check_positive(dx, "dx")
    depth = float(depth)
    if not math.isfinite(depth) or depth == 0:
        raise ValueError(f"depth={depth!r} must be finite and non-zero (m; > 0 for a dip)")
    n = max(int(math.ceil(length / dx)), 8) + 1
    x = float(position) + np.linspace(-length / 2, length / 2, n)
    r = -depth / 2 * (1 + np.cos(2 * np.pi * (x - position) / length))
    r[0] = r[-1] = 0.0
    return TrackProfile(x, r, {"defect": "dip", "position": float(position), "depth": depth,
                               "length": length})


# ------------------------------------------------------------------ hanging sleepers

#: profiles already computed (TrackProfile is immutable), keyed by every parameter and the load
_PROFILE_CACHE: dict = {}


def _boef_beta(rail_EI: float, foundation_modulus: float) -> float:
    return (foundation_modulus / (4.0 * rail_EI)) ** 0.25


@dataclass(frozen=True, eq=False)
class HangingSleepers:
    """Hanging (voided) sleepers at a bridge approach: a rail on a bilinear foundation.

    Notes
    -----
    One rail (bending stiffness ``rail_EI``) on a Winkler foundation of modulus
    ``k = support_stiffness / sleeper_spacing`` (N/m^2: the rail-seat + ballast
    stiffness of one sleeper under one rail, smeared over its spacing).  Under
    sleeper ``i`` (centred at ``start + i * sleeper_spacing``, tributary length one
    spacing) there is a gap ``g_i``: the foundation there carries nothing until the
    rail has deflected by ``g_i`` and ``k (w - g_i)`` after (the bilinear support of
    the train-track-bridge models of bridge approaches).  Elsewhere (and under a
    sleeper with ``g_i = 0``) the support is linear, in tension too: the rail is
    fastened to the sleepers.  With ``support='discrete'`` the rail rests instead on
    one spring ``support_stiffness`` at every sleeper (spacing ``sleeper_spacing``), the
    hanging ones engaging after their gap closes.  For a wheel load ``P`` at ``x_P``
    the rail deflection ``w(x; x_P)`` (downward positive) solves the beam equation
    ``EI w'''' + q(w) = P delta(x - x_P)``; it is discretised with Hermite beam
    elements (spacing ``h``, a node on every sleeper) and the contact of each
    support found by an active-set iteration (a few linear solves).  On the
    continuous foundation, far from the gaps and everywhere when the gaps are 0, the
    deflection under the wheel is the BOEF value ``P beta / (2 k)``,
    ``beta = (k / 4EI)^(1/4)``; on discrete sleepers it is within a few per cent of it.

    The wheel runs over the deflected rail: :meth:`profile` gives the extra sag under
    the wheel, ``r(x_P) = -(w(x_P; x_P) - w_ref)`` (elevation, negative = lower), with
    ``w_ref`` the deflection on the regular track, as a load-dependent
    :class:`TrackProfile`.

    Parameters
    ----------
    start : float
        Position of the first hanging sleeper, m (bridge frame).
    n_sleepers : int
        Number of hanging sleepers, >= 1.
    gap : float or sequence of float
        Gap under each sleeper, m, >= 0 (one value for all, or one per sleeper).
    sleeper_spacing : float, optional
        m (default 0.6).
    support_stiffness : float, optional
        Vertical stiffness of one sleeper's support under one rail, N/m (default
        6.0e7: rail pad and ballast in series, about 60 kN/mm).
    rail_EI : float, optional
        N m^2 (default one UIC 60 rail, 6.42e6).
    support : {'continuous', 'discrete'}, optional
        Winkler foundation smeared over the sleeper spacing (default; without gaps it
        reproduces the BOEF closed form), or discrete springs at the sleepers.
    """

    start: float
    n_sleepers: int
    gap: object
    sleeper_spacing: float = 0.6
    support_stiffness: float = 6.0e7
    rail_EI: float = RAIL_EI_UIC60
    support: str = "continuous"

    def __post_init__(self):
        o = "HangingSleepers"
        check_option(self.support, ("continuous", "discrete"), f"{o}.support")
        object.__setattr__(self, "start", float(self.start))
        n = check_positive_int(self.n_sleepers, f"{o}.n_sleepers")
        object.__setattr__(self, "n_sleepers", n)
        g = np.atleast_1d(np.asarray(self.gap, dtype=float))
        if g.size == 1:
            g = np.full(n, float(g[0]))
        if g.size != n:
            raise ValueError(
                f"{o}.gap has {g.size} values but n_sleepers={n}; give one gap or one per sleeper")
        if np.any(~np.isfinite(g)) or np.any(g < 0):
            raise ValueError(f"{o}.gap={g.tolist()} must be finite and >= 0 (m)")
        object.__setattr__(self, "gap", tuple(float(v) for v in g))
        for name in ("sleeper_spacing", "support_stiffness", "rail_EI"):
            object.__setattr__(self, name, check_positive(getattr(self, name), f"{o}.{name}"))

    @property
    def sleeper_positions(self) -> np.ndarray:
        return self.start + self.sleeper_spacing * np.arange(self.n_sleepers)

    @property
    def foundation_modulus(self) -> float:
        """k = support_stiffness / sleeper_spacing, N/m^2."""
        return self.support_stiffness / self.sleeper_spacing

    @property
    def beta(self) -> float:
        """BOEF wavenumber (k / 4EI)^(1/4), 1/m."""
        return _boef_beta(self.rail_EI, self.foundation_modulus)

    def boef_deflection(self, wheel_load: float) -> float:
        """Closed-form deflection under a wheel on the regular track, P beta / (2k), m."""
        return float(wheel_load) * self.beta / (2.0 * self.foundation_modulus)

    def _mesh(self, h, x_min, x_max):
        """Nodes every ``s / m`` (m integer) with a node on every sleeper."""
        b = self.beta
        s = self.sleeper_spacing
        m = max(4, int(math.ceil(s / h)))
        n_lo = int(math.ceil((self.start - min(self.start - s / 2, x_min) + 12.0 / b) / s))
        n_hi = int(math.ceil((max(self.sleeper_positions[-1] + s / 2, x_max)
                              - self.sleeper_positions[-1] + 12.0 / b) / s))
        n_sl = n_lo + self.n_sleepers - 1 + n_hi  # sleeper intervals in the mesh
        x = (self.start - n_lo * s) + (s / m) * np.arange(n_sl * m + 1)
        return x, m, n_lo

    def _supports(self, x, m, n_lo):
        """Support stiffness (N/m) and gap (m) at every node."""
        s = self.sleeper_spacing
        g = np.zeros_like(x)
        if self.support == "continuous":
            h = np.diff(x)
            ks = np.zeros(x.size)
            ks[:-1] += h / 2
            ks[1:] += h / 2
            ks *= self.foundation_modulus
            for xi, gi in zip(self.sleeper_positions, self.gap):
                g[(x >= xi - s / 2 - 1e-9) & (x < xi + s / 2 - 1e-9)] = gi
        else:
            ks = np.zeros(x.size)
            ks[::m] = self.support_stiffness
            for i, gi in enumerate(self.gap):
                g[(n_lo + i) * m] = gi
        return ks, g

    def _assemble(self, x):
        import scipy.sparse as sp

        n = x.size
        h = np.diff(x)
        EI = self.rail_EI
        rows, cols, vals = [], [], []
        for e in range(n - 1):
            L = h[e]
            ke = EI / L ** 3 * np.array([[12, 6 * L, -12, 6 * L],
                                         [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                         [-12, -6 * L, 12, -6 * L],
                                         [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
            dofs = np.array([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3])
            rows.append(np.repeat(dofs, 4))
            cols.append(np.tile(dofs, 4))
            vals.append(ke.ravel())
        return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(2 * n, 2 * n))

    def deflection(self, wheel_load: float, positions=None, *, h: float = 0.05):
        """Rail deflection under a wheel load at each wheel position.

        Parameters
        ----------
        wheel_load : float
            Load of one wheel on one rail, N (half the axle load), > 0.
        positions : array_like, optional
            Wheel positions, m (default: the nodes covering the hanging zone +- 6/beta).
        h : float, optional
            Element length of the rail mesh, m.

        Returns
        -------
        x, w : ndarray
            Wheel positions (m) and deflection under the wheel (m, downward positive).
        """
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        P = check_positive(wheel_load, "wheel_load", fix="give one wheel's load in N")
        h = check_positive(h, "h")
        h = min(h, 1.0 / (8.0 * self.beta))
        b = self.beta
        s = self.sleeper_spacing
        if positions is None:
            lo = self.start - s / 2 - 6 / b
            hi = self.sleeper_positions[-1] + s / 2 + 6 / b
            positions = lo + (hi - lo) * np.arange(int(math.ceil((hi - lo) / h)) + 1) / math.ceil((hi - lo) / h)
        xp = np.atleast_1d(np.asarray(positions, dtype=float))
        if xp.size == 0 or not np.all(np.isfinite(xp)):
            raise ValueError("positions must be finite wheel positions (m)")
        xm, m, n_lo = self._mesh(h, float(xp.min()), float(xp.max()))
        ks, g = self._supports(xm, m, n_lo)
        K = self._assemble(xm)
        n = xm.size
        w_out = np.empty(xp.size)
        active = ks > 0  # start from full contact; warm-started along the passage
        cache = {}
        for i, x0 in enumerate(xp):
            # the load at x0, shared between the two nodes around it (consistent for a point load
            # on a Hermite element at the nodes; the mesh is fine against 1/beta)
            j = int(np.clip(np.searchsorted(xm, x0) - 1, 0, n - 2))
            t = (x0 - xm[j]) / (xm[j + 1] - xm[j])
            L = xm[j + 1] - xm[j]
            N = np.array([1 - 3 * t ** 2 + 2 * t ** 3, L * (t - 2 * t ** 2 + t ** 3),
                          3 * t ** 2 - 2 * t ** 3, L * (-t ** 2 + t ** 3)])
            F = np.zeros(2 * n)
            F[2 * j:2 * j + 4] = P * N
            for _ in range(100):
                key = active.tobytes()
                if key not in cache:
                    kd = np.zeros(2 * n)
                    kd[0::2] = ks * active
                    cache[key] = spla.splu((K + sp.diags(kd)).tocsc())
                rhs = F.copy()
                rhs[0::2] += ks * active * g
                u = cache[key].solve(rhs)
                w = u[0::2]
                new = ((w > g) | (g == 0.0)) & (ks > 0)  # supports without a gap are linear
                if np.array_equal(new, active):
                    break
                active = new
            else:  # pragma: no cover - the bilinear iteration converges in a few steps
                raise RuntimeError("hanging-sleeper contact iteration did not converge")
            w_out[i] = N[0] * u[2 * j] + N[1] * u[2 * j + 1] + N[2] * u[2 * j + 2] + N[3] * u[2 * j + 3]
        return xp, w_out

    def profile(self, wheel_load: float, *, h: float = 0.05) -> TrackProfile:
        """The extra sag under a wheel of load ``wheel_load`` (N) as a :class:`TrackProfile`.

        ``r(x) = -(w(x; x) - w_ref)`` with ``w_ref`` the deflection of the same rail model
        without gaps (so that ``gap = 0`` gives ``r = 0``), elevation positive up.
        """
        key = (self.start, self.n_sleepers, self.gap, self.sleeper_spacing, self.support_stiffness,
               self.rail_EI, self.support, float(wheel_load), float(h))
        hit = _PROFILE_CACHE.get(key)
        if hit is not None:
            return hit
        x, w = self.deflection(wheel_load, h=h)
        ref = HangingSleepers(self.start, self.n_sleepers, 0.0, self.sleeper_spacing,
                              self.support_stiffness, self.rail_EI, self.support)
        _, w0 = ref.deflection(wheel_load, x, h=h)
        r = -(w - w0)
        r[0] = r[-1] = 0.0
        out = TrackProfile(x, r, {"defect": "hanging_sleepers", "start": self.start,
                                  "n_sleepers": self.n_sleepers, "gap": self.gap,
                                  "wheel_load": float(wheel_load)})
        if len(_PROFILE_CACHE) >= 256:
            _PROFILE_CACHE.pop(next(iter(_PROFILE_CACHE)))
        _PROFILE_CACHE[key] = out
        return out


#: kinds of :func:`load_spread` and the scenario names they answer to
SPREAD_KINDS = ("sleepers", "boef", "none")
_SPREAD_ALIASES = {"ballasted": "sleepers", "slab": "boef", "point": "none"}
#: default foundation modulus of a rail on elastic pads, N/m^2
FOUNDATION_MODULUS = 1.0e8
#: width of a sleeper's footprint, m (monoblock concrete sleeper) for the ballast spread
SLEEPER_WIDTH = 0.25


@dataclass(frozen=True, eq=False)
class LoadSpread:
    """How the track hands one axle load to the deck: points along the track and weights.

    Unpacks as ``offsets, weights`` (``off, w = load_spread(...)``).

    Attributes
    ----------
    offsets : ndarray
        m along the track relative to the axle (positive ahead of it, in the deck's x).
    weights : ndarray
        Share of the axle load at each offset; they sum to 1.
    kind : str
        'sleepers', 'boef' or 'none'.
    description : str
        The distribution in plain words (printed by reports).
    sleepers : (float, float) or None
        ``(spacing, first)``, m: the loads reach the deck only at sleepers fixed on it,
        every ``spacing`` m from ``first`` m after the girder's entry support (x = 0),
        and on as far as the kernel reaches beyond both ends (the approaches carry their
        share to the ground).  ``offsets`` / ``weights`` are then the kernel on a fine
        grid: the sleeper at distance ``d`` from an axle takes the share
        ``weight(d) * spacing / grid step`` (interpolated), normalised so that the
        sleepers of the whole track take the axle load.  None (default): the points
        ``x + offsets`` move with the axle.
    rail : (float, float, float) or None
        With ``sleepers``: ``(rail_EI, modulus, approach_modulus)`` (N m^2, N/m^2, N/m^2):
        the shares are then the exact static reactions of the rail as a beam on
        discrete elastic supports (:func:`rail_on_sleepers`), ``modulus * spacing`` per
        sleeper on the deck and ``approach_modulus * spacing`` per sleeper beyond its
        ends, so that an axle near an abutment hands the approach its own share.
    soft : tuple of (float, float, float)
        With ``rail``: ``(x_lo, x_hi, factor)`` ranges (m, bridge frame) whose sleepers'
        supports are multiplied by ``factor`` (hanging or voided sleepers at an
        approach: factor < 1).
    """

    offsets: np.ndarray
    weights: np.ndarray
    kind: str = "custom"
    description: str = ""
    sleepers: tuple | None = None
    rail: tuple | None = None
    soft: tuple = ()

    def __post_init__(self):
        o = np.atleast_1d(np.asarray(self.offsets, float)).copy()
        w = np.atleast_1d(np.asarray(self.weights, float)).copy()
        if o.shape != w.shape or o.ndim != 1 or o.size == 0:
            raise ValueError(f"LoadSpread: {o.size} offsets for {w.size} weights; give one weight "
                             "per offset")
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(w))):
            raise ValueError("LoadSpread: offsets and weights must be finite")
        if not np.isclose(w.sum(), 1.0, rtol=1e-6):
            raise ValueError(f"LoadSpread weights sum to {w.sum():g}; they must sum to 1")
        o.flags.writeable = False
        w.flags.writeable = False
        object.__setattr__(self, "offsets", o)
        object.__setattr__(self, "weights", w)
        if self.sleepers is not None:
            try:
                spacing, first = (float(v) for v in self.sleepers)
            except (TypeError, ValueError):
                raise ValueError(f"LoadSpread: sleepers={self.sleepers!r} must be (spacing, first) "
                                 "in m") from None
            if not (math.isfinite(spacing) and 0.1 <= spacing <= 2.0):
                raise ValueError(f"LoadSpread: sleeper spacing {spacing!r} m must be between 0.1 "
                                 "and 2 m")
            if not (math.isfinite(first) and 0.0 <= first < spacing):
                raise ValueError(f"LoadSpread: the first sleeper at {first!r} m must lie within "
                                 f"one spacing ({spacing:g} m) of the entry support: 0 <= first < "
                                 "spacing")
            if o.size < 3 or np.any(np.diff(o) <= 0):
                raise ValueError("LoadSpread: with fixed sleepers the offsets are the kernel's "
                                 "grid: at least 3, increasing")
            object.__setattr__(self, "sleepers", (spacing, first))
        if self.rail is not None:
            if self.sleepers is None:
                raise ValueError("LoadSpread: rail=(EI, modulus, approach_modulus) needs fixed "
                                 "sleepers (sleepers=(spacing, first))")
            try:
                rail = tuple(float(v) for v in self.rail)
            except (TypeError, ValueError):
                rail = ()
            if len(rail) != 3 or not all(math.isfinite(v) and v > 0 for v in rail):
                raise ValueError(f"LoadSpread: rail={self.rail!r} must be (rail_EI N m^2, modulus "
                                 "N/m^2, approach_modulus N/m^2), all > 0")
            object.__setattr__(self, "rail", rail)
        soft = []
        for item in self.soft or ():
            try:
                lo, hi, fac = (float(v) for v in item)
            except (TypeError, ValueError):
                raise ValueError(f"LoadSpread: soft={self.soft!r} must hold (x_lo, x_hi, factor) "
                                 "triples") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi and math.isfinite(fac)
                    and fac > 0):
                raise ValueError(f"LoadSpread: soft range {item!r} must have x_lo < x_hi (m) and "
                                 "a factor > 0")
            soft.append((lo, hi, fac))
        if soft and self.rail is None:
            raise ValueError("LoadSpread: soft supports need the rail model (rail=...)")
        object.__setattr__(self, "soft", tuple(soft))
        if not self.description:
            object.__setattr__(self, "description",
                               "each axle load at one point of the deck (point loads)"
                               if o.size == 1 and o[0] == 0.0 else
                               f"each axle load spread over {o.size} points "
                               f"{o.min():+.2f} .. {o.max():+.2f} m around the axle")

    def __iter__(self):
        yield self.offsets
        yield self.weights

    def __len__(self) -> int:
        return 2

    @property
    def n_points(self) -> int:
        return int(self.offsets.size)

    @property
    def extent(self) -> float:
        """Largest distance (m) from the axle that carries load."""
        return float(np.max(np.abs(self.offsets)))

    def sleeper_shares(self, x, sleeper_x, length: float | None = None) -> np.ndarray:
        """Share of an axle load at ``x`` that each sleeper at ``sleeper_x`` takes, shape
        ``(len(x), len(sleeper_x))`` (rows sum to 1 when ``sleeper_x`` covers the reach
        around every ``x``).  Only for fixed sleepers (``sleepers`` given); with ``rail``
        the girder ``length`` (m) says which sleepers lie on the deck."""
        if self.sleepers is None:
            raise ValueError("sleeper_shares needs fixed sleepers (LoadSpread.sleepers)")
        x = np.atleast_1d(np.asarray(x, float))
        xs = np.asarray(sleeper_x, float)
        if self.rail is not None:
            if length is None:
                raise ValueError("sleeper_shares: give the girder length (m) for a rail on "
                                 "sleepers: the deck's and the approaches' supports differ")
            return rail_on_sleepers(x, xs, self.supports(xs, length), self.rail[0])
        d = np.subtract.outer(xs, x).T
        dens = np.interp(d, self.offsets, self.weights, left=0.0, right=0.0)
        tot = dens.sum(axis=1, keepdims=True)
        return np.divide(dens, tot, out=np.zeros_like(dens), where=tot > 0)

    def supports(self, sleeper_x, length: float) -> np.ndarray:
        """Support stiffness of each sleeper (N/m): the deck's modulus times the spacing on
        the deck, the approaches' beyond its ends, times the ``soft`` factors."""
        if self.rail is None or self.sleepers is None:
            raise ValueError("supports needs the rail model (LoadSpread.rail)")
        xs = np.asarray(sleeper_x, float)
        _, k, k_app = self.rail
        deck = (xs > 0.0) & (xs < float(length))
        out = np.where(deck, k, k_app) * self.sleepers[0]
        for lo, hi, fac in self.soft:
            out = np.where((xs >= lo) & (xs <= hi), out * fac, out)
        return out

    def sleeper_x(self, length: float) -> np.ndarray:
        """x of every sleeper that can carry load of an axle on a girder ``length`` m long:
        those on the deck and, beyond both ends, as far as the kernel reaches (m)."""
        spacing, first = self.sleepers
        reach = 1.5 * self.extent + spacing
        k0 = math.floor((-reach - first) / spacing)
        k1 = math.ceil((length + reach - first) / spacing)
        return first + spacing * np.arange(k0, k1 + 1)

    def __repr__(self) -> str:
        return f"<LoadSpread {self.kind}: {self.description}>"


def rail_on_sleepers(x, sleeper_x, support, rail_EI: float) -> np.ndarray:
    """Reactions of a rail on discrete elastic supports under a unit load: share of an axle
    load at each ``x`` taken by each sleeper, shape ``(len(x), len(sleeper_x))``.

    The rail is an Euler-Bernoulli beam (Hermite elements, a twelfth of the sleeper
    spacing long) resting on one spring per sleeper; it runs on two characteristic
    lengths beyond the outermost sleepers, where it is clamped.  By reciprocity the
    reaction of sleeper ``s`` to a load at ``x`` is ``k_s w_s(x)``, with ``w_s`` the
    rail's deflection under a unit load on sleeper ``s``: one banded solve per sleeper.

    Parameters
    ----------
    x : array_like
        Load positions, m.
    sleeper_x : array_like
        Sleeper positions, m, increasing and evenly spaced.
    support : array_like
        Stiffness of each sleeper's support (pads, sleeper, ballast in series), N/m.
    rail_EI : float
        Bending stiffness of the rail(s) that the supports carry, N m^2.

    Returns
    -------
    ndarray
        Reactions per unit load (each row sums to 1 for a load well inside the sleepers).
    """
    xs = np.asarray(sleeper_x, float)
    k = np.broadcast_to(np.asarray(support, float), xs.shape)
    if xs.size < 2 or np.any(np.diff(xs) <= 0):
        raise ValueError("rail_on_sleepers: sleeper_x must hold two or more increasing positions")
    W, x0, h = _rail_green(tuple(np.round(xs, 9)), tuple(np.round(k, 3)), float(rail_EI))
    x = np.atleast_1d(np.asarray(x, float))
    ne = W.shape[0] // 2 - 1
    e, N = _hermite_rows(x, x0, h, ne)
    w = sum(N[:, c:c + 1] * W[2 * e + c] for c in range(4))
    out = w * k[None, :]
    out[(x < x0) | (x > x0 + ne * h)] = 0.0
    return out


def _rail_banded(xs_a: np.ndarray, k_a: np.ndarray, EI: float):
    """The rail on its sleeper springs in banded storage: ``(ab, x0, h, n_elements, nodes)``."""
    spacing = float(np.median(np.diff(xs_a)))
    h = spacing / 12.0
    beta = (float(np.median(k_a)) / spacing / (4.0 * EI)) ** 0.25
    reach = h * math.ceil(2.0 * (2.0 * math.pi / beta) / h)   # a whole number of elements
    x0 = xs_a[0] - reach
    ne = int(round((xs_a[-1] - xs_a[0]) / h)) + 2 * int(round(reach / h))
    n = 2 * (ne + 1)
    ke = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                 [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    # banded storage, 3 sub- and 3 super-diagonals: ab[3 + i - j, j] = K[i, j]
    ab = np.zeros((7, n))
    for a in range(4):
        for b in range(4):
            ab[3 + a - b, np.arange(ne) * 2 + b] += ke[a, b]
    nodes = np.rint((xs_a - x0) / h).astype(np.int64)
    np.add.at(ab[3], 2 * nodes, k_a)
    for d in (0, 1, n - 2, n - 1):   # clamped rail ends
        for off in range(-3, 4):
            j = d + off
            if 0 <= j < n:
                ab[3 + d - j, j] = 0.0   # row d
                ab[3 + j - d, d] = 0.0   # column d
        ab[3, d] = 1.0
    return ab, float(x0), float(h), ne, nodes


def _hermite_rows(x: np.ndarray, x0: float, h: float, ne: int):
    """Element index and the four Hermite weights of each point ``x``."""
    e = np.clip(np.floor((x - x0) / h).astype(np.int64), 0, ne - 1)
    u = np.clip((x - x0) / h - e, 0.0, 1.0)
    N = np.stack([1 - 3 * u ** 2 + 2 * u ** 3, h * (u - 2 * u ** 2 + u ** 3),
                  3 * u ** 2 - 2 * u ** 3, h * (u ** 3 - u ** 2)], axis=1)
    return e, N


@lru_cache(maxsize=32)
def _rail_green(xs: tuple, k: tuple, EI: float):
    """Rail deflections (DOF, sleeper) under a unit load on each sleeper (cached)."""
    import scipy.linalg

    xs_a, k_a = np.asarray(xs), np.asarray(k)
    ab, x0, h, ne, nodes = _rail_banded(xs_a, k_a, EI)
    F = np.zeros((ab.shape[1], xs_a.size))
    F[2 * nodes, np.arange(xs_a.size)] = 1.0
    W = scipy.linalg.solve_banded((3, 3), ab, F)
    W.flags.writeable = False
    return W, x0, h


def rail_sag(x, sleeper_x, support, rail_EI: float) -> np.ndarray:
    """Deflection of the rail under a unit load, at the load: ``w(x; x)`` (m/N) for each
    load position ``x``, for the rail on discrete elastic supports of
    :func:`rail_on_sleepers`."""
    import scipy.linalg

    xs = np.asarray(sleeper_x, float)
    k = np.broadcast_to(np.asarray(support, float), xs.shape).copy()
    ab, x0, h, ne, nodes = _rail_banded(xs, k, float(rail_EI))
    x = np.atleast_1d(np.asarray(x, float))
    e, N = _hermite_rows(x, x0, h, ne)
    F = np.zeros((ab.shape[1], x.size))
    for c in range(4):
        F[2 * e + c, np.arange(x.size)] = N[:, c]
    W = scipy.linalg.solve_banded((3, 3), ab, F)
    return np.einsum("ij,ij->j", F, W)


@dataclass(frozen=True, eq=False)
class SoftSupport:
    """Sleepers with a softer support at an approach (hanging or voided sleepers, settled
    ballast): the wheel sinks deeper there than on the rest of the track.

    A load-dependent rail profile for :attr:`PassageModel.defects`:
    ``r(x) = -P (w_soft(x; x) - w(x; x))`` under a wheel pair of axle load ``P``, with
    ``w`` the rail's deflection at the load on its discrete sleeper supports
    (:func:`rail_sag`) with and without the ``soft`` factors of ``spread``.

    Parameters
    ----------
    spread : LoadSpread
        The track's rail model (``sleepers``, ``rail``) with its ``soft`` ranges.
    length : float
        Girder length, m (which sleepers lie on the deck).
    """

    spread: LoadSpread
    length: float

    def __post_init__(self):
        if self.spread.rail is None or not self.spread.soft:
            raise ValueError("SoftSupport needs a rail model with soft ranges (LoadSpread.soft)")

    def profile(self, wheel_load: float) -> TrackProfile:
        """The extra sag under a wheel of load ``wheel_load`` (N; the axle load is twice
        it, carried by the rail pair of the model) as a :class:`TrackProfile`."""
        sp = self.spread
        x, sag = _soft_sag(sp.offsets.tobytes(), sp.weights.tobytes(), sp.sleepers, sp.rail,
                           sp.soft, float(self.length))
        r = -2.0 * float(wheel_load) * sag
        r[0] = r[-1] = 0.0
        return TrackProfile(x, r, {"defect": "soft_support", "soft": sp.soft,
                                   "wheel_load": float(wheel_load)})


@lru_cache(maxsize=64)
def _soft_sag(offsets: bytes, weights: bytes, sleepers: tuple, rail: tuple, soft: tuple,
              length: float):
    """``(x, w_soft(x; x) - w(x; x))`` per unit axle load around the soft ranges (cached: the
    sag is linear in the load, so every axle of a train and every passage share it)."""
    sp = LoadSpread(np.frombuffer(offsets), np.frombuffer(weights), "boef", "x",
                    sleepers, rail, soft)
    xs = sp.sleeper_x(length)
    lo = min(r[0] for r in soft) - 3.0
    hi = max(r[1] for r in soft) + 3.0
    xs_all = np.concatenate([xs, sleepers[1] + sleepers[0] * np.arange(
        math.floor((lo - 6.0 - sleepers[1]) / sleepers[0]),
        math.ceil((hi + 6.0 - sleepers[1]) / sleepers[0]) + 1)])
    xs_all = np.unique(np.round(xs_all, 9))
    x = np.arange(lo, hi + 1e-9, 0.05)
    w1 = rail_sag(x, xs_all, sp.supports(xs_all, length), rail[0])
    w0 = rail_sag(x, xs_all, replace(sp, soft=()).supports(xs_all, length), rail[0])
    x.flags.writeable = False
    return x, w1 - w0


def load_spread(kind: str = "sleepers", sleeper_spacing: float = 0.6, *,
                rail_EI: float = RAIL_EI_UIC60, foundation_modulus: float = FOUNDATION_MODULUS,
                dx: float | None = None, extent: float | None = None,
                ballast_depth: float = 0.0, sleeper_width: float = SLEEPER_WIDTH,
                fixed_sleepers: bool = False, first_sleeper: float | None = None) -> LoadSpread:
    """How an axle load spreads on the deck: offsets (m) and weights summing to 1.

    Parameters
    ----------
    kind : {'sleepers', 'boef', 'none'} (or the scenario's 'ballasted', 'slab')
        'sleepers' ('ballasted'): EN 1991-2 6.3.6.2, the rail hands the axle load to
        the sleeper under it (1/2) and its two neighbours (1/4 each); 'boef' ('slab'):
        the support pressure of a rail on an elastic foundation,
        ``q(x)/P = beta/2 exp(-beta|x|) (cos beta|x| + sin beta|x|)`` with
        ``beta = (k / (4 EI))^(1/4)``, sampled every ``dx`` m over ``|x| <= extent`` and
        normalised to sum 1 (the small negative lobes, where the rail lifts off, are
        kept); 'none': the point load.
    sleeper_spacing : float, optional
        m (default 0.6).
    rail_EI, foundation_modulus : float, optional
        For 'boef': rail bending stiffness N m^2 and foundation modulus N/m^2 (both
        for the rails of the track together, or both per rail: only their ratio counts).
    dx : float, optional
        For 'boef': sample spacing, m (default ``sleeper_spacing``: the share of each
        rail support).
    extent : float, optional
        For 'boef': half-width of the kernel, m (default ``2 pi / beta``).
    ballast_depth : float, optional
        For 'sleepers': depth of ballast under the sleepers, m; when > 0 each sleeper's
        share spreads further through the ballast at 4:1 (EN 1991-2 6.3.6.3) uniformly
        over ``sleeper_width + ballast_depth / 2``, sampled at 5 points per sleeper.
    sleeper_width : float, optional
        m (default 0.25), for the ballast spread.
    fixed_sleepers : bool, optional
        For 'boef': the rail hands the load to sleepers fixed on the deck every
        ``sleeper_spacing`` m (the physical load path of a ballasted track), each taking
        the kernel's share at its distance from the axle; the kernel is then sampled
        finely (``dx`` default ``sleeper_spacing / 10``).  Default False: the kernel's
        points move with the axle.
    first_sleeper : float, optional
        With ``fixed_sleepers``: x of the first sleeper after the entry support, m
        (default half a spacing).

    Returns
    -------
    LoadSpread
        Unpacks as ``offsets, weights``; ``description`` says it in words.
    """
    kind = _SPREAD_ALIASES.get(kind, kind) if isinstance(kind, str) else kind
    check_option(kind, SPREAD_KINDS, "kind")
    s = check_positive(sleeper_spacing, "sleeper_spacing",
                       fix="give the sleeper spacing in m (0.6 is usual)")
    if s > 2.0:
        raise ValueError(f"sleeper_spacing={s:g} m is implausible: sleepers lie 0.5-0.75 m apart "
                         "(limit 2 m); give it in m")
    if kind == "none":
        return LoadSpread(np.array([0.0]), np.array([1.0]), "none",
                          "each axle load at one point of the deck (point loads)")
    if kind == "sleepers":
        off, w = np.array([-s, 0.0, s]), np.array([0.25, 0.5, 0.25])
        text = (f"each axle load spread by the rail over three sleepers {s:g} m apart, "
                "1/4 - 1/2 - 1/4 (EN 1991-2 6.3.6.2)")
        d = float(ballast_depth)
        if not math.isfinite(d) or d < 0 or d > 2.0:
            raise ValueError(f"ballast_depth={ballast_depth!r} must be between 0 and 2 m")
        if d > 0:
            width = check_positive(sleeper_width, "sleeper_width") + d / 2
            sub = width * (np.arange(5) - 2) / 5.0
            off = (off[:, None] + sub[None, :]).ravel()
            w = np.repeat(w / 5.0, 5)
            text += (f", then through {d:g} m of ballast at 4:1 over {width:.2f} m under each "
                     "sleeper (EN 1991-2 6.3.6.3)")
        return LoadSpread(off, w, "sleepers", text)
    EI = check_positive(rail_EI, "rail_EI", fix="give the rail bending stiffness in N m^2")
    k = check_positive(foundation_modulus, "foundation_modulus",
                       fix="give the foundation modulus in N/m^2")
    b = _boef_beta(EI, k)
    dx = (s / 10 if fixed_sleepers else s) if dx is None else check_positive(dx, "dx")
    extent = 2 * np.pi / b if extent is None else check_positive(extent, "extent")
    if extent / dx > 2000:
        raise ValueError(f"load_spread: extent {extent:.3g} m sampled every {dx:.3g} m gives more "
                         "than 4000 points; give a larger dx (or check rail_EI / "
                         "foundation_modulus)")
    m = int(math.floor(extent / dx + 1e-9))
    off = dx * np.arange(-m, m + 1)
    a = b * np.abs(off)
    q = b / 2 * np.exp(-a) * (np.cos(a) + np.sin(a))
    text = (f"each axle load spread by the rail on an elastic foundation (rail EI {EI:.3g} N m^2, "
            f"foundation modulus {k:.3g} N/m^2: characteristic length {1 / b:.2f} m), "
            f"{off.size} points over +-{m * dx:.2f} m")
    if not fixed_sleepers:
        return LoadSpread(off, q / q.sum(), "boef", text)
    first = 0.5 * s if first_sleeper is None else float(first_sleeper)
    text = (f"each axle load spread by the rail over the sleepers {s:g} m apart, fixed on the "
            f"deck (the first {first:g} m after the support), as a beam on an elastic foundation "
            f"(rail EI {EI:.3g} N m^2, foundation modulus {k:.3g} N/m^2: characteristic length "
            f"{1 / b:.2f} m)")
    return LoadSpread(off, q / q.sum(), "boef", text, sleepers=(s, first))
