"""Figures of a simulated passage: deck response at the sensors, contact forces."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_simulation", "plot_contact_forces"]


def plot_simulation(result, *, channels=None, ax=None):
    """Deck response at the sensors against time, with the time the train is on the span shaded.

    Parameters
    ----------
    result : oma.sim.SimulationResult
    channels : sequence of str, optional
        Sensors to draw (default all), one panel each.
    ax : Axes or array of Axes, optional

    Returns
    -------
    (fig, axes)
    """
    from matplotlib.figure import Figure

    rec = result.record
    names = list(rec.channels) if channels is None else (
        [channels] if isinstance(channels, str) else list(channels))
    for c in names:
        if c not in rec.channels:
            raise ValueError(f"channel {c!r} is not in the simulated record; channels are "
                             f"{list(rec.channels)}")
    if ax is None:
        fig = Figure(figsize=(9, 1.8 * len(names) + 0.9), layout="constrained")
        axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)
        axes = axes[:, 0]
    else:
        axes = np.atleast_1d(ax)
        if axes.size < len(names):
            raise ValueError(f"ax holds {axes.size} axes for {len(names)} channels")
        fig = axes.flat[0].figure
    t_on, t_off = result.on_bridge
    for a, c in zip(axes, names):
        if np.isfinite(t_on):
            a.axvspan(t_on, t_off, color="#fde8c8", lw=0)
        a.plot(rec.time, rec[c], lw=0.8, color="tab:blue")
        a.set_ylabel(f"{c}\n({rec.units[rec.index(c)]})")
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    m = result.model
    axes[0].set_title(f"{m.train.name} at {m.entry_speed * 3.6:.0f} km/h ({m.direction}), "
                      f"{m.vehicle_model}, {m.bridge.n_modes} modes")
    return fig, axes


def plot_contact_forces(result, *, axles=None, ax=None):
    """Wheel-rail contact forces (kN) against time, for some axles (default the first four)."""
    from matplotlib.figure import Figure

    P = result.contact_forces
    if P is None:
        raise ValueError("the result holds no contact forces (simulate(..., store_states=False)); "
                         "simulate with store_states=True")
    idx = list(range(min(4, P.shape[0]))) if axles is None else list(axles)
    if ax is None:
        fig = Figure(figsize=(9, 3.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    for i in idx:
        ax.plot(result.time, P[i] / 1e3, lw=0.8, label=f"axle {i + 1}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force (kN)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig, ax
