"""missing_mode: the line it reads from the free decay, the shape it picks, the mode it
adds, and the diagnosis that recovers a mode oma.sim added to synthetic passages."""

import sys
from pathlib import Path

import numpy as np
import pytest

from oma.compare import compare, diagnose
from oma.compare.passages import t_exit
from oma.sim import BridgeModel, PassageModel, simulate
from oma.sim.effects import get_effect
from oma.sim.effects.missing_mode import (MissingMode, best_shape, shifted_mode_near,
                                         unexplained_peak)
from oma.sim.vehicles import MovingForce, Train

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "compare"))
from _compare_scenario import measured  # noqa: E402

L = 15.0
MASS = 12000.0
SENSORS = [("A1", 3.75, -1.4), ("A2", 7.5, -1.4), ("A3", 11.25, -1.4),
           ("B1", 3.75, 1.4), ("B2", 7.5, 1.4), ("B3", 11.25, 1.4)]
FS = 128.0
DURATION = 9.0


def _bridge():
    """15 m span, bending 1 (5.9 Hz) and 2 (23.6 Hz), a torsion mode at 8.6 Hz."""
    b = BridgeModel.from_beam(L, 8.6e9, MASS, 0.015, decks=(("A", -1.4), ("B", 1.4)),
                              n_modes=2)
    return b.with_mode(8.6, 0.02, transverse=(0.0, 1 / 1.4), modal_mass=30000.0)


def _train():
    veh = []
    for car in range(3):
        veh.append(MovingForce(axle_positions=tuple(-25.5 * car + a
                                                    for a in (0.0, -2.5, -18.0, -20.5)),
                               axle_loads=(120e3,) * 4))
    return Train("test_train", tuple(veh))


def _models(bridge):
    tr = _train()
    return [PassageModel(bridge, tr, 27.0, t_entry=1.5, track_y=-1.4, direction="x+"),
            PassageModel(bridge, tr, 40.0, t_entry=1.2, track_y=1.4, direction="x-")]


def _measured(models, seed, noise=0.004):
    return measured(models, noise=noise, seed=seed, duration=DURATION, fs=FS, sensors=SENSORS)


def _comparison(model, measured):
    sim = simulate(model, fs=FS, duration=DURATION, sensors=SENSORS).record
    return compare(sim, measured, t_entry=model.t_entry, t_exit=t_exit(model),
                   modes=model.bridge.frequency_hz, speed=model.entry_speed,
                   train=model.train)


def _with_missing(models, frequency, zeta, **kw):
    return [m.replace(bridge=m.bridge.with_mode(frequency, zeta, **kw)) for m in models]


@pytest.fixture(scope="module")
def base():
    return _models(_bridge())


@pytest.fixture(scope="module")
def third_bending(base):
    """Passages of a bridge with one more mode: 10 Hz, 1.5 %, sin(3 pi x / L), the modal
    mass of the mass rule (m L / 2 = 90 000 kg)."""
    return _measured(_with_missing(base, 10.0, 0.015, sine_term=3), seed=11)


# ---------------------------------------------------------------- shapes (closed forms)
def test_best_shape_reads_term_and_kind_at_three_stations():
    x = np.array([3.75, 7.5, 11.25] * 2)
    y = np.array([-1.4] * 3 + [1.4] * 3)
    s3 = np.sin(3 * np.pi * x / L)                    # (0.71, -1, 0.71) on both lines
    k, tors, mac = best_shape(s3, x, y, L)
    assert (k, tors) == (3, False) and mac == pytest.approx(1.0)
    # the term 5 alias of term 3 at these stations: the lowest term is kept
    k, tors, _ = best_shape(np.sin(5 * np.pi * x / L), x, y, L)
    assert (k, tors) == (3, False)
    s2t = np.sin(2 * np.pi * x / L) * y / 1.4          # antisymmetric across the width
    k, tors, mac = best_shape(s2t, x, y, L)
    assert (k, tors) == (2, True) and mac == pytest.approx(1.0)
    assert best_shape(np.zeros(6), x, y, L) == (1, False, 0.0)


# ---------------------------------------------------------------- the line
def test_the_line_of_the_missing_mode_is_read_from_the_free_decay(base, third_bending):
    c = _comparison(base[0], third_bending[0])
    peak = unexplained_peak(c)
    assert peak is not None and peak["phase"] == "free"
    assert peak["frequency_hz"] == pytest.approx(10.0, rel=0.005)
    assert peak["excess"] > 10
    eff = MissingMode().configure(base[0], c, {"model": base[0]})
    assert eff.found and (eff.sine_term, eff.torsion) == (3, False)
    f = eff.parameters[0]
    assert f.name == "frequency_hz" and f.low < 10.0 < f.high
    assert f.high / f.low == pytest.approx(1.02 / 0.98)
    assert eff.signature(c) > 0.3


