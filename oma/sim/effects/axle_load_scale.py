"""axle_load_scale: the axle loads differ from the catalogue (payload)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Effect, Parameter, clip01, replace_model, scale_explained

__all__ = ["AxleLoadScale"]


@dataclass(frozen=True)
class AxleLoadScale(Effect):
    """Every axle load (and vehicle mass) times a factor: ``PassageModel.axle_load_scale``.

    Signature: the residual is mostly a scaled copy of the simulation (the
    shape agrees, the amplitude does not) in both the forced phase and the
    free decay.
    """

    name = "axle_load_scale"
    description = "axle loads differ from the catalogue (payload)"
    parameters = (Parameter("scale", 0.6, 1.6, 1.0, "-", "factor on every axle load", log=True,
                            null=1.0, tolerance=0.03),)

    def apply(self, model, params=None):
        p = self.as_dict(params)
        return replace_model(model, axle_load_scale=model.axle_load_scale * p["scale"])

    def signature(self, comparison, context=None) -> float:
        k, explained = scale_explained(comparison, "response")
        kf, ef = scale_explained(comparison, "forced")
        kd, ed = scale_explained(comparison, "free")
        agree = 1.0 - min(1.0, abs(kf - kd) / max(abs(k - 1.0), 1e-3) / 2) \
            if "free" in comparison.phases else 0.5
        return clip01(explained * (0.5 + 0.5 * agree) * clip01(abs(k - 1.0) / 0.03))

    def evidence(self, comparison, context=None, params=None) -> str:
        k, explained = scale_explained(comparison, "response")
        word = "heavier" if k > 1 else "lighter"
        text = (f"the measured response is {k:.2f} x the simulated one with the same shape: "
                f"a single factor removes {100 * explained:.0f} % of the residual energy, "
                f"as {word} axles would")
        return self._with_fit(text, params)

    def describe(self, params, model=None) -> str:
        s = self.as_dict(params)["scale"]
        if abs(s - 1) < 5e-4:
            return "axle loads as in the catalogue (x 1.000)"
        word = "heavier" if s > 1 else "lighter"
        text = f"axle loads {100 * abs(s - 1):.1f} % {word} than the catalogue (x {s:.3f})"
        if model is not None:
            try:
                w = float(np.max(model.train.static_axle_loads)) * model.axle_load_scale
                text += f": heaviest axle {w / 1e3:.0f} kN -> {w * s / 1e3:.0f} kN"
            except (AttributeError, ValueError):
                pass
        return text
