"""missing_mode: a mode that the modal set lacks."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .base import Effect, Parameter, clip01, replace_model

__all__ = ["MissingMode", "unexplained_peak"]


def _power_spectrum(x, fs, nfft):
    return np.abs(np.fft.rfft(x, n=nfft, axis=-1)) ** 2


def unexplained_peak(comparison, *, phase=None, tolerance=0.06):
    """The strongest spectral peak of the measurement that no modelled mode explains.

    Looked for in the free decay (where the bridge rings at its own frequencies)
    when it lasts at least 1 s, else over the whole response.

    Returns
    -------
    dict or None
        'frequency_hz', 'share' (of the residual energy within +-5 % of it),
        'excess' (measured / simulated power at the peak), 'shape' (real
        operating shape across the sensors at that frequency).
    """
    if phase is None:
        free = comparison.phases.get("free")
        phase = "free" if free is not None and free[1] - free[0] >= 1.0 else "response"
    if phase not in comparison.phases:
        return None
    sl = comparison.phase_slice(phase)
    e = comparison.measured.data[:, sl]
    n = comparison.simulated.data[:, sl]
    fs = comparison.fs
    nfft = max(e.shape[1], int(fs / 0.05))
    f = np.fft.rfftfreq(nfft, 1 / fs)
    E = np.fft.rfft(e, n=nfft, axis=-1)
    pe = np.sum(np.abs(E) ** 2, axis=0)
    ps = np.sum(_power_spectrum(n, fs, nfft), axis=0)
    top = fs / 2 if comparison.lowpass is None else comparison.lowpass.cutoff * 0.9
    from scipy.signal import find_peaks

    keep = (f > 0.5) & (f < top)
    idx, _ = find_peaks(np.where(keep, pe, 0.0), prominence=0.02 * pe[keep].max()
                        if keep.any() and pe[keep].max() > 0 else None)
    modes = np.asarray(comparison.modes_hz, float)
    best, best_excess = None, 0.0
    for i in idx:
        if modes.size and np.min(np.abs(modes - f[i]) / modes) < tolerance:
            continue
        excess = pe[i] / max(ps[i], 1e-30 * pe[i] + 1e-300)
        score = pe[i] * min(excess, 100.0)
        if excess > 4.0 and score > best_excess:
            best, best_excess = i, score
    if best is None:
        return None
    f0 = float(f[best])
    R = np.fft.rfft(n - e, n=nfft, axis=-1)
    pr = np.sum(np.abs(R) ** 2, axis=0)
    band = (f >= 0.95 * f0) & (f <= 1.05 * f0)
    share = float(pr[band].sum() / pr.sum()) if pr.sum() > 0 else 0.0
    col = E[:, best]
    ref = col[np.argmax(np.abs(col))]
    shape = np.real(col * np.conj(ref) / abs(ref))
    return {"frequency_hz": f0, "share": share, "excess": float(pe[best] / max(ps[best], 1e-300)),
            "shape": shape}


@dataclass(frozen=True)
class MissingMode(Effect):
    """One more mode in the bridge model (``bridge.with_mode``): a sine shape along the
    span (term ``sine_term``), bending or torsion across the width.

    :meth:`configure` reads the frequency and the shape from the unexplained
    spectral peak of the measurement; the fit then tunes the frequency (within
    +-4 %) and the mode's participation (1 / modal mass, relative to the
    bridge's mass rule).

    Signature: a peak in the measured spectrum, far from every modelled mode,
    that holds a large share of the residual energy.
    """

    name = "missing_mode"
    description = "a mode that the modal set lacks"
    frequency_hz: float | None = None
    sine_term: int = 1
    torsion: bool = False
    damping_ratio: float = 0.015

    @property
    def parameters(self):
        f = self.frequency_hz if self.frequency_hz is not None else 10.0
        lo, hi = (0.96 * f, 1.04 * f) if self.frequency_hz is not None else (1.0, 30.0)
        return (Parameter("frequency_hz", lo, hi, f, "Hz", "frequency of the added mode"),
                Parameter("participation", 0.05, 5.0, 1.0, "-",
                          "1 / modal mass relative to the bridge's mass rule", log=True))

    def configure(self, model, comparison, context=None) -> "MissingMode":
        peak = unexplained_peak(comparison)
        if peak is None:
            return self
        x = comparison.measured.positions[:, 0]
        y = comparison.measured.positions[:, 1]
        L = model.bridge.span
        best, best_mac = (1, False), -1.0
        if np.all(np.isfinite(x)):
            yy = np.nan_to_num(y)
            half = max(np.max(np.abs(yy)), 1e-9)
            for k in (1, 2, 3, 4):
                for tors in (False, True):
                    phi = np.sin(k * np.pi * x / L) * ((yy / half) if tors else 1.0)
                    den = np.dot(phi, phi) * np.dot(peak["shape"], peak["shape"])
                    if den <= 0:
                        continue
                    mac = np.dot(phi, peak["shape"]) ** 2 / den
                    if mac > best_mac + 1e-9:
                        best, best_mac = (k, tors), mac
        return replace(self, frequency_hz=peak["frequency_hz"], sine_term=best[0],
                       torsion=best[1])

    def apply(self, model, params=None):
        p = self.as_dict(params)
        b = model.bridge
        lo, hi = b.width
        half = max(abs(lo), abs(hi))
        transverse = (0.0, 1.0 / half) if self.torsion and half > 0 else (1.0, 0.0)
        try:
            probe = b.with_mode(p["frequency_hz"], self.damping_ratio, sine_term=self.sine_term,
                                transverse=transverse)
            i = int(np.flatnonzero(np.isclose(probe.frequency_hz, p["frequency_hz"]))[0])
            m = probe.modal_mass[i]
        except ValueError:
            m = float(np.mean(b.modal_mass))
        new = b.with_mode(p["frequency_hz"], self.damping_ratio, sine_term=self.sine_term,
                          transverse=transverse, modal_mass=m / p["participation"])
        return replace_model(model, bridge=new)

    def signature(self, comparison, context=None) -> float:
        peak = unexplained_peak(comparison)
        if peak is None:
            return 0.0
        return clip01(peak["share"] / 0.3)

    def evidence(self, comparison, context=None, params=None) -> str:
        peak = unexplained_peak(comparison)
        if peak is None:
            return self._with_fit("no spectral peak of the measurement is left unexplained by "
                                  "the modes", params)
        return self._with_fit(f"the measured spectrum has a peak at {peak['frequency_hz']:.2f} Hz, "
                              f"{peak['excess']:.0f} x the simulated power there and far from every "
                              f"modelled mode; it holds {100 * peak['share']:.0f} % of the residual "
                              "energy: the modal set lacks a mode", params)

    def describe(self, params, model=None) -> str:
        p = self.as_dict(params)
        kind = "torsion" if self.torsion else "bending"
        return (f"a {kind} mode at {p['frequency_hz']:.2f} Hz (shape sin({self.sine_term} pi x / L)"
                f", damping {100 * self.damping_ratio:.1f} %) with {p['participation']:.2f} x the "
                "participation of the mass rule")