def test_a_weak_line_far_below_the_first_mode_is_still_found(base):
    """The missing mode rings at 0.1 % of the power of the first mode in the free decay:
    its excess over the simulation, not its size, makes it a line."""
    meas = _measured(_with_missing(base, 12.8, 0.015, sine_term=3, modal_mass=1.5e6),
                     seed=3, noise=0.001)
    c = _comparison(base[0], meas[0])
    peak = unexplained_peak(c)
    assert peak is not None
    assert peak["frequency_hz"] == pytest.approx(12.8, rel=0.005)
    assert peak["power_share"] < 0.02


def test_a_torsion_mode_is_read_as_torsion(base):
    meas = _measured(_with_missing(base, 14.0, 0.015, sine_term=2,
                                   transverse=(0.0, 1 / 1.4)), seed=5)
    c = _comparison(base[1], meas[1])
    eff = MissingMode().configure(base[1], c, {"model": base[1]})
    assert eff.frequency_hz == pytest.approx(14.0, rel=0.005)
    assert (eff.sine_term, eff.torsion) == (2, True)
    m = eff.apply(base[1], {"frequency_hz": 14.0, "participation": 1.0,
                            "damping_ratio": 0.015})
    i = int(np.flatnonzero(np.isclose(m.bridge.frequency_hz, 14.0))[0])
    np.testing.assert_allclose(m.bridge.transverse[i], [0.0, 1 / 1.4])


def test_no_line_no_mode(base):
    """The measurement is the baseline plus noise: nothing to add, the model stays."""
    c = _comparison(base[0], _measured(base, seed=2)[0])
    assert unexplained_peak(c) is None
    eff = MissingMode().configure(base[0], c, {"model": base[0]})
    assert not eff.found and eff.parameters == ()
    assert eff.apply(base[0], {}) is base[0]
    assert eff.signature(c) == 0.0
    assert "no spectral line" in eff.evidence(c)


def test_a_shifted_mode_is_not_a_missing_one(base):
    """Mode 2 (torsion, 8.6 Hz) 13 % lower under the train: the line at 7.5 Hz is that
    mode, shifted (the stiffness effects' case), not a new mode."""
    shifted = [m.replace(bridge=m.bridge.with_modes(
        frequency_hz=np.where(np.isclose(m.bridge.frequency_hz, 8.6),
                              0.87 * 8.6, m.bridge.frequency_hz))) for m in base]
    c = _comparison(base[0], _measured(shifted, seed=4)[0])
    assert unexplained_peak(c) is None


def test_the_evidence_of_the_damping_step_is_the_fallback(base):
    """No line in the spectrum (the free decay is the baseline's), but the damping step
    measured a free-decay line far from every mode: that frequency and damping start the
    fit."""
    c = _comparison(base[0], _measured(base, seed=2)[0])
    ctx = {"model": base[0], "passage": "1",
           "free_decay": {"1": [(5.9, 0.015), (11.3, 0.021)]}}
    eff = MissingMode().configure(base[0], c, ctx)
    assert eff.frequency_hz == pytest.approx(11.3)
    assert eff.damping_ratio == pytest.approx(0.021)
    assert {p.name: p.start for p in eff.parameters}["damping_ratio"] == pytest.approx(0.021)
    assert "11.30 Hz" in eff.evidence(c, ctx)


# ---------------------------------------------------------------- the mode it adds
def test_the_added_mode_has_the_mass_rule_over_the_participation(base):
    eff = MissingMode(frequency_hz=10.0, sine_term=3, searched=True)
    m = eff.apply(base[0], {"frequency_hz": 10.0, "participation": 1.0,
                            "damping_ratio": 0.02})
    b = m.bridge
    assert b.n_modes == base[0].bridge.n_modes + 1
    i = int(np.flatnonzero(np.isclose(b.frequency_hz, 10.0))[0])
    assert b.modal_mass[i] == pytest.approx(MASS * L / 2, rel=1e-6)    # m L / 2
    assert b.damping_ratio[i] == pytest.approx(0.02)
    m2 = eff.apply(base[0], {"frequency_hz": 10.0, "participation": 2.0,
                             "damping_ratio": 0.02})
    assert m2.bridge.modal_mass[i] == pytest.approx(MASS * L / 4, rel=1e-6)
    # two values (frequency, participation): the damping stays at the configured value
    m3 = eff.apply(base[0], [10.0, 1.0])
    assert m3.bridge.damping_ratio[i] == pytest.approx(0.015)
    words = eff.describe({"frequency_hz": 10.0, "participation": 2.0,
                          "damping_ratio": 0.02}, base[0])
    assert "bending mode at 10.00 Hz" in words and "sin(3 pi x / L)" in words
    assert "damping 2.0 %" in words and "modal mass 45000 kg" in words


