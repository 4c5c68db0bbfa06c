"""missing_mode: a mode that the modal set lacks.

A mode can be missing from the identified set because the ambient record does not
excite it, because the sensors sit near its nodes, or because the bridge is stiffer or
softer at ambient level than under a train.  A train passage still rings it: after the
last axle has left, the measured free decay holds a spectral line that no modelled mode
explains and the simulation does not have.  The effect reads that line (frequency,
operating shape across the sensors, damping from the other steps when they found it),
adds one mode of the matching sine shape along the span, bending or torsion across the
width, with the modal mass of the mass rule, and fits its frequency (in a narrow band
around the line), its participation and its damping.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .base import Effect, Parameter, clip01, evidence_from, replace_model

__all__ = ["MissingMode", "unexplained_peak", "best_shape", "shifted_mode_near"]

#: a measured line is "explained" when a modelled mode lies within this relative distance
MODE_TOLERANCE = 0.06
#: the measured power at a line must exceed the simulated one plus the background this
#: many times
MIN_EXCESS = 4.0
#: relative half-width of the frequency search around a line read from the free decay
FREQUENCY_BAND = 0.02
#: ... around a free-decay frequency the damping step measured
EVIDENCE_BAND = 0.04
#: ... around a line read from the whole response (the forcing spectrum shifts it)
RESPONSE_BAND = 0.08
#: a line within this relative distance of a modelled mode that the measurement lacks is
#: taken for that mode, shifted, not for a new one
NEIGHBOUR = 0.3
#: relative half-width of the window in which a modelled mode's own line is looked for
SHIFT_WINDOW = 0.015
#: relative half-width of the neighbourhood whose median power is the local floor
LOCAL_BAND = 0.15
#: sine terms along the span tried for the shape
MAX_SINE_TERM = 6


def _moved_away(f, pe, ps, mode_hz, width=None) -> bool:
    """True when the simulation rings at ``mode_hz`` but the measurement does not: the
    measured power within ``width`` Hz of the mode (default 1.5 % of it: the mode's own
    line, not the flank of a shifted one) is under a quarter of the simulated one."""
    half = SHIFT_WINDOW * mode_hz if width is None else max(width, SHIFT_WINDOW * mode_hz)
    near = np.abs(f - mode_hz) <= half
    if not near.any():
        return False
    return bool(pe[near].max() < 0.25 * ps[near].max())


def _local_floor(f, power, f0, rel=LOCAL_BAND, min_half=1.0) -> float:
    """The median of ``power`` within ``rel`` of ``f0`` (at least ``min_half`` Hz).  Of
    the residual power, it is the level of the noise and of the misfit a line has to
    stand above; the modelled modes that the simulation matches do not raise it."""
    half = max(rel * f0, min_half)
    near = np.abs(f - f0) <= half
    return float(np.median(power[near])) if near.any() else 0.0


def _window(n: int) -> np.ndarray:
    return np.hanning(n) if n >= 8 else np.ones(n)


def _parabolic(y: np.ndarray, i: int) -> float:
    """Sub-bin offset of the maximum ``y[i]`` from a parabola through its neighbours."""
    if i <= 0 or i >= y.size - 1:
        return 0.0
    a, b, c = y[i - 1], y[i], y[i + 1]
    den = a - 2 * b + c
    if not np.isfinite(den) or den >= 0:
        return 0.0
    return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))


def _background(comparison, nfft: int, window_energy: float) -> np.ndarray | float:
    """The measured power spectrum before the train arrives (sensor noise and ambient
    vibration), scaled to a window of energy ``window_energy`` and smoothed over 0.5 Hz;
    0 without an approach phase of 0.5 s or more."""
    if "approach" not in comparison.phases:
        return 0.0
    a = comparison.measured.data[:, comparison.phase_slice("approach")]
    fs = float(comparison.fs)
    if a.shape[-1] < max(16, int(0.5 * fs)):
        return 0.0
    a = a - a.mean(axis=-1, keepdims=True)
    wa = _window(a.shape[1])
    pa = np.sum(np.abs(np.fft.rfft(a * wa, n=nfft, axis=-1)) ** 2, axis=0)
    pa *= window_energy / float(np.sum(wa ** 2))
    k = max(1, int(round(0.5 / (fs / nfft))))
    return np.convolve(pa, np.ones(k) / k, mode="same")


def _phase_data(comparison, phase):
    sl = comparison.phase_slice(phase)
    return comparison.measured.data[:, sl], comparison.simulated.data[:, sl]


def _default_phase(comparison) -> str:
    free = comparison.phases.get("free")
    return "free" if free is not None and free[1] - free[0] >= 1.0 else "response"


def _spectra(comparison, phase):
    """``(f, E, pe, ps, pn, pr)`` of a phase: frequencies (Hz), the measured spectra per
    sensor, the measured, simulated, background and residual (measured - simulated)
    power summed over the sensors (Hann window, zero-padded to 0.01 Hz or finer); None
    without data."""
    if phase not in comparison.phases:
        return None
    e, n = _phase_data(comparison, phase)
    if e.shape[-1] < 16:
        return None
    fs = float(comparison.fs)
    w = _window(e.shape[1])
    nfft = int(max(e.shape[1], 2 ** int(np.ceil(np.log2(fs / 0.01)))))
    f = np.fft.rfftfreq(nfft, 1 / fs)
    E = np.fft.rfft(e * w, n=nfft, axis=-1)
    pe = np.sum(np.abs(E) ** 2, axis=0)
    ps = np.sum(np.abs(np.fft.rfft(n * w, n=nfft, axis=-1)) ** 2, axis=0)
    pn = np.broadcast_to(_background(comparison, nfft, float(np.sum(w ** 2))), pe.shape)
    pr = np.sum(np.abs(np.fft.rfft((e - n) * w, n=nfft, axis=-1)) ** 2, axis=0)
    return f, E, pe, ps, pn, pr


def _modes(comparison) -> np.ndarray:
    m = np.asarray(getattr(comparison, "modes_hz", ()), float)
    return m[np.isfinite(m) & (m > 0)]


def _line_width(comparison, phase) -> float:
    """Half a resolution cell of the phase, Hz."""
    t0, t1 = comparison.phases[phase]
    return 0.5 / max(float(t1 - t0), 1e-9)


def shifted_mode_near(comparison, frequency_hz, *, phase=None) -> float | None:
    """The modelled mode within 30 % of ``frequency_hz`` that the simulation rings at but
    the measurement does not (a mode shifted by a stiffness change), or None.

    Parameters
    ----------
    comparison : oma.compare.Comparison
    frequency_hz : float
        A measured line, Hz.
    phase : str, optional
        Default: the free decay when it lasts 1 s or more, else the response.
    """
    phase = phase or _default_phase(comparison)
    sp = _spectra(comparison, phase)
    if sp is None:
        return None
    f, _, pe, ps, _, _ = sp
    width = _line_width(comparison, phase)
    for m in _modes(comparison):
        if abs(m - frequency_hz) / m < NEIGHBOUR and _moved_away(f, pe, ps, m, width):
            return float(m)
    return None


def _refine_in_free_decay(comparison, f0: float) -> float:
    """A line read from the whole response is shifted by the forcing spectrum; a free
    decay too short to be searched (four periods of the line or more) still rings at the
    mode's own frequency: the peak of its residual power within +-15 % of ``f0``."""
    free = comparison.phases.get("free")
    if free is None or free[1] - free[0] < 4.0 / f0:
        return f0
    sp = _spectra(comparison, "free")
    if sp is None:
        return f0
    f, pr = sp[0], sp[5]
    near = np.abs(f - f0) <= 0.15 * f0
    if not near.any():
        return f0
    i = int(np.flatnonzero(near)[np.argmax(pr[near])])
    if i in (int(np.flatnonzero(near)[0]), int(np.flatnonzero(near)[-1])):
        return f0  # no maximum inside the band
    return float(f[i] + (f[1] - f[0]) * _parabolic(np.log(np.maximum(pr, 1e-300)), i))


