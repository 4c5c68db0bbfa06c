"""vehicle_dynamics: inertia and suspension of the vehicles."""

from __future__ import annotations

from dataclasses import dataclass

from .base import (Effect, NeedsVehicles, clip01, replace_model,
                   residual_share, scale_explained)

__all__ = ["VehicleDynamics", "dtw_gain"]


def dtw_gain(comparison, phase) -> float:
    """``1 - nMAE_DTW / nMAE`` in a phase (0 when the phase is absent or DTW was skipped)."""
    if phase not in comparison.phases:
        return 0.0
    plain = comparison.error("nmae", phase)
    warped = comparison.error("nmae_dtw", phase)
    if not (plain > 0) or warped != warped:
        return 0.0
    return clip01(1.0 - warped / plain)


@dataclass(frozen=True)
class VehicleDynamics(NeedsVehicles, Effect):
    """Each vehicle's own dynamics (moving masses, oscillators, pitch-plane cars)
    strongly coupled to the bridge instead of constant moving forces:
    ``PassageModel.vehicle_model = 'full'``.  No parameters: the vehicles come
    from the train catalogue or the scenario's train tables.

    Signature: the residual lies while the train is on the bridge (the
    vehicles' inertia and suspensions change the forces there), not in the free
    decay, and is not a mere scale.
    """

    name = "vehicle_dynamics"
    description = ("inertia and suspension of the vehicles (moving masses, oscillators, "
                   "multibody cars)")
    parameters = ()

    def apply(self, model, params=None):
        self.as_dict(params)
        return replace_model(model, vehicle_model="full")

    def signature(self, comparison, context=None) -> float:
        forced = residual_share(comparison, phase="forced")
        _, explained = scale_explained(comparison, "forced")
        model = (context or {}).get("model")
        if model is not None and getattr(model, "vehicle_model", "") == "full":
            return 0.0
        return clip01(forced * (1.0 - explained) * (1.0 - 0.5 * dtw_gain(comparison, "forced")))

    def describe(self, params, model=None) -> str:
        return "the vehicles' own inertia and suspensions, strongly coupled to the deck"

    def evidence(self, comparison, context=None, params=None) -> str:
        forced = residual_share(comparison, phase="forced")
        return self._with_fit(f"{100 * forced:.0f} % of the residual energy lies while the train is on the "
                "bridge and it is not a mere scale: the forces the vehicles put on the deck "
                "differ from constant axle loads (inertia and suspension)", params)
