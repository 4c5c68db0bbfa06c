"""Figures of a Comparison: time overlay, spectrum overlay, residual spectrogram, residual map."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_time_overlay", "plot_spectrum_overlay", "plot_residual_spectrogram",
           "plot_residual_map"]

_PHASE_COLOURS = {"approach": "0.9", "forced": "#fde8c8", "free": "#dcebf7"}
_PHASE_WORDS = {"approach": "approach", "forced": "train on the bridge", "free": "free decay"}


def _axes(ax, n, *, sharex=True):
    from matplotlib.figure import Figure

    if ax is not None:
        axes = np.atleast_1d(ax)
        if axes.size < n:
            raise ValueError(f"ax holds {axes.size} axes for {n} sensors; pass sensor=NAME or "
                             "enough axes")
        return axes.flat[0].figure, axes
    fig = Figure(figsize=(9, 1.9 * n + 0.9), layout="constrained")
    axes = fig.subplots(n, 1, sharex=sharex, squeeze=False)
    return fig, axes[:, 0]


def _sensors(comparison, sensor):
    if sensor is None:
        return list(comparison.channels)
    names = [sensor] if isinstance(sensor, str) else list(sensor)
    for s in names:
        if s not in comparison.channels:
            raise ValueError(f"sensor {s!r} is not among the compared channels "
                             f"{list(comparison.channels)}")
    return names


def _shade_phases(ax, comparison):
    """Shade the phases; each shading carries a legend label (its phase in words)."""
    for name, (a, b) in comparison.phases.items():
        if name in _PHASE_COLOURS:
            ax.axvspan(a, b, color=_PHASE_COLOURS[name], zorder=0, lw=0,
                       label=_PHASE_WORDS[name])


def plot_time_overlay(comparison, sensor=None, *, ax=None, show_residual=False):
    """Measured and simulated time series laid over each other, one axes per sensor.

    Phases are shaded (grey: approach, orange: train on the bridge, blue: free decay).

    Returns
    -------
    fig, axes
    """
    names = _sensors(comparison, sensor)
    fig, axes = _axes(ax, len(names))
    t = comparison.time
    for a, s in zip(axes, names):
        _shade_phases(a, comparison)
        i = comparison.channels.index(s)
        a.plot(t, comparison.measured.data[i], color="k", lw=0.8, label="measured")
        a.plot(t, comparison.simulated.data[i], color="C3", lw=0.8, alpha=0.85,
               label="simulated")
        if show_residual:
            a.plot(t, comparison.residual[i], color="C0", lw=0.6, label="residual")
        k = comparison.channels.index(s)
        nm = comparison.metric("nmae", "response")[k]
        nd = comparison.metric("nmae_dtw", "response")[k]
        a.set_title(f"{s}: nMAE {nm:.2f}, after DTW {nd:.2f}", fontsize=9, loc="left")
        a.set_ylabel(comparison.measured.units[i])
    axes[0].legend(loc="upper right", fontsize=8, ncol=5)
    axes[len(names) - 1].set_xlabel("time (s)")
    return fig, axes


def plot_spectrum_overlay(comparison, sensor=None, *, phase="response", ax=None, log=True):
    """Amplitude spectra of measured and simulated signals in one phase, mode bands marked."""
    from ..compare.metrics import amplitude_spectrum

    names = _sensors(comparison, sensor)
    fig, axes = _axes(ax, len(names))
    sl = comparison.phase_slice(phase)
    fs = comparison.fs
    top = fs / 2 if comparison.lowpass is None else min(fs / 2, comparison.lowpass.cutoff * 1.2)
    for a, s in zip(axes, names):
        i = comparison.channels.index(s)
        f, am = amplitude_spectrum(comparison.measured.data[i, sl], fs)
        _, asim = amplitude_spectrum(comparison.simulated.data[i, sl], fs)
        keep = f <= top
        a.plot(f[keep], am[keep], color="k", lw=0.8, label="measured")
        a.plot(f[keep], asim[keep], color="C3", lw=0.8, label="simulated")
        for j, fm in enumerate(comparison.modes_hz):
            a.axvline(fm, color="0.6", lw=0.6, ls="--")
            a.text(fm, 0.99, f" mode {j + 1}\n {fm:.2f} Hz", transform=a.get_xaxis_transform(),
                   fontsize=6.5, color="0.35", va="top", ha="left")
        # passing frequencies: labels on separate rows from the bottom, so that close ones
        # (car and bogie) never overlap
        passing = sorted((fp, name) for name, fp in comparison.passing_frequencies.items()
                         if np.isfinite(fp) and fp <= top)
        for k, (fp, name) in enumerate(passing):
            a.axvline(fp, color="C2", lw=0.6, ls=":")
            a.text(fp, 0.02 + 0.09 * k, f" {name} {fp:.2f} Hz",
                   transform=a.get_xaxis_transform(), fontsize=6.5, color="C2", va="bottom",
                   ha="left")
        if log:
            a.set_yscale("log")
        a.set_title(f"{s}: amplitude spectrum ({phase})", fontsize=9, loc="left")
        a.set_ylabel(comparison.measured.units[i])
    axes[0].legend(loc="upper right", fontsize=8)
    axes[len(names) - 1].set_xlabel("frequency (Hz)")
    return fig, axes


def plot_residual_spectrogram(comparison, sensor=None, *, ax=None, nperseg=None):
    """Spectrogram of the residual N - E, phases marked by vertical lines."""
    from scipy import signal

    names = _sensors(comparison, sensor)
    fig, axes = _axes(ax, len(names))
    fs = comparison.fs
    n = comparison.time.size
    if nperseg is None:
        nperseg = int(min(n, max(16, round(fs * 1.0))))
    top = fs / 2 if comparison.lowpass is None else min(fs / 2, comparison.lowpass.cutoff * 1.2)
    for a, s in zip(axes, names):
        i = comparison.channels.index(s)
        f, tt, sxx = signal.spectrogram(comparison.residual[i], fs=fs, nperseg=nperseg,
                                        noverlap=int(nperseg * 0.9))
        keep = f <= top
        db = 10 * np.log10(sxx[keep] + 1e-30)
        vmax = db.max()
        mesh = a.pcolormesh(tt + comparison.time[0], f[keep], db, shading="auto",
                            vmin=vmax - 60, vmax=vmax, cmap="magma")
        for name, (p0, p1) in comparison.phases.items():
            if name in ("forced",):
                a.axvline(p0, color="w", lw=0.8, ls="--")
                a.axvline(p1, color="w", lw=0.8, ls="--")
        a.set_ylabel("Hz")
        a.set_title(f"{s}: residual spectrogram (dB)", fontsize=9, loc="left")
        fig.colorbar(mesh, ax=a, pad=0.01)
    axes[len(names) - 1].set_xlabel("time (s)")
    return fig, axes


def plot_residual_map(residual_map, *, ax=None, annotate=True):
    """Heatmap of the residual-energy share: rows phase x sensor, columns frequency bands.

    Accepts a ResidualMap or a Comparison.
    """
    from matplotlib.figure import Figure

    rmap = getattr(residual_map, "residual_map", residual_map)
    share = rmap.share  # (phases, bands, sensors)
    n_p, n_b, n_s = share.shape
    grid = share.transpose(0, 2, 1).reshape(n_p * n_s, n_b)
    labels = [f"{p} / {s}" for p in rmap.phases for s in rmap.sensors]
    if ax is None:
        fig = Figure(figsize=(1.1 * n_b + 3, 0.32 * len(labels) + 1.6), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    im = ax.imshow(grid * 100, aspect="auto", cmap="viridis", vmin=0)
    ax.set_xticks(range(n_b), [f"{b.name}\n{b.low:.1f}-{b.high:.1f} Hz" for b in rmap.bands],
                  rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    for k in range(1, n_p):
        ax.axhline(k * n_s - 0.5, color="w", lw=1.5)
    if annotate and grid.size <= 400:
        for r in range(grid.shape[0]):
            for c in range(n_b):
                v = grid[r, c] * 100
                if v >= 0.5:
                    ax.text(c, r, f"{v:.0f}", ha="center", va="center", fontsize=7,
                            color="w" if v < 50 else "k")
    fig.colorbar(im, ax=ax, label="share of residual energy (%)")
    ax.set_title("where the residual lies", fontsize=10, loc="left")
    return fig, ax
