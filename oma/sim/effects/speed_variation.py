"""speed_variation: the train accelerates or brakes on the bridge.

The acceleration range covers plausible traction and braking (-1.5 .. +1.0 m/s^2);
its error has narrow minima (the axles must come back in phase), so the fit must
scan the whole range, both signs, before any local search (``Parameter.grid``).
The free-decay start time measured by the damping step is evidence of its own: a
free decay that starts later than the stated speed predicts means braking, earlier
means accelerating (``evidence={"free_decay_start_s": t}``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import Effect, Parameter, clip01, evidence_from, replace_model
from .vehicle_dynamics import dtw_gain

__all__ = ["SpeedVariation", "acceleration_from_timing"]

#: bounds, m/s^2: traction up to +1.0, service and emergency braking down to -1.5
LOW, HIGH = -1.5, 1.0
#: points of the coarse scan over the whole range (steps of 0.05 m/s^2, 0 included)
GRID = 51


def acceleration_from_timing(distance: float, v0: float, tau: float) -> float:
    """The constant acceleration (m/s^2) that carries a train ``distance`` m from the entry
    in ``tau`` s at entry speed ``v0`` m/s: ``a = 2 (distance - v0 tau) / tau^2``
    (NaN when ``tau <= 0``)."""
    if not (tau > 0 and math.isfinite(tau)):
        return float("nan")
    return 2.0 * (distance - v0 * tau) / tau ** 2


def _timing(model, evidence):
    """(measured start, predicted start, acceleration from them) or None."""
    t_meas = evidence.get("free_decay_start_s")
    if t_meas is None or not math.isfinite(t_meas):
        return None
    v0 = model.entry_speed
    if not v0 > 0:
        return None
    distance = model.bridge.span + float(getattr(model.train, "length", 0.0))
    t_pred = model.t_entry + distance / v0
    return t_meas, t_pred, acceleration_from_timing(distance, v0, t_meas - model.t_entry)


@dataclass(frozen=True)
class SpeedVariation(Effect):
    """A constant acceleration from the entry speed: ``PassageModel.speed`` becomes an
    ``oma.sim.speed.SpeedProfile(v0, acceleration)``.

    Signature: while the train is on the bridge the two records drift apart in
    time (dynamic time warping removes much of the error), the free decay keeps
    its frequency; and, with the damping step's evidence, the measured free decay
    starts at another time than the stated speed predicts.
    """

    name = "speed_variation"
    description = "the train accelerates or brakes on the bridge"
    parameters = (Parameter("acceleration", LOW, HIGH, 0.0, "m/s^2",
                            "constant acceleration from the entry (negative: braking); scan "
                            "both signs over the whole range before a local search",
                            null=0.0, tolerance=0.05, grid=GRID),)

    def start_from(self, model, evidence=None) -> dict:
        """The acceleration that makes the last axle leave when the measured free decay
        starts (kept within the bounds); 0 without that evidence."""
        ev = evidence_from(evidence=evidence) if evidence is not None else {}
        t = _timing(model, ev)
        a = 0.0 if t is None or not math.isfinite(t[2]) else t[2]
        return {"acceleration": float(min(HIGH, max(LOW, a)))}

    def apply(self, model, params=None):
        p = self.as_dict(params)
        if p["acceleration"] == 0.0:
            return model
        from ..speed import SpeedProfile

        return replace_model(model, speed=SpeedProfile(model.entry_speed, p["acceleration"],
                                                       allow_stop=True))

    @staticmethod
    def _timing_shift(comparison, context):
        """Relative shift of the measured free-decay start against the comparison's (the
        stated speed's) free phase start: (shift, t_measured, t_predicted) or None."""
        ev = evidence_from(context)
        t_meas = ev.get("free_decay_start_s")
        if t_meas is None or not math.isfinite(t_meas):
            return None
        t_pred = ev.get("predicted_free_decay_start_s")
        if t_pred is None:
            if "free" not in comparison.phases:
                return None
            t_pred = float(comparison.phases["free"][0])
        t_on = float(comparison.phases.get("forced", comparison.phases.get("response",
                                                                         (0.0, 0.0)))[0])
        dur = max(t_pred - t_on, 1e-3)
        return (t_meas - t_pred) / dur, t_meas, t_pred

    def signature(self, comparison, context=None) -> float:
        g_forced = dtw_gain(comparison, "forced")
        g_free = dtw_gain(comparison, "free")
        score = clip01((g_forced - 0.2) / 0.5) * clip01(1.0 - 0.5 * g_free)
        t = self._timing_shift(comparison, context)
        if t is not None:
            # 3 % of the crossing time late or early is a clear timing error
            score = max(score, clip01((abs(t[0]) - 0.01) / 0.03))
        return float(score)

    def evidence(self, comparison, context=None, params=None) -> str:
        g = dtw_gain(comparison, "forced")
        t = self._timing_shift(comparison, context)
        if t is not None:
            rel, tm, tp = t
            word = "later" if tm > tp else "earlier"
            means = "braking" if tm > tp else "accelerating"
            text = (f"the measured free decay starts at {tm:.2f} s, {abs(tm - tp):.2f} s {word} "
                    f"than the stated speed predicts ({tp:.2f} s), as a train {means} on the "
                    f"bridge; a time warp removes {100 * g:.0f} % of the error while it crosses")
        else:
            text = (f"while the train is on the bridge a time warp removes {100 * g:.0f} % of the "
                    "error: the measured response runs ahead of or behind the simulated one more "
                    "and more, as a train that accelerates or brakes")
        if params is None:
            return text
        return text + "; fitted: " + self.describe(params)

    def describe(self, params, model=None) -> str:
        a = self.as_dict(params)["acceleration"]
        if abs(a) < 5e-4:
            return "constant speed (acceleration 0 m/s^2)"
        word = "accelerates" if a > 0 else "brakes"
        text = f"the train {word} at {abs(a):.2f} m/s^2 (acceleration {a:+.2f} m/s^2)"
        if model is not None and model.entry_speed > 0:
            v0 = model.entry_speed
            L = model.bridge.span + float(getattr(model.train, "length", 0.0))
            v2 = v0 * v0 + 2 * a * L
            v1 = math.sqrt(v2) if v2 > 0 else 0.0
            text += f", {v0:.1f} m/s at entry and {v1:.1f} m/s when its last axle leaves"
        return text
