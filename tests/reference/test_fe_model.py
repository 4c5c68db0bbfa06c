"""The direct finite-element model of sample_records/hidden/fe_model.py against closed forms
(Fryba moving force, Yang & Yau sprung mass, beam frequencies) and against oma.sim on
the physics both share (moving force, sprung mass), plus time-step convergence.

The model itself imports nothing from oma; only this test does (to compare).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
_name = "oma_hidden_fe_model"
if _name not in sys.modules:
    _spec = importlib.util.spec_from_file_location(_name, ROOT / "sample_records" / "hidden" /
                                                   "fe_model.py")
    _mod = importlib.util.module_from_spec(_spec)
    sys.modules[_name] = _mod
    _spec.loader.exec_module(_mod)
fe = sys.modules[_name]

L = 25.0
M_BEAM = 2303.0


def _beam(EI, zeta):
    return fe.Bridge(spans=(L,), mass=M_BEAM, EI_s=EI, lines=1, tracks=(0.0,),
                     track=fe.Track(kind="none"), element=0.5, damping=(zeta,) * 60,
                     damping_other=zeta, modal_band=400.0)


def _midspan(br, vehicles, v, *, dt=1 / 4096, t_entry=0.05, tail=0.0):
    p = fe.Passage(tuple(vehicles), fe.SpeedProfile(v), t_entry, "x+", 0)
    t, Y, extra = fe.simulate(br, p, duration=t_entry + L / v + tail, sensors=[(L / 2, 0.0)],
                              displacement=True, dt=dt, run_in=0.0)
    return t, Y[0], extra


def test_the_model_imports_nothing_from_oma():
    src = (ROOT / "sample_records" / "hidden" / "fe_model.py").read_text()
    assert "import oma" not in src and "from oma" not in src


def test_simply_supported_frequencies_match_the_closed_form():
    st = fe.build_structure(_beam(2.87e9, 0.0))
    f, _, mm = fe.modes(st, n=6)
    want = [(j * np.pi / L) ** 2 * np.sqrt(2.87e9 / M_BEAM) / (2 * np.pi) for j in (1, 2, 3, 4)]
    np.testing.assert_allclose(f[:4], want, rtol=5e-3)
    assert abs(f[0] - 2.8057) < 1e-3
    # shapes scaled to max 1 at a node (the peak of an even mode lies between nodes)
    np.testing.assert_allclose(mm[:4], M_BEAM * L / 2, rtol=5e-3)


@pytest.mark.parametrize("zeta, want", [(0.0, 12.1799), (0.02, 11.8157)])
def test_fryba_moving_force(zeta, want):
    """REFERENCES.md: P = 100 kN at 27.78 m/s over L = 25 m."""
    _, w, _ = _midspan(_beam(2.87e9, zeta), [fe.moving_forces([0.0], [100e3])], 27.78, tail=0.5)
    assert -w.min() * 1e3 == pytest.approx(want, rel=2e-3)


def test_yang_yau_sprung_mass():
    """REFERENCES.md: Mv = 5750 kg, kv = 1595 kN/m at 100 km/h: 2.4073 mm, 0.1480 m/s^2."""
    v = 100 / 3.6
    _, w, extra = _midspan(_beam(8.323e9, 0.0), [fe.single_oscillator(0.0, 5750.0, 1595e3, 0.0)], v)
    assert -w.min() * 1e3 == pytest.approx(2.4073, rel=3e-3)
    assert np.abs(extra["vehicle_acceleration"]).max() == pytest.approx(0.1480, rel=1e-2)


def test_time_step_convergence():
    """Halving dt changes the peak midspan displacement of a ballasted-track passage by
    less than 0.2 % and the peak deck acceleration by less than 2 %."""
    br = fe.Bridge(spans=(15.0,), EI_s=8.75557073e9, EI_a=8.89846205e7, GJ=5.06092327e8)
    st = fe.build_structure(br, 0)
    p = fe.Passage((fe.moving_forces([0.0, -2.5, -12.0, -14.5], [135e3] * 4),),
                   fe.SpeedProfile(30.0), 0.5, "x+", 0)
    out = {}
    for dt in (1 / 512, 1 / 1024):
        _, d, _ = fe.simulate(br, p, duration=1.6, dt=dt, sensors=[(7.5, -1.4)], structure=st,
                              displacement=True, run_in=0.0)
        _, a, _ = fe.simulate(br, p, duration=1.6, dt=dt, sensors=[(7.5, -1.4)], structure=st,
                              run_in=0.0)
        out[dt] = (-d.min(), np.abs(a).max())
    (d1, a1), (d2, a2) = out[1 / 512], out[1 / 1024]
    assert d1 == pytest.approx(d2, rel=2e-3)
    assert a1 == pytest.approx(a2, rel=2e-2)


def test_track_spreads_the_axle_load_and_keeps_the_static_deflection():
    """A parked axle on the ballasted track: the deck deflects as under the point load
    within 6 % (the rail spreads it over the sleepers: the midspan deflection is 2.3 %
    lower on the loaded line), and never more."""
    br = fe.Bridge(spans=(15.0,), EI_s=8.75557073e9, EI_a=8.89846205e7, GJ=5.06092327e8)
    pt = fe.Bridge(spans=(15.0,), EI_s=8.75557073e9, EI_a=8.89846205e7, GJ=5.06092327e8,
                   track=fe.Track(kind="none"))
    res = []
    for b in (br, pt):
        p = fe.Passage((fe.moving_forces([0.0], [100e3]),), fe.SpeedProfile(1e-6, v_min=1e-6),
                       -7.5 / 1e-6, "x+", 0)
        _, d, _ = fe.simulate(b, p, duration=0.01, dt=1 / 512, sensors=[(7.5, -1.4), (7.5, 1.4)],
                              displacement=True, run_in=0.0)
        res.append(d[:, 0])
    np.testing.assert_allclose(res[0], res[1], rtol=6e-2)
    assert abs(res[0][0]) < abs(res[1][0])


def _oma():
    pytest.importorskip("oma")
    import oma.sim as osim

    return osim


def test_moving_force_agrees_with_oma_sim():
    osim = _oma()
    EI, v = 2.87e9, 27.78
    ob = osim.BridgeModel.from_beam(L, EI, M_BEAM, 0.02, max_frequency=400.0)
    train = osim.Train("one", (osim.MovingForce((0.0,), (100e3,)),))
    pm = osim.PassageModel(ob, train, v, t_entry=0.05)
    sim = osim.simulate(pm, fs=4096.0, duration=0.05 + L / v + 0.5, sensors=[("m", L / 2, 0.0)],
                        quantity="displacement", dt=1 / 4096)
    w_oma = np.asarray(sim.record.data)[0]
    _, w_fe, _ = _midspan(_beam(EI, 0.02), [fe.moving_forces([0.0], [100e3])], v, tail=0.5)
    assert -w_fe.min() == pytest.approx(-w_oma.min(), rel=1e-2)
    n = min(w_fe.size, w_oma.size)
    assert np.abs(w_fe[:n] - w_oma[:n]).max() < 0.01 * np.abs(w_oma).max()


def test_sprung_mass_agrees_with_oma_sim():
    osim = _oma()
    from oma.sim.vehicles import AxleSingleOscillator

    EI, v = 8.323e9, 100 / 3.6
    ob = osim.BridgeModel.from_beam(L, EI, M_BEAM, 0.0, n_modes=20)
    train = osim.Train("sm", (AxleSingleOscillator(0.0, 5750.0, 1595e3, 0.0),))
    pm = osim.PassageModel(ob, train, v, t_entry=0.05, vehicle_model="full")
    sim = osim.simulate(pm, fs=4096.0, duration=0.05 + L / v, sensors=[("m", L / 2, 0.0)],
                        quantity="displacement", dt=1 / 4096, check_dt=False)
    w_oma = np.asarray(sim.record.data)[0]
    _, w_fe, _ = _midspan(_beam(EI, 0.0), [fe.single_oscillator(0.0, 5750.0, 1595e3, 0.0)], v)
    assert -w_fe.min() == pytest.approx(-w_oma.min(), rel=1e-2)


def test_per_mode_stiffness_change_moves_only_the_chosen_modes():
    br = fe.Bridge(spans=(15.0,), EI_s=8.75557073e9, EI_a=8.89846205e7, GJ=5.06092327e8,
                   frequency_scale=((0, 0.94), (1, 0.87)))
    st = fe.build_structure(br, 0)
    md = fe._modal_terms(st)
    K = st.K.toarray() + (md["B"] * md["dk"]) @ md["B"].T
    import scipy.linalg as sla

    w2 = sla.eigh(K, st.M.toarray(), eigvals_only=True, subset_by_index=(0, 5))
    f = np.sqrt(w2) / (2 * np.pi)
    want = np.sort(md["f"][:6] * np.array([0.94, 0.87, 1, 1, 1, 1]))
    np.testing.assert_allclose(f, want, rtol=1e-6)


def test_fra_profile_rms():
    """FRA class 4 over 0.5-80 m: the sampled RMS (1 km) matches the PSD integral within 10 %."""
    x = np.linspace(0, 1000, 10001)
    r = fe.fra_profile(x, 7, 4)
    om = np.linspace(2 * np.pi / 80, 2 * np.pi / 0.5, 200000)
    S = 0.25 * 0.5376 * 0.8245 ** 2 / (om ** 2 * (om ** 2 + 0.8245 ** 2)) * 1e-4
    want = np.sqrt(np.trapezoid(S, om))
    assert np.std(r) == pytest.approx(want, rel=0.1)
