"""The Effect interface: one physical effect the baseline model may lack.

An effect declares its parameters (bounds, start guess, units), how it changes a
passage model (:meth:`Effect.apply`) and the signature its absence leaves in the
residual of a comparison (:meth:`Effect.signature`, a score in [0, 1]).  The
comparison is taken by duck typing (``oma.compare.Comparison``: this layer may
not import ``oma.compare``); the helpers below read the few attributes it needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Mapping, Sequence

import numpy as np

__all__ = ["Parameter", "Effect", "clip01", "free_decay_rates", "decay_log_ratio",
           "residual_share", "scale_explained", "replace_model", "evidence_from",
           "EVIDENCE_KEYS", "ABSURD_FACTOR"]

#: the keys of the evidence an effect may receive (all optional, SI units)
EVIDENCE_KEYS = {
    "free_decay_frequencies_hz": "frequencies measured in the free decay after the train, Hz",
    "free_decay_damping": "damping ratios measured in the free decay (same order), -",
    "free_decay_start_s": "record time at which the measured free decay starts, s",
    "predicted_free_decay_start_s": "record time at which the last axle leaves the bridge at "
                                    "the stated speed, s",
}
#: values beyond the bounds by more than this many bound widths (or, for log-scaled
#: parameters, this factor squared times the bounds) are refused as absurd
ABSURD_FACTOR = 10.0


def _per_passage(context: Mapping) -> dict:
    """The evidence of one passage from the per-passage tables of a diagnosis context:
    ``'free_decay': {passage: [(frequency_hz, damping_ratio), ...]}`` and
    ``'free_decay_start': {passage: t}``, for ``context['passage']`` (every passage's
    rows when it is not given or not in the table)."""
    out = {}
    passage = context.get("passage")
    fd = context.get("free_decay")
    if isinstance(fd, Mapping) and fd and "free_decay_frequencies_hz" not in context:
        rows = fd.get(str(passage), fd.get(passage)) if passage is not None else None
        if rows is None:
            rows = [r for v in fd.values() for r in (v or ())]
        f, z = [], []
        for r in rows or ():
            if isinstance(r, Mapping):
                f.append(r.get("frequency_hz", np.nan))
                z.append(r.get("damping_ratio", np.nan))
            else:
                r = list(r)
                f.append(r[0] if r else np.nan)
                z.append(r[1] if len(r) > 1 else np.nan)
        if f:
            out["free_decay_frequencies_hz"] = f
            out["free_decay_damping"] = z
    st = context.get("free_decay_start")
    if isinstance(st, Mapping) and "free_decay_start_s" not in context and passage is not None:
        t = st.get(str(passage), st.get(passage))
        if t is not None:
            out["free_decay_start_s"] = t
    return out


def evidence_from(context=None, evidence=None) -> dict:
    """The evidence handed to an effect: ``evidence``, else ``context['evidence']``, else the
    evidence keys found in ``context`` itself, or the per-passage tables of a diagnosis
    context (``'free_decay': {passage: [(f_hz, zeta), ...]}``, ``'free_decay_start':
    {passage: t}`` for ``context['passage']``); ``{}`` when there is none.

    Values of :data:`EVIDENCE_KEYS` are converted to float arrays (lists) or floats;
    ``t_free`` is accepted for ``free_decay_start_s``.
    """
    src = evidence
    if src is None and isinstance(context, Mapping):
        src = context.get("evidence")
        if src is None:
            src = {k: context[k] for k in (*EVIDENCE_KEYS, "t_free") if k in context}
            src.update(_per_passage(context))
    if not src:
        return {}
    if not isinstance(src, Mapping):
        raise ValueError(f"evidence must be a mapping with keys among {sorted(EVIDENCE_KEYS)}, "
                         f"got {type(src).__name__}")
    out = {}
    for k, v in src.items():
        key = "free_decay_start_s" if k == "t_free" else k
        if key in ("free_decay_frequencies_hz", "free_decay_damping"):
            arr = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
            out[key] = arr
        elif key in EVIDENCE_KEYS:
            if v is None:
                continue
            out[key] = float(v)
        else:
            out[key] = v
    return out


@dataclass(frozen=True)
class Parameter:
    """One parameter of an effect.

    Attributes
    ----------
    name : str
    low, high : float
        Bounds searched by the fit.
    start : float
        Start guess (also the value of "no effect" when the effect has one).
    units : str
        '-', 'Hz', 'm', 'm/s^2', ...
    description : str
    log : bool
        Search on a logarithmic scale (scale factors, stiffnesses).
    null : float or None
        The value that means "no effect" (None: the parameter has no such value).
    tolerance : float
        The smallest departure from ``null`` that counts as the effect: within
        it, a fitted value is what the identification uncertainty of the
        baseline already allows (relative for ``log`` parameters:
        ``|ln(v / null)| > ln(1 + tolerance)``).  ``inf``: the parameter never
        counts on its own (a nuisance that goes along with the others).
    grid : int
        Points of the coarse scan that precedes the local search of a fit (more for
        parameters whose error has narrow minima, e.g. a speed change that must bring
        the axles back in phase).
    """

    name: str
    low: float
    high: float
    start: float
    units: str = "-"
    description: str = ""
    log: bool = False
    null: float | None = None
    tolerance: float = 0.0
    grid: int = 9

    def departs(self, value: float) -> bool:
        """True when ``value`` is beyond the no-effect tolerance."""
        if self.null is None:
            return True
        if not np.isfinite(self.tolerance):
            return False
        if self.log and self.null > 0 and value > 0:
            return abs(np.log(value / self.null)) > np.log1p(self.tolerance)
        return abs(value - self.null) > self.tolerance

    def __post_init__(self):
        if not (np.isfinite(self.low) and np.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"parameter {self.name!r}: bounds ({self.low}, {self.high}) must be "
                             "finite with low < high")
        if not self.low <= self.start <= self.high:
            raise ValueError(f"parameter {self.name!r}: start {self.start} lies outside its "
                             f"bounds ({self.low}, {self.high})")
        if self.log and self.low <= 0:
            raise ValueError(f"parameter {self.name!r}: a log-scaled parameter needs low > 0")

    def plausible_range(self) -> tuple[float, float]:
        """The values accepted at all (beyond them a value is absurd, not a fit)."""
        if self.log:
            return self.low / ABSURD_FACTOR ** 2, self.high * ABSURD_FACTOR ** 2
        w = self.high - self.low
        return self.low - ABSURD_FACTOR * w, self.high + ABSURD_FACTOR * w

    def to_dict(self) -> dict:
        return {"name": self.name, "low": self.low, "high": self.high, "start": self.start,
                "units": self.units, "description": self.description, "log": self.log,
                "null": self.null, "tolerance": self.tolerance, "grid": self.grid}


def clip01(x) -> float:
    x = float(x)
    if not np.isfinite(x):
        return 0.0
    return float(min(1.0, max(0.0, x)))


def replace_model(model, **changes):
    """``model.replace(**changes)`` with an error naming the effect's needs."""
    try:
        return model.replace(**changes)
    except TypeError as exc:
        raise TypeError(f"{type(model).__name__}.replace({', '.join(changes)}) failed: {exc}; "
                        "the effect needs these fields of the passage model") from None


