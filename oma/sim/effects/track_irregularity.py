"""track_irregularity: vertical track irregularities exciting dynamic wheel forces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Effect, NeedsVehicles, Parameter, clip01, replace_model

__all__ = ["TrackIrregularity"]


def _high_band_excess(comparison, phase="forced"):
    """Share of the residual energy above the first mode in ``phase`` and the measured /
    simulated band-RMS ratio there."""
    rmap = comparison.residual_map
    if phase not in rmap.phases:
        return 0.0, 1.0
    p = rmap.phases.index(phase)
    modes = [i for i, b in enumerate(rmap.bands) if b.kind == "mode"]
    high = [i for i, b in enumerate(rmap.bands)
            if b.kind in ("above", "octave") or (b.kind == "mode" and modes and i != modes[0])]
    if not high:
        return 0.0, 1.0
    share = float(rmap.share[p][high].sum())
    q = comparison.phase_names.index(phase)
    names = [b.name for b in comparison.bands]
    idx = [names.index(rmap.bands[i].name) for i in high]
    m = np.sqrt(np.nansum(comparison.band_rms_measured[:, q][:, idx] ** 2))
    s = np.sqrt(np.nansum(comparison.band_rms_simulated[:, q][:, idx] ** 2))
    return share, (m / s if s > 0 else np.inf)


@dataclass(frozen=True)
class TrackIrregularity(NeedsVehicles, Effect):
    """A random vertical rail profile from a standard PSD (German low interference by
    default), scaled by a factor: ``PassageModel.irregularity``.  Needs the vehicle
    dynamics underneath (``vehicle_model='full'``, set by :meth:`apply`).

    A random profile cannot match a measurement in time: judged on spectra and
    band RMS only (``stochastic``): the expected band power of a few realisations
    (``diagnose(realisations=3)``) against the measured one.  Signature: during
    the passage the measured record holds more energy above the first mode than
    the simulation.

    Notes
    -----
    The band power of one short passage over a random profile scatters by tens
    of per cent between realisations (the resonant bands most), so a single
    measured passage can only show an irregularity that dominates that scatter:
    on the 15 m test span a German-high profile at twice its PSD amplitude, or an
    FRA class 4 profile, is found; a German-low profile is not (the verdict is
    then ``none``, not a false effect).
    """

    name = "track_irregularity"
    description = "vertical track irregularities exciting dynamic wheel forces"
    parameters = (Parameter("scale", 0.1, 10.0, 1.0, "-",
                            "factor on a German low-interference profile", log=True,
                            null=0.1, tolerance=1.0),)
    stochastic = True
    requires = ("vehicle_dynamics",)
    kind: str = "german_low"
    seed: int = 12345
    margin: float = 20.0

    def apply(self, model, params=None):
        from ..track import irregularity_profile

        p = self.as_dict(params)
        span, length = model.bridge.span, model.train.length
        v = model.entry_speed
        if hasattr(model.speed, "speed"):
            v = max(v, float(np.max(np.asarray(model.speed.speed(np.linspace(0, 60, 61))))))
        # the whole path of the wheels: from the run-in before the record start to
        # one minute after the entry
        behind = length + v * (max(model.t_entry, 0.0) + 3.0) + self.margin
        ahead = v * 60.0 + self.margin
        lo, hi = (-behind, span + ahead) if model.direction == "x+" else (-ahead, span + behind)
        prof = irregularity_profile(hi - lo, kind=self.kind, seed=self.seed, start=lo)
        return replace_model(model, vehicle_model="full", irregularity=prof.scaled(p["scale"]))

    def signature(self, comparison, context=None) -> float:
        share, ratio = _high_band_excess(comparison, "forced")
        return clip01(share * 1.5) * clip01((ratio - 1.0) / 0.5)

    def describe(self, params, model=None) -> str:
        s = self.as_dict(params)["scale"]
        word = ("as rough as it" if abs(s - 1) < 5e-3 else
                "rougher than it" if s > 1 else "smoother than it")
        return (f"a random rail profile {s:.2f} x the {self.kind.replace('_', ' ')} "
                f"interference spectrum ({word})")

    def evidence(self, comparison, context=None, params=None) -> str:
        share, ratio = _high_band_excess(comparison, "forced")
        return self._with_fit(f"while the train is on the bridge the measurement holds {ratio:.1f} x the "
                f"simulated RMS above the first mode ({100 * share:.0f} % of the residual "
                "energy), broadband and not locked in time: random dynamic wheel forces from "
                "track irregularities", params)
