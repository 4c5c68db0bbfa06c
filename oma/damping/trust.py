"""How far a damping fit can be trusted: uncertainty, quality flag and reasons.

A fit of damped sinusoids always returns numbers; whether they are the
damping of the structure depends on things the fit cannot see by itself:

- the **relative residual** ``||x - fit|| / ||x||``: near 1 the model explains
  nothing of the decay (``bad`` above 0.5, ``uncertain`` above 0.3);
- a **damping ratio below 0.05 %**: no bridge mode is that lightly damped,
  an electrical line or a rotating machine is (``bad``);
- the **frequency against the identified modes** (a ModalSet), when given:
  more than ``mode_tolerance`` (3 %) from every mode is ``uncertain``;
- the **decay start against the signal**: forced vibration left in the
  "free decay" (the train still on the span, a braking train) shows as an
  envelope that grows or stays level after the start, as an instantaneous
  frequency that drifts, and as a damping ratio that changes when the fit
  starts later;
- the **spread** of the estimate: the standard deviation over fits from later
  start times and over single channels (see :func:`fit_spread`).
"""

from __future__ import annotations

import numpy as np

from ._result import DampingEstimate
from .decrement import hilbert_envelope

__all__ = ["rate_fit", "decay_checks", "fit_spread", "combine_spread", "RESIDUAL_BAD",
           "RESIDUAL_UNCERTAIN", "ZETA_SUSPECT"]

#: relative residual above which a fit is 'bad'
RESIDUAL_BAD = 0.5
#: relative residual above which a fit is 'uncertain'
RESIDUAL_UNCERTAIN = 0.3
#: damping ratio below which a component is not taken for a structural mode
ZETA_SUSPECT = 5e-4


def decay_checks(decay, estimate: DampingEstimate, *, floor_ratio: float = 0.1) -> dict:
    """Numbers that tell a free decay from forced vibration, on the fitted channel.

    The Hilbert envelope of the channel where the fit is largest is averaged
    over each period of the dominant component, from half a period after the
    start until it falls below ``floor_ratio`` of its start value (or to the
    end).

    Returns
    -------
    dict
        ``envelope_rise``: largest envelope after the first period divided by
        the envelope over the first period (about exp(-2 pi zeta) < 1 for a
        free decay; above 1 when the vibration grows after the start);
        ``rising_steps``: fraction of period-to-period steps whose envelope
        grows by more than 3 %; ``frequency_drift``: relative standard
        deviation of the per-period instantaneous frequency; ``periods``:
        the number of periods used.  NaN when the decay is shorter than four
        periods.
    """
    data = np.asarray(decay.data, dtype=np.float64)
    names = list(decay.channels)
    out = {"envelope_rise": np.nan, "rising_steps": np.nan, "frequency_drift": np.nan,
           "periods": 0}
    if estimate.n_components == 0:
        return out
    k = int(np.argmax(np.sqrt(np.sum(estimate.amplitude ** 2, axis=0))))
    f0 = float(estimate.damped_frequency_hz[k])
    c_est = int(np.argmax(estimate.amplitude[:, k]))
    ch = estimate.channels[c_est]
    c = names.index(ch) if ch in names else int(np.argmax(np.std(data, axis=1)))
    x = data[c]
    fs = float(decay.fs)
    per = max(2, int(round(fs / f0)))
    if x.size < 4 * per:
        return out
    env, ph = hilbert_envelope(x)
    start = per // 2
    n_per = (x.size - start) // per
    blocks = env[start:start + n_per * per].reshape(n_per, per).mean(axis=1)
    freq = np.diff(ph[start:start + (n_per) * per:per]) * fs / (2 * np.pi * per)
    # the part above the floor: up to the first block under floor_ratio of the first
    low = np.flatnonzero(blocks < floor_ratio * blocks[0])
    stop = int(low[0]) if low.size else n_per
    stop = max(stop, 4)
    b = blocks[:stop]
    if b.size < 4:
        return out
    out["envelope_rise"] = float(b[1:].max() / b[0])
    steps = b[1:] / b[:-1]
    out["rising_steps"] = float(np.mean(steps > 1.03))
    fr = freq[:min(stop, freq.size)]
    if estimate.n_components == 1 and fr.size >= 3:
        out["frequency_drift"] = float(np.std(fr) / max(abs(np.mean(fr)), 1e-12))
    out["periods"] = int(b.size)
    return out


