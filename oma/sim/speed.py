"""Speed profiles of a passage: constant speed, or constant acceleration from the entry.

``SpeedProfile(v0, acceleration, t_start)``: the train front (first axle) enters at
``t_start`` with speed ``v0``; before ``t_start`` it runs at the constant ``v0``; from
``t_start`` on it accelerates (``acceleration > 0``) or brakes (``< 0``) uniformly.  A
braking train that would stop stays where it stopped (only with ``allow_stop=True``).

    position(t) = v0 tau + a tau^2 / 2,   tau = t - t_start >= 0   (m travelled since entry)
    speed(t)    = v0 + a tau
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SpeedProfile"]


@dataclass(frozen=True)
class SpeedProfile:
    """Speed of a train: ``v0`` (m/s) at ``t_start`` (s), then constant ``acceleration`` (m/s^2).

    Parameters
    ----------
    v0 : float
        Speed at entry, m/s, > 0.
    acceleration : float, optional
        m/s^2 (default 0); negative for braking.
    t_start : float, optional
        Time (s) at which the first axle is at the entry (position 0).
    allow_stop : bool, optional
        Accept a braking profile that stops (``check_clears`` then refuses nothing);
        after the stop the position stays constant and the speed is 0.

    Raises
    ------
    ValueError
        For v0 <= 0 or non-finite numbers.
    """

    v0: float
    acceleration: float = 0.0
    t_start: float = 0.0
    allow_stop: bool = False

    def __post_init__(self):
        for name in ("v0", "acceleration", "t_start"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(float(v)):
                raise ValueError(f"SpeedProfile.{name}={v!r} must be a finite number")
            object.__setattr__(self, name, float(v))
        if self.v0 <= 0:
            raise ValueError(
                f"SpeedProfile.v0={self.v0!r} m/s must be > 0; a train that enters the span moves "
                f"(a parked train is a static load case, not a passage)")
        from .limits import MAX_ACCELERATION, check_speed

        check_speed(self.v0, "SpeedProfile.v0")
        if abs(self.acceleration) > MAX_ACCELERATION:
            raise ValueError(f"SpeedProfile.acceleration={self.acceleration:g} m/s^2 is beyond the "
                             f"limit of +-{MAX_ACCELERATION:g} m/s^2 (trains brake at about 1-2.5 "
                             "m/s^2); give it in m/s^2")

    # ------------------------------------------------------------------ derived
    @property
    def stop_time(self) -> float:
        """Time at which a braking train stops (inf when it never stops), s."""
        if self.acceleration >= 0:
            return math.inf
        return self.t_start - self.v0 / self.acceleration

    @property
    def stop_distance(self) -> float:
        """Distance from the entry at which a braking train stops (inf when it never stops), m."""
        if self.acceleration >= 0:
            return math.inf
        return -self.v0 ** 2 / (2 * self.acceleration)

    def position(self, t) -> np.ndarray:
        """Distance (m) the train front has travelled since the entry (negative before)."""
        t = np.asarray(t, dtype=float)
        tau = t - self.t_start
        tau_a = np.clip(tau, 0.0, self.stop_time - self.t_start)
        ahead = self.v0 * tau_a + 0.5 * self.acceleration * tau_a ** 2
        return np.where(tau < 0, self.v0 * tau, ahead)

    def speed(self, t) -> np.ndarray:
        """Speed at time ``t``, m/s (0 after a stop)."""
        t = np.asarray(t, dtype=float)
        tau = t - self.t_start
        v = self.v0 + self.acceleration * np.clip(tau, 0.0, None)
        v = np.where(tau < 0, self.v0, v)
        return np.maximum(v, 0.0)

    def time_at(self, x) -> np.ndarray:
        """Time (s) at which the front has travelled ``x`` m (inf where it never gets there)."""
        x = np.asarray(x, dtype=float)
        a, v0 = self.acceleration, self.v0
        out = np.empty(np.shape(x))
        neg = x < 0
        out[neg] = self.t_start + x[neg] / v0
        pos = ~neg
        xp = x[pos]
        if a == 0:
            tau = xp / v0
        else:
            disc = v0 * v0 + 2 * a * xp
            with np.errstate(invalid="ignore"):
                tau = np.where(disc >= 0, 2 * xp / (v0 + np.sqrt(np.maximum(disc, 0.0))), np.inf)
            if a < 0:
                tau = np.where(xp > self.stop_distance, np.inf, tau)
        out[pos] = self.t_start + tau
        return out if out.ndim else float(out)

    def check_clears(self, distance: float, *, what: str = "the train") -> None:
        """Raise ValueError when the train stops before travelling ``distance`` m.

        Use ``distance = span + train length``: the last axle must leave the span.
        Does nothing when ``allow_stop`` is True.
        """
        if self.allow_stop or self.stop_distance >= distance:
            return
        raise ValueError(
            f"{what} brakes at {self.acceleration} m/s^2 from {self.v0} m/s and stops after "
            f"{self.stop_distance:.1f} m, before its last axle leaves the span ({distance:.1f} m "
            f"from the entry); brake less (acceleration >= {-self.v0 ** 2 / (2 * distance):.4g} "
            f"m/s^2) or pass allow_stop=True")
