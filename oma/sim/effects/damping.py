"""damping: the damping of the passage differs from the damping the model uses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import (Effect, Parameter, clip01, decay_log_ratio, free_decay_rates,
                   replace_model, residual_share)

__all__ = ["Damping"]


@dataclass(frozen=True)
class Damping(Effect):
    """Every damping ratio times a factor: ``bridge.with_damping(scale * zeta)``.

    Signature: the measured free decay dies out faster (or slower) than the
    simulated one at a constant rate (a straight log envelope).
    """

    name = "damping"
    description = "damping of the passage differs from the damping the model uses"
    parameters = (Parameter("damping_scale", 0.25, 4.0, 1.0, "-",
                            "factor on every damping ratio", log=True, null=1.0,
                            tolerance=0.3),)
    overrides = ("damping",)

    def apply(self, model, params=None):
        p = self.as_dict(params)
        b = model.bridge
        z = np.minimum(b.damping_ratio * p["damping_scale"], 0.5)
        return replace_model(model, bridge=b.with_damping(z))

    def signature(self, comparison, context=None) -> float:
        d = decay_log_ratio(comparison)
        # a steady extra (or missing) decay: a straight log-envelope ratio
        straight = clip01(1.0 - abs(d["curvature"]) / max(abs(d["linear"]), 0.1))
        return clip01((abs(d["linear"]) - 0.1) / 0.5) * straight * \
            clip01(2 * residual_share(comparison, phase="free"))

    def evidence(self, comparison, context=None, params=None) -> str:
        r = free_decay_rates(comparison)
        sm, ss = r["measured"][0], r["simulated"][0]
        if not (np.isfinite(sm) and np.isfinite(ss)):
            return self._with_fit("no free decay to judge the damping on", params)
        word = "faster" if sm > ss else "slower"
        text = (f"the measured free decay dies out {word} than the simulated one "
                f"(decay rate {sm:.3f} 1/s measured vs {ss:.3f} 1/s simulated) at a steady "
                "rate: the damping of the passage differs from the model's")
        if params is not None:
            s = self.as_dict(params)["damping_scale"]
            if (s > 1) != (sm > ss) and abs(s - 1) > 0.05:
                text += " (the fit goes the other way: check the free decay)"
        return self._with_fit(text, params)

    def describe(self, params, model=None) -> str:
        s = self.as_dict(params)["damping_scale"]
        if abs(s - 1) < 5e-4:
            return "damping as in the model (x 1.000)"
        word = "more" if s > 1 else "less"
        text = f"{word} damping than the model: every damping ratio x {s:.3f}"
        if model is not None:
            z = np.asarray(model.bridge.damping_ratio)[np.argsort(model.bridge.frequency_hz)]
            text += (f" (mode 1: {100 * z[0]:.2f} % -> {100 * min(z[0] * s, 0.5):.2f} %)")
        return text
