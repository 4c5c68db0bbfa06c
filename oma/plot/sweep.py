"""Figure of a speed sweep: maximum deck acceleration against speed, resonance speeds, limit."""

from __future__ import annotations

import numpy as np

from ._figure import agg_figure

__all__ = ["plot_sweep"]

_UNITS = {"km/h": 3.6, "m/s": 1.0}


def plot_sweep(result, *, ax=None, frequencies=None, spacing=None, orders=(1, 2, 3, 4),
               limit: float | None = 3.5, speed_unit: str = "km/h", quantity: str = "acceleration"):
    """Maximum deck response against speed with the resonance speeds ``v = f d / i`` marked.

    Parameters
    ----------
    result : oma.sim.SweepResult
    ax : matplotlib Axes, optional
        Default: a new :class:`matplotlib.figure.Figure` (not registered with pyplot).
    frequencies : sequence of float, optional
        Hz whose resonance speeds are marked (default: the bridge's first mode).
    spacing : float, optional
        Regular load spacing d, m (default: :func:`oma.sim.characteristic_spacing` of the
        sweep's train, recorded in ``result.meta['spacing']``).
    orders : sequence of int
        The ``i`` of ``v = f d / i``.
    limit : float or None
        Deck acceleration limit drawn as a line, m/s^2 (EN 1990 A2: 3.5 ballasted track,
        5.0 direct fastening); None for no line.
    speed_unit : {'km/h', 'm/s'}
    quantity : {'acceleration', 'displacement'}

    Returns
    -------
    (fig, ax)
    """
    if speed_unit not in _UNITS:
        raise ValueError(f"speed_unit={speed_unit!r} must be 'km/h' or 'm/s'")
    if quantity not in ("acceleration", "displacement"):
        raise ValueError(f"quantity={quantity!r} must be 'acceleration' or 'displacement'")
    k = _UNITS[speed_unit]
    if ax is None:
        fig = agg_figure(figsize=(8, 4.2), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    v = result.speeds * k
    y = result.max_acceleration if quantity == "acceleration" else result.max_displacement * 1e3
    # points with the same curve (symmetric positions) are drawn once under one legend
    # entry naming them all, so that no legend entry stands for a hidden curve
    groups = []
    for i, name in enumerate(result.points):
        for g in groups:
            ref = y[:, g[0]]
            if np.allclose(y[:, i], ref, rtol=1e-6, atol=1e-12 * max(1.0, np.nanmax(np.abs(ref)))):
                g.append(i)
                break
        else:
            groups.append([i])
    styles = ("-", "--", "-.", ":")
    for k, g in enumerate(groups):
        ax.plot(v, y[:, g[0]], lw=1.2, ls=styles[(k // 10) % len(styles)],
                label=" = ".join(str(result.points[i]) for i in g))
    unit = "m/s$^2$" if quantity == "acceleration" else "mm"
    ax.set_xlabel(f"speed ({speed_unit})")
    ax.set_ylabel(f"max |{quantity}| ({unit})")
    ax.set_title(f"{result.train}: {result.bridge.n_modes} modes, moving forces")
    d = spacing if spacing is not None else result.meta.get("spacing")
    if frequencies is None:
        frequencies = [float(result.bridge.frequency_hz[0])]
    if d:
        lo, hi = v.min(), v.max()
        for f in frequencies:
            for i in orders:
                vr = f * d / i * k
                if lo <= vr <= hi:
                    ax.axvline(vr, color="0.5", ls=":", lw=1)
                    ax.annotate(f"{f:.2f} Hz x {d:g} m / {i}", (vr, 1.0), xycoords=("data", "axes fraction"),
                                rotation=90, va="top", ha="right", fontsize=7, color="0.35")
    if limit is not None and quantity == "acceleration":
        ax.axhline(limit, color="tab:red", lw=1.2, ls="--", label=f"limit {limit:g} m/s$^2$")
    ax.set_xlim(v.min(), v.max())
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return fig, ax