def test_registry_effect_is_the_unconfigured_one():
    eff = get_effect("missing_mode")
    assert isinstance(eff, MissingMode) and eff.found
    assert [p.name for p in eff.parameters] == ["frequency_hz", "participation",
                                                "damping_ratio"]


# ---------------------------------------------------------------- the whole diagnosis
@pytest.fixture(scope="module")
def diagnosis(base, third_bending):
    return diagnose(base, third_bending,
                    candidates=["missing_mode", "traffic_stiffness", "axle_load_scale",
                                "damping"])


def test_diagnosis_recovers_the_mode_oma_sim_added(diagnosis):
    d = diagnosis
    assert d.verdict == "missing_mode", d.summary()
    r = d["missing_mode"]
    assert r.significant and not r.at_bound
    # measured (oma.sim, noise 4 mm/s^2): 10.0001 Hz, 1.500 %, participation 1.00
    assert r.parameters["frequency_hz"] == pytest.approx(10.0, rel=0.002)
    assert r.parameters["damping_ratio"] == pytest.approx(0.015, rel=0.05)
    assert r.parameters["participation"] == pytest.approx(1.0, rel=0.05)
    # measured: validation nMAE 0.70 -> 0.014
    assert r.error_after["validation"] <= 0.1 * r.error_before["validation"]
    assert "line at 10.00 Hz" in r.evidence and "sin(3 pi x / L) (MAC 1.00)" in r.evidence
    assert "bending mode at 10.00 Hz" in r.evidence and "damping 1.5 %" in r.evidence


def test_a_shifted_mode_in_the_damping_evidence_is_not_a_missing_one(base):
    """The damping step found the shifted torsion mode at 7.5 Hz, far (13 %) from the
    modelled 8.6 Hz: the model's 8.6 Hz line is absent from the measurement, so 7.5 Hz is
    that mode, not a new one."""
    shifted = [m.replace(bridge=m.bridge.with_modes(
        frequency_hz=np.where(np.isclose(m.bridge.frequency_hz, 8.6),
                              0.87 * 8.6, m.bridge.frequency_hz))) for m in base]
    c = _comparison(base[0], _measured(shifted, seed=4)[0])
    ctx = {"model": base[0], "passage": "1",
           "free_decay": {"1": [(5.9, 0.015), (0.87 * 8.6, 0.02)]}}
    eff = MissingMode().configure(base[0], c, ctx)
    assert not eff.found
    assert "no spectral line" in eff.evidence(c, ctx)


def test_the_damping_the_free_decay_gave_starts_the_fit_and_is_quoted(base, third_bending):
    c = _comparison(base[0], third_bending[0])
    ctx = {"model": base[0], "passage": "1",
           "free_decay": {"1": [(5.9, 0.015), (9.93, 0.018)]}}
    eff = MissingMode().configure(base[0], c, ctx)
    assert eff.frequency_hz == pytest.approx(10.0, rel=0.005)    # the line, not the 9.93
    assert {p.name: p.start for p in eff.parameters}["damping_ratio"] == pytest.approx(0.018)
    words = eff.evidence(c, ctx, {"frequency_hz": 10.0, "participation": 1.0,
                                  "damping_ratio": 0.03})
    assert "the damping step measured 1.8 % damping at this line (the fit: 3.0 %)" in words


def test_shifted_mode_near_names_the_mode_the_measurement_lacks(base):
    shifted = [m.replace(bridge=m.bridge.with_modes(
        frequency_hz=np.where(np.isclose(m.bridge.frequency_hz, 8.6),
                              0.87 * 8.6, m.bridge.frequency_hz))) for m in base]
    c = _comparison(base[0], _measured(shifted, seed=4)[0])
    assert shifted_mode_near(c, 0.87 * 8.6) == pytest.approx(8.6)
    assert shifted_mode_near(c, 14.0) is None               # 63 % away: not its neighbour
    c0 = _comparison(base[0], _measured(base, seed=2)[0])
    assert shifted_mode_near(c0, 0.87 * 8.6) is None        # 8.6 Hz rings as modelled


def test_a_short_free_decay_is_read_over_the_whole_response(base, third_bending):
    """A record that ends 0.5 s after the train: the line is looked for in the response."""
    m = base[1]
    rec = third_bending[1]
    n = int((t_exit(m) + 0.5) * FS)
    short = rec.with_data(rec.data[:, :n])
    sim = simulate(m, fs=FS, duration=n / FS, sensors=SENSORS).record
    c = compare(sim, short, t_entry=m.t_entry, t_exit=t_exit(m), modes=m.bridge.frequency_hz,
                speed=m.entry_speed, train=m.train)
    peak = unexplained_peak(c)
    assert peak is not None and peak["phase"] == "response"
    # the forced response alone puts the line at 10.95 Hz; its short free decay at 10.0
    assert peak["frequency_hz"] == pytest.approx(10.0, rel=0.005)
