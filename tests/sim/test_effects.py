"""oma.sim.effects: the registry, the parameters, what apply changes, signatures in [0, 1]."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from oma.sim import AmplitudeDamping, PassageModel
from oma.sim.effects import EFFECT_NAMES, Effect, Parameter, get_effect, with_effect

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "compare"))
from _compare_scenario import baselines  # noqa: E402

SCENARIO_TABLE = ["vehicle_dynamics", "damping", "amplitude_dependent_damping",
                  "track_irregularity", "traffic_stiffness", "approach_transition",
                  "speed_variation", "load_eccentricity", "missing_mode", "axle_load_scale"]


def test_registry_holds_every_scenario_name():
    assert sorted(EFFECT_NAMES) == sorted(SCENARIO_TABLE)
    for name in SCENARIO_TABLE:
        eff = get_effect(name)
        assert isinstance(eff, Effect) and eff.name == name
        assert eff.description
        for p in eff.parameters:
            assert isinstance(p, Parameter) and p.low <= p.start <= p.high and p.units


def test_unknown_effect_lists_the_names():
    with pytest.raises(ValueError, match="unknown effect 'bearing'; known effects are "
                                         "vehicle_dynamics, damping"):
        get_effect("bearing")


def test_parameter_bounds_are_checked():
    with pytest.raises(ValueError, match="start 3.0 lies outside its bounds"):
        Parameter("k", 0.0, 1.0, 3.0)
    with pytest.raises(ValueError, match="log-scaled parameter needs low > 0"):
        Parameter("k", 0.0, 1.0, 0.5, log=True)
    eff = get_effect("axle_load_scale")
    with pytest.raises(ValueError, match=re.escape("takes 1 parameter(s) ['scale'], got 2")):
        eff.as_dict([1.0, 2.0])
    with pytest.raises(ValueError, match="unknown parameter"):
        eff.as_dict({"factor": 1.1})


@pytest.fixture(scope="module")
def model() -> PassageModel:
    return baselines()[0]


def test_apply_changes_the_documented_field(model):
    m = with_effect(model, "axle_load_scale", [1.15])
    assert m.axle_load_scale == pytest.approx(1.15) and model.axle_load_scale == 1.0
    m = with_effect(model, "traffic_stiffness", {"frequency_scale": 0.95})
    np.testing.assert_allclose(m.bridge.frequency_hz, 0.95 * model.bridge.frequency_hz)
    m = with_effect(model, "damping", [2.0])
    np.testing.assert_allclose(m.bridge.damping_ratio, 2 * model.bridge.damping_ratio)
    m = with_effect(model, "amplitude_dependent_damping", [0.05, 0.5])
    assert isinstance(m.amplitude_damping, AmplitudeDamping)
    assert m.amplitude_damping.coefficient == 0.05
    np.testing.assert_allclose(m.amplitude_damping.zeta0, 0.5 * model.bridge.damping_ratio)
    assert with_effect(model, "vehicle_dynamics").vehicle_model == "full"
    m = with_effect(model, "speed_variation", [0.5])
    assert m.entry_speed == pytest.approx(model.entry_speed)
    assert float(m.speed.speed(2.0)) == pytest.approx(model.entry_speed + 1.0)
    m = with_effect(model, "load_eccentricity", [0.3])
    assert m.track_y == pytest.approx(model.track_y - 0.3)  # baseline track at y < 0
    m = with_effect(model, "approach_transition", [0.004])
    assert m.vehicle_model == "full" and len(m.defects) == 1
    assert float(m.defects[0](-2.0)) == pytest.approx(-0.004)
    m = with_effect(model, "track_irregularity", [2.0])
    assert m.vehicle_model == "full" and m.irregularity is not None
    assert float(np.ptp(m.irregularity(np.linspace(0, 15, 100)))) > 0
    mm = get_effect("missing_mode")
    m = type(mm)(frequency_hz=12.5, sine_term=1).apply(model, [12.5, 1.0])
    assert m.bridge.n_modes == model.bridge.n_modes + 1
    assert np.isclose(m.bridge.frequency_hz, 12.5).any()


def test_signatures_are_scores_and_point_at_the_right_effect(model):
    from oma.compare import compare
    from oma.compare.diagnose import _t_exit, default_simulate
    from oma.sim import simulate

    sensors = [("A2", 7.5, -1.4), ("B2", 7.5, 1.4), ("A1", 3.75, -1.4)]
    base = simulate(model, fs=256.0, duration=8.0, sensors=sensors).record

    def comparison(hidden, params):
        meas = simulate(with_effect(model, hidden, params), fs=256.0, duration=8.0,
                        sensors=sensors).record
        return compare(base, meas, t_entry=model.t_entry, t_exit=_t_exit(model),
                       modes=model.bridge.frequency_hz, speed=model.entry_speed,
                       train=model.train)

    for hidden, params in [("axle_load_scale", [1.2]), ("traffic_stiffness", {"frequency_scale": 0.95}),
                           ("load_eccentricity", [0.7])]:
        c = comparison(hidden, params)
        scores = {n: get_effect(n).signature(c, {"model": model}) for n in EFFECT_NAMES}
        assert all(0.0 <= s <= 1.0 for s in scores.values()), scores
        assert scores[hidden] >= 0.9, (hidden, scores)
        assert isinstance(get_effect(hidden).evidence(c), str)
    assert default_simulate  # imported for the side-by-side use in the diagnosis tests


def test_no_effect_tolerance():
    ts = get_effect("traffic_stiffness")
    assert not ts.departs([1.004])      # within the identification uncertainty
    assert ts.departs([0.95])
    dmp = get_effect("damping")
    assert not dmp.departs([1.2]) and not dmp.departs([1 / 1.25])
    assert dmp.departs([1.8]) and dmp.departs([0.5])
    amp = get_effect("amplitude_dependent_damping")
    assert not amp.departs([0.0, 1.6])  # the zeta0 scale alone never counts
    assert amp.departs([0.05, 1.0])
    assert get_effect("vehicle_dynamics").departs([])
    assert Parameter("f", 1.0, 30.0, 10.0).departs(10.0)  # no null: always counts



def test_approach_transition_softens_the_sleepers_next_to_the_abutments():
    """On a track whose rail is modelled on its sleepers the approach effect also fits the
    support of the sleepers next to each abutment; without that model it is the dip alone."""
    from oma.scenario import TrackSpec
    from oma.sim.track import SoftSupport

    eff = get_effect("approach_transition")
    m = baselines()[0]
    assert [p.name for p in eff.parameters_for(m)] == ["depth"]      # point loads: no rail
    ls = TrackSpec().load_spread()          # the default ballasted track
    mr = m.replace(load_spread=ls)
    assert [p.name for p in eff.parameters_for(mr)] == ["depth", "support"]
    out = eff.apply(mr, {"depth": 0.01, "support": 0.2})
    L = mr.bridge.span
    assert out.vehicle_model == "full"
    np.testing.assert_allclose(out.load_spread.soft, [(-1.8, -1e-6, 0.2), (L + 1e-6, L + 1.8, 0.2)])
    assert any(isinstance(d, SoftSupport) for d in out.defects)
    assert "support x 0.20" in eff.describe({"depth": 0.01, "support": 0.2})
    assert eff.apply(mr, [0.01]).load_spread is ls                     # the dip alone
