"""Spectral figures: ANPSD and the singular values of the CSD matrix."""

from __future__ import annotations

import numpy as np

from ._figure import agg_figure

__all__ = ["plot_spectrum", "plot_singular_values", "mode_lines", "new_figure"]

#: line style of a mode by its quality class ('' = not assessed)
MODE_STYLE = {"": dict(color="tab:red", ls="-"), "certain": dict(color="tab:red", ls="-"),
              "uncertain": dict(color="tab:orange", ls="--"),
              "suspect": dict(color="0.4", ls=":")}


def new_figure(figsize, nrows: int = 1, ncols: int = 1, **subplot_kw):
    """A Figure with an Agg canvas and constrained layout (no pyplot state); (fig, axes)."""
    fig = agg_figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, **subplot_kw)
    return fig, axes


def mode_lines(ax, modes, *, label: bool = True) -> None:
    """Vertical lines at the modes' frequencies, styled by quality, labelled at the top."""
    quality = getattr(modes, "quality", None) or ("",) * modes.n_modes
    for fm, q in zip(modes.frequency_hz, quality):
        style = MODE_STYLE.get(q, MODE_STYLE[""])
        ax.axvline(fm, lw=0.9, alpha=0.7, **style)
        if label:
            ax.text(fm, 1.0, f" {fm:.3g}", transform=ax.get_xaxis_transform(), rotation=90,
                    ha="center", va="bottom", fontsize="x-small", color=style["color"],
                    clip_on=False)
    for q in ("certain", "uncertain", "suspect"):
        if q in quality:
            ax.plot([], [], lw=0.9, label=f"mode ({q})", **MODE_STYLE[q])


def plot_spectrum(spectrum, *, ax=None, modes=None, label=None):
    """A single-curve Spectrum (ANPSD, PSD, singular value) on a log scale.

    Returns
    -------
    (fig, ax)
    """
    if ax is None:
        fig, ax = new_figure((9, 3.8))
    else:
        fig = ax.figure
    v = np.asarray(spectrum.values)
    if v.ndim != 1:
        raise ValueError(f"plot_spectrum draws one curve; this spectrum has values {v.shape} "
                         "(use oma.signal.anpsd or plot_singular_values)")
    ax.semilogy(spectrum.frequency_hz, v, lw=0.9, label=label or spectrum.kind)
    if modes is not None:
        mode_lines(ax, modes)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(spectrum.kind)
    return fig, ax


def plot_singular_values(fdd_result, *, n: int = 3, ax=None, modes=None):
    """The first ``n`` singular values of an FDD result, dB.

    Returns
    -------
    (fig, ax)
    """
    if ax is None:
        fig, ax = new_figure((9, 3.8))
    else:
        fig = ax.figure
    s = fdd_result.singular_values
    for k in range(min(n, s.shape[1])):
        ax.plot(fdd_result.frequency_hz, 10 * np.log10(np.maximum(s[:, k], 1e-300)), lw=0.8,
                label=f"s{k + 1}")
    if modes is not None:
        mode_lines(ax, modes)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("singular value [dB]")
    ax.legend(fontsize="small")
    return fig, ax
