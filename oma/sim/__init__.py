"""The bridge simulator: modes along the track, vehicles, trains, track, Newmark passages.

::

    BridgeModel        modes along the deck as functions of (x, y): one simply supported span, a chain
                       of them, or a girder continuous over intermediate supports; from a beam or
                       a ModalSet
    continuous_beam_modes  modes of a uniform girder continuous over intermediate supports (Ritz)
    en1991_cutoff      the EN 1991-2 mode cut-off max(30 Hz, 1.5 f1, f3)
    PassageModel       everything one passage depends on (every effect is a change of its fields)
    AmplitudeDamping   zeta_j(a) = zeta0_j + c_j a^p_j
    Parked             the 'speed' of a standing train (static load case)
    simulate           one passage -> SimulationResult (Record at the sensors, contact forces, vehicles)
    sweep              maximum deck response of a moving-force train against speed -> SweepResult
    sweep_size         the work of a sweep (steps, estimated seconds) before it runs
    resonance_speeds   v = f d / i; characteristic_spacing: the regular spacing d of a train

    MovingForce, MovingMass, AxleSingleOscillator, AxleDoubleOscillator, PitchPlaneCar
                       vehicle models; Train (vehicles in order, axle positions behind the front)
    vehicle_from_dict, train_from_dict   the scenario's [trains.NAME] tables
    catalogue          trains with published data (en57, alfa_pendular, acela, hslm_a1..a10)
    irregularity_psd, irregularity_profile, TrackProfile, read_profile, dip, HangingSleepers,
    load_spread        track irregularities, local defects, load spreading
    LoadSpread         how the track hands an axle load to the deck (offsets, weights, description)
    limits             the physical and size limits inputs are checked against
    SpeedProfile       constant speed or constant acceleration from the entry
"""

from .bridge import BridgeModel, continuous_beam_modes, en1991_cutoff, fit_tension
from .model import AmplitudeDamping, Parked, PassageModel
from .simulate import (SimulationResult, SweepResult, characteristic_spacing, resonance_speeds,
                       simulate, sweep, sweep_size, time_step)
from .speed import SpeedProfile
from .track import (HangingSleepers, LoadSpread, TrackProfile, dip, irregularity_profile,
                    irregularity_psd, load_spread, read_profile)
from .trains import CATALOGUE_NAMES, catalogue
from . import effects  # noqa: F401  (registers the effects with PassageModel.with_effect)
from .vehicles import (AxleDoubleOscillator, AxleSingleOscillator, MovingForce, MovingMass,
                       PitchPlaneCar, Train, train_from_dict, vehicle_from_dict)

__all__ = ["BridgeModel", "en1991_cutoff", "continuous_beam_modes", "fit_tension", "LoadSpread", "sweep_size", "PassageModel", "AmplitudeDamping", "Parked", "simulate",
           "SimulationResult", "sweep", "SweepResult", "resonance_speeds", "characteristic_spacing",
           "time_step",
           "MovingForce", "MovingMass", "AxleSingleOscillator", "AxleDoubleOscillator",
           "PitchPlaneCar", "Train", "vehicle_from_dict", "train_from_dict", "catalogue",
           "CATALOGUE_NAMES", "irregularity_psd", "irregularity_profile", "TrackProfile",
           "read_profile", "dip", "HangingSleepers", "load_spread", "SpeedProfile"]