def fit_spread(fit, decay_full, t_first: float, t_end: float, ref: DampingEstimate | None = None,
               *, step: float = 0.25,
               n_starts: int = 3, min_duration: float = 1.0, channels=True,
               min_channel_amplitude: float = 0.3):
    """Refits of one band: from later start times and on single channels.

    Parameters
    ----------
    fit : callable
        ``fit(record) -> DampingEstimate`` (the method with its band and options).
    decay_full : Record
        The band-filtered whole record.
    t_first, t_end : float
        Start of the kept fit and end of the free decay, s.
    ref : DampingEstimate, optional
        The joint fit (its amplitudes choose the single channels).
    step : float
        Spacing of the later starts, s.
    n_starts : int
        Later starts tried (each must leave ``min_duration`` s and half the decay).
    channels : bool
        Also fit each channel alone (channels whose amplitude in the joint
        fit is at least ``min_channel_amplitude`` of the largest).

    Returns
    -------
    (later, single) : two lists of DampingEstimate
        Fits that failed are left out.
    """
    later, single = [], []
    span = t_end - t_first
    for k in range(1, int(n_starts) + 1):
        t0 = t_first + k * step
        if t_end - t0 < max(min_duration, 0.5 * span):
            break
        try:
            later.append(fit(decay_full.select(time=(t0, t_end))))
        except ValueError:
            break
    if channels and ref is not None and len(ref.channels) > 1 and ref.n_components:
        size = np.sqrt(np.sum(ref.amplitude ** 2, axis=1))
        seg = decay_full.select(time=(t_first, t_end))
        for ch, a in zip(ref.channels, size):
            if a < min_channel_amplitude * size.max() or ch not in seg.channels:
                continue
            try:
                single.append(fit(seg.select(channels=[ch])))
            except ValueError:
                continue
    return later, single


def _match(ref: DampingEstimate, other: DampingEstimate):
    """(f, zeta) of ``other``'s component nearest each of ``ref``'s, NaN when none within 10 %."""
    f = np.full(ref.n_components, np.nan)
    z = np.full(ref.n_components, np.nan)
    if other.n_components == 0:
        return f, z
    for i, fr in enumerate(ref.frequency_hz):
        j = int(np.argmin(np.abs(other.frequency_hz - fr)))
        if abs(other.frequency_hz[j] / fr - 1) < 0.10:
            f[i], z[i] = other.frequency_hz[j], other.damping_ratio[j]
    return f, z


def combine_spread(ref: DampingEstimate, later, single):
    """Standard deviations of f and zeta over the reference fit, later starts and channels.

    Returns
    -------
    frequency_std, damping_std : ndarray, shape (n_components,)
        NaN when fewer than two fits are available.
    later_change : ndarray, shape (n_components,)
        Median relative change of zeta from the reference to the later starts.
    n_fits : int
    """
    fs_, zs_ = [ref.frequency_hz], [ref.damping_ratio]
    zl = []
    for e in later:
        f, z = _match(ref, e)
        fs_.append(f)
        zs_.append(z)
        zl.append(z)
    for e in single:
        f, z = _match(ref, e)
        fs_.append(f)
        zs_.append(z)
    F, Z = np.array(fs_), np.array(zs_)
    K = ref.n_components
    f_std, z_std, change = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
    ZL = np.array(zl).reshape(-1, K)
    for k in range(K):
        ok = np.isfinite(Z[:, k])
        if ok.sum() >= 2:
            f_std[k] = np.std(F[ok, k], ddof=1)
            z_std[k] = np.std(Z[ok, k], ddof=1)
        okl = np.isfinite(ZL[:, k])
        if okl.any() and ref.damping_ratio[k] > 0:
            change[k] = np.median(np.abs(ZL[okl, k] / ref.damping_ratio[k] - 1))
    return f_std, z_std, change, int(np.max(np.sum(np.isfinite(Z), axis=0))) if K else 1