def unexplained_peak(comparison, *, phase=None, tolerance=MODE_TOLERANCE,
                     min_excess=MIN_EXCESS):
    """The strongest spectral line of the measurement that no modelled mode explains.

    Looked for in the free decay (where the bridge rings at its own frequencies) when it
    lasts at least 1 s, else over the whole response.  The spectra are Hann-windowed and
    zero-padded to 0.01 Hz or finer.  A line counts when it is a local maximum of the
    measured power, lies further than ``tolerance`` (relative) from every modelled mode,
    its measured power exceeds ``min_excess`` times the simulated power plus a
    background (the larger of the measured power before the train arrives and the
    median residual power, measured minus simulated, within 15 % of the line, at least
    1 Hz and four resolution cells: noise and misfit), and no modelled mode within 30 %
    of it is absent from the measurement (such a line is more likely that mode, shifted
    by a stiffness change, than a new one: :func:`shifted_mode_near`).  Among those the
    line with the largest measured power times its excess (capped at 100) is taken; its
    frequency is refined by a parabola through the log power (and, for a line of the
    whole response, by the peak of the residual power of a short free decay within
    +-15 %: the forcing spectrum shifts a line of the forced response).

    Parameters
    ----------
    comparison : oma.compare.Comparison
    phase : str, optional
        'free', 'forced' or 'response' (default: 'free' when it lasts 1 s or more).
    tolerance : float
        Relative distance to a modelled mode within which a line is explained.
    min_excess : float
        Smallest ratio of measured power to simulated power plus background.

    Returns
    -------
    dict or None
        'frequency_hz' (Hz), 'phase', 'share' (of the residual energy of the response
        within +-5 % of the line), 'excess' (measured / (simulated + background) power
        at the line), 'shape' (real operating shape across the sensors at the line,
        largest entry positive), 'power_share' (the line's share of the measured power
        of the phase, within +-5 %).
    """
    phase = phase or _default_phase(comparison)
    sp = _spectra(comparison, phase)
    if sp is None:
        return None
    f, E, pe, ps, pn, pr = sp
    fs = float(comparison.fs)
    lowpass = getattr(comparison, "lowpass", None)
    top = fs / 2 * 0.95 if lowpass is None else min(fs / 2 * 0.95, 0.9 * lowpass.cutoff)
    keep = (f > 0.5) & (f < top)
    if not keep.any() or pe[keep].max() <= 0:
        return None
    from scipy.signal import find_peaks

    idx, _ = find_peaks(np.where(keep, pe, 0.0), prominence=1e-6 * pe[keep].max())
    modes = _modes(comparison)
    width = _line_width(comparison, phase)
    moved = [m for m in modes if _moved_away(f, pe, ps, m, width)]
    best, best_score, best_excess = None, 0.0, 0.0
    for i in idx:
        if modes.size and np.min(np.abs(modes - f[i]) / modes) < tolerance:
            continue
        if any(abs(m - f[i]) / m < NEIGHBOUR for m in moved):
            continue  # more likely that mode, shifted (a stiffness change), than a new one
        bg = max(pn[i], _local_floor(f, pr, f[i], min_half=max(1.0, 8 * width)))
        excess = pe[i] / max(ps[i] + bg, 1e-30 * pe[i] + 1e-300)
        score = pe[i] * min(excess, 100.0)
        if excess > min_excess and score > best_score:
            best, best_score, best_excess = int(i), score, excess
    if best is None:
        return None
    df = f[1] - f[0]
    f0 = float(f[best] + df * _parabolic(np.log(np.maximum(pe, 1e-300)), best))
    if phase != "free":
        f0 = _refine_in_free_decay(comparison, f0)
    band = (f >= 0.95 * f0) & (f <= 1.05 * f0)
    # the residual share over the whole response (the forced part holds a missing mode too)
    if "response" in comparison.phases:
        er, nr = _phase_data(comparison, "response")
    else:
        er, nr = _phase_data(comparison, phase)
    wr = _window(er.shape[1])
    nfr = int(max(er.shape[1], f.size * 2 - 2))
    fr = np.fft.rfftfreq(nfr, 1 / fs)
    pr = np.sum(np.abs(np.fft.rfft((nr - er) * wr, n=nfr, axis=-1)) ** 2, axis=0)
    band_r = (fr >= 0.95 * f0) & (fr <= 1.05 * f0)
    share = float(pr[band_r].sum() / pr.sum()) if pr.sum() > 0 else 0.0
    col = E[:, best]
    ref = col[np.argmax(np.abs(col))]
    shape = np.real(col * np.conj(ref) / abs(ref)) if abs(ref) > 0 else np.zeros(len(col))
    return {"frequency_hz": f0, "phase": phase, "share": share,
            "excess": float(best_excess), "shape": shape,
            "power_share": float(pe[band].sum() / pe[keep].sum())}


