"""Stabilisation of poles over model orders.

Each pole of order n is compared with the poles of the previous order in the
set: the best match (smallest relative frequency difference plus 1 - MAC) is
found, and the pole is

- ``STABLE`` (2) when the relative frequency change is within ``freq_tol``,
  the relative damping change within ``damping_tol`` and the MAC at least
  ``mac_tol``;
- ``STABLE_FREQUENCY`` (1) when only the frequency criterion holds;
- ``UNSTABLE`` (0) otherwise, and for every pole outside the admissible
  damping range (``min_damping`` < zeta < ``max_damping``) or outside
  ``freq_range``.  The lower bound (0.05 % by default) keeps out harmonic
  lines (electrical lines at 16.7, 50 or 60 Hz and their harmonics, rotating
  machinery): a sinusoid is a pole of (almost) zero damping, stable over every
  order, that no structure has.

The classes go in the indicator ``'stability'`` of the returned PoleSet, along
with ``'admissible'`` (bool), ``'d_freq'``, ``'d_damp'`` and ``'mac_prev'``.
"""

from __future__ import annotations

import numpy as np

from .._stats import unique
from .._validation import check_fraction, check_positive, check_range
from ..core import PoleSet

__all__ = ["stabilization", "STABLE", "STABLE_FREQUENCY", "UNSTABLE", "CLASS_NAMES"]

UNSTABLE, STABLE_FREQUENCY, STABLE = 0, 1, 2
CLASS_NAMES = {UNSTABLE: "unstable", STABLE_FREQUENCY: "stable in frequency", STABLE: "stable"}


def stabilization(poles: PoleSet, *, freq_tol: float = 0.01, damping_tol: float = 0.05,
                  mac_tol: float = 0.98, max_damping: float = 0.2, min_damping: float = 5e-4,
                  freq_range=None, min_mpc: float = 0.0, min_emac: float = 0.0) -> PoleSet:
    """Classify the poles of a multi-order PoleSet by their stability over orders.

    Parameters
    ----------
    poles : PoleSet
        Poles of several model orders (from :func:`ssi_cov`, :func:`era`, ...).
    freq_tol : float
        Largest relative frequency change to the previous order (0.01 = 1 %).
    damping_tol : float
        Largest relative damping change (0.05 = 5 %).
    mac_tol : float
        Smallest MAC with the matched pole of the previous order.
    max_damping : float
        Poles with damping ratio outside (min_damping, max_damping) are
        inadmissible (classed unstable).
    min_damping : float
        Smallest admissible damping ratio (default 5e-4 = 0.05 %: harmonic
        lines, not modes, sit below it; 0 admits every positive damping).
    freq_range : (float, float), optional
        Admissible frequency band, Hz; default (0, fs / 2) when the sampling
        rate is known, else everything.
    min_mpc : float
        Poles with a smaller modal phase collinearity are inadmissible
        (default 0: no MPC criterion).
    min_emac : float
        Poles with a smaller EMAC (ERA's indicator ``'emac'``) are
        inadmissible (default 0: no EMAC criterion; ignored without the indicator).

    Returns
    -------
    PoleSet
        The same poles with the indicators described in the module docstring,
        and the criteria in ``meta['stabilization']``.
    """
    freq_tol = check_positive(freq_tol, "freq_tol")
    damping_tol = check_positive(damping_tol, "damping_tol")
    mac_tol = check_fraction(mac_tol, "mac_tol", closed_right=True)
    max_damping = check_positive(max_damping, "max_damping")
    min_damping = check_fraction(min_damping, "min_damping")
    if min_damping >= max_damping:
        raise ValueError(f"min_damping={min_damping:g} must be below max_damping="
                         f"{max_damping:g}; e.g. min_damping=5e-4, max_damping=0.2")
    min_mpc = check_fraction(min_mpc, "min_mpc", closed_right=True)
    min_emac = check_fraction(min_emac, "min_emac", closed_right=True)
    if not isinstance(poles, PoleSet):
        raise TypeError(f"poles must be a PoleSet, got {type(poles).__name__}")
    f = poles.frequency_hz
    z = poles.damping_ratio
    fs = poles.meta.get("fs")
    if freq_range is None:
        lo, hi = 0.0, (0.5 * fs if fs else np.inf)
    else:
        lo, hi = check_range(freq_range, "freq_range", low=0.0)
    admissible = (np.isfinite(f) & (z > min_damping) & (z > 0) & (z < max_damping) & (f > lo) & (f < hi))
    if "mpc" in poles.indicators and min_mpc > 0:
        admissible &= poles.indicators["mpc"] >= min_mpc
    if "emac" in poles.indicators and min_emac > 0:
        admissible &= poles.indicators["emac"] >= min_emac
    n = len(poles)
    cls = np.zeros(n, dtype=np.int64)
    d_freq = np.full(n, np.nan)
    d_damp = np.full(n, np.nan)
    mac_prev = np.full(n, np.nan)
    orders = unique(poles.orders)
    shapes = poles.shapes
    norms = np.sum(np.abs(shapes) ** 2, axis=0)
    for prev, cur in zip(orders[:-1], orders[1:]):
        ic = np.flatnonzero((poles.orders == cur) & admissible)
        ip = np.flatnonzero((poles.orders == prev) & admissible)
        if ic.size == 0 or ip.size == 0:
            continue
        df = np.abs(f[ic][:, None] - f[ip][None, :]) / f[ip][None, :]
        num = np.abs(shapes[:, ic].conj().T @ shapes[:, ip]) ** 2
        with np.errstate(invalid="ignore", divide="ignore"):
            mac = num / np.outer(norms[ic], norms[ip])
        score = df + (1 - mac)
        best = np.argmin(score, axis=1)
        rows = np.arange(ic.size)
        dfb = df[rows, best]
        macb = mac[rows, best]
        zb = z[ip][best]
        dzb = np.abs(z[ic] - zb) / zb
        d_freq[ic], d_damp[ic], mac_prev[ic] = dfb, dzb, macb
        freq_ok = dfb <= freq_tol
        cls[ic] = np.where(freq_ok & (dzb <= damping_tol) & (macb >= mac_tol), STABLE,
                           np.where(freq_ok, STABLE_FREQUENCY, UNSTABLE))
    meta = dict(poles.meta)
    meta["stabilization"] = {"freq_tol": freq_tol, "damping_tol": damping_tol, "mac_tol": mac_tol,
                             "max_damping": max_damping, "min_damping": min_damping,
                             "freq_range": [lo, hi],
                             "min_mpc": min_mpc, "min_emac": min_emac}
    out = poles.with_indicators(stability=cls, admissible=admissible, d_freq=d_freq,
                                d_damp=d_damp, mac_prev=mac_prev)
    return PoleSet(out.poles, out.shapes, out.orders, out.channels, out.method, out.indicators,
                   meta)
