"""Effects per mode and with their evidence: traffic_stiffness one factor per mode started
from the free-decay frequencies, speed_variation over both signs started from the free-decay
start time, describe() agreeing with the direction of the values, absurd values refused."""

import ast
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from oma.sim import BridgeModel, PassageModel, SpeedProfile, catalogue
from oma.sim.effects import EFFECT_NAMES, get_effect
from oma.sim.effects.base import evidence_from
from oma.sim.effects.speed_variation import acceleration_from_timing

SIM = Path(__file__).resolve().parents[2] / "oma" / "sim"


@pytest.fixture(scope="module")
def model():
    b = BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02, max_frequency=60.0)  # 4 modes
    return PassageModel(b, catalogue("en57"), 30.0, t_entry=1.0)


def _fake_comparison(modes_hz, *, t_free=(6.0, 12.0), t_forced=(1.0, 6.0)):
    """The few attributes the signatures read: no measured peak shift, no DTW gain."""
    n = len(modes_hz)
    z = np.zeros((1, 4, n))
    return SimpleNamespace(
        modes_hz=np.asarray(modes_hz, float), phases={"forced": t_forced, "free": t_free,
                                                      "response": (t_forced[0], t_free[1])},
        phase_names=["approach", "forced", "free", "response"], peak_measured=z,
        peak_frequency_measured=z + np.nan, peak_frequency_simulated=z + np.nan,
        error=lambda metric, phase: 1.0)


# ------------------------------------------------------------------ traffic_stiffness
def test_per_mode_factors_change_only_the_targeted_frequencies(model):
    eff = get_effect("traffic_stiffness")
    f0 = model.bridge.frequency_hz
    assert [p.name for p in eff.parameters] == ["frequency_scale_1", "frequency_scale_2"]
    for p in eff.parameters:
        assert (p.low, p.high, p.null) == (0.8, 1.1, 1.0)
    only1 = eff.apply(model, {"frequency_scale_1": 0.94, "frequency_scale_2": 1.0}).bridge.frequency_hz
    assert_allclose(only1, f0 * [0.94, 1, 1, 1])
    only2 = eff.apply(model, [1.0, 0.87]).bridge.frequency_hz
    assert_allclose(only2, f0 * [1, 0.87, 1, 1])  # the modes above keep their frequencies
    three = eff.apply(model, [0.95, 0.9, 1.02]).bridge.frequency_hz
    assert_allclose(three, f0 * [0.95, 0.9, 1.02, 1])
    # the modal masses (and shapes) stay: the stiffness changes
    assert_allclose(eff.apply(model, [0.9, 0.9]).bridge.modal_mass, model.bridge.modal_mass)
    # one factor for every mode, as before
    assert_allclose(eff.apply(model, {"frequency_scale": 0.96}).bridge.frequency_hz, 0.96 * f0)
    assert_allclose(model.with_effect("traffic_stiffness", {"frequency_scale": 0.96})
                    .bridge.frequency_hz, 0.96 * f0)


def test_mode_order_is_by_frequency():
    b = BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02, n_modes=3)
    # modes stored out of frequency order
    shuffled = b.select([2, 0, 1])
    m = PassageModel(shuffled, catalogue("en57"), 30.0)
    out = get_effect("traffic_stiffness").apply(m, [0.9, 1.0]).bridge.frequency_hz
    assert_allclose(out, shuffled.frequency_hz * [1.0, 0.9, 1.0])


