"""diagnose(): a hidden effect ranks first and the validation error falls; a control says none."""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from oma.compare import ErrorHistory, diagnose, error_history  # noqa: E402
from oma.plot.diagnosis import plot_diagnosis, plot_error_history  # noqa: E402
from oma.sim.effects import EFFECT_NAMES, get_effect, with_effect  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _compare_scenario import baselines, measured  # noqa: E402


def _softening(scale):
    """Every frequency factor of traffic_stiffness at ``scale``."""
    return {n: scale for n in get_effect("traffic_stiffness").parameter_names}


@pytest.fixture(scope="module")
def base():
    return baselines()


@pytest.fixture(scope="module")
def hidden_load(base):
    meas = measured([with_effect(m, "axle_load_scale", [1.15]) for m in base], seed=1)
    return diagnose(base, meas)


def test_hidden_axle_load_scale_ranks_first(hidden_load):
    d = hidden_load
    assert d.verdict == "axle_load_scale"
    top = d.ranking[0]
    assert top.effect == "axle_load_scale" and top.significant
    assert top.parameters["scale"] == pytest.approx(1.15, rel=0.02)
    assert top.error_after["validation"] <= 0.5 * top.error_before["validation"]
    assert top.error_after["fit"] < top.error_before["fit"]
    assert {r.effect for r in d.ranking} == set(EFFECT_NAMES)


def test_json_follows_scenario_md(hidden_load):
    j = json.loads(hidden_load.to_json(modes=[{"frequency_hz": 6.0}]))
    assert list(j)[:1] == ["modes"]
    assert j["verdict"] == "axle_load_scale"
    assert set(j["baseline"]["error"]) == {"1", "2"}
    assert set(j["baseline"]["error"]["2"]) == {"nmae", "nmae_dtw"}
    entry = j["ranking"][0]
    for key in ("effect", "score", "parameters", "error_before", "error_after", "evidence"):
        assert key in entry
    assert set(entry["error_before"]) == {"fit", "validation"}
    assert 0.0 <= entry["score"] <= 1.0
    assert "1.15" in entry["evidence"] or "heavier" in entry["evidence"]


def test_history_and_figures(hidden_load):
    h = hidden_load.history
    assert isinstance(h, ErrorHistory)
    assert h.labels[0] == "baseline" and h.labels[-1] == "+ axle_load_scale"
    assert h.labels[1:-1] in ((), ("calibrated",))
    assert h.reduction() > 0.5
    assert len(h.to_frame()) == 2 * len(h.labels)
    fig, _ = plot_error_history(h)
    fig2, _ = plot_diagnosis(hidden_load)
    fig3, _ = plot_error_history(hidden_load)
    plt.close("all")


def test_error_history_of_two_added_effects(base):
    truth = [with_effect(with_effect(m, "axle_load_scale", [1.1]), "traffic_stiffness",
                         _softening(0.96)) for m in base]
    meas = measured(truth, seed=5)
    h = error_history(base, meas, [("axle_load_scale", [1.1]),
                                   ("traffic_stiffness", _softening(0.96))])
    assert h.labels == ("baseline", "+ axle_load_scale", "+ traffic_stiffness")
    v = h.values[:, 1]
    assert v[2] < 0.2 * v[0]
    assert h.parameters[2] == _softening(0.96)
    assert h.to_dict()["steps"][1]["parameters"] == {"scale": 1.1}


def test_hidden_traffic_stiffness(base):
    meas = measured([with_effect(m, "traffic_stiffness", {"frequency_scale": 0.95}) for m in base],
                    seed=2)
    d = diagnose(base, meas, candidates=["traffic_stiffness", "damping", "axle_load_scale",
                                         "speed_variation", "amplitude_dependent_damping"])
    assert d.verdict == "traffic_stiffness"
    top = d["traffic_stiffness"]
    for v in top.parameters.values():
        assert v == pytest.approx(0.95, abs=0.005)
    assert top.error_after["validation"] <= 0.5 * top.error_before["validation"]


def test_control_without_effect_says_none(base):
    meas = measured(base, seed=3)
    d = diagnose(base, meas)
    assert d.verdict == "none"
    assert not any(r.significant for r in d.ranking)
    assert "none" in d.summary()


def test_bad_passages(base):
    meas = measured(base, seed=4)
    with pytest.raises(ValueError, match="needs two passages"):
        diagnose(base[:1], meas[:1])
    with pytest.raises(ValueError, match="both '1'"):
        diagnose(base, meas, fit_passage=0, validation_passage="1")
    with pytest.raises(ValueError, match="unknown effect 'nope'"):
        diagnose(base, meas, candidates=["nope"])
    with pytest.raises(ValueError, match="validation_passage=5 names no passage"):
        diagnose(base, meas, validation_passage=5)


CONFUSABLE = {
    "damping": ["damping", "amplitude_dependent_damping", "axle_load_scale", "traffic_stiffness"],
    "amplitude_dependent_damping": ["damping", "amplitude_dependent_damping", "axle_load_scale"],
    "speed_variation": ["speed_variation", "traffic_stiffness", "axle_load_scale"],
    "load_eccentricity": ["load_eccentricity", "axle_load_scale", "missing_mode"],
    "vehicle_dynamics": ["vehicle_dynamics", "approach_transition", "axle_load_scale",
                         "damping"],
}
HIDDEN = {"damping": [1.8], "amplitude_dependent_damping": [0.05, 1.0],
          "speed_variation": [0.6], "load_eccentricity": [0.6], "vehicle_dynamics": []}