class Effect:
    """Base class of the effects (subclasses are small frozen dataclasses).

    Class attributes
    ----------------
    name : str
        The vocabulary of SCENARIO.md.
    description : str
        The missing physics, in plain words.
    parameters : tuple of Parameter
    stochastic : bool
        Judged on spectra and band RMS only (a random profile cannot match in time).
    requires : tuple of str
        Effects that must be in the model underneath (e.g. ``vehicle_dynamics``).
    overrides : tuple of str
        Baseline quantities ('frequency', 'damping') the effect sets itself.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    parameters: ClassVar[tuple] = ()
    stochastic: ClassVar[bool] = False
    requires: ClassVar[tuple] = ()
    #: baseline quantities this effect sets itself ('frequency', 'damping'): the
    #: diagnosis' calibration of the baseline leaves them alone while it is fitted
    overrides: ClassVar[tuple] = ()

    # ------------------------------------------------------------ parameters
    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def parameters_for(self, model, comparison=None, context=None, evidence=None) -> tuple:
        """The parameters to fit for this model and residual (default :attr:`parameters`,
        their starts taken from :meth:`start_from` when there is evidence).

        Effects whose bounds depend on the data (a missing mode's frequency, the number
        of modes) override this.

        Parameters
        ----------
        model : PassageModel
        comparison : oma.compare.Comparison, optional
        context : mapping, optional
            May carry the evidence (``context['evidence']`` or its keys, see
            :func:`evidence_from`).
        evidence : mapping, optional
            Measured facts other steps found (:data:`EVIDENCE_KEYS`: free-decay
            frequencies, damping, start time).
        """
        ev = evidence_from(context, evidence)
        if not ev:
            return self.parameters
        return self._with_starts(self.parameters, self.start_from(model, ev))

    def start_from(self, model, evidence=None) -> dict:
        """Start values ``{name: value}`` of the fit from the evidence (default: each
        parameter's start; effects that can read their value from the evidence override
        this).  Values are kept within the bounds."""
        return {p.name: p.start for p in self.parameters}

    @staticmethod
    def _with_starts(parameters, starts) -> tuple:
        from dataclasses import replace as _replace

        out = []
        for p in parameters:
            v = starts.get(p.name, p.start)
            v = float(min(p.high, max(p.low, v))) if np.isfinite(v) else p.start
            out.append(_replace(p, start=v))
        return tuple(out)

    def describe(self, params, model=None) -> str:
        """The fitted values in plain words with units (each effect says which way they go).

        Parameters
        ----------
        params : mapping or sequence
            The effect's parameter values (as for :meth:`apply`).
        model : PassageModel, optional
            Lets an effect quote the model's values (frequencies, speed).
        """
        parameters = self.parameters if model is None else self.parameters_for(model)
        vals = self.as_dict(params, parameters)
        if not vals:
            return self.description
        return "; ".join(f"{p.description or p.name} = {vals[p.name]:.4g}"
                         + ("" if p.units in ("-", "") else f" {p.units}")
                         for p in parameters if p.name in vals)

    def configure(self, model, comparison=None, context=None) -> "Effect":
        """This effect tuned to the data before its fit (default: unchanged).

        Effects whose form is read from the residual (a missing mode's
        frequency and shape) return a configured copy.
        """
        return self

    def as_dict(self, params, parameters=None) -> dict:
        """Parameter values as ``{name: value}``, checked against the bounds."""
        parameters = self.parameters if parameters is None else parameters
        names = [p.name for p in parameters]
        if isinstance(params, Mapping):
            unknown = [k for k in params if k not in names]
            if unknown:
                raise ValueError(f"effect {self.name!r}: unknown parameter(s) {unknown}; its "
                                 f"parameters are {names}")
            out = {p.name: float(params.get(p.name, p.start)) for p in parameters}
        else:
            vals = list(np.atleast_1d(np.asarray(params, dtype=float))) if params is not None \
                else [p.start for p in parameters]
            if len(vals) != len(parameters):
                raise ValueError(f"effect {self.name!r} takes {len(parameters)} parameter(s) "
                                 f"{names}, got {len(vals)} value(s)")
            out = {p.name: float(v) for p, v in zip(parameters, vals)}
        for p in parameters:
            v = out[p.name]
            if not np.isfinite(v):
                raise ValueError(f"effect {self.name!r}: parameter {p.name}={v} must be finite")
            lo, hi = p.plausible_range()
            if not lo <= v <= hi:
                raise ValueError(f"effect {self.name!r}: parameter {p.name}={v:g} is far outside "
                                 f"its bounds [{p.low:g}, {p.high:g}] {p.units} (values beyond "
                                 f"{lo:g} .. {hi:g} are refused as implausible); give a value "
                                 "within or near the bounds")
        return out

    def departs(self, values, parameters=None) -> bool:
        """True when the fitted ``values`` are beyond every parameter's no-effect
        tolerance for at least one parameter (always True without parameters)."""
        parameters = self.parameters if parameters is None else parameters
        vals = self.as_dict(values, parameters)
        if not parameters:
            return True
        return any(p.departs(vals[p.name]) for p in parameters)

    def applicable(self, model) -> bool:
        """False when the effect cannot change this model (default True)."""
        return True

    def not_applicable_reason(self, model) -> str:
        return ""

    # ------------------------------------------------------------ behaviour
    def apply(self, model, params=None):
        """The passage model with this effect added (a new model)."""
        raise NotImplementedError

    def signature(self, comparison, context=None) -> float:
        """How strongly the residual looks like what this effect's absence leaves, in [0, 1]."""
        raise NotImplementedError

    def evidence(self, comparison, context=None, params=None) -> str:
        """Plain words: what in the residual points at this effect; with the fitted
        ``params``, followed by :meth:`describe` of them (the direction words of both
        come from the same numbers)."""
        return self._with_fit(self.description, params)

    def _with_fit(self, text: str, params, model=None) -> str:
        if params is None:
            return text
        return f"{text}; fitted: {self.describe(params, model)}"

    @property
    def judged_on(self) -> tuple[str, str]:
        """``(metric, phase)`` of the error this effect is judged on: the time-domain nMAE
        of the whole response for deterministic effects; for stochastic ones the
        log band-RMS error while the train is on the bridge (spectra only)."""
        return ("spectral_log", "forced") if self.stochastic else ("nmae", "response")

    def error(self, comparison) -> float:
        """The error this effect is judged on (see :attr:`judged_on`)."""
        metric, phase = self.judged_on
        if phase not in comparison.phases:
            phase = "response"
        return comparison.error(metric, phase)

    def __repr__(self) -> str:
        ps = ", ".join(f"{p.name} [{p.low:g}, {p.high:g}] {p.units}" for p in self.parameters)
        return f"<Effect {self.name}: {ps or 'no parameters'}>"


