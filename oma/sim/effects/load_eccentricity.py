"""load_eccentricity: the track is off the deck centreline and excites torsion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Effect, Parameter, clip01, replace_model

__all__ = ["LoadEccentricity", "antisymmetric_share"]


def antisymmetric_share(comparison, phase="response") -> float:
    """Share of the residual energy that is antisymmetric across the deck width
    (sensors at different ``y``): what a missing torsional excitation leaves."""
    if phase not in comparison.phases:
        return 0.0
    y = comparison.measured.positions[:, 1]
    if not np.all(np.isfinite(y)) or np.ptp(y) <= 1e-6:
        return 0.0
    w = y - y.mean()
    w = w / np.sqrt(np.sum(w * w))
    r = comparison.residual[:, comparison.phase_slice(phase)]
    total = float(np.sum(r * r))
    if total <= 0:
        return 0.0
    return float(np.sum((w @ r) ** 2) / total)


@dataclass(frozen=True)
class LoadEccentricity(Effect):
    """The wheels run further from the deck centreline than the model assumes:
    ``PassageModel.track_y = y0 + e sign(y0)`` (``y0`` the baseline track position;
    ``sign(0) = +1``), so that one fitted eccentricity ``e`` carries over to a
    passage on the other track.

    Signature: the residual is antisymmetric across the deck (opposite sign on
    the two sides): the torsion modes are excited in the measurement and not
    in the simulation.
    """

    name = "load_eccentricity"
    description = "the track is off the deck centreline and excites torsion"
    parameters = (Parameter("eccentricity", -1.5, 1.5, 0.0, "m",
                            "extra distance of the wheels from the centreline, on the side "
                            "of the baseline track", null=0.0, tolerance=0.1),)

    def parameters_for(self, model, comparison=None, context=None, evidence=None):
        lo, hi = model.bridge.width
        half = max(abs(lo), abs(hi), 0.5)
        return (Parameter("eccentricity", -half, half, 0.0, "m",
                          "extra distance of the wheels from the centreline, on the side "
                          "of the baseline track", null=0.0, tolerance=0.1),)

    def apply(self, model, params=None):
        p = self.as_dict(params, self.parameters_for(model))
        side = 1.0 if model.track_y >= 0 else -1.0
        return replace_model(model, track_y=model.track_y + side * p["eccentricity"])

    def signature(self, comparison, context=None) -> float:
        return clip01((antisymmetric_share(comparison) - 0.2) / 0.5)

    def evidence(self, comparison, context=None, params=None) -> str:
        a = antisymmetric_share(comparison)
        text = (f"{100 * a:.0f} % of the residual energy is antisymmetric across the deck "
                "(opposite sign on its two sides): torsion is excited in the measurement, "
                "as by wheels off the centreline")
        return self._with_fit(text, params)

    def describe(self, params, model=None) -> str:
        vals = self.as_dict(params, self.parameters_for(model) if model is not None else
                            (Parameter("eccentricity", -1e3, 1e3, 0.0, "m"),))
        e = vals["eccentricity"]
        if abs(e) < 5e-4:
            return "the wheels run where the model puts them (eccentricity 0 m)"
        word = "further from" if e > 0 else "closer to"
        text = f"the wheels run {abs(e):.2f} m {word} the deck centreline than the model assumes"
        if model is not None:
            side = 1.0 if model.track_y >= 0 else -1.0
            text += f" (y = {model.track_y:.2f} m -> {model.track_y + side * e:.2f} m)"
        return text
