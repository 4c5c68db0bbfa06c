"""A small synthetic campaign for the diagnosis tests: a 15 m span with a bending and a
torsion mode, a short train of double-oscillator axles, two passages."""

import numpy as np

from oma.sim import BridgeModel, PassageModel, simulate
from oma.sim.vehicles import AxleDoubleOscillator, Train

SENSORS = [("A1", 3.75, -1.4), ("A2", 7.5, -1.4), ("A3", 11.25, -1.4),
           ("B1", 3.75, 1.4), ("B2", 7.5, 1.4), ("B3", 11.25, 1.4)]
FS = 128.0


def bridge():
    b = BridgeModel.from_beam(15.0, 8.2e9, 12000.0, 0.015, decks=(("A", -1.4), ("B", 1.4)),
                              n_modes=2)
    return b.with_mode(8.6, 0.02, transverse=(0.0, 1 / 1.4), modal_mass=90000.0)


def train():
    veh = []
    for car in range(3):
        for ax in (0.0, -2.5, -17.0, -19.5):
            veh.append(AxleDoubleOscillator(axle_position=-24.0 * car + ax, sprung_mass=7000.0,
                                            unsprung_mass=1500.0, stiffness=1.6e6,
                                            damping=2.0e4))
    return Train("test_train", tuple(veh))


def baselines():
    b, tr = bridge(), train()
    return [PassageModel(b, tr, 24.0, t_entry=1.5, track_y=-0.7, direction="x+"),
            PassageModel(b, tr, 31.0, t_entry=1.2, track_y=-0.7, direction="x+")]


def measured(models, *, noise=0.003, seed=0, duration=8.0, fs=FS, sensors=SENSORS):
    """Simulated passages with seeded white measurement noise (``noise`` m/s^2 std)."""
    rng = np.random.default_rng(seed)
    out = []
    for m in models:
        rec = simulate(m, fs=fs, duration=duration, sensors=sensors).record
        out.append(rec.with_data(rec.data + noise * rng.standard_normal(rec.data.shape)))
    return out