# ---------------------------------------------------------------------------
# helpers shared by the signatures
# ---------------------------------------------------------------------------

def _phase(comparison, phase):
    if phase not in comparison.phases:
        return None, None
    sl = comparison.phase_slice(phase)
    return comparison.simulated.data[:, sl], comparison.measured.data[:, sl]


def residual_share(comparison, *, phase=None, kind=None) -> float:
    """Share of the residual energy in a phase and/or in bands of a kind
    ('static', 'mode', 'above', 'octave')."""
    rmap = comparison.residual_map
    s = rmap.share
    if phase is not None:
        if phase not in rmap.phases:
            return 0.0
        s = s[[rmap.phases.index(phase)]]
    if kind is not None:
        idx = [i for i, b in enumerate(rmap.bands) if b.kind == kind]
        if not idx:
            return 0.0
        s = s[:, idx]
    return float(s.sum())


def scale_explained(comparison, phase="response") -> tuple[float, float]:
    """Best single scale ``k`` (E ~ k N) and the share of the residual energy it removes."""
    n, e = _phase(comparison, phase)
    if n is None:
        return 1.0, 0.0
    nn = float(np.sum(n * n))
    if nn <= 0:
        return 1.0, 0.0
    k = float(np.sum(n * e) / nn)
    before = float(np.sum((n - e) ** 2))
    after = float(np.sum((k * n - e) ** 2))
    return k, (1.0 - after / before) if before > 0 else 0.0