def best_shape(shape, x, y, span: float, *, max_term: int = MAX_SINE_TERM):
    """The sine term and the kind (bending or torsion) whose shape at the sensors best
    matches an operating shape (largest MAC; the lowest term among equals, as sensors at
    a few stations cannot tell a term from its aliases).

    Parameters
    ----------
    shape : array_like, shape (n_sensors,)
    x, y : array_like
        Sensor positions along the span and across the width, m.
    span : float
        Length of the span, m.
    max_term : int

    Returns
    -------
    (int, bool, float)
        Sine term, True for torsion, MAC in [0, 1].
    """
    s = np.asarray(shape, float)
    x = np.asarray(x, float)
    yy = np.nan_to_num(np.asarray(y, float))
    best, best_mac = (1, False), -1.0
    if not (np.all(np.isfinite(x)) and s.size == x.size and np.dot(s, s) > 0):
        return 1, False, 0.0
    half = float(np.max(np.abs(yy)))
    kinds = (False, True) if half > 1e-9 else (False,)
    for k in range(1, int(max_term) + 1):
        for tors in kinds:
            phi = np.sin(k * np.pi * x / span) * ((yy / half) if tors else 1.0)
            den = np.dot(phi, phi) * np.dot(s, s)
            if den <= 1e-12 * np.dot(s, s):
                continue
            mac = float(np.dot(phi, s) ** 2 / den)
            if mac > best_mac + 1e-6:
                best, best_mac = (k, tors), mac
    return best[0], best[1], max(best_mac, 0.0)