def test_free_decay_frequencies_start_the_fit(model):
    eff = get_effect("traffic_stiffness")
    f = model.bridge.frequency_hz
    ev = {"free_decay_frequencies_hz": [0.94 * f[0], 0.945 * f[0], 0.87 * f[1]],
          "free_decay_damping": [0.02, 0.02, 0.015]}
    params = eff.parameters_for(model, evidence=ev)
    assert [p.name for p in params] == ["frequency_scale_1", "frequency_scale_2"]
    assert params[0].start == pytest.approx(0.9425) and params[1].start == pytest.approx(0.87)
    assert eff.start_from(model, ev) == {"frequency_scale_1": pytest.approx(0.9425),
                                         "frequency_scale_2": pytest.approx(0.87)}
    # through the context as the diagnosis passes it
    assert eff.parameters_for(model, None, {"evidence": ev})[1].start == pytest.approx(0.87)
    ctx = {"passage": "2", "free_decay": {"1": [(f[0], 0.01)],
                                          "2": [(0.94 * f[0], 0.02), (0.87 * f[1], 0.015)]}}
    assert [p.start for p in eff.parameters_for(model, None, ctx)] == pytest.approx([0.94, 0.87])
    assert evidence_from(ctx)["free_decay_damping"] == pytest.approx([0.02, 0.015])
    assert evidence_from({"free_decay_start": {"1": 4.2}, "passage": "1"}) == {
        "free_decay_start_s": 4.2}
    assert evidence_from({"model": None}) == {}
    # evidence on mode 3 asks for a third factor; a frequency far from every mode is ignored
    ev3 = {"free_decay_frequencies_hz": [0.95 * f[0], 0.97 * f[2], 1.7 * f[0]]}
    p3 = eff.parameters_for(model, evidence=ev3)
    assert [p.start for p in p3] == pytest.approx([0.95, 1.0, 0.97])
    # a start below the bounds is kept at the bound
    assert eff.start_from(model, {"free_decay_frequencies_hz": [0.81 * f[0]]}) == {
        "frequency_scale_1": pytest.approx(0.81), "frequency_scale_2": 1.0}


def test_free_decay_frequencies_are_matched_to_the_modes_in_order():
    """9.62 / 11.58 Hz at ambient level, 8.9-9.1 and 10.1-10.2 Hz in the free decays: the
    10.15 Hz group is mode 2 lowered by 12 %, not mode 1 raised by 5 %."""
    from oma.sim.effects.traffic_stiffness import evidence_shifts

    ev = {"free_decay_frequencies_hz": [8.9, 9.1, 10.1, 10.2, 9.0, 10.15]}
    sh = evidence_shifts([11.58, 9.62, 25.0], ev)
    assert sorted(sh) == [0, 1]
    assert sh[0] == pytest.approx(9.0 / 9.62, rel=1e-3)
    assert sh[1] == pytest.approx(10.15 / 11.58, rel=2e-3)
    # a lone frequency far from every mode is left out; one near mode 3 goes there
    assert evidence_shifts([9.62, 11.58, 25.0], {"free_decay_frequencies_hz": [40.0]}) == {}
    assert list(evidence_shifts([9.62, 11.58, 25.0], {"free_decay_frequencies_hz": [24.0]})) == [2]


def test_signature_and_evidence_use_the_free_decay_frequencies(model):
    eff = get_effect("traffic_stiffness")
    f = model.bridge.frequency_hz
    comp = _fake_comparison(f)
    assert eff.signature(comp) == 0.0
    ev = {"free_decay_frequencies_hz": [0.94 * f[0], 0.87 * f[1]]}
    assert eff.signature(comp, {"evidence": ev}) == pytest.approx(1.0)
    small = {"free_decay_frequencies_hz": [1.001 * f[0]]}
    assert eff.signature(comp, {"evidence": small}) == 0.0
    text = eff.evidence(comp, {"evidence": ev}, params=[0.94, 0.87])
    assert "-6.0 %" in text and "-13.0 %" in text
    assert "mode 1 6.0 % lower" in text and "mode 2 13.0 % lower" in text


def test_traffic_describe_follows_the_values(model):
    eff = get_effect("traffic_stiffness")
    d = eff.describe([0.94, 1.05], model)
    assert "mode 1 6.0 % lower" in d and "mode 2 5.0 % higher" in d
    f = model.bridge.frequency_hz
    assert f"{f[0]:.2f} Hz -> {0.94 * f[0]:.2f} Hz" in d
    assert "the modes above mode 2 keep their identified frequencies" in d
    assert "unchanged" in eff.describe([1.0, 0.9])


# ------------------------------------------------------------------ speed_variation
def test_speed_range_covers_traction_and_braking_with_a_scan_over_both_signs():
    (p,) = get_effect("speed_variation").parameters
    assert p.low <= -1.5 and p.high >= 1.0
    grid = np.linspace(p.low, p.high, p.grid)
    assert (grid < -0.5).sum() >= 10 and (grid > 0.5).sum() >= 5
    assert np.min(np.abs(grid)) < 1e-12  # constant speed is on the grid
    assert np.max(np.diff(grid)) <= 0.1