def _envelope_rate(x, fs, floor=0.0):
    """Decay rate sigma (1/s) of a free decay from its log envelope, first and second half.

    Only the part of the envelope above ``floor`` (e.g. a few times the noise RMS)
    and above 5 % of its peak is used: noise flattens the tail.
    """
    from scipy.signal import hilbert

    if x.size < 16:
        return np.nan, np.nan, np.nan
    env = np.abs(hilbert(x))
    n = env.size
    cut = slice(int(0.05 * n), int(0.95 * n))  # the Hilbert envelope is poor at the ends
    t = np.arange(n)[cut] / fs
    y = env[cut]
    ok = y > 1e-12 * max(y.max(), 1e-300)
    t, ly = t[ok], np.log(y[ok])
    if t.size < 8:
        return np.nan, np.nan, np.nan
    # a noise floor flattens the tail: use the part above 5 % of the peak envelope
    level = max(ly.max() + np.log(0.05), np.log(floor) if floor > 0 else -np.inf)
    above = ly > level
    if above.sum() < 8:
        return np.nan, np.nan, np.nan
    # keep the first stretch above the level (the decay), not noise bumps later on
    last = int(np.flatnonzero(~above)[0]) if (~above).any() else above.size
    if last >= 8:
        above[last:] = False
    t, ly = t[above], ly[above]
    h = t.size // 2
    whole = -np.polyfit(t, ly, 1)[0]
    first = -np.polyfit(t[:h], ly[:h], 1)[0] if h >= 4 else np.nan
    second = -np.polyfit(t[h:], ly[h:], 1)[0] if t.size - h >= 4 else np.nan
    return whole, first, second


