"""Everything one passage simulation depends on: :class:`PassageModel`.

Every physical effect of the diagnosis (``oma.sim.effects``) is a change of a
field of this frozen dataclass (``model.replace(...)``): vehicle dynamics is
``vehicle_model='full'``, traffic stiffness is ``bridge.with_frequencies(...)``,
amplitude-dependent damping is ``amplitude_damping=AmplitudeDamping(...)``, an
approach defect is a profile in ``defects``, and so on.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .._validation import check_option, check_positive
from .bridge import BridgeModel
from .limits import check_speed
from .track import LoadSpread

__all__ = ["PassageModel", "AmplitudeDamping", "Parked", "VEHICLE_MODES", "DIRECTIONS",
           "register_effect"]

#: effect name -> effect class; filled by :mod:`oma.sim.effects` when it is imported (the
#: effects depend on this module, never the other way round)
_EFFECTS: dict = {}


def register_effect(cls):
    """Make an effect class known to :meth:`PassageModel.with_effect` by its name (a decorator)."""
    _EFFECTS[cls.name] = cls
    return cls

VEHICLE_MODES = ("moving_force", "full")
DIRECTIONS = ("x+", "x-")


@dataclass(frozen=True, eq=False)
class AmplitudeDamping:
    """Amplitude-dependent damping ``zeta_j(a) = zeta0_j + coefficient_j * a ** exponent_j``.

    ``a`` is the mode's acceleration amplitude (m/s^2) at the peak of its shape,
    estimated at every step from the modal state as
    ``omega_j^2 sqrt(q_j^2 + (qdot_j / omega_j)^2) max|phi_j|``.  The damping
    ratio is kept within ``[0, 0.99]``.

    Parameters
    ----------
    coefficient : float or array_like
        ``c_j`` per mode (or one for all), units ``(m/s^2)^-p``.
    exponent : float or array_like
        ``p_j`` (default 1: linear growth with amplitude).
    zeta0 : float or array_like, optional
        Damping at zero amplitude; default the bridge's ``damping_ratio``.
    """

    coefficient: Any
    exponent: Any = 1.0
    zeta0: Any = None

    def arrays(self, bridge: BridgeModel):
        n = bridge.n_modes
        c = np.broadcast_to(np.asarray(self.coefficient, float), (n,)).copy()
        p = np.broadcast_to(np.asarray(self.exponent, float), (n,)).copy()
        z0 = (bridge.damping_ratio.copy() if self.zeta0 is None
              else np.broadcast_to(np.asarray(self.zeta0, float), (n,)).copy())
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(p)) and np.all(np.isfinite(z0))):
            raise ValueError("amplitude_damping: coefficient, exponent and zeta0 must be finite")
        if np.any(p <= 0):
            raise ValueError(f"amplitude_damping: exponent={p.tolist()} must be > 0")
        return z0, c, p


@dataclass(frozen=True)
class Parked:
    """A train standing still with its front ``position`` m past the entry abutment.

    Use as the ``speed`` of a :class:`PassageModel` for the static load case: the
    simulation starts from the static equilibrium and stays there.
    """

    position: float

    def __post_init__(self):
        v = float(self.position)
        if not np.isfinite(v):
            raise ValueError(f"Parked.position={self.position!r} must be finite (m)")
        object.__setattr__(self, "position", v)

    def speed(self, t):
        return np.zeros(np.shape(t))

    def __call__(self, t):  # pragma: no cover - convenience
        return self.position

    def position_at(self, t):
        return np.full(np.shape(t), self.position)


@dataclass(frozen=True, eq=False)
class PassageModel:
    """One train passage over the bridge: every input of :func:`oma.sim.simulate`.

    Parameters
    ----------
    bridge : BridgeModel
    train : oma.sim.vehicles.Train
    speed : float, SpeedProfile or Parked
        m/s at entry (constant), ``Parked(position)`` for a standing train, or an object with ``position(t)``, ``speed(t)``
        (and optionally ``acceleration(t)``) of the time ``t`` since the first
        axle crossed the entry abutment.  Before entry the train runs at the
        entry speed.
    direction : {'x+', 'x-'}
        ``'x-'``: the train enters at ``x = span`` and runs towards ``x = 0``.
    t_entry : float
        s after the record start when the first axle is at the entry abutment.
    track_y : float
        Transverse position of the wheels, m (excites torsion when off the centreline).
    vehicle_model : {'moving_force', 'full'}
        ``'moving_force'``: the static axle loads only; ``'full'``: each vehicle's
        own dynamics (moving masses, oscillators, pitch-plane cars) strongly
        coupled to the bridge.
    axle_load_scale : float
        Multiplies every mass and load of the train (payload).
    irregularity : TrackProfile or None
        Vertical rail profile ``r(x)`` (m, elevation up; x in bridge coordinates,
        so the approach of an ``'x+'`` passage is at x < 0 and that of an ``'x-'``
        passage at x > span); reaches the bridge only with ``vehicle_model='full'``
        (constant moving forces do not feel the rail).
    defects : tuple
        Further profiles added to ``irregularity`` (a dip, ...).  A load-dependent
        defect (``HangingSleepers``: an object with ``profile(wheel_load)``) gets each
        axle's static wheel load (half the axle load: one rail).
    load_spread : None, LoadSpread, (offsets, weights) or an object with ``offsets``, ``weights``
        Distribution of each axle load over several points of the deck
        (e.g. 25/50/25 % over three sleepers, :func:`oma.sim.load_spread`), offsets in m
        along the track; stored as a :class:`~oma.sim.track.LoadSpread`.  None: point
        loads.  A model built for a scenario passage
        (:meth:`oma.scenario.Scenario.passage_model`) spreads the loads as the
        scenario's ``[track]`` says.
    amplitude_damping : AmplitudeDamping or None
    meta : dict
        Carried (passage number, source), not interpreted.
    """

    bridge: BridgeModel
    train: Any
    speed: Any
    direction: str = "x+"
    t_entry: float = 0.0
    track_y: float = 0.0
    vehicle_model: str = "moving_force"
    axle_load_scale: float = 1.0
    irregularity: Any = None
    defects: tuple = ()
    load_spread: Any = None
    amplitude_damping: AmplitudeDamping | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.bridge, BridgeModel):
            raise ValueError(f"bridge must be a BridgeModel, got {type(self.bridge).__name__}")
        if not hasattr(self.train, "vehicles") or not hasattr(self.train, "axle_positions"):
            raise ValueError(f"train must be an oma.sim Train, got {type(self.train).__name__}")
        check_option(self.direction, DIRECTIONS, "direction")
        check_option(self.vehicle_model, VEHICLE_MODES, "vehicle_model")
        if isinstance(self.speed, numbers.Real) and not isinstance(self.speed, bool):
            v = float(self.speed)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"speed={self.speed!r} must be a finite speed >= 0 m/s "
                                 "(use direction='x-' for the other way)")
            v = check_speed(v, allow_zero=True)
            object.__setattr__(self, "speed", v)
        elif not isinstance(self.speed, Parked) and not (hasattr(self.speed, "position")
                                                          and hasattr(self.speed, "speed")):
            raise ValueError(f"speed={self.speed!r} must be a number (m/s) or a SpeedProfile "
                             "with position(t) and speed(t)")
        for name in ("t_entry", "track_y"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, numbers.Real) or not np.isfinite(val):
                raise ValueError(f"{name}={val!r} must be a finite number")
            object.__setattr__(self, name, float(val))
        if np.any(self.bridge.transverse[:, 1] != 0):
            y0, y1 = self.bridge.width
            tol = 0.25 * (y1 - y0) + 1e-9
            if not (y0 - tol <= self.track_y <= y1 + tol):
                raise ValueError(f"track_y={self.track_y:g} m lies outside the deck width "
                                 f"{y0:g} .. {y1:g} m of the bridge (its torsion modes would be "
                                 "extrapolated); give the track's transverse position on the deck")
        check_positive(self.axle_load_scale, "axle_load_scale",
                       fix="1.0 is the catalogue load; 1.1 is 10 % heavier")
        object.__setattr__(self, "axle_load_scale", float(self.axle_load_scale))
        d = self.defects
        if d is None:
            d = ()
        elif not isinstance(d, (tuple, list)):
            d = (d,)
        object.__setattr__(self, "defects", tuple(d))
        for prof, name in [(self.irregularity, "irregularity")] + [(p, f"defects[{i}]")
                                                                  for i, p in enumerate(self.defects)]:
            if prof is None:
                continue
            if not (callable(prof) or hasattr(prof, "profile_for_load") or hasattr(prof, "profile")):
                raise ValueError(f"{name} must be a track profile (callable r(x), with slope(x)), "
                                 f"got {type(prof).__name__}")
        if self.amplitude_damping is not None and not isinstance(self.amplitude_damping,
                                                                 AmplitudeDamping):
            raise ValueError("amplitude_damping must be an AmplitudeDamping or None")
        if self.amplitude_damping is not None:
            self.amplitude_damping.arrays(self.bridge)
        ls = self.load_spread
        if ls is not None and not isinstance(ls, LoadSpread):
            if hasattr(ls, "offsets") and hasattr(ls, "weights"):
                ls = LoadSpread(ls.offsets, ls.weights)
            else:
                try:
                    o, w = ls
                except (TypeError, ValueError):
                    raise ValueError("load_spread must be None, a LoadSpread, (offsets, weights) or "
                                     "an object with offsets and weights") from None
                try:
                    ls = LoadSpread(o, w)
                except ValueError as exc:
                    raise ValueError(f"load_spread: {exc}".replace("LoadSpread", "load_spread")
                                     .replace("load_spread: load_spread", "load_spread")) from None
            object.__setattr__(self, "load_spread", ls)
        object.__setattr__(self, "meta", dict(self.meta or {}))

    @property
    def load_distribution(self) -> str:
        """How each axle load reaches the deck, in plain words."""
        if self.load_spread is None:
            return "each axle load at one point of the deck (point loads)"
        return self.load_spread.description

    @property
    def description(self) -> str:
        """The passage model in plain words: train, vehicle model, speed, track, load spread."""
        tr = self.train
        n_ax = len(getattr(tr, "axle_positions", ()))
        veh = ("static axle loads (moving forces)" if self.vehicle_model == "moving_force"
               else "its vehicles' own dynamics (inertia and suspensions)")
        if isinstance(self.speed, Parked):
            sp = f"standing with its front {self.speed.position:g} m past the entry"
        elif isinstance(self.speed, float):
            sp = f"{self.speed:g} m/s ({3.6 * self.speed:.0f} km/h) constant"
        else:
            acc = getattr(self.speed, "acceleration", None)
            acc = acc if isinstance(acc, numbers.Real) else None
            sp = (f"{self.entry_speed:g} m/s at entry"
                  + ("" if acc is None else (f", accelerating at {acc:g} m/s^2" if acc > 0 else
                                             f", braking at {-acc:g} m/s^2" if acc < 0 else
                                             ", constant")))
        scale = "" if self.axle_load_scale == 1.0 else f", loads x {self.axle_load_scale:g}"
        extras = []
        if self.irregularity is not None:
            extras.append("a rail irregularity profile")
        if self.defects:
            extras.append(f"{len(self.defects)} local track defect(s)")
        if self.amplitude_damping is not None:
            extras.append("amplitude-dependent damping")
        extra = ("; with " + ", ".join(extras)) if extras else ""
        return (f"train {getattr(tr, 'name', '?')!r} ({n_ax} axles) as {veh}{scale}, {sp}, "
                f"direction {self.direction}, track at y = {self.track_y:g} m; "
                f"{self.load_distribution}{extra}")

    def replace(self, **changes) -> "PassageModel":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def with_effect(self, effect, params=None) -> "PassageModel":
        """A copy with a physical effect added (see :mod:`oma.sim.effects`).

        Parameters
        ----------
        effect : str or Effect
            An effect name of SCENARIO.md (``'vehicle_dynamics'``, ``'traffic_stiffness'``,
            ...) or an Effect object.
        params : mapping or sequence, optional
            Its parameter values (default: each parameter's start value).

        Examples
        --------
        ``model.with_effect("traffic_stiffness", {"frequency_scale": 0.96})``
        """
        if isinstance(effect, str):
            if effect not in _EFFECTS:
                known = ", ".join(_EFFECTS) or "none (import oma.sim.effects)"
                raise ValueError(f"unknown effect {effect!r}; known effects are {known}")
            effect = _EFFECTS[effect]()
        if not hasattr(effect, "apply"):
            raise ValueError(f"effect must be an effect name or an Effect, got "
                             f"{type(effect).__name__}")
        return effect.apply(self, params)

    @property
    def entry_speed(self) -> float:
        """Speed at entry, m/s."""
        if isinstance(self.speed, float):
            return self.speed
        if isinstance(self.speed, Parked):
            return 0.0
        return float(np.asarray(self.speed.speed(self._t0())))

    def front_position(self, t) -> np.ndarray:
        """Distance (m) the first axle has travelled past the entry abutment at record time ``t``."""
        tau = np.asarray(t, float) - self.t_entry
        if isinstance(self.speed, float):
            return self.speed * tau
        if isinstance(self.speed, Parked):
            return np.full(np.shape(tau), self.speed.position)
        v0 = self.entry_speed
        pos = np.array(np.where(tau >= 0, 0.0, v0 * tau), dtype=float)
        after = tau >= 0
        if np.any(after):
            pos[after] = np.asarray(self.speed.position(tau[after] + self._t0()), float)
        return pos

    def _t0(self) -> float:
        # a SpeedProfile may carry its own time origin (t_start); t_entry of the model rules
        return float(getattr(self.speed, "t_start", 0.0))

    def kinematics(self, t):
        """``(s, sdot, sddot)`` of the train front at record times ``t`` (m, m/s, m/s^2)."""
        t = np.asarray(t, float)
        s = self.front_position(t)
        if isinstance(self.speed, float):
            return s, np.full_like(t, self.speed), np.zeros_like(t)
        tau = t - self.t_entry
        after = tau >= 0
        sd = np.full_like(t, self.entry_speed)
        if isinstance(self.speed, Parked):
            return s, sd, np.zeros_like(t)
        if np.any(after):
            sd[after] = np.asarray(self.speed.speed(tau[after] + self._t0()), float)
        sdd = np.gradient(sd, t) if t.size > 1 else np.zeros_like(t)
        return s, sd, sdd
