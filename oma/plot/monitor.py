"""Figures of a monitoring campaign: tracked frequencies over time and temperature, novelty.

The functions take the two tables of ``oma monitor`` (pandas DataFrames: the
modes and the records, as in ``modes.parquet`` / ``records.parquet``) and
return a :class:`matplotlib.figure.Figure` (no pyplot, no global state).
"""

from __future__ import annotations

import numpy as np

from ._figure import agg_figure, png_bytes

__all__ = ["plot_frequency_time", "plot_frequency_temperature", "plot_novelty", "figure_png"]

_TRAIN = "#1f77b4"
_LATER = "#7f7f7f"
_ALARM = "#d62728"


def _figure(n_rows, width=8.0, height=1.9):
    fig = agg_figure(figsize=(width, max(2.6, height * n_rows + 0.8)))
    axes = fig.subplots(n_rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _training_span(ax, records):
    tr = records[records["training"]]
    if not tr.empty:
        ax.axvspan(tr["start"].min(), tr["start"].max(), color=_TRAIN, alpha=0.08, lw=0)


def plot_frequency_time(modes, records):
    """Frequency of each track against time; training period shaded, alarms marked.

    Parameters
    ----------
    modes, records : pandas.DataFrame
        The tables of a monitoring run.

    Returns
    -------
    matplotlib.figure.Figure
    """
    tracks = sorted(modes["track"].unique()) or [1]
    fig, axes = _figure(len(tracks))
    alarm_t = records.loc[records["alarm"], "start"]
    for ax, k in zip(axes, tracks):
        s = modes[modes["track"] == k]
        tr = s["training"].to_numpy(bool)
        _training_span(ax, records)
        ax.plot(s["start"][~tr], s["frequency_hz"][~tr], ".", ms=3, color=_LATER, label="monitored")
        ax.plot(s["start"][tr], s["frequency_hz"][tr], ".", ms=3, color=_TRAIN, label="training")
        if "frequency_model_hz" in s:
            ax.plot(s["start"], s["frequency_model_hz"], "-", lw=0.6, color="k", alpha=0.6,
                    label="environmental model")
        if len(alarm_t):
            ax.plot(alarm_t, np.full(len(alarm_t), ax.get_ylim()[0]), "|", color=_ALARM,
                    ms=8, label="alarm")
        ax.set_ylabel(f"track {k}\nf (Hz)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right", ncol=4)
    axes[0].set_title("Tracked frequencies (training period shaded)", fontsize=10)
    axes[-1].set_xlabel("start of record")
    fig.autofmt_xdate()
    fig.tight_layout()
    return fig


def plot_frequency_temperature(modes):
    """Frequency of each track against temperature, with the environmental model.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    tracks = sorted(modes["track"].unique()) or [1]
    n = len(tracks)
    fig = Figure(figsize=(3.2 * min(n, 4), 2.9 * int(np.ceil(n / 4))))
    axes = np.atleast_1d(fig.subplots(int(np.ceil(n / 4)), min(n, 4), squeeze=False)).ravel()
    for ax, k in zip(axes, tracks):
        s = modes[(modes["track"] == k) & np.isfinite(modes["temperature_degC"])]
        tr = s["training"].to_numpy(bool)
        ax.plot(s["temperature_degC"][~tr], s["frequency_hz"][~tr], ".", ms=3, color=_LATER,
                label="monitored")
        ax.plot(s["temperature_degC"][tr], s["frequency_hz"][tr], ".", ms=3, color=_TRAIN,
                label="training")
        if "frequency_model_hz" in s and tr.any():
            o = s[tr].sort_values("temperature_degC")
            ax.plot(o["temperature_degC"], o["frequency_model_hz"], "-", color="k", lw=1,
                    label="model")
        ax.set_title(f"track {k}", fontsize=9)
        ax.set_xlabel("temperature (degC)")
        ax.grid(alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    axes[0].set_ylabel("frequency (Hz)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_novelty(records):
    """The novelty statistic per record with its threshold; exceedances and alarms marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(1, height=2.6)
    ax = axes[0]
    _training_span(ax, records)
    v = records["novelty"].to_numpy(float)
    ok = np.isfinite(v) & (v > 0)
    floor = np.nanmin(v[ok]) if ok.any() else 1e-3
    ax.semilogy(records["start"][ok], v[ok], ".-", lw=0.5, ms=3, color=_LATER, label="novelty")
    ex = records["exceed"].to_numpy(bool) & ok
    al = records["alarm"].to_numpy(bool) & ok
    ax.semilogy(records["start"][ex], v[ex], "o", mfc="none", color=_ALARM, ms=5,
                label="above threshold")
    ax.semilogy(records["start"][al], v[al], "o", color=_ALARM, ms=4, label="alarm")
    thr = float(records["threshold"].iloc[0]) if len(records) else np.nan
    if np.isfinite(thr):
        ax.axhline(thr, color="k", ls="--", lw=1, label=f"threshold {thr:.3g}")
    ax.set_ylim(bottom=max(floor * 0.5, 1e-6))
    ax.set_ylabel("Hotelling T$^2$")
    ax.set_xlabel("start of record")
    ax.set_title("Novelty over the residuals of all tracks (training period shaded)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left")
    fig.autofmt_xdate()
    fig.tight_layout()
    return fig


def figure_png(fig, dpi: int = 90) -> bytes:
    """The figure as PNG bytes (Agg canvas, no pyplot)."""
    return png_bytes(fig, dpi=dpi)