def free_decay_rates(comparison, *, band=None) -> dict:
    """Decay rates of the free phase, measured and simulated, averaged over sensors.

    Parameters
    ----------
    band : (float, float), optional
        Band-pass (Hz) applied first; default around the strongest mode of the
        free phase (its partition band).

    Returns
    -------
    dict with 'measured' and 'simulated', each (whole, first half, second half), 1/s,
    and 'frequency_hz' of the mode looked at (NaN without a free phase).
    """
    from scipy import signal

    nan3 = (np.nan, np.nan, np.nan)
    n, e = _phase(comparison, "free")
    if n is None or n.shape[1] < 32:
        return {"measured": nan3, "simulated": nan3, "frequency_hz": np.nan}
    fs = comparison.fs
    f0 = np.nan
    if band is None:
        bands = [b for b in comparison.residual_map.bands if b.kind == "mode"]
        if bands:
            rm = comparison.band_rms_measured
            p = comparison.phase_names.index("free")
            idx = [i for i, b in enumerate(comparison.bands) if b.kind == "mode"]
            k = int(np.argmax(np.nansum(rm[:, p, idx] ** 2, axis=0)))
            band = (bands[k].low, bands[k].high)
            f0 = bands[k].centre
    if band is not None and band[1] < fs / 2:
        lo = max(band[0], 0.05)
        sos = signal.butter(4, [lo, band[1]], btype="band", output="sos", fs=fs)
        n = signal.sosfiltfilt(sos, n, axis=-1)
        e = signal.sosfiltfilt(sos, e, axis=-1)
    # the noise in the band: white noise of the approach phase scaled to the band width
    noise = np.nan_to_num(np.asarray(getattr(comparison, "noise_rms", np.zeros(len(e)))))
    if band is not None:
        width = (min(band[1], fs / 2) - max(band[0], 0.0)) / (fs / 2)
        noise = noise * np.sqrt(max(width, 0.0))
    rm = np.array([_envelope_rate(x, fs, 4.0 * nz) for x, nz in zip(e, noise)])
    rs = np.array([_envelope_rate(x, fs, 4.0 * nz) for x, nz in zip(n, noise)])
    with np.errstate(all="ignore"):
        return {"measured": tuple(np.nanmean(rm, axis=0)) if np.isfinite(rm).any() else nan3,
                "simulated": tuple(np.nanmean(rs, axis=0)) if np.isfinite(rs).any() else nan3,
                "frequency_hz": f0}


