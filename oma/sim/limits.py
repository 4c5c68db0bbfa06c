"""Physical and size limits of the simulator: inputs beyond them are refused before any work.

MAX_SPEED            m/s (540 km/h); service trains run up to 100 m/s (360 km/h)
MAX_ACCELERATION     m/s^2 of traction or braking
MAX_FREQUENCY        Hz: the highest ``max_frequency`` a bridge model may keep
MAX_MODES            modes of one bridge model
MAX_STATE_VALUES     values one simulation may allocate (8 bytes each: 1.5 GiB)
MAX_SWEEP_STEPS      time steps over all speeds of one sweep (about half an hour on one core)

Each check names the value, the limit and the fix (``simulate`` and ``sweep`` check
their sizes before allocating; ``oma.sim.simulate.sweep_size`` estimates a sweep's time).
"""

from __future__ import annotations

__all__ = ["MAX_SPEED", "MAX_FREQUENCY", "MAX_MODES", "MAX_STATE_VALUES", "MAX_SWEEP_STEPS",
           "MAX_ACCELERATION",
           "check_speed"]

#: m/s (540 km/h): beyond any train that runs, and where the moving-load model ends
MAX_SPEED = 150.0
#: Hz: the highest mode a bridge model may keep
MAX_FREQUENCY = 500.0
#: m/s^2: a train's acceleration or braking (emergency braking is about 1.5-2.5 m/s^2)
MAX_ACCELERATION = 5.0
#: modes of one bridge model
MAX_MODES = 400
#: values of one simulation's stored states (samples x (modes + vehicle states + sensors) x 3)
MAX_STATE_VALUES = 2.0e8
#: time steps x speeds of one sweep (about an hour on one core)
MAX_SWEEP_STEPS = 5.0e9


def check_speed(value, name: str = "speed", *, allow_zero: bool = False) -> float:
    """``value`` as a float in m/s, or ValueError naming the limit.

    Parameters
    ----------
    allow_zero : bool
        Accept 0 (a standing train at the entry).
    """
    import math

    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name}={value!r} must be a finite speed > 0 m/s"
                         + (" (0 for a train standing at the entry)" if allow_zero else ""))
    if v > MAX_SPEED:
        raise ValueError(f"{name}={v:g} m/s is above the limit of {MAX_SPEED:g} m/s "
                         f"({3.6 * MAX_SPEED:.0f} km/h): no train runs that fast; give the speed "
                         "in m/s (km/h / 3.6)")
    return v