@pytest.mark.parametrize("hidden", list(HIDDEN))
def test_hidden_effect_among_its_lookalikes(base, hidden):
    meas = measured([with_effect(m, hidden, HIDDEN[hidden]) for m in base], seed=6)
    d = diagnose(base, meas, candidates=CONFUSABLE[hidden])
    assert d.verdict == hidden, d.summary()
    top = d[hidden]
    assert top.error_after["validation"] <= 0.5 * top.error_before["validation"]


def test_missing_mode_is_found_and_added(base):
    truth = [m.replace(bridge=m.bridge.with_mode(12.5, 0.015, sine_term=1, modal_mass=60000.0))
             for m in base]
    meas = measured(truth, seed=7)
    d = diagnose(base, meas, candidates=["missing_mode", "traffic_stiffness", "axle_load_scale"])
    assert d.verdict == "missing_mode"
    assert d["missing_mode"].parameters["frequency_hz"] == pytest.approx(12.5, rel=0.01)
    assert "12.5" in d["missing_mode"].evidence


def _off_baseline(models):
    """The truth differs from the baseline by what an identification leaves: +0.4 % in
    frequency, -15 % in damping."""
    return [m.replace(bridge=m.bridge.with_frequencies(1.004)
                      .with_damping(m.bridge.damping_ratio * 0.85)) for m in models]


def test_identification_errors_are_not_an_effect(base):
    meas = measured(_off_baseline(base), seed=8)
    d = diagnose(base, meas)
    assert d.verdict == "none", d.summary()
    assert d.calibration["frequency_scale"] == pytest.approx(1.004, abs=0.001)
    assert d.calibration["damping_scale"] == pytest.approx(0.85, abs=0.08)
    assert d.baseline["2"].nmae < 0.5 * d.raw_baseline["2"].nmae


@pytest.mark.parametrize("hidden,params", [("vehicle_dynamics", []),
                                           ("axle_load_scale", [1.15]),
                                           ("damping", [1.8])])
def test_hidden_effect_under_identification_errors(base, hidden, params):
    meas = measured([with_effect(m, hidden, params) for m in _off_baseline(base)], seed=9)
    d = diagnose(base, meas, candidates=CONFUSABLE.get(hidden, None) or
                 ["axle_load_scale", "damping", "traffic_stiffness", "speed_variation"])
    assert d.verdict == hidden, d.summary()
    top = d[hidden]
    assert top.error_after["validation"] <= 0.5 * top.error_before["validation"]


def test_vehicle_effects_are_skipped_for_constant_forces(base):
    forces = [m.replace(train=m.train.as_moving_forces()) for m in base]
    meas = measured([with_effect(m, "axle_load_scale", [1.2]) for m in forces], seed=10)
    d = diagnose(forces, meas, candidates=["vehicle_dynamics", "track_irregularity",
                                           "axle_load_scale"])
    assert set(d.skipped) == {"vehicle_dynamics", "track_irregularity"}
    assert [r.effect for r in d.ranking] == ["axle_load_scale"]
    assert d.verdict == "axle_load_scale"
    assert "constant moving forces" in d.to_dict()["skipped"]["vehicle_dynamics"]


def test_two_hidden_effects_are_added_in_turn(base):
    """Forward selection: both effects added, in one metric along the way, the first
    entry's error_before is the calibrated baseline's, the history shows every step."""
    truth = [with_effect(with_effect(m, "axle_load_scale", [1.2]), "traffic_stiffness",
                         _softening(0.95))
             for m in base]
    meas = measured(truth, seed=11)
    d = diagnose(base, meas, candidates=["axle_load_scale", "traffic_stiffness", "damping"],
                 calibrate=False)
    assert set(d.added) == {"axle_load_scale", "traffic_stiffness"}, d.summary()
    assert d.verdict == d.added[0]
    j = json.loads(d.to_json())
    added = j["added"]
    assert [a["metric"] for a in added] == ["nmae", "nmae"]
    assert added[0]["error_before"]["validation"] == pytest.approx(
        d.baseline["2"].error("nmae", "response"), rel=1e-6)
    assert added[1]["error_before"] == added[0]["error_after"]
    assert added[-1]["error_after"]["validation"] <= 0.5 * added[0]["error_before"]["validation"]
    assert d["axle_load_scale"].parameters["scale"] == pytest.approx(1.2, rel=0.03)
    assert d.history.labels == ("baseline", "+ " + d.added[0], "+ " + d.added[1])


def test_an_inverted_sensor_is_warned_and_left_out(base):
    meas = measured(base, seed=12)
    flipped = [m.with_data(np.where(np.arange(m.n_channels)[:, None] == 4, -m.data, m.data))
               for m in meas]
    d = diagnose(base, flipped, candidates=["axle_load_scale", "damping"])
    assert any(w.startswith("B2:") and "inverted" in w for w in d.warnings), d.warnings
    assert d.correlations["B2"]["1"] < -0.9
    assert d.verdict == "none", d.summary()
    assert "B2" in d.baseline["2"].excluded


def test_one_passage_or_the_same_passage_is_refused(base):
    meas = measured(base, seed=13)
    with pytest.raises(ValueError, match="both '2'"):
        diagnose(base, meas, fit_passage=[0, 1], validation_passage=1)
