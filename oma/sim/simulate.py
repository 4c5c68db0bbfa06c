"""Simulate a train passage: :func:`simulate` (one passage) and :func:`sweep` (many speeds).

Newmark time integration in modal coordinates (``beta = 1/4, gamma = 1/2`` by
default, general ``beta, gamma`` allowed).  Moving forces give uncoupled modal
equations under a time-varying force; vehicles with inertia or suspensions are
strongly coupled to the bridge by displacement compatibility (wheel =
bridge deflection under the axle + rail profile) and solved with the bridge as
one system every step.  Off the span the wheels follow the rail on rigid
ground, so a vehicle reaches the bridge already oscillating when the approach
has a defect.

Time step rule
--------------
A given ``dt`` must obey ``dt <= 1 / (10 f_max)`` with ``f_max`` the highest
bridge frequency kept (and, for ``vehicle_model='full'``, the highest vehicle
frequency with the wheels held); for ``2 beta < gamma`` (conditionally stable
schemes) also ``omega_max dt < 0.9 / sqrt(gamma/2 - beta)``.  The default ``dt``
is finer, for accurate time histories: the largest ``1 / (fs k)`` (integer
``k``, so output samples fall on steps) with ``dt <= 1 / (100 f_max)``: the
Newmark period error ``(omega dt)^2 / 12`` of the highest mode is then 0.03 %.
(At 10 steps per period it is 3 %, and the acceleration time history of a
4-mode bridge under a moving-force train differs from the exact one by 2 % of
its peak.)
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .._validation import check_option, check_positive
from ..core import Record, SensorLayout
from . import _kernels
from ._assembly import assemble_train, newmark_blocks
from .bridge import BridgeModel
from .limits import MAX_STATE_VALUES, MAX_SWEEP_STEPS, MAX_SPEED
from .model import PassageModel

__all__ = ["simulate", "SimulationResult", "sweep", "SweepResult", "resonance_speeds",
           "characteristic_spacing", "time_step", "simulation_size", "sweep_size"]

#: seconds per (time step x mode x (1 + output points)) of the sweep kernel on one core
#: (measured by benchmarks/bench_sim.py; used for the run-time estimate only)
SWEEP_SECONDS_PER_UNIT = 4e-9
#: a sweep estimated to take longer than this (s) reports its progress
PROGRESS_SECONDS = 2.0

#: steps per period of the highest mode kept: the coarsest dt accepted
STEPS_PER_PERIOD = 10
#: steps per period of the highest mode kept by the default dt
DEFAULT_STEPS_PER_PERIOD = 100
#: steps per period of the highest mode in :func:`sweep` (peaks within 1.2 % of a sampled sine)
SWEEP_STEPS_PER_PERIOD = 20
#: default run-in (s) before the record start when the vehicles meet a rail profile
RUN_IN = 2.0


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """What :func:`simulate` returns.

    Attributes
    ----------
    record : oma.Record
        Deck response at the sensors (acceleration m/s^2 or displacement m, z up),
        channels named as the sensors; t = 0 is the record start.
    contact_forces : ndarray, shape (n_axles, n_samples)
        Wheel-rail contact force of each axle, N (compression positive; the static
        axle load for moving forces).
    vehicle_response : dict
        ``'displacement'``, ``'velocity'``, ``'acceleration'``: arrays (n_vehicle_dofs, n_samples)
        of the vehicles' internal DOFs (m or rad, from static equilibrium, z up);
        ``'dofs'``: a label per DOF; ``'vehicle'``: the vehicle index of each DOF.
    time : ndarray, shape (n_samples,)
        s from the record start.
    modal : dict
        ``'q'``, ``'qdot'``, ``'qddot'``: modal coordinates (n_modes, n_samples).
    axle_x : ndarray, shape (n_axles, n_samples)
        Position of each axle in bridge coordinates, m.
    model : PassageModel
    dt : float
        Integration step, s.
    """

    record: Record
    contact_forces: np.ndarray
    vehicle_response: dict
    time: np.ndarray
    modal: dict
    axle_x: np.ndarray
    model: PassageModel
    dt: float

    @property
    def on_bridge(self) -> tuple[float, float]:
        """``(t_first_axle_on, t_last_axle_off)`` in record time, s (NaN when never on)."""
        L = self.model.bridge.span
        on = np.any((self.axle_x >= 0) & (self.axle_x <= L), axis=0)
        if not on.any():
            return (math.nan, math.nan)
        idx = np.flatnonzero(on)
        return (float(self.time[idx[0]]), float(self.time[idx[-1]]))


# ---------------------------------------------------------------------------
# input helpers
# ---------------------------------------------------------------------------

def _sensors(sensors, bridge: BridgeModel):
    zs = []
    if isinstance(sensors, SensorLayout):
        names, xy = [], []
        for s in sensors:
            if s.direction not in (None, "z"):
                continue
            y = s.position[1]
            if not np.isfinite(y):
                y = bridge.deck_y(s.deck) if s.deck is not None else bridge.decks[0][1]
            names.append(s.name)
            xy.append((s.position[0], y))
            zs.append(float(s.position[2]) if len(s.position) > 2 else 0.0)
    else:
        names, xy = [], []
        for i, row in enumerate(sensors):
            try:
                name, x, y = row
            except (TypeError, ValueError):
                raise ValueError(f"sensors[{i}]={row!r} must be (name, x, y) with x, y in m") from None
            names.append(str(name))
            xy.append((float(x), float(y)))
            zs.append(0.0)
    if not names:
        raise ValueError("sensors is empty: give a SensorLayout or a list of (name, x, y) "
                         "with vertical sensors")
    xy = np.array(xy, dtype=float)
    for n, (x, _) in zip(names, xy):
        if not np.isfinite(x) or x < -1e-9 or x > bridge.span + 1e-9:
            raise ValueError(f"sensor {n!r} at x={float(x)!r} m lies outside the span 0 <= x <= "
                             f"{bridge.span:g} m; correct its x position")
    return names, xy, np.array(zs, dtype=float)


def _spread(load_spread):
    if load_spread is None:
        return np.zeros(1), np.ones(1)
    if hasattr(load_spread, "offsets") and hasattr(load_spread, "weights"):
        o, w = load_spread.offsets, load_spread.weights
    else:
        try:
            o, w = load_spread
        except (TypeError, ValueError):
            raise ValueError("load_spread must be None, (offsets, weights) or an object with "
                             "offsets and weights") from None
    o = np.atleast_1d(np.asarray(o, float))
    w = np.atleast_1d(np.asarray(w, float))
    if o.shape != w.shape or o.size == 0:
        raise ValueError(f"load_spread: {o.size} offsets for {w.size} weights; give one weight "
                         "per offset")
    if not np.isclose(w.sum(), 1.0, rtol=1e-6):
        raise ValueError(f"load_spread weights sum to {w.sum():g}; they must sum to 1")
    return o, w


def shape_table(bridge: BridgeModel, track_y: float, load_spread=None):
    """Wheel shape tables ``(tab, tab1, tab2, x0, dx)`` on a uniform x grid.

    ``tab[:, j]`` is mode j's shape seen by a wheel at x on the track ``y = track_y``,
    averaged over the load-spread points (zero off the span); ``tab1``, ``tab2``
    are its first and second x-derivatives.  The spread costs nothing in the time
    stepping: it is folded into these tables once
    (:meth:`BridgeModel.along_spread`, exact).
    """
    off, w = _spread(load_spread)
    L = bridge.span
    lo, hi = -max(0.0, off.max()), L - min(0.0, off.min())
    n_x = max(4001, 64 * bridge.n_terms + 1)
    x = np.linspace(lo, hi, n_x)
    across = bridge.across(track_y)[0]
    if getattr(load_spread, "sleepers", None) is not None:
        # sleepers fixed on the deck: sum over sleepers of share(x_s - x) * phi(x_s)
        xs = load_spread.sleeper_x(L)
        on = (xs > 0.0) & (xs < L)
        phi = np.zeros((xs.size, bridge.n_modes))
        phi[on] = bridge.along(xs[on]) * across
        tab = _mm(load_spread.sleeper_shares(x, xs, L), phi)
        dx = float(x[1] - x[0])
        tab1 = np.gradient(tab, dx, axis=0)
        tab2 = np.gradient(tab1, dx, axis=0)
        return (np.ascontiguousarray(tab), np.ascontiguousarray(tab1),
                np.ascontiguousarray(tab2), float(lo), dx)
    tabs = [np.ascontiguousarray(bridge.along_spread(x, off, w, derivative=d) * across)
            for d in range(3)]
    return tabs[0], tabs[1], tabs[2], float(lo), float(x[1] - x[0])


def time_step(bridge: BridgeModel, fs: float, *, vehicle_hz: float = 0.0, dt=None,
              beta: float = 0.25, gamma: float = 0.5, check: bool = True) -> tuple[float, int]:
    """The integration step and the number of steps per output sample.

    Returns ``(dt, k)`` with ``dt = 1 / (fs k)``.  ValueError when a given ``dt``
    breaks the rule of this module or does not divide ``1/fs``.
    """
    fmax = max(bridge.max_frequency, vehicle_hz)
    limit = 1.0 / (STEPS_PER_PERIOD * fmax)
    if 2 * beta < gamma:
        crit = 1.0 / math.sqrt(gamma / 2 - beta) / (2 * math.pi * fmax)
        limit = min(limit, 0.9 * crit)
    if dt is None:
        fine = min(limit, 1.0 / (DEFAULT_STEPS_PER_PERIOD * fmax))
        k = max(1, int(math.ceil(1.0 / (fs * fine) - 1e-9)))
        return 1.0 / (fs * k), k
    dt = check_positive(dt, "dt")
    k = 1.0 / (fs * dt)
    if abs(k - round(k)) > 1e-6 * max(1.0, k) or round(k) < 1:
        raise ValueError(f"dt={dt!r} s must divide the output interval 1/fs = {1 / fs:g} s "
                         f"(dt = 1/(fs k) for an integer k); use dt={1 / (fs * max(1, math.ceil(k))):g}")
    if check and dt > limit * (1 + 1e-9):
        src = (f"the bridge's highest mode is {bridge.max_frequency:g} Hz" if fmax == bridge.max_frequency
               else f"the vehicles' highest frequency (wheels held) is {vehicle_hz:g} Hz")
        raise ValueError(f"dt={dt:g} s is too coarse for the modes kept: {src} and the rule is "
                         f"dt <= 1/({STEPS_PER_PERIOD} f_max) = {limit:g} s; use a smaller dt "
                         "(or dt=None), or keep fewer modes")
    return dt, int(round(k))


def _profile_arrays(model: PassageModel, X: np.ndarray, xdot: np.ndarray, t: np.ndarray,
                    loads: np.ndarray):
    """Rail profile r, rdot, rddot under every axle: arrays (n_steps + 1, n_axles)."""
    profs = ([model.irregularity] if model.irregularity is not None else []) + list(model.defects)
    n_t, n_ax = X.shape
    R = np.zeros((n_t, n_ax))
    Rs = np.zeros((n_t, n_ax))
    for p in profs:
        cache = {}
        for i in range(n_ax):
            if callable(p):
                prof = p
            else:  # load-dependent defect (hanging sleepers): the wheel load is half the axle load
                key = round(float(loads[i]), 6)
                if key not in cache:
                    cache[key] = (p.profile_for_load(loads[i] / 2) if hasattr(p, "profile_for_load")
                                  else p.profile(loads[i] / 2))
                prof = cache[key]
            xi = X[:, i]
            if i == 0:
                _check_profile_ends(prof, X)
            R[:, i] += np.asarray(prof(xi), float)
            if hasattr(prof, "slope"):
                Rs[:, i] += np.asarray(prof.slope(xi), float)
            else:
                h = 1e-3
                Rs[:, i] += (np.asarray(prof(xi + h), float) - np.asarray(prof(xi - h), float)) / (2 * h)
    Rd = Rs * xdot[:, None]
    Rdd = np.gradient(Rd, t, axis=0) if n_t > 1 else np.zeros_like(Rd)
    for a, nm in ((R, "r"), (Rd, "rdot"), (Rdd, "rddot")):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"the rail profile gives non-finite {nm} under the axles; check the "
                             "irregularity/defects (their x range must cover the approach)")
    return (np.ascontiguousarray(R), np.ascontiguousarray(Rd), np.ascontiguousarray(Rdd))


def _check_profile_ends(prof, X):
    """Warn when the wheels run over an end of a sampled profile whose value there is not 0."""
    x = getattr(prof, "x", None)
    r = getattr(prof, "r", None)
    if x is None or r is None:
        return
    lo, hi = float(np.min(X)), float(np.max(X))
    for xe, re, side in ((x[0], r[0], "starts"), (x[-1], r[-1], "ends")):
        if lo < xe < hi and abs(re) > 1e-9:
            import warnings

            warnings.warn(f"the rail profile {side} at x={xe:g} m with r={re * 1e3:.3g} mm inside the "
                          f"wheels' path ({lo:.1f} .. {hi:.1f} m): the wheels jump there; give a "
                          "profile that covers the whole path (e.g. irregularity_profile(..., "
                          f"start={np.floor(lo) - 10:g}))", UserWarning, stacklevel=4)


_DOF_LABELS = {
    "PitchPlaneCar": ("body z", "body pitch", "front bogie z", "front bogie pitch",
                      "rear bogie z", "rear bogie pitch"),
    "AxleSingleOscillator": ("sprung z",),
    "AxleDoubleOscillator": ("sprung z",),
}


def _dof_labels(train):
    labels, veh = [], []
    for iv, v in enumerate(train.vehicles):
        names = _DOF_LABELS.get(type(v).__name__, tuple(f"dof{k}" for k in range(v.n_internal)))
        for k in range(v.n_internal):
            labels.append(f"{iv}:{names[k] if k < len(names) else f'dof{k}'}")
            veh.append(iv)
    return tuple(labels), np.asarray(veh, dtype=np.int64)


def _mm(a, b):
    """Matrix product without BLAS (see :func:`oma.sim.bridge._mm`)."""
    return np.einsum("ij,jk->ik", a, b)


def _mv(a, x):
    return np.einsum("ij,j->i", a, x)


def _dense_initial(bridge, vs, H, H1, H2, r, rd, rdd, dq0=None, dv0=None):
    """Static equilibrium (internal velocities zero), plus an optional modal offset and
    velocity, and the consistent initial accelerations."""
    n_m, n_f, n_ax = bridge.n_modes, vs.n_internal, vs.n_axles
    Kb = bridge.omega ** 2 * bridge.modal_mass
    Kff = np.zeros((n_f, n_f))
    Cff = np.zeros((n_f, n_f))
    Kfc = np.zeros((n_f, n_ax))
    Cfc = np.zeros((n_f, n_ax))
    for iv in range(vs.n_vehicles):
        f0, f1 = vs.f_start[iv], vs.f_start[iv + 1]
        a0, a1 = vs.a_start[iv], vs.a_start[iv + 1]
        Kff[f0:f1, f0:f1] = vs.Kff[iv, :f1 - f0, :f1 - f0]
        Cff[f0:f1, f0:f1] = vs.Cff[iv, :f1 - f0, :f1 - f0]
        Kfc[f0:f1, a0:a1] = vs.Kfc[iv, :f1 - f0, :a1 - a0]
        Cfc[f0:f1, a0:a1] = vs.Cfc[iv, :f1 - f0, :a1 - a0]
    Kc = np.diag(vs.Kc)
    A = np.zeros((n_m + n_f, n_m + n_f))
    A[:n_m, :n_m] = np.diag(Kb) + _mm(_mm(H.T, Kc), H)
    A[:n_m, n_m:] = _mm(H.T, Kfc.T)
    A[n_m:, :n_m] = _mm(Kfc, H)
    A[n_m:, n_m:] = Kff
    b = np.concatenate([-_mv(H.T, vs.W + vs.Kc * r), -_mv(Kfc, r)])
    x = np.linalg.solve(A, b)
    q0, u0 = x[:n_m], x[n_m:]
    dq0 = np.zeros(n_m) if dq0 is None else dq0
    v0 = np.zeros(n_m) if dv0 is None else dv0
    q0 = q0 + dq0
    Cb = 2 * bridge.damping_ratio * bridge.omega * bridge.modal_mass
    z0 = _mv(H, q0) + r
    zd0 = _mv(H, v0) + _mv(H1, q0) + rd
    Mq = np.diag(bridge.modal_mass) + _mm(H.T * vs.Mc, H)
    rq = -Kb * q0 - Cb * v0 - _mv(H.T, vs.W + vs.Mc * (2 * _mv(H1, v0) + _mv(H2, q0) + rdd)
                                  + vs.Cc * zd0 + vs.Kc * z0 + _mv(Kfc.T, u0))
    a_q = np.linalg.solve(Mq, rq)
    a_f = (-_mv(Kff, u0) - _mv(Cfc, zd0) - _mv(Kfc, z0)) / vs.Mff if n_f else np.zeros(0)
    return q0, u0, a_q, a_f


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------

def simulate(model: PassageModel, *, fs: float, duration: float, sensors,
             quantity: str = "acceleration", beta: float = 0.25, gamma: float = 0.5,
             dt: float | None = None, run_in: float | None = None,
             check_dt: bool = True, initial_modal=None,
             store_states: bool = True) -> SimulationResult:
    """Simulate one passage and return the deck response at the sensors as a Record.

    Parameters
    ----------
    model : PassageModel
        Bridge, train, speed, entry time, track position, vehicle model, effects.
    fs : float
        Output sampling rate, Hz.
    duration : float
        Record length, s (from the record start t = 0).
    sensors : SensorLayout or sequence of (name, x, y)
        Where the deck response is wanted (x along the span, y across, m).  The
        model is vertical: sensors of a layout with direction 'x' or 'y' are
        left out of the record (NaN y: the sensor's deck, else the first deck).
    quantity : {'acceleration', 'displacement'}
        m/s^2 or m, z up (a load deflects the deck to negative values).
    beta, gamma : float
        Newmark parameters (default: average acceleration, unconditionally stable).
    dt : float, optional
        Integration step, s; default the largest ``1/(fs k)`` with
        ``dt <= 1/(100 f_max)`` (see the time step rule of this module).
    run_in : float, optional
        Seconds simulated before t = 0 (and discarded), so that vehicles on a
        rail profile start in their steady motion.  Default 2 s when the
        vehicles meet a rail profile, else 0.
    check_dt : bool
        Enforce the ``dt <= 1/(10 f_max)`` rule (True).  Set False only to
        reproduce a published case that uses a coarser step on purpose.
    store_states : bool
        Keep the modal, vehicle and contact-force histories (True).  False keeps the
        sensor record only (faster for long coupled runs: no large arrays);
        ``contact_forces``, ``vehicle_response`` and ``modal`` are then None.
    initial_modal : (q0, qdot0), optional
        Modal displacement (m) and velocity (m/s) added to the static state at
        the first step (e.g. the vibration left by a previous train).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        A sensor outside the span, a time step too coarse, a passage that never
        reaches the bridge within the record, inconsistent vehicle parameters.

    Examples
    --------
    Frýba's moving force (REFERENCES.md): 100 kN at 27.78 m/s over a 25 m beam.

    >>> from oma.sim import BridgeModel, PassageModel, simulate
    >>> from oma.sim.vehicles import MovingForce, Train
    >>> bridge = BridgeModel.from_beam(25.0, 2.87e9, 2303.0, 0.02, n_modes=9)
    >>> train = Train("P", (MovingForce((0.0,), (100e3,)),))
    >>> res = simulate(PassageModel(bridge, train, 27.78), fs=1000.0, duration=2.0,
    ...                sensors=[("mid", 12.5, 0.0)], quantity="displacement")
    >>> round(float(-res.record.data.min()) * 1e3, 2)  # mm (11.8157 published)
    11.81

    The same passage with vehicle dynamics is ``model.replace(vehicle_model='full')``
    (with vehicles that have inertia), an approach dip is
    ``model.replace(defects=(dip(-5.0, 0.004, 3.0),))``.
    """
    if not isinstance(model, PassageModel):
        raise ValueError(f"model must be a PassageModel, got {type(model).__name__}")
    fs = check_positive(fs, "fs", fix="give the output sampling rate in Hz")
    duration = check_positive(duration, "duration", fix="give the record length in s")
    check_option(quantity, ("acceleration", "displacement"), "quantity")
    beta = float(beta)
    gamma = float(gamma)
    if not (0 <= beta <= 0.5 and 0.5 <= gamma <= 1.0):
        raise ValueError(f"beta={beta!r}, gamma={gamma!r}: Newmark needs 0 <= beta <= 0.5 and "
                         "0.5 <= gamma <= 1 (average acceleration: beta=0.25, gamma=0.5)")
    bridge = model.bridge
    names, xy, zs = _sensors(sensors, bridge)
    train = model.train
    if model.axle_load_scale != 1.0:
        train = train.scaled(model.axle_load_scale)
    if model.vehicle_model == "moving_force":
        train = train.as_moving_forces()
    vs = assemble_train(train, name=f"train {train.name!r}")
    coupled = vs.coupled
    dt, k = time_step(bridge, fs, vehicle_hz=vs.max_frequency_hz if coupled else 0.0, dt=dt,
                      beta=beta, gamma=gamma, check=check_dt)
    profiles = model.irregularity is not None or len(model.defects) > 0
    if run_in is None:
        run_in = RUN_IN if (coupled and profiles) else 0.0
    run_in = float(run_in)
    if run_in < 0:
        raise ValueError(f"run_in={run_in!r} must be >= 0 s")
    n_skip = int(math.ceil(run_in / dt - 1e-9))
    n_out = int(round(duration * fs))
    if n_out < 2:
        raise ValueError(f"duration={duration!r} s at fs={fs!r} Hz gives fewer than 2 samples")
    n_steps = n_skip + (n_out - 1) * k
    n_values = simulation_size(n_steps, n_out, bridge.n_modes, len(names), vs.n_axles,
                               vs.n_internal if coupled else 0,
                               profiles=coupled and profiles, store_states=store_states)
    if n_values > MAX_STATE_VALUES:
        raise ValueError(
            f"duration={duration:g} s at fs={fs:g} Hz with dt={dt:.3g} s ({n_steps} steps, "
            f"{bridge.n_modes} modes, {len(names)} sensors) needs about {n_values:.3g} state values "
            f"({8 * n_values / 2 ** 30:.1f} GiB), above the limit of {MAX_STATE_VALUES:.3g}; "
            "simulate a shorter duration, a lower fs, or fewer modes")
    t = (np.arange(n_steps + 1) - n_skip) * dt
    s, sd, sdd = model.kinematics(t)
    sign = 1.0 if model.direction == "x+" else -1.0
    x_entry = 0.0 if sign > 0 else bridge.span
    L = bridge.span
    # does any axle reach the span within the record?
    s_out = s[n_skip::k]
    X_out = x_entry + sign * (s_out[None, :] + vs.axle_offset[:, None])
    if not np.any((X_out >= 0) & (X_out <= L)):
        raise ValueError(
            f"no axle of train {train.name!r} is on the span during the record (t_entry="
            f"{model.t_entry:g} s, duration={duration:g} s, entry speed {model.entry_speed:g} m/s); "
            "check t_entry, speed and duration")
    tab, tab1, tab2, tab_x0, tab_dx = shape_table(bridge, model.track_y, model.load_spread)
    Mb = np.ascontiguousarray(bridge.modal_mass)
    omega = np.ascontiguousarray(bridge.omega)
    shape_max = np.ascontiguousarray(bridge.shape_max)
    if model.amplitude_damping is not None:
        zeta0, amp_c, amp_p = model.amplitude_damping.arrays(bridge)
        amp_on = 1
    else:
        zeta0, amp_c, amp_p, amp_on = (bridge.damping_ratio.copy(), np.zeros(bridge.n_modes),
                                       np.ones(bridge.n_modes), 0)
    n_m = bridge.n_modes
    out_q = np.zeros((n_out, n_m))
    out_v = np.zeros((n_out, n_m))
    out_a = np.zeros((n_out, n_m))
    # initial state (static equilibrium at the first step)
    X0 = x_entry + sign * (s[0] + vs.axle_offset)
    H0 = _interp_rows(tab, tab_x0, tab_dx, X0)
    dq0 = np.zeros(n_m)
    dv0 = np.zeros(n_m)
    if initial_modal is not None:
        try:
            dq0, dv0 = (np.asarray(a, float).reshape(n_m) for a in initial_modal)
        except (TypeError, ValueError):
            raise ValueError(f"initial_modal must be (q0, qdot0), each with {n_m} values "
                             "(one per mode)") from None
    if not coupled:
        q0 = -_mv(H0.T, vs.W) / (omega ** 2 * Mb) + dq0
        F, g0, ds = _train_force_table(tab, tab_x0, tab_dx, L, sign, x_entry, vs)
        _kernels.moving_force_newmark(F, g0, ds, np.ascontiguousarray(s), dt, beta, gamma, Mb,
                                      omega, zeta0, amp_c, amp_p, shape_max, amp_on,
                                      q0, dv0, n_skip, k, out_q, out_v, out_a)
        P_out = np.repeat(vs.W[:, None], n_out, axis=1)
        xf_out = np.zeros((0, n_out))
        vf_out = np.zeros((0, n_out))
        af_out = np.zeros((0, n_out))
    else:
        if profiles:
            X = x_entry + sign * (s[:, None] + vs.axle_offset[None, :])
            R, Rd, Rdd = _profile_arrays(model, X, sign * sd, t, vs.W)
        else:
            R = Rd = Rdd = np.zeros((1, vs.n_axles))
        H1_0 = _interp_rows(tab1, tab_x0, tab_dx, X0) * (sign * sd[0])
        H2_0 = (_interp_rows(tab2, tab_x0, tab_dx, X0) * sd[0] ** 2
                + _interp_rows(tab1, tab_x0, tab_dx, X0) * (sign * sdd[0]))
        q0, u0, a_q0, a_f0 = _dense_initial(bridge, vs, H0, H1_0, H2_0, R[0], Rd[0], Rdd[0],
                                            dq0, dv0)
        Sffinv, Ginv, Ginv2, Scf, P, Q, Rdiag = newmark_blocks(vs, dt, beta, gamma)
        n_f = vs.n_internal
        n_keep = n_out if store_states else 1
        out_q = np.zeros((n_keep, n_m))
        out_v = np.zeros((n_keep, n_m))
        out_a = np.zeros((n_keep, n_m))
        out_xf = np.zeros((n_keep, n_f))
        out_vf = np.zeros((n_keep, n_f))
        out_af = np.zeros((n_keep, n_f))
        out_P = np.zeros((n_keep, vs.n_axles))
        out_s = np.zeros((n_out, len(names)))
        Phi = np.ascontiguousarray(bridge.output_matrix(xy))
        _kernels.coupled_newmark(
            dt, beta, gamma, Mb, omega, zeta0, amp_c, amp_p, shape_max, amp_on,
            tab, tab1, tab2, tab_x0, tab_dx,
            np.ascontiguousarray(s), np.ascontiguousarray(sd), np.ascontiguousarray(sdd),
            sign, x_entry, vs.axle_offset, R, Rd, Rdd, profiles,
            vs.W, vs.Mc, vs.Cc, vs.Kc, vs.axle_vehicle, vs.f_start, vs.a_start, vs.Cff, vs.Kff,
            vs.Cfc, vs.Kfc, Sffinv, Ginv, Ginv2, Scf, P, Q, Rdiag,
            q0, dv0, a_q0, u0, np.zeros(n_f), a_f0, n_skip, k,
            Phi, quantity == "acceleration", bool(store_states), out_s,
            out_q, out_v, out_a, out_xf, out_vf, out_af, out_P)
        P_out = out_P.T
        xf_out = out_xf.T
        vf_out = out_vf.T
        af_out = out_af.T
    if coupled:
        data = out_s.T
    else:
        Phi = bridge.output_matrix(xy)
        data = _mm(Phi, (out_a if quantity == "acceleration" else out_q).T)
    if not (np.all(np.isfinite(data)) and np.all(np.isfinite(out_q))
            and (not coupled or np.all(np.isfinite(P_out)))):
        raise ValueError("the simulation diverged (non-finite response); reduce dt or check the "
                         "vehicle parameters and the effect values")
    time = np.arange(n_out) / fs
    positions = np.column_stack([xy, np.where(np.isfinite(zs), zs, 0.0)])
    record = Record(data, fs, names, units="m/s^2" if quantity == "acceleration" else "m",
                    positions=positions, directions="z",
                    meta={"source": "oma.sim.simulate", "train": train.name,
                          "speed": model.entry_speed, "t_entry": model.t_entry,
                          "direction": model.direction, "vehicle_model": model.vehicle_model,
                          "quantity": quantity, "dt": dt, **{f"model_{k2}": v for k2, v in
                                                            model.meta.items()}})
    labels, veh = _dof_labels(train) if coupled else ((), np.zeros(0, np.int64))
    keep = store_states or not coupled
    return SimulationResult(record=record, contact_forces=P_out if keep else None,
                            vehicle_response={"displacement": xf_out, "velocity": vf_out,
                                              "acceleration": af_out,
                                              "dofs": labels, "vehicle": veh} if keep else None,
                            time=time, modal={"q": out_q.T, "qdot": out_v.T,
                                              "qddot": out_a.T} if keep else None,
                            axle_x=X_out, model=model, dt=dt)


def simulation_size(n_steps: int, n_out: int, n_modes: int, n_sensors: int, n_axles: int,
                    n_vehicle_dofs: int = 0, *, profiles: bool = False,
                    store_states: bool = True) -> float:
    """Number of float values :func:`simulate` allocates (8 bytes each), for the size check.

    Kinematics (4 per step), rail profiles under the axles (3 per step and axle), and
    the outputs: modal states (3 per mode), vehicle states (3 per DOF), contact forces
    and sensors per output sample.
    """
    per_step = 4 + (3 * n_axles if profiles else 0)
    per_out = 3 * n_modes + n_sensors + ((3 * n_vehicle_dofs + n_axles) if store_states else 0)
    return float(n_steps + 1) * per_step + float(n_out) * per_out


def _interp_rows(tab, x0, dx, x):
    """Linear interpolation of table rows at positions x (zero outside), shape (len(x), n_m)."""
    u = (np.asarray(x, float) - x0) / dx
    kk = np.floor(u).astype(np.int64)
    ok = (kk >= 0) & (kk < tab.shape[0] - 1)
    out = np.zeros((u.size, tab.shape[1]))
    w = (u - kk)[ok, None]
    out[ok] = (1 - w) * tab[kk[ok]] + w * tab[kk[ok] + 1]
    return out


def _train_force_table(tab, tab_x0, tab_dx, L, sign, x_entry, vs):
    """Modal force table of the axle loads as a function of the front position."""
    x_lo, x_hi = tab_x0, tab_x0 + (tab.shape[0] - 1) * tab_dx
    if sign > 0:
        s_lo, s_hi = x_lo - vs.axle_offset.max(), x_hi - vs.axle_offset.min()
    else:
        s_lo, s_hi = (L - x_hi) - vs.axle_offset.max(), (L - x_lo) - vs.axle_offset.min()
    ds = tab_dx
    n_grid = int(math.ceil((s_hi - s_lo) / ds)) + 2
    F = _kernels.force_table(tab, tab_x0, tab_dx, s_lo, ds, n_grid, sign, x_entry,
                             vs.axle_offset, vs.W)
    return F, s_lo, ds


# ---------------------------------------------------------------------------
# sweep
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SweepResult:
    """Maximum deck response against speed (moving forces).

    Attributes
    ----------
    speeds : ndarray
        m/s.
    max_acceleration, max_displacement : ndarray, shape (n_speeds, n_points)
        m/s^2 and m (absolute values).
    points : tuple of str
        Names of the output points.
    positions : ndarray, shape (n_points, 2)
        x, y in m.
    train : str
    bridge : BridgeModel
    dt : float
    """

    speeds: np.ndarray
    max_acceleration: np.ndarray
    max_displacement: np.ndarray
    points: tuple
    positions: np.ndarray
    train: str
    bridge: BridgeModel
    dt: float
    meta: dict = field(default_factory=dict)

    @property
    def peak_acceleration(self) -> np.ndarray:
        """Maximum over the points for each speed, m/s^2."""
        return self.max_acceleration.max(axis=1)

    def critical_speed(self) -> float:
        """The speed of the largest deck acceleration, m/s."""
        return float(self.speeds[int(np.argmax(self.peak_acceleration))])


def resonance_speeds(frequency_hz: float, spacing: float, orders: Sequence[int] = (1, 2, 3, 4)):
    """EN 1991-2 resonance speeds ``v = f d / i`` (m/s) for a regular axle spacing ``d`` (m)."""
    f = check_positive(frequency_hz, "frequency_hz")
    d = check_positive(spacing, "spacing")
    return np.array([f * d / int(i) for i in orders])


def characteristic_spacing(train, *, min_spacing: float = 5.0) -> float:
    """The regular spacing d (m) of a train's loads, for the resonance speeds ``v = f d / i``.

    ``train.meta['D']`` (the coach length of an HSLM train) when given; else the lag
    (>= ``min_spacing``) of the highest peak of the autocorrelation of the axle loads
    on a 0.05 m grid (the coach length of a regular train).
    """
    meta = getattr(train, "meta", {}) or {}
    if "D" in meta:
        return float(meta["D"])
    pos = -np.asarray(train.axle_positions, float)
    loads = np.asarray(train.static_axle_loads, float)
    h = 0.05
    n = int(np.ceil(pos.max() / h)) + 1
    comb = np.zeros(n)
    np.add.at(comb, np.round(pos / h).astype(int), loads)
    if n < 4:
        raise ValueError(f"train {train.name!r} is too short to have a regular spacing")
    spec = np.fft.rfft(comb, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    lo = int(np.ceil(min_spacing / h))
    hi = max(lo + 1, n // 2)
    if lo >= ac.size:
        raise ValueError(f"train {train.name!r} ({pos.max():.1f} m) has no spacing above "
                         f"{min_spacing} m")
    seg = ac[lo:hi]
    return float((lo + int(np.argmax(seg))) * h)


def _duration_words(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def sweep_size(bridge: BridgeModel, train, speeds, *, n_points: int = 3,
               free_decay: float = 1.0, dt: float | None = None) -> dict:
    """The work of a :func:`sweep` before it runs: steps and an estimate of the run time.

    Returns
    -------
    dict
        'steps' (time steps over all speeds), 'seconds' (estimate on one core), 'dt' (s).
    """
    speeds = np.atleast_1d(np.asarray(speeds, float))
    fmax = bridge.max_frequency
    dt = 1.0 / (SWEEP_STEPS_PER_PERIOD * fmax) if dt is None else float(dt)
    length = float(getattr(train, "length", 0.0))
    with np.errstate(divide="ignore"):
        steps = float(np.sum(np.ceil(((bridge.span + length) / speeds + free_decay) / dt)))
    seconds = steps * bridge.n_modes * (1 + 2 * n_points) * SWEEP_SECONDS_PER_UNIT
    return {"steps": steps, "seconds": seconds, "dt": dt}


def sweep(bridge: BridgeModel, train, speeds, *, points=None, track_y: float = 0.0,
          load_spread=None, free_decay: float = 1.0, dt: float | None = None,
          beta: float = 0.25, gamma: float = 0.5, axle_load_scale: float = 1.0,
          progress=None, max_steps: float = MAX_SWEEP_STEPS) -> SweepResult:
    """Maximum deck acceleration and displacement of a moving-force train for many speeds.

    Parameters
    ----------
    bridge : BridgeModel
    train : Train
        Its static axle loads are used (moving forces).
    speeds : array_like
        m/s, each > 0.
    points : sequence of (name, x, y), optional
        Output points; default midspan and the quarter points on the first deck (the
        midspan of every span of a chain).
    track_y : float
    load_spread : optional
        As in :class:`PassageModel`.
    free_decay : float
        Seconds simulated after the last axle leaves (the maximum may occur then).
    dt : float, optional
        Default ``1 / (20 f_max)`` (refused when coarser than ``1 / (10 f_max)``).
    beta, gamma : float
        Newmark parameters.
    progress : callable, optional
        Called with a line of text (speeds done, seconds left) about every 5 % of a sweep
        whose estimated run time exceeds ``PROGRESS_SECONDS`` (2 s), and at its start.
    max_steps : float, optional
        Refuse sweeps of more time steps over all speeds than this (default 5e9, about an
        hour on one core), before any work.

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Speeds not in ``(0, 150]`` m/s, a too coarse ``dt``, or a sweep above ``max_steps``
        (the message gives the estimated run time).
    """
    speeds = np.atleast_1d(np.asarray(speeds, float))
    if speeds.size == 0 or np.any(~np.isfinite(speeds)) or np.any(speeds <= 0):
        raise ValueError("speeds must be finite and > 0 m/s")
    if np.any(speeds > MAX_SPEED):
        raise ValueError(f"speeds up to {speeds.max():g} m/s: the limit is {MAX_SPEED:g} m/s "
                         f"({3.6 * MAX_SPEED:.0f} km/h); give speeds in m/s (km/h / 3.6)")
    if points is None:
        y0 = bridge.decks[0][1]
        if len(bridge.spans) == 1:
            points = [("x=L/4", bridge.span / 4, y0), ("x=L/2", bridge.span / 2, y0),
                      ("x=3L/4", 3 * bridge.span / 4, y0)]
        else:
            points = [(f"span {i + 1} midspan", x0 + Ls / 2, y0)
                      for i, (x0, Ls) in enumerate(zip(bridge.span_starts, bridge.spans))]
    names, xy, _ = _sensors(points, bridge)
    if axle_load_scale != 1.0:
        train = train.scaled(axle_load_scale)
    vs = assemble_train(train.as_moving_forces(), name=f"train {train.name!r}")
    fmax = bridge.max_frequency
    if dt is None:
        dt = 1.0 / (SWEEP_STEPS_PER_PERIOD * fmax)
    else:
        dt = check_positive(dt, "dt")
        if dt > 1.0 / (STEPS_PER_PERIOD * fmax) * (1 + 1e-9):
            raise ValueError(f"dt={dt:g} s is too coarse: the rule is dt <= 1/({STEPS_PER_PERIOD} "
                             f"f_max) = {1 / (STEPS_PER_PERIOD * fmax):g} s")
    free_decay = float(free_decay)
    if not (math.isfinite(free_decay) and free_decay >= 0):
        raise ValueError(f"free_decay={free_decay!r} must be >= 0 s")
    length = -vs.axle_offset.min()
    n_steps = np.ceil(((bridge.span + length) / speeds + free_decay) / dt).astype(np.int64)
    size = sweep_size(bridge, train, speeds, n_points=len(names), free_decay=free_decay, dt=dt)
    if size["steps"] > max_steps:
        raise ValueError(
            f"the sweep over {speeds.size} speeds ({speeds.min():g} .. {speeds.max():g} m/s) needs "
            f"{size['steps']:.3g} time steps of {dt:.3g} s, above the limit of {max_steps:.3g} "
            f"(estimated {_duration_words(size['seconds'])} on one core); sweep fewer speeds (a larger "
            "step), or keep fewer modes")
    tab, tab1, tab2, x0, dx = shape_table(bridge, track_y, load_spread)
    F, g0, ds = _train_force_table(tab, x0, dx, bridge.span, 1.0, 0.0, vs)
    Phi = np.ascontiguousarray(bridge.output_matrix(xy))
    args = (beta, gamma, np.ascontiguousarray(bridge.modal_mass),
            np.ascontiguousarray(bridge.omega), np.ascontiguousarray(bridge.damping_ratio), Phi)
    if progress is None or size["seconds"] < PROGRESS_SECONDS:
        max_a, max_d = _kernels.moving_force_sweep(F, g0, ds, np.ascontiguousarray(speeds),
                                                   n_steps, dt, *args)
    else:
        import time

        progress(f"sweep: {speeds.size} speeds, {size['steps']:.3g} time steps, about "
                 f"{size['seconds']:.0f} s on one core")
        n_chunks = min(20, speeds.size)
        bounds = np.linspace(0, speeds.size, n_chunks + 1).astype(int)
        max_a = np.zeros((speeds.size, len(names)))
        max_d = np.zeros((speeds.size, len(names)))
        t0 = time.perf_counter()
        done_steps = 0.0
        for c0, c1 in zip(bounds[:-1], bounds[1:]):
            if c1 <= c0:
                continue
            a_c, d_c = _kernels.moving_force_sweep(F, g0, ds, np.ascontiguousarray(speeds[c0:c1]),
                                                   np.ascontiguousarray(n_steps[c0:c1]), dt, *args)
            max_a[c0:c1], max_d[c0:c1] = a_c, d_c
            done_steps += float(n_steps[c0:c1].sum())
            el = time.perf_counter() - t0
            left = el * (size["steps"] - done_steps) / max(done_steps, 1.0)
            progress(f"sweep: {c1}/{speeds.size} speeds done, {el:.0f} s, about {left:.0f} s left")
    if not (np.all(np.isfinite(max_a)) and np.all(np.isfinite(max_d))):
        raise ValueError("the sweep diverged (non-finite response); check the bridge and dt")
    try:
        d = characteristic_spacing(train)
    except ValueError:
        d = None
    return SweepResult(speeds, max_a, max_d, tuple(names), xy, train.name, bridge, dt,
                       meta={"spacing": d, "track_y": float(track_y)})