def decay_log_ratio(comparison) -> dict:
    """How the measured free decay departs from the simulated one.

    The log envelopes (Hilbert, in the band of the strongest mode of the free
    phase, sensors pooled) are subtracted, ``d(t) = ln E(t) - ln N(t)``, where both
    stand above six times the noise; filter and envelope artefacts common to
    both cancel.  ``d`` is fitted with ``a + b t + c t^2`` over the window ``T``.

    Returns
    -------
    dict
        'linear' = ``b T`` (negative: the measurement dies out faster, a constant
        extra damping), 'curvature' = ``c T^2`` (positive: faster while the
        amplitude is large, then slower, amplitude-dependent damping), 'T' (s);
        zeros when there is no usable free decay.
    """
    from scipy import signal
    from scipy.signal import hilbert

    out = {"linear": 0.0, "curvature": 0.0, "T": 0.0}
    n, e = _phase(comparison, "free")
    if n is None or n.shape[1] < 64:
        return out
    fs = comparison.fs
    idx = [i for i, b in enumerate(comparison.bands) if b.kind == "mode"]
    if not idx:
        return out
    p = comparison.phase_names.index("free")
    k = idx[int(np.argmax(np.nansum(comparison.band_rms_measured[:, p][:, idx] ** 2, axis=0)))]
    lo, hi = max(comparison.bands[k].low, 0.05), min(comparison.bands[k].high, 0.99 * fs / 2)
    sos = signal.butter(4, [lo, hi], btype="band", output="sos", fs=fs)
    # filter the whole record, then cut the free phase: no filter edge at its start
    sl = comparison.phase_slice("free")
    n = signal.sosfiltfilt(sos, comparison.simulated.data, axis=-1)[:, sl]
    e = signal.sosfiltfilt(sos, comparison.measured.data, axis=-1)[:, sl]
    en = np.sqrt(np.sum(np.abs(hilbert(n, axis=-1)) ** 2, axis=0))
    ee = np.sqrt(np.sum(np.abs(hilbert(e, axis=-1)) ** 2, axis=0))
    noise = np.nan_to_num(np.asarray(getattr(comparison, "noise_rms", np.zeros(len(e)))))
    top = fs / 2 if comparison.lowpass is None else min(fs / 2, comparison.lowpass.cutoff)
    floor = 6.0 * np.sqrt(np.sum(noise ** 2) * (hi - lo) / top)
    m = en.size
    ok = np.zeros(m, bool)
    ok[int(0.1 * m):int(0.9 * m)] = True
    ok &= (en > max(floor, 0.05 * en.max())) & (ee > max(floor, 0.05 * ee.max()))
    if (~ok[int(0.1 * m):]).any():  # the first stretch only
        first_bad = int(0.1 * m) + int(np.flatnonzero(~ok[int(0.1 * m):])[0])
        ok[first_bad:] = False
    if ok.sum() < 32:
        return out
    t = np.arange(m)[ok] / fs
    t = t - t[0]
    T = float(t[-1])
    if T <= 0:
        return out
    d = np.log(ee[ok]) - np.log(en[ok])
    c2, c1, _ = np.polyfit(t / T, d, 2)
    return {"linear": float(c1 + c2), "curvature": float(c2), "T": T}


def has_vehicle_dynamics(model) -> bool:
    """True when some vehicle of the train has its own dynamics (not a constant force)."""
    return any(type(v).__name__ != "MovingForce" for v in model.train.vehicles)


class NeedsVehicles:
    """Mixin: the effect acts through the vehicles' dynamics."""

    def applicable(self, model) -> bool:
        return has_vehicle_dynamics(model)

    def not_applicable_reason(self, model) -> str:
        return ("the train is constant moving forces: no vehicle parameters to give it "
                "dynamics")
