"""Mode-shape figures: shapes along the span, and a MAC matrix."""

from __future__ import annotations

import numpy as np

from .spectra import new_figure

__all__ = ["plot_mode_shapes", "plot_mac"]


def plot_mode_shapes(modes, *, ax=None, modes_to_plot=None, along: str = "x", group_by: str = "y"):
    """Real parts of the (normalised) shapes against sensor position along the span.

    Parameters
    ----------
    modes : ModalSet
        Positions must be known on the ``along`` axis (else the channel index is used).
    ax : matplotlib Axes or array of Axes, optional
        One axes per mode.
    modes_to_plot : sequence of int, optional
        Mode indices; default all.
    along : {'x', 'y', 'z'}
        Position coordinate on the horizontal axis.
    group_by : {'x', 'y', 'z'} or None
        Sensors with the same value of this coordinate form one line (e.g. the
        two deck edges).

    Returns
    -------
    (fig, axes)
    """
    from ..modal.normalization import normalize_shapes, realize_shapes

    idx = list(range(modes.n_modes)) if modes_to_plot is None else list(modes_to_plot)
    if not idx:
        raise ValueError("the modal set holds no mode to plot")
    axis = "xyz".index(along)
    pos = np.asarray(modes.positions, dtype=float)
    xs = pos[:, axis] if np.all(np.isfinite(pos[:, axis])) else np.arange(len(modes.channels))
    groups = [np.arange(len(modes.channels))]
    if group_by is not None and np.all(np.isfinite(pos[:, "xyz".index(group_by)])):
        g = pos[:, "xyz".index(group_by)]
        groups = [np.flatnonzero(g == v) for v in np.unique(g)]
    if ax is None:
        fig, axes = new_figure((7, 1.6 * len(idx) + 0.8), len(idx), 1, sharex=True,
                               squeeze=False)
        axes = axes[:, 0]
    else:
        axes = np.atleast_1d(ax)
        fig = axes.flat[0].figure
    shapes = normalize_shapes(realize_shapes(modes.shapes)).real
    for a, k in zip(axes, idx):
        for g in groups:
            o = g[np.argsort(xs[g])]
            a.plot(xs[o], shapes[o, k], "o-", ms=4)
        a.axhline(0, color="0.6", lw=0.6)
        a.set_ylabel(f"{modes.frequency_hz[k]:.3f} Hz", fontsize="small")
        a.set_title(_mode_title(modes, k), fontsize="x-small", loc="right")
    axes[-1].set_xlabel(f"{along} [m]" if xs is pos[:, axis] else "channel")
    return fig, axes


def _mode_title(modes, k) -> str:
    """'f = 3.997 +- 0.002 Hz, zeta = 0.59 +- 0.08 %, MPC 1.00, certain' (what is known)."""
    f, z = modes.frequency_hz[k], modes.damping_ratio[k]
    fs_, zs = modes.frequency_std[k], modes.damping_std[k]
    parts = [f"f = {f:.4g}" + (f" ± {fs_:.2g}" if np.isfinite(fs_) else "") + " Hz",
             f"ζ = {100 * z:.2f}" + (f" ± {100 * zs:.2f}" if np.isfinite(zs) else "") + " %"]
    mpc = getattr(modes, "mpc", None)
    if mpc is not None and np.isfinite(mpc[k]):
        parts.append(f"MPC {mpc[k]:.2f}")
    q = getattr(modes, "quality", None)
    if q and q[k]:
        parts.append(q[k])
    return ", ".join(parts)


def plot_mac(a, b=None, *, ax=None, labels=None):
    """MAC matrix between two ModalSets (or auto-MAC of one) as an annotated image.

    Returns
    -------
    (fig, ax)
    """
    b = a if b is None else b
    mac = a.mac(b)
    if ax is None:
        fig, ax = new_figure((1 + 0.6 * mac.shape[1], 1 + 0.6 * mac.shape[0]))
    else:
        fig = ax.figure
    im = ax.imshow(mac, vmin=0, vmax=1, cmap="viridis")
    for i in range(mac.shape[0]):
        for j in range(mac.shape[1]):
            ax.text(j, i, f"{mac[i, j]:.2f}", ha="center", va="center", fontsize=7,
                    color="w" if mac[i, j] < 0.6 else "k")
    ax.set_xticks(range(mac.shape[1]), [f"{v:.2f}" for v in b.frequency_hz], rotation=90)
    ax.set_yticks(range(mac.shape[0]), [f"{v:.2f}" for v in a.frequency_hz])
    ax.set_xlabel(labels[1] if labels else f"{b.method} [Hz]")
    ax.set_ylabel(labels[0] if labels else f"{a.method} [Hz]")
    fig.colorbar(im, ax=ax, label="MAC")
    return fig, ax
