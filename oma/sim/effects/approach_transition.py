"""approach_transition: a track defect at the bridge approach (dip, hanging sleepers)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import (Effect, NeedsVehicles, Parameter, clip01,
                   replace_model, residual_share, scale_explained)
from .vehicle_dynamics import dtw_gain

__all__ = ["ApproachTransition"]


@dataclass(frozen=True)
class ApproachTransition(NeedsVehicles, Effect):
    """A cosine dip of the rail just before the entry abutment (a settled transition
    zone, hanging sleepers): a profile in ``PassageModel.defects``.  Needs the
    vehicle dynamics underneath (``vehicle_model='full'``, set by :meth:`apply`).

    Parameters of the fit: the depth of the dip (m), and, on a track whose rail is
    modelled on its sleepers (the scenario's ballasted track), ``support``: the factor on
    the support stiffness of the ``hanging`` sleepers next to each abutment on the
    approaches (hanging or voided sleepers: < 1).  The softer sleepers change how the
    rail hands each axle to the deck and let the wheels sink deeper there
    (:class:`~oma.sim.track.SoftSupport`).  The dip is centred ``offset`` m before the
    abutment and ``length`` m long.

    Signature: a deterministic residual while the train is on the bridge that
    neither a scale nor a time warp removes (the vehicles enter the span bouncing).
    """

    name = "approach_transition"
    description = "a track defect at the bridge approach (dip, hanging sleepers)"
    parameters = (Parameter("depth", 0.0, 0.02, 0.002, "m", "depth of the dip before the "
                            "entry abutment", null=0.0, tolerance=0.0005),
                  Parameter("support", 0.05, 2.0, 1.0, "-", "factor on the support stiffness "
                            "of the sleepers next to each abutment", log=True, null=1.0,
                            tolerance=0.25))
    requires = ("vehicle_dynamics",)
    offset: float = 2.0
    length: float = 4.0
    hanging: int = 3

    @staticmethod
    def _rail(model):
        ls = getattr(model, "load_spread", None)
        return ls if getattr(ls, "rail", None) is not None else None

    def parameters_for(self, model, comparison=None, context=None, evidence=None) -> tuple:
        params = super().parameters_for(model, comparison, context, evidence)
        if self._rail(model) is None:   # no rail on sleepers: the dip alone
            params = tuple(p for p in params if p.name != "support")
        return params

    def as_dict(self, params, parameters=None) -> dict:
        if parameters is None and params is not None and not isinstance(params, dict) and \
                np.size(params) == 1:
            parameters = self.parameters[:1]
        d = super().as_dict(params, parameters)
        d.setdefault("support", 1.0)
        return d

    def apply(self, model, params=None):
        from dataclasses import replace

        from ..track import SoftSupport, dip

        p = self.as_dict(params)
        L = model.bridge.span
        x = -self.offset if model.direction == "x+" else L + self.offset
        defects = tuple(model.defects)
        changes = {}
        if p["depth"] > 0:
            defects = defects + (dip(x, p["depth"], self.length),)
        ls = self._rail(model)
        if ls is not None and abs(p["support"] - 1.0) > 1e-9:
            reach = self.hanging * ls.sleepers[0]
            soft = tuple(ls.soft) + ((-reach, -1e-6, p["support"]), (L + 1e-6, L + reach,
                                                                      p["support"]))
            ls = replace(ls, soft=soft)
            changes["load_spread"] = ls
            defects = defects + (SoftSupport(ls, L),)
        return replace_model(model, vehicle_model="full", defects=defects, **changes)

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
        p = self.as_dict(params)
        d = p["depth"]
        text = ("no dip at the approach (depth 0 mm)" if d < 5e-6 else
                f"a dip {1e3 * d:.1f} mm deep in the rail {self.offset:g} m before the entry "
                "abutment")
        s = p.get("support", 1.0)
        if abs(s - 1.0) > 5e-3:
            text += (f"; the {self.hanging} sleepers next to each abutment on the approaches "
                     f"{'softer' if s < 1 else 'stiffer'}: support x {s:.2f}")
        return text
