"""Stabilisation diagram: poles over model order, with the ANPSD or first singular value behind."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_stabilization"]


def _constrained(fig) -> bool:
    engine = fig.get_layout_engine()
    return engine is not None and type(engine).__name__ == "ConstrainedLayoutEngine"

_STYLE = {2: dict(marker="o", color="tab:green", label="stable", s=14),
          1: dict(marker="+", color="tab:blue", label="stable in frequency", s=16),
          0: dict(marker=".", color="0.7", label="unstable", s=5)}


def plot_stabilization(poles, *, spectrum=None, modes=None, ax=None, freq_range=None,
                       show_unstable: bool = True):
    """Stabilisation diagram of a stabilised PoleSet.

    Parameters
    ----------
    poles : PoleSet
        With the ``'stability'`` indicator of :func:`oma.identify.stabilization`.
    spectrum : Spectrum, optional
        A curve to draw behind (ANPSD or a singular value), on a log scale at
        the right axis.
    modes : ModalSet, optional
        Selected modes, drawn as vertical lines labelled with their frequency
        (Hz) at the top; solid for quality 'certain' (or not assessed), dashed
        for 'uncertain', dotted for 'suspect'.
    ax : matplotlib Axes, optional
    freq_range : (float, float), optional
        Frequency axis limits, Hz.
    show_unstable : bool
        Draw the unstable (and inadmissible) poles in grey.

    Returns
    -------
    (fig, ax)
    """
    from .spectra import mode_lines, new_figure

    if "stability" not in poles.indicators:
        raise ValueError("poles have no 'stability' indicator; call "
                         "oma.identify.stabilization(poles) first")
    if ax is None:
        fig, ax = new_figure((9, 5.5))
    else:
        fig = ax.figure
    f = poles.frequency_hz
    cls = np.asarray(poles.indicators["stability"])
    adm = np.asarray(poles.indicators.get("admissible", np.ones(len(poles), bool)))
    for c in (0, 1, 2):
        if c == 0 and not show_unstable:
            continue
        m = (cls == c) & (adm if c else np.ones_like(adm))
        ax.scatter(f[m], poles.orders[m], **_STYLE[c])
    if modes is not None:
        mode_lines(ax, modes)
    if spectrum is not None:
        ax2 = ax.twinx()
        ax2.semilogy(spectrum.frequency_hz, np.abs(spectrum.values), color="k", lw=0.8,
                     alpha=0.6)
        ax2.set_ylabel(spectrum.kind)
        ax.set_zorder(ax2.get_zorder() + 1)   # poles in front of the spectrum
        ax.patch.set_visible(False)
    if freq_range is None:
        fs = poles.meta.get("fs")
        lo, hi = poles.meta.get("stabilization", {}).get("freq_range", [0, fs / 2 if fs else None])
        freq_range = (lo, hi if hi and np.isfinite(hi) else np.nanmax(f[adm]) if adm.any() else 1)
    ax.set_xlim(*freq_range)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("model order")
    ax.set_title(f"Stabilisation diagram ({poles.method})", pad=28 if modes is not None else 6)
    # below the axes, outside the diagram: it never covers poles
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6),
               fontsize="small", frameon=False) if _constrained(fig) else \
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.12),
                  ncol=min(len(labels), 6), fontsize="small", frameon=False)
    return fig, ax