def _evidence_line(model, context, tolerance=MODE_TOLERANCE):
    """``(frequency_hz, damping_ratio)`` of the first free-decay line the other steps
    measured (``context``'s evidence) that no mode of ``model`` explains, or None."""
    ev = evidence_from(context) if context is not None else {}
    fr = np.asarray(ev.get("free_decay_frequencies_hz", ()), float)
    zs = np.asarray(ev.get("free_decay_damping", np.full(fr.size, np.nan)), float)
    modes = np.asarray(model.bridge.frequency_hz, float)
    for k, f in enumerate(fr):
        if not (np.isfinite(f) and f > 0):
            continue
        if modes.size and np.min(np.abs(modes - f) / modes) < tolerance:
            continue
        z = float(zs[k]) if k < zs.size else np.nan
        return float(f), z
    return None


def _evidence_damping(frequency, context, rel=0.04):
    """The free-decay damping the other steps measured within ``rel`` of ``frequency``."""
    ev = evidence_from(context) if context is not None else {}
    fr = np.asarray(ev.get("free_decay_frequencies_hz", ()), float)
    zs = np.asarray(ev.get("free_decay_damping", np.full(fr.size, np.nan)), float)
    best = None
    for k, f in enumerate(fr):
        if k < zs.size and np.isfinite(f) and np.isfinite(zs[k]) and zs[k] > 0 \
                and abs(f / frequency - 1) < rel:
            if best is None or abs(f / frequency - 1) < best[0]:
                best = (abs(f / frequency - 1), float(zs[k]))
    return None if best is None else best[1]