def test_free_decay_start_time_gives_the_sign(model):
    eff = get_effect("speed_variation")
    D = model.bridge.span + model.train.length
    t_pred = model.t_entry + D / 30.0
    late = eff.start_from(model, {"free_decay_start_s": t_pred + 0.1})["acceleration"]
    early = eff.start_from(model, {"free_decay_start_s": t_pred - 0.2})["acceleration"]
    assert late < 0 < early
    # the start is the acceleration that carries the last axle off at the measured time
    prof = SpeedProfile(30.0, late, model.t_entry)
    assert -1.5 < late
    assert float(prof.time_at(D)) == pytest.approx(t_pred + 0.1, rel=1e-9)
    # far later than any braking explains: kept at the bound
    assert eff.start_from(model, {"free_decay_start_s": t_pred + 5})["acceleration"] == -1.5
    assert acceleration_from_timing(D, 30.0, D / 30.0) == pytest.approx(0.0)
    assert eff.start_from(model, {}) == {"acceleration": 0.0}
    # the signature and the sentence
    comp = _fake_comparison(model.bridge.frequency_hz, t_free=(t_pred, t_pred + 6),
                            t_forced=(model.t_entry, t_pred))
    assert eff.signature(comp) == 0.0
    assert eff.signature(comp, {"evidence": {"free_decay_start_s": t_pred + 0.3}}) == 1.0
    text = eff.evidence(comp, {"free_decay_start_s": t_pred + 0.1}, params=[late])
    assert "later" in text and "braking" in text and "brakes" in text
    text = eff.evidence(comp, {"free_decay_start_s": t_pred - 0.2}, params=[early])
    assert "earlier" in text and "accelerating" in text and "accelerates" in text


def test_speed_describe_follows_the_sign(model):
    eff = get_effect("speed_variation")
    assert "brakes at 0.80 m/s^2" in eff.describe([-0.8], model)
    up = eff.describe([0.5])
    assert "accelerates at 0.50 m/s^2" in up
    v_end = math.sqrt(30.0 ** 2 + 2 * 0.5 * (model.bridge.span + model.train.length))
    assert f"{v_end:.1f} m/s when its last axle leaves" in eff.describe([0.5], model)
    assert "constant speed" in eff.describe([0.0])


# ------------------------------------------------------------------ every effect
@pytest.mark.parametrize("name, low, high, words", [
    ("axle_load_scale", 0.8, 1.2, ("lighter", "heavier")),
    ("damping", 0.5, 2.0, ("less", "more")),
    ("traffic_stiffness", 0.9, 1.05, ("lower", "higher")),
    ("speed_variation", -0.5, 0.5, ("brakes", "accelerates")),
    ("load_eccentricity", -0.3, 0.3, ("closer to", "further from")),
    ("track_irregularity", 0.5, 2.0, ("smoother", "rougher")),
])
def test_describe_says_the_direction_of_the_values(name, low, high, words):
    eff = get_effect(name)
    n = len(eff.parameters)
    lo, hi = eff.describe([low] * n), eff.describe([high] * n)
    assert words[0] in lo and words[1] not in lo
    assert words[1] in hi and words[0] not in hi


def test_every_effect_describes_its_start_and_refuses_absurd_values(model):
    for name in EFFECT_NAMES:
        eff = get_effect(name)
        assert isinstance(eff.describe([p.start for p in eff.parameters]), str)
        for p in eff.parameters:
            vals = {q.name: q.start for q in eff.parameters}
            vals[p.name] = 1e300
            with pytest.raises(ValueError, match=rf"{p.name}=1e\+300 is far outside its bounds "
                                                 rf"\[{p.low:g}, {p.high:g}\]"):
                eff.as_dict(vals)
    # slightly outside the bounds is still a value (a user's what-if)
    assert get_effect("axle_load_scale").as_dict({"scale": 1.8}) == {"scale": 1.8}
    with pytest.raises(ValueError, match=r"scale=1e\+300 is far outside its bounds \[0.6, 1.6\]"):
        model.with_effect("axle_load_scale", {"scale": 1e300})


# ------------------------------------------------------------------ imports
def _imports(path):
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            out.add(("." * node.level) + (node.module or ""))
    return out


def test_no_import_circle_between_the_model_and_the_effects():
    assert not any("effects" in m for m in _imports(SIM / "model.py"))
    uses_model = [f.name for f in (SIM / "effects").glob("*.py")
                  if any(m.endswith("model") for m in _imports(f))]
    assert uses_model  # the effects may depend on the model
    for f in (SIM / "effects").glob("*.py"):
        assert not any(m in ("..", "..simulate") for m in _imports(f)), f.name
