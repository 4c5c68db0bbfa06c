"""approach_transition: a track defect at the bridge approach (dip, hanging sleepers)."""

from __future__ import annotations

from dataclasses import dataclass

from .base import (Effect, NeedsVehicles, Parameter, clip01,
                   replace_model, residual_share, scale_explained)
from .vehicle_dynamics import dtw_gain

__all__ = ["ApproachTransition"]


@dataclass(frozen=True)
class ApproachTransition(NeedsVehicles, Effect):
    """A cosine dip of the rail just before the entry abutment (a settled transition
    zone, hanging sleepers): a profile in ``PassageModel.defects``.  Needs the
    vehicle dynamics underneath (``vehicle_model='full'``, set by :meth:`apply`).

    Parameters of the fit: the depth of the dip (m).  The dip is centred
    ``offset`` m before the abutment and ``length`` m long.

    Signature: a deterministic residual while the train is on the bridge that
    neither a scale nor a time warp removes (the vehicles enter the span bouncing).
    """

    name = "approach_transition"
    description = "a track defect at the bridge approach (dip, hanging sleepers)"
    parameters = (Parameter("depth", 0.0, 0.02, 0.002, "m", "depth of the dip before the "
                            "entry abutment", null=0.0, tolerance=0.0005),)
    requires = ("vehicle_dynamics",)
    offset: float = 2.0
    length: float = 4.0

    def apply(self, model, params=None):
        from ..track import dip

        p = self.as_dict(params)
        x = -self.offset if model.direction == "x+" else model.bridge.span + self.offset
        defects = tuple(model.defects)
        if p["depth"] > 0:
            defects = defects + (dip(x, p["depth"], self.length),)
        return replace_model(model, vehicle_model="full", defects=defects)

    def signature(self, comparison, context=None) -> float:
        forced = residual_share(comparison, phase="forced")
        _, explained = scale_explained(comparison, "forced")
        return clip01(forced * (1.0 - explained) * (1.0 - dtw_gain(comparison, "forced")))

    def evidence(self, comparison, context=None, params=None) -> str:
        forced = residual_share(comparison, phase="forced")
        text = (f"{100 * forced:.0f} % of the residual energy lies while the train is on the "
                "bridge, locked in time and not a scale: the vehicles enter the span already "
                "bouncing, as after a dip or hanging sleepers at the approach")
        return self._with_fit(text, params)

    def describe(self, params, model=None) -> str:
        d = self.as_dict(params)["depth"]
        if d < 5e-6:
            return "no dip at the approach (depth 0 mm)"
        return (f"a dip {1e3 * d:.1f} mm deep in the rail {self.offset:g} m before the entry "
                "abutment")
