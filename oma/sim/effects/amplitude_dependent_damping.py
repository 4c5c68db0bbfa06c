"""amplitude_dependent_damping: damping grows with vibration amplitude."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import AmplitudeDamping
from .base import Effect, Parameter, clip01, decay_log_ratio, free_decay_rates, replace_model

__all__ = ["AmplitudeDependentDamping"]


@dataclass(frozen=True)
class AmplitudeDependentDamping(Effect):
    """``zeta = s zeta0 + c a`` with ``a`` the modal acceleration amplitude (m/s^2) and
    ``zeta0`` the model's damping: ``PassageModel.amplitude_damping =
    AmplitudeDamping(c, 1, s zeta0)``.  The factor ``s`` lets the fit lower the
    small-amplitude damping when the model's damping was estimated at the
    passage's own (larger) amplitude.

    Signature: the measured free decay dies out faster while the amplitude is
    large and slower at its tail (a curved log envelope); the simulated decay
    has a constant rate.  The forced peaks are lower than simulated.
    """

    name = "amplitude_dependent_damping"
    description = "damping grows with vibration amplitude"
    parameters = (Parameter("coefficient", 0.0, 0.2, 0.01, "(m/s^2)^-1",
                            "growth of the damping ratio per m/s^2 of modal acceleration",
                            null=0.0, tolerance=0.005),
                  Parameter("zeta0_scale", 0.2, 2.0, 1.0, "-",
                            "factor on the model's damping at zero amplitude", log=True,
                            null=1.0, tolerance=float("inf")))
    overrides = ("damping",)

    def apply(self, model, params=None):
        p = self.as_dict(params)
        z0 = np.asarray(model.bridge.damping_ratio) * p["zeta0_scale"]
        return replace_model(model, amplitude_damping=AmplitudeDamping(
            p["coefficient"], 1.0, np.minimum(z0, 0.5)))

    def signature(self, comparison, context=None) -> float:
        d = decay_log_ratio(comparison)
        # faster while large, then slower: a convex log-envelope ratio, beyond 0.15 (15 %)
        return clip01((d["curvature"] - 0.1) / 0.4)

    def evidence(self, comparison, context=None, params=None) -> str:
        r = free_decay_rates(comparison)
        m = r["measured"]
        word = "grows" if not (m[1] < m[2]) else "falls"
        text = (f"the measured free decay dies out at {m[1]:.3f} 1/s while the amplitude is large "
                f"and {m[2]:.3f} 1/s at its tail, whereas the simulated decay keeps one rate "
                f"({r['simulated'][0]:.3f} 1/s): the damping {word} with amplitude")
        return self._with_fit(text, params)

    def describe(self, params, model=None) -> str:
        p = self.as_dict(params)
        c, s = p["coefficient"], p["zeta0_scale"]
        if c < 5e-5:
            text = "no growth of damping with amplitude (coefficient 0)"
        else:
            text = (f"the damping ratio grows by {c:.4f} per m/s^2 of modal acceleration "
                    f"(+{100 * c:.2f} percentage points of damping ratio at 1 m/s^2)")
        if abs(s - 1) >= 5e-4:
            text += f", with the small-amplitude damping x {s:.3f}"
        return text
