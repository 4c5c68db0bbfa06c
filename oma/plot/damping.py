"""Figures of damping estimates: fitted decays over measured ones, segments, zeta(a)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._figure import agg_figure

__all__ = ["plot_decay_fit", "plot_passage_damping", "plot_segments", "plot_amplitude_law"]


def _axes(ax, **kw):
    if ax is None:
        fig = agg_figure(**kw)
        return fig, fig.add_subplot(1, 1, 1)
    return ax.figure, ax


def plot_decay_fit(decay, estimate, *, channel: str | None = None, ax=None, envelope: bool = True,
                   title: str | None = None):
    """The measured free decay, the fitted sum of damped sinusoids, and its envelope.

    Parameters
    ----------
    decay : Record
        The (filtered) free decay the estimate was fitted on.
    estimate : DampingEstimate
    channel : str, optional
        Default: the channel where the fitted components are largest.
    ax : matplotlib Axes, optional
    envelope : bool
        Also draw +- the envelope of the fitted model.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = _axes(ax, figsize=(7, 3))
    names = list(estimate.channels)
    if channel is None:
        c = int(np.argmax(np.sum(estimate.amplitude ** 2, axis=1))) if estimate.amplitude.size else 0
        channel = names[c]
    if channel not in names or channel not in decay.channels:
        raise KeyError(f"channel {channel!r} is not in the fit (channels {names}); choose one "
                       "of them")
    c = names.index(channel)
    x = decay.channel(channel)
    t = np.arange(x.size) / decay.fs
    model = estimate.model(t)[c]
    ax.plot(t, x, color="0.45", lw=1.6, label=f"measured {channel}")
    ax.plot(t, model, color="C3", lw=0.7, label=f"{estimate.method} fit")
    if envelope and estimate.n_components:
        env = np.sum(estimate.amplitude[c][:, None] * np.exp(np.outer(estimate.poles.real, t)),
                     axis=0)
        ax.plot(t, env, color="C0", lw=0.8, ls="--", label="fitted envelope")
        ax.plot(t, -env, color="C0", lw=0.8, ls="--")
    parts = ", ".join(f"{f:.2f} Hz / {100 * z:.2f} %"
                      for f, z in zip(estimate.frequency_hz, estimate.damping_ratio))
    ax.set_title(title if title is not None else parts, fontsize=9)
    ax.set_xlabel("time in the free decay (s)")
    unit = decay.units[decay.index(channel)]
    ax.set_ylabel(f"{channel} ({unit})")
    ax.legend(fontsize=7, loc="upper right")
    return fig, ax


def plot_passage_damping(results, *, max_modes: int = 6, figsize=None):
    """One row per passage, one column per fitted band: fitted decay over measured.

    Parameters
    ----------
    results : PassageDamping or sequence of PassageDamping
    max_modes : int
        Columns drawn at most.

    Returns
    -------
    (fig, axes)
        ``axes`` has shape (n_passages, n_columns).
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    n_col = max(1, min(max_modes, max(len(r.estimates) for r in results)))
    fig = agg_figure(figsize=figsize or (3.6 * n_col, 2.6 * len(results)))
    axes = np.array(fig.subplots(len(results), n_col, squeeze=False))
    for i, res in enumerate(results):
        label = Path(res.name).name if res.name else f"passage {i + 1}"
        for j in range(n_col):
            ax = axes[i, j]
            if j >= len(res.estimates):
                if j == 0:
                    ax.set_axis_off()
                    ax.text(0.02, 0.5, f"{label}: no fit\n{(res.error or '')[:160]}",
                            fontsize=7, va="center", wrap=True, transform=ax.transAxes)
                else:
                    ax.set_visible(False)
                continue
            est, dec = res.estimates[j], res.decays[j]
            band = res.bands[j]
            # each panel names its own channel (the one drawn), never a neighbour's
            plot_decay_fit(dec, est, ax=ax,
                           title=f"{label}: {band[0]:.1f}-{band[1]:.1f} Hz, {est.method} "
                                 f"({est.quality})\n"
                                 + ", ".join(f"{f:.2f} Hz, {100 * z:.2f} %" for f, z in
                                             zip(est.frequency_hz, est.damping_ratio)))
            if i < len(results) - 1:
                ax.set_xlabel("")
    fig.tight_layout()
    return fig, axes


def plot_segments(segments, *, channel: str | None = None, ax=None):
    """A passage record with its approach, forced and free-decay phases shaded."""
    fig, ax = _axes(ax, figsize=(8, 3))
    rec = segments.record
    ch = channel or rec.channels[int(np.argmax(np.max(np.abs(rec.data), axis=1)))]
    ax.plot(rec.time, rec.channel(ch), color="0.3", lw=0.6)
    ax.axvspan(segments.t_entry, segments.t_exit, color="C1", alpha=0.15, label="train on span")
    ax.axvspan(segments.t_free, segments.t_end, color="C2", alpha=0.15, label="free decay (fitted)")
    ax.axvline(segments.t_exit, color="C1", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{ch} ({rec.units[rec.index(ch)]})")
    ax.set_title(f"passage segments ({segments.method})", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return fig, ax


def plot_amplitude_law(dependence, law=None, *, true_law=None, ax=None):
    """Damping ratio against amplitude: the window estimates and the fitted law."""
    fig, ax = _axes(ax, figsize=(5, 3.2))
    ax.plot(dependence.amplitude, 100 * dependence.damping_ratio, "o", ms=4, color="C0",
            label=f"windows ({dependence.method})")
    a = np.linspace(max(dependence.amplitude.min(), 1e-12), dependence.amplitude.max(), 100)
    if law is not None:
        ax.plot(a, 100 * law(a), color="C3",
                label=f"fit: {100 * law.zeta0:.2f} % + c a^{law.p:.2f}")
    if true_law is not None:
        ax.plot(a, 100 * np.asarray(true_law(a)), color="k", ls="--", lw=0.8, label="true")
    ax.set_xlabel("acceleration amplitude (m/s^2)")
    ax.set_ylabel("damping ratio (%)")
    ax.legend(fontsize=7)
    return fig, ax