@dataclass(frozen=True)
class MissingMode(Effect):
    """One more mode in the bridge model (``bridge.with_mode``): a sine shape along the
    span (term ``sine_term``), bending or torsion across the width.

    :meth:`configure` reads the frequency and the shape from the spectral line of the
    measured free decay that no modelled mode explains (else from the free-decay
    frequencies the damping step measured); the fit then tunes the frequency within
    +-2 % of that line (wider when the line is less certain, see :attr:`band`), the
    mode's participation (1 / modal mass, relative to the bridge's mass rule: ``m L / 2``
    for a bending sine of a uniform span) and its damping.  Without such a line the
    configured effect has no parameters and does not change the model.

    Signature: a line in the measured spectrum, far from every modelled mode, that
    holds a large share of the residual energy.

    Attributes
    ----------
    frequency_hz : float or None
        Frequency of the line, Hz (None: not read yet).
    sine_term : int
        The shape along the span is ``sin(sine_term pi x / L)``.
    torsion : bool
        Torsion across the width (antisymmetric) instead of bending.
    damping_ratio : float
        Start value of the damping fit (the free-decay damping when it was measured).
    searched : bool
        True once :meth:`configure` looked; with ``frequency_hz=None`` it found nothing.
    shape_mac : float or None
        MAC between the operating shape at the line and the chosen sine shape.
    band : float
        Relative half-width of the frequency search: 2 % around a line of the free
        decay, 4 % around a frequency the damping step measured, 8 % around a line of
        the whole response (a short free decay: the forcing spectrum shifts the line).
    """

    name = "missing_mode"
    description = "a mode that the modal set lacks"
    frequency_hz: float | None = None
    sine_term: int = 1
    torsion: bool = False
    damping_ratio: float = 0.015
    searched: bool = False
    shape_mac: float | None = None
    band: float = FREQUENCY_BAND

    @property
    def found(self) -> bool:
        """False when :meth:`configure` found no unexplained line."""
        return not (self.searched and self.frequency_hz is None)

    @property
    def parameters(self):
        if not self.found:
            return ()
        f = self.frequency_hz if self.frequency_hz is not None else 10.0
        lo, hi = ((1 - self.band) * f, (1 + self.band) * f) \
            if self.frequency_hz is not None else (1.0, 30.0)
        z = float(np.clip(self.damping_ratio, 0.005, 0.07))
        return (Parameter("frequency_hz", lo, hi, f, "Hz", "frequency of the added mode"),
                Parameter("participation", 0.2, 5.0, 1.0, "-",
                          "1 / modal mass relative to the bridge's mass rule", log=True),
                Parameter("damping_ratio", 0.004, 0.08, z, "-",
                          "damping ratio of the added mode", log=True))

    def parameters_for(self, model, comparison=None, context=None, evidence=None) -> tuple:
        return self.parameters

    def as_dict(self, params, parameters=None) -> dict:
        """Parameter values as ``{name: value}``; a sequence of two values (frequency,
        participation) keeps the damping at :attr:`damping_ratio`."""
        parameters = self.parameters if parameters is None else parameters
        if (params is not None and not isinstance(params, dict) and not hasattr(params, "keys")
                and len(parameters) == 3):
            vals = list(np.atleast_1d(np.asarray(params, dtype=float)))
            if len(vals) == 2:
                params = vals + [parameters[2].start]
        return super().as_dict(params, parameters)

    def configure(self, model, comparison, context=None) -> "MissingMode":
        peak = unexplained_peak(comparison)
        L = model.bridge.span
        if peak is None:
            line = _evidence_line(model, context)
            if line is None or shifted_mode_near(comparison, line[0]) is not None:
                return replace(self, frequency_hz=None, searched=True)
            f0, z0 = line
            # the operating shape at the evidence frequency, from the free decay
            shape = _shape_at(comparison, f0)
            band = EVIDENCE_BAND
        else:
            f0, shape = peak["frequency_hz"], peak["shape"]
            z0 = _evidence_damping(f0, context)
            band = FREQUENCY_BAND if peak["phase"] == "free" else RESPONSE_BAND
        x = comparison.measured.positions[:, 0]
        y = comparison.measured.positions[:, 1]
        k, tors, mac = best_shape(shape, x, y, L) if shape is not None else (1, False, None)
        z = z0 if z0 is not None and np.isfinite(z0) and z0 > 0 else self.damping_ratio
        return replace(self, frequency_hz=float(f0), sine_term=int(k), torsion=bool(tors),
                       damping_ratio=float(np.clip(z, 0.005, 0.07)), searched=True,
                       shape_mac=None if mac is None else float(mac), band=band)

    def _mass_rule(self, bridge, transverse) -> float:
        """Modal mass (kg) of the unit-max shape by the bridge's mass rule (``m L / 2`` for
        a bending sine of a uniform span), or the mean of the modal masses when the bridge
        has no mass per length."""
        # the rule does not depend on the frequency: probe above every mode, so that the
        # new mode is the last one of the frequency-ordered set
        top = 2.0 * float(np.max(bridge.frequency_hz, initial=1.0)) + 1.0
        try:
            probe = bridge.with_mode(top, 0.0, sine_term=self.sine_term,
                                     transverse=transverse)
        except ValueError:
            return float(np.mean(bridge.modal_mass))
        return float(probe.modal_mass[int(np.argmax(probe.frequency_hz))])

    def _transverse(self, bridge):
        lo, hi = bridge.width
        half = max(abs(lo), abs(hi))
        return (0.0, 1.0 / half) if self.torsion and half > 0 else (1.0, 0.0)

    def apply(self, model, params=None):
        if not self.found:
            return model
        p = self.as_dict(params)
        b = model.bridge
        transverse = self._transverse(b)
        m = self._mass_rule(b, transverse)
        new = b.with_mode(p["frequency_hz"], p["damping_ratio"], sine_term=self.sine_term,
                          transverse=transverse, modal_mass=m / p["participation"])
        return replace_model(model, bridge=new)

    def signature(self, comparison, context=None) -> float:
        peak = unexplained_peak(comparison)
        if peak is None:
            return 0.0
        return clip01(peak["share"] / 0.3)

    def evidence(self, comparison, context=None, params=None) -> str:
        peak = unexplained_peak(comparison)
        ctx = context if isinstance(context, dict) else {}
        if peak is None:
            model = ctx.get("model")
            line = _evidence_line(model, context) if model is not None else None
            if line is not None and shifted_mode_near(comparison, line[0]) is not None:
                line = None
            if line is None:
                return self._with_fit("no spectral line of the measurement is left "
                                      "unexplained by the modes", params)
            f0 = line[0]
            text = (f"the free decay rings at {f0:.2f} Hz (as the damping step measured it), "
                    "far from every modelled mode: the modal set lacks a mode")
        else:
            f0 = peak["frequency_hz"]
            where = "free decay" if peak["phase"] == "free" else "response"
            text = (f"the measured {where} has a spectral line at {f0:.2f} Hz, "
                    f"{peak['excess']:.0f} x the simulated power and the background there "
                    "and far from every modelled mode; it holds "
                    f"{100 * peak['share']:.0f} % of the residual energy: the modal set "
                    "lacks a mode")
        if self.found and self.frequency_hz is not None and self.shape_mac is not None:
            kind = "torsion (antisymmetric across the width)" if self.torsion else "bending"
            text += (f"; its operating shape across the sensors is the {kind} sine "
                     f"sin({self.sine_term} pi x / L) (MAC {self.shape_mac:.2f})")
        z_meas = _evidence_damping(f0, context)
        if z_meas is not None:
            text += f"; the damping step measured {100 * z_meas:.1f} % damping at this line"
            if params is not None and self.found:
                z_fit = self.as_dict(params)["damping_ratio"]
                text += f" (the fit: {100 * z_fit:.1f} %)"
        return self._with_fit(text, params)

    def describe(self, params, model=None) -> str:
        if not self.found:
            return "no mode added (no unexplained spectral line)"
        p = self.as_dict(params)
        kind = "torsion" if self.torsion else "bending"
        text = (f"a {kind} mode at {p['frequency_hz']:.2f} Hz (shape sin({self.sine_term} pi "
                f"x / L), damping {100 * p['damping_ratio']:.1f} %) with "
                f"{p['participation']:.2f} x the participation of the mass rule")
        if model is not None:
            b = model.bridge
            m = self._mass_rule(b, self._transverse(b))
            text += f" (modal mass {m / p['participation']:.0f} kg)"
        return text


def _shape_at(comparison, frequency_hz):
    """Real operating shape across the sensors at ``frequency_hz`` in the free decay (or
    the response), largest entry positive; None without data."""
    phase = "free" if "free" in comparison.phases else "response"
    if phase not in comparison.phases:
        return None
    e, _ = _phase_data(comparison, phase)
    if e.shape[-1] < 16:
        return None
    t = np.arange(e.shape[1]) / float(comparison.fs)
    col = (e * _window(e.shape[1])) @ np.exp(-2j * np.pi * frequency_hz * t)
    ref = col[np.argmax(np.abs(col))]
    if abs(ref) == 0:
        return None
    return np.real(col * np.conj(ref) / abs(ref))
