"""Checks before a diagnosis: what the user must look at before trusting a fit.

- a sensor whose measured signal is anti-correlated with the baseline is probably
  inverted (mounted the other way, or counted downward-positive): reported, never
  aligned away;
- passages that all run at one speed cannot tell speed-dependent effects apart;
- a unit the scenario gives that contradicts the unit the record file states.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

__all__ = ["sensor_correlations", "inverted_sensor_warnings", "speed_spread_warning",
           "unit_conflicts"]


def sensor_correlations(comparison, phase: str = "response") -> dict:
    """Correlation coefficient of measured and simulated signal per sensor in ``phase``.

    Returns
    -------
    dict
        Sensor -> r in [-1, 1] (NaN for a silent channel).
    """
    c = comparison
    if phase not in c.phases:
        phase = "response"
    sl = c.phase_slice(phase)
    out = {}
    for k, name in enumerate(c.channels):
        n = np.asarray(c.simulated.data[k, sl], float)
        e = np.asarray(c.measured.data[k, sl], float)
        ok = np.isfinite(n) & np.isfinite(e)
        n, e = n[ok], e[ok]
        if n.size:
            n, e = n - n.mean(), e - e.mean()
        den = float(np.sqrt(np.sum(n * n) * np.sum(e * e)))
        out[str(name)] = float(np.sum(n * e) / den) if den > 0 else float("nan")
    return out


def inverted_sensor_warnings(comparisons: Mapping, *, threshold: float = -0.5) -> tuple[list, dict]:
    """Sensors whose measured signal is anti-correlated with the baseline.

    Parameters
    ----------
    comparisons : mapping
        Passage name -> Comparison of the baseline.
    threshold : float
        A sensor whose correlation, averaged over the passages, is below this is flagged.

    Returns
    -------
    warnings : list of str
    correlations : dict
        Sensor -> {passage: r}.
    """
    per: dict = {}
    for name, c in comparisons.items():
        for s, r in sensor_correlations(c).items():
            per.setdefault(s, {})[str(name)] = r
    out = []
    for s, d in per.items():
        vals = np.array([v for v in d.values() if np.isfinite(v)])
        if vals.size and float(vals.mean()) < threshold:
            rs = ", ".join(f"{v:.2f}" for v in d.values())
            out.append(f"{s}: measured and simulated are anti-correlated (r = {rs} on "
                       f"passage(s) {', '.join(d)}): is the sensor inverted (mounted the other "
                       "way or counted downward-positive)? Its sign was not changed")
    return out, per


def speed_spread_warning(speeds: Sequence[float], *, min_ratio: float = 1.15) -> str:
    """A warning when the passages' speeds are too close for speed-dependent effects
    (vehicle dynamics, speed change, track irregularities) to be told apart from
    speed-independent ones ("" otherwise)."""
    v = np.asarray([float(s) for s in speeds], float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size < 2:
        return ""
    if v.max() / v.min() < min_ratio:
        return (f"passages[*].speed: every passage runs at {v.min():.1f}-{v.max():.1f} m/s; "
                "effects that depend on speed cannot be told apart from those that do not "
                f"with these passages (a spread of at least {100 * (min_ratio - 1):.0f} % is "
                "needed); add a passage at another speed")
    return ""


def unit_conflicts(stated: Mapping, in_file: Mapping, *, file: str = "") -> list[str]:
    """Channels whose scenario unit contradicts the unit the record file states.

    Parameters
    ----------
    stated : mapping
        Sensor -> unit given in the scenario (``[[sensors]] units``).
    in_file : mapping
        Channel -> unit the file states (None or '' when it states none).

    Returns
    -------
    list of str
        One message per conflict, naming both units.
    """
    try:
        from ..core.units import normalise_unit
    except ImportError:  # pragma: no cover
        def normalise_unit(u):
            return str(u).strip().lower()

    def same(a, b):
        try:
            return normalise_unit(a) == normalise_unit(b)
        except (ValueError, KeyError):
            return str(a).strip().lower() == str(b).strip().lower()

    out = []
    for ch, u_file in in_file.items():
        if not u_file or ch not in stated or not stated[ch]:
            continue
        if not same(str(stated[ch]), str(u_file)):
            where = file or "the record file"
            out.append(f"sensor {ch}: the scenario says units = {stated[ch]!r} but {where} "
                       f"states {u_file!r}; correct [[sensors]] units or the file")
    return out
