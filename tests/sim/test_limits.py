"""Physically implausible inputs and oversized runs are refused before any work, with the limit."""

import importlib
import time

import numpy as np
import pytest

from oma.sim import BridgeModel, PassageModel, SpeedProfile, catalogue, simulate, sweep
from oma.sim.limits import MAX_SPEED, check_speed
from oma.sim.vehicles import MovingForce, Train

sim_module = importlib.import_module("oma.sim.simulate")

BEAM = BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02)
FORCE = Train("P", (MovingForce((0.0, -3.0), (1e5, 1e5)),))
MID = [("mid", 10.0, 0.0)]


def test_speeds_beyond_any_train_are_refused():
    for bad in (1e6, 150.5):
        with pytest.raises(ValueError, match=r"above the limit of 150 m/s \(540 km/h\)"):
            PassageModel(BEAM, FORCE, bad)
        with pytest.raises(ValueError, match=r"SpeedProfile.v0=.* above the limit of 150 m/s"):
            SpeedProfile(bad, 0.0)
    assert PassageModel(BEAM, FORCE, MAX_SPEED).speed == MAX_SPEED
    assert PassageModel(BEAM, FORCE, 0.0).speed == 0.0  # a train standing at the entry
    with pytest.raises(ValueError, match="must be a finite speed > 0"):
        check_speed(0.0)
    with pytest.raises(ValueError, match=r"acceleration=-9 m/s\^2 is beyond the limit of \+-5"):
        SpeedProfile(30.0, -9.0)
    with pytest.raises(ValueError, match=r"speeds up to 200 m/s: the limit is 150 m/s"):
        sweep(BEAM, FORCE, [50.0, 200.0])


def test_mode_counts_and_frequencies_beyond_a_bridge_model_are_refused():
    with pytest.raises(ValueError, match=r"max_frequency=1e\+09 Hz is above the limit of 500 Hz"):
        BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02, max_frequency=1e9)
    with pytest.raises(ValueError, match=r"max_frequency=1e\+09 Hz is above the limit of 500 Hz"):
        BridgeModel.from_beam(48.0, 5e9, 1e4, 0.02, spans=(15.0, 18.0, 15.0), continuous=True,
                              max_frequency=1e9)
    with pytest.raises(ValueError, match=r"keeps 1[0-9]{3} modes .* above the limit of 400"):
        BridgeModel.from_beam(2000.0, 5e9, 1e4, 0.02, max_frequency=400.0)
    with pytest.raises(ValueError, match=r"1000 modes is above the limit of 400"):
        BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02, n_modes=1000)


def test_simulation_size_is_checked_before_allocation():
    m = PassageModel(BEAM, FORCE, 30.0)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"duration=1e\+07 s at fs=100 Hz .* above the limit of "
                                         r"2e\+08; simulate a shorter duration, a lower fs"):
        simulate(m, fs=100.0, duration=1e7, sensors=MID)
    assert time.perf_counter() - t0 < 5.0  # refused, not computed
    n = sim_module.simulation_size(1000, 101, 4, 2, 2)
    assert n == 1001 * 4 + 101 * (3 * 4 + 2 + 2)


def test_a_diverging_simulation_raises_instead_of_returning_nan():
    stiff = BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02, n_modes=12)  # up to 400 Hz
    m = PassageModel(stiff, FORCE, 30.0)
    # central differences (beta = 0) with a step far beyond its stability limit
    with pytest.raises(ValueError, match="diverged"):
        simulate(m, fs=100.0, duration=2.0, sensors=MID, beta=0.0, gamma=0.5, dt=0.01,
                 check_dt=False)


def test_sweep_size_is_estimated_refused_and_reported(monkeypatch):
    speeds = np.linspace(30.0, 60.0, 12)
    size = sim_module.sweep_size(BEAM, FORCE, speeds)
    assert size["steps"] > 0 and size["seconds"] > 0
    with pytest.raises(ValueError, match=r"the sweep over 12 speeds \(30 .. 60 m/s\) needs .* time "
                                         r"steps .* above the limit of 1e\+03 \(estimated 0 s"):
        sweep(BEAM, FORCE, speeds, max_steps=1000)
    quiet = sweep(BEAM, FORCE, speeds)
    lines = []
    monkeypatch.setattr(sim_module, "PROGRESS_SECONDS", 0.0)
    loud = sweep(BEAM, FORCE, speeds, progress=lines.append)
    np.testing.assert_allclose(loud.max_acceleration, quiet.max_acceleration)
    assert lines[0].startswith("sweep: 12 speeds")
    assert lines[-1].startswith("sweep: 12/12 speeds done")
    assert len(lines) == 13


def test_catalogue_train_passage_is_within_the_limits():
    # an ordinary passage is not touched by the checks
    res = simulate(PassageModel(BEAM, catalogue("en57"), 40.0), fs=200.0, duration=3.0, sensors=MID)
    assert np.all(np.isfinite(res.record.data))