def rate_fit(estimate: DampingEstimate, decay=None, *, modes=None, later=(), single=(),
             mode_tolerance: float = 0.03, max_spread: float = 0.3,
             max_later_change: float = 0.25, check_start: bool = True,
             require_spread: bool = False) -> DampingEstimate:
    """The fit with its uncertainty, quality flag ('good', 'uncertain', 'bad') and reasons.

    Parameters
    ----------
    estimate : DampingEstimate
        The fit.
    decay : Record, optional
        The (band-filtered) decay it was fitted on: for the start checks.
    modes : ModalSet or array_like of float, optional
        Identified natural frequencies, Hz: each component must lie within
        ``mode_tolerance`` (relative) of one.
    later, single : sequences of DampingEstimate
        Refits from later starts and on single channels (:func:`fit_spread`).
    max_spread : float
        A standard deviation of zeta above this fraction of zeta is 'uncertain'.
    max_later_change : float
        A later start changing zeta by more than this fraction is 'uncertain'
        (forced vibration at the start of the decay, or amplitude-dependent damping).
    check_start : bool
        Run the envelope and instantaneous-frequency checks.
    require_spread : bool
        A fit without any refit to estimate its spread (a decay too short for
        a later start, one channel) is at best 'uncertain'.

    Returns
    -------
    DampingEstimate
        With ``quality``, ``reasons``, ``frequency_std``, ``damping_std`` and
        ``meta['checks']`` (the numbers behind the flag) and
        ``meta['uncertainty']`` (what the standard deviations come from).
    """
    bad, unsure = [], []
    res = estimate.residual
    if not np.isfinite(res) or res > RESIDUAL_BAD:
        bad.append(f"relative residual {res:.2f} > {RESIDUAL_BAD:g}: the damped sinusoids do "
                   "not describe the decay")
    elif res > RESIDUAL_UNCERTAIN:
        unsure.append(f"relative residual {res:.2f} > {RESIDUAL_UNCERTAIN:g}")
    for f, z in zip(estimate.frequency_hz, estimate.damping_ratio):
        if z < ZETA_SUSPECT:
            bad.append(f"zeta = {100 * z:.3g} % at {f:.3f} Hz is below {100 * ZETA_SUSPECT:g} %: "
                       "an electrical line or a machine, not a structural mode")
    if modes is not None:
        fm = np.asarray(getattr(modes, "frequency_hz", modes), dtype=np.float64).ravel()
        fm = fm[np.isfinite(fm)]
        for f in estimate.frequency_hz:
            if fm.size == 0:
                break
            j = int(np.argmin(np.abs(fm - f)))
            dev = abs(f / fm[j] - 1)
            if dev > mode_tolerance:
                unsure.append(f"{f:.3f} Hz is {100 * dev:.1f} % from the nearest identified mode "
                              f"({fm[j]:.3f} Hz), more than {100 * mode_tolerance:g} %")
    checks = {"residual": res}
    if decay is not None and check_start:
        d = decay_checks(decay, estimate)
        checks.update(d)
        rise, steps, drift = d["envelope_rise"], d["rising_steps"], d["frequency_drift"]
        if np.isfinite(rise) and rise > 1.5:
            bad.append(f"the envelope grows to {rise:.2f} times its start value after the "
                       "start: forced vibration in the free decay (start later, give t_exit)")
        elif np.isfinite(rise) and rise > 1.2:
            unsure.append(f"the envelope rises to {rise:.2f} times its start value: forced "
                          "vibration at the start of the decay?")
        if np.isfinite(steps) and steps > 0.3:
            unsure.append(f"the envelope grows in {100 * steps:.0f} % of the periods: not a "
                          "monotonic decay")
        if np.isfinite(drift) and drift > 0.02:
            unsure.append(f"the instantaneous frequency varies by {100 * drift:.1f} % along "
                          "the decay: not one free mode")
    f_std, z_std, change, n_fits = combine_spread(estimate, list(later), list(single))
    checks["later_start_change"] = change.tolist()
    for f, z, zs, ch in zip(estimate.frequency_hz, estimate.damping_ratio, z_std, change):
        if np.isfinite(ch) and ch > max_later_change:
            unsure.append(f"a later start changes zeta at {f:.2f} Hz by {100 * ch:.0f} %: "
                          "forced vibration at the start, or amplitude-dependent damping")
        elif np.isfinite(zs) and z > 0 and zs / z > max_spread:
            unsure.append(f"zeta at {f:.2f} Hz scatters by {100 * zs / z:.0f} % over start "
                          "times and channels")
    if require_spread and not len(later) and not len(single):
        unsure.append("no uncertainty estimate: the decay is too short for a later start and "
                      "there is one channel")
    quality = "bad" if bad else ("uncertain" if unsure else "good")
    src = []
    if len(later):
        src.append(f"{len(later)} later start(s)")
    if len(single):
        src.append(f"{len(single)} single channel(s)")
    return estimate.with_quality(quality, bad + unsure, frequency_std=f_std, damping_std=z_std,
                                 checks=checks, n_fits=n_fits,
                                 uncertainty=("std over the fit and " + " and ".join(src))
                                 if src else "none")
