"""Physical effects a passage model may lack, each with parameters, ``apply`` and a signature.

One module per effect; :func:`get_effect` finds one by its SCENARIO.md name.

=============================  ==================================================
name                           the missing physics
=============================  ==================================================
vehicle_dynamics               inertia and suspension of the vehicles
damping                        damping of the passage differs from the model's
amplitude_dependent_damping    damping grows with vibration amplitude
track_irregularity             vertical track irregularities (stochastic)
traffic_stiffness              frequencies under traffic differ from ambient ones
approach_transition            a track defect at the bridge approach
speed_variation                the train accelerates or brakes on the bridge
load_eccentricity              the track is off the centreline and excites torsion
missing_mode                   a mode that the modal set lacks
axle_load_scale                axle loads differ from the catalogue (payload)
=============================  ==================================================
"""

from __future__ import annotations

from .amplitude_dependent_damping import AmplitudeDependentDamping
from .approach_transition import ApproachTransition
from .axle_load_scale import AxleLoadScale
from .base import Effect, Parameter
from .damping import Damping
from .load_eccentricity import LoadEccentricity
from .missing_mode import MissingMode
from .speed_variation import SpeedVariation
from .track_irregularity import TrackIrregularity
from .traffic_stiffness import TrafficStiffness
from .vehicle_dynamics import VehicleDynamics
from ..model import register_effect

__all__ = ["Effect", "Parameter", "EFFECTS", "EFFECT_NAMES", "get_effect", "with_effect",
           "VehicleDynamics", "Damping", "AmplitudeDependentDamping", "TrackIrregularity",
           "TrafficStiffness", "ApproachTransition", "SpeedVariation", "LoadEccentricity",
           "MissingMode", "AxleLoadScale"]

#: name -> effect class, in the order of the SCENARIO.md table
EFFECTS = {cls.name: cls for cls in (VehicleDynamics, Damping, AmplitudeDependentDamping,
                                     TrackIrregularity, TrafficStiffness, ApproachTransition,
                                     SpeedVariation, LoadEccentricity, MissingMode,
                                     AxleLoadScale)}
EFFECT_NAMES = tuple(EFFECTS)
for _cls in EFFECTS.values():
    register_effect(_cls)
del _cls


def get_effect(name) -> Effect:
    """The effect called ``name`` (an Effect instance is returned as is).

    Raises
    ------
    ValueError
        Unknown name, listing the known ones.
    """
    if isinstance(name, Effect):
        return name
    try:
        return EFFECTS[name]()
    except (KeyError, TypeError):
        raise ValueError(f"unknown effect {name!r}; known effects are "
                         f"{', '.join(EFFECT_NAMES)}") from None


def with_effect(model, effect, params=None):
    """``model`` with ``effect`` (a name or an Effect) added with ``params``
    (mapping or sequence; default each parameter's start value)."""
    return get_effect(effect).apply(model, params)
