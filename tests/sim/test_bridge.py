"""BridgeModel: analytical beam, sine-series fit of identified shapes, modal masses, changes."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from oma.core import ModalSet
from oma.sim import BridgeModel, en1991_cutoff


def test_beam_frequencies_and_en1991_cutoff():
    b = BridgeModel.from_beam(25.0, 2.87e9, 2303.0, 0.02)
    assert_allclose(b.frequency_hz, [2.8057, 11.2226, 25.2509], rtol=1e-4)
    assert en1991_cutoff(b.frequency_hz) == 30.0
    assert_allclose(b.modal_mass, 2303.0 * 25.0 / 2)
    # a stiff short span: the cut-off is 1.5 f1 or f3
    s = BridgeModel.from_beam(10.0, 5e10, 10000.0, 0.02)
    f1 = s.frequency_hz[0]
    assert f1 > 20
    assert s.max_frequency <= max(30.0, 1.5 * f1, 9 * f1) + 1e-9
    assert s.n_modes == 3
    assert BridgeModel.from_beam(25.0, 2.87e9, 2303.0, 0.02, max_frequency=12.0).n_modes == 2
    assert BridgeModel.from_beam(25.0, 2.87e9, 2303.0, 0.02, n_modes=7).n_modes == 7


def test_shapes_and_derivatives():
    b = BridgeModel.from_beam(20.0, 1e9, 1000.0, 0.0, n_modes=3)
    x = np.array([0.0, 5.0, 10.0, 20.0, 25.0, -1.0])
    phi = b.shape(x)
    assert_allclose(phi[:4, 0], np.sin(np.pi * x[:4] / 20))
    assert_allclose(phi[4:], 0.0)  # off the span
    d1 = b.shape(5.0, derivative=1)[0]
    assert_allclose(d1, np.arange(1, 4) * np.pi / 20 * np.cos(np.arange(1, 4) * np.pi * 5 / 20))
    d2 = b.shape(5.0, derivative=2)[0]
    assert_allclose(d2, -(np.arange(1, 4) * np.pi / 20) ** 2 * np.sin(np.arange(1, 4) * np.pi / 4))
    assert_allclose(b.shape_max, 1.0, rtol=1e-6)
    assert_allclose(b.output_matrix([[10.0, 0.0], [5.0, np.nan]]), b.shape([10.0, 5.0]))


def _modal_set(L=15.0, with_torsion=True, xs=(2.5, 5.0, 7.5, 10.0, 12.5)):
    xs = np.asarray(xs, float)
    pos, chans = [], []
    for side, y in (("L", 1.4), ("R", -1.4)):
        for i, x in enumerate(xs):
            chans.append(f"{side}{i}")
            pos.append((x, y, 0.0))
    pos = np.array(pos)
    shapes = [np.sin(np.pi * pos[:, 0] / L) * 0.3,           # bending 1 (arbitrary scale)
              -np.sin(2 * np.pi * pos[:, 0] / L) * 2.0]      # bending 2
    f = [5.0, 19.0]
    if with_torsion:
        shapes.insert(1, np.sin(np.pi * pos[:, 0] / L) * pos[:, 1] / 1.4 * (1 + 0.3j))
        f.insert(1, 9.0)
    S = np.array(shapes).T.astype(complex)
    return ModalSet(f, [0.01] * len(f), S, chans, pos, ["z"] * len(chans))


def test_from_modal_set_recovers_bending_and_torsion():
    ms = _modal_set()
    b = BridgeModel.from_modal_set(ms, 15.0, mass_per_length=12000.0,
                                   decks=(("A", 1.4), ("B", -1.4)))
    assert b.n_modes == 3
    assert_allclose(b.frequency_hz, [5.0, 9.0, 19.0])
    x = np.linspace(0, 15, 31)
    # unit-max normalisation, sign of the largest value positive
    assert_allclose(b.shape(x, 0.0)[:, 0], np.sin(np.pi * x / 15), atol=1e-6)
    # torsion: equal maxima at both edges, the tie goes to y_min
    assert_allclose(b.shape(x, -1.4)[:, 1], np.sin(np.pi * x / 15), atol=1e-6)
    assert_allclose(b.shape(x, 1.4)[:, 1], -np.sin(np.pi * x / 15), atol=1e-6)
    assert_allclose(np.abs(b.shape(x, 0.0)[:, 2]), np.abs(np.sin(2 * np.pi * x / 15)), atol=1e-6)
    assert_allclose(b.shape(x, 0.0)[:, 1], 0.0, atol=1e-9)
    # modal masses: m L / 2 for bending, m L / 2 * W^2/12 / 1.4^2 = m L / 6 for torsion (uniform width)
    assert_allclose(b.modal_mass, [12000 * 7.5, 12000 * 7.5 / 3, 12000 * 7.5], rtol=1e-6)
    assert_allclose(b.shape_max, 1.0, rtol=1e-4)


def test_few_sensors_warn_and_cannot_interpolate_raises():
    ms = _modal_set(with_torsion=False, xs=(5.0,))
    with pytest.warns(UserWarning, match="only 1 distinct sensor position"):
        BridgeModel.from_modal_set(ms, 15.0, mass_per_length=1e4)
    # a sensor on the node of the second mode cannot see it
    with pytest.warns(UserWarning), pytest.raises(ValueError, match=r"mode 2 \(19.000 Hz\) cannot"):
        BridgeModel.from_modal_set(_modal_set(with_torsion=False, xs=(7.5,)), 15.0,
                                   mass_per_length=1e4)
    ms0 = _modal_set(with_torsion=False, xs=(0.0, 15.0))
    with pytest.raises(ValueError, match="every vertical sensor sits on a support"):
        BridgeModel.from_modal_set(ms0, 15.0, mass_per_length=1e4)
    far = _modal_set(with_torsion=False, xs=(5.0, 16.0))
    with pytest.raises(ValueError, match="lies outside the span"):
        BridgeModel.from_modal_set(far, 15.0, mass_per_length=1e4)
    with pytest.raises(ValueError, match="no modal masses: give mass_per_length"):
        BridgeModel.from_modal_set(_modal_set(), 15.0)
    with pytest.raises(ValueError, match="no mode of the modal set lies below"):
        BridgeModel.from_modal_set(_modal_set(), 15.0, mass_per_length=1e4, max_frequency=1.0)


def test_three_sensors_fit_the_first_two_modes_exactly():
    ms = _modal_set(with_torsion=False, xs=(3.75, 7.5, 11.25))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = BridgeModel.from_modal_set(ms, 15.0, mass_per_length=1e4)
    x = np.linspace(0, 15, 61)
    assert_allclose(b.shape(x)[:, 0], np.sin(np.pi * x / 15), atol=1e-5)


def test_changes_for_effects():
    b = BridgeModel.from_beam(25.0, 2.87e9, 2303.0, 0.02)
    soft = b.with_frequencies(0.95)
    assert_allclose(soft.frequency_hz, 0.95 * b.frequency_hz)
    assert_allclose(b.with_frequencies([2.7, 11.0, 25.0]).frequency_hz, [2.7, 11.0, 25.0])
    assert_allclose(b.with_damping(0.03).damping_ratio, 0.03)
    with pytest.raises(ValueError, match="give one value per mode"):
        b.with_damping([0.01, 0.02])
    with pytest.raises(ValueError, match="a ratio, not percent"):
        b.with_damping(2.0)
    with pytest.raises(ValueError, match="shape vanishes on the deck"):
        b.with_mode(7.0, 0.015, transverse=(0.0, 1.0))  # torsion on a deck of zero width
    wide = b.with_modes(width=(-2.0, 2.0))
    added = wide.with_mode(7.0, 0.015, transverse=(0.0, 1.0))
    assert added.n_modes == 4 and added.frequency_hz[1] == 7.0
    assert_allclose(added.shape(12.5, 2.0)[0, 1], 1.0)  # as given, scaled to unit max
    assert_allclose(added.modal_mass[1], 2303.0 * 12.5 / 3)
    bent = b.with_mode(40.0, 0.02, sine_term=4)
    assert_allclose(bent.modal_mass[-1], 2303.0 * 12.5)
    assert_allclose(bent.shape(6.25)[0, -1], 0.0, atol=1e-12)
    replaced = b.with_mode(3.0, 0.05, index=0)
    assert replaced.frequency_hz[0] == 3.0 and replaced.n_modes == 3
    assert b.select([0, 2]).n_modes == 2
    with pytest.raises(ValueError, match="unknown field"):
        b.with_modes(stiffness=1.0)
    with pytest.raises(ValueError, match="outside the span"):
        b.output_matrix([[26.0, 0.0]])
    with pytest.raises(ValueError, match="deck='C' is not a deck"):
        b.deck_y("C")


def test_chain_of_simply_supported_spans():
    from oma.sim import PassageModel, simulate
    from oma.sim.vehicles import MovingForce, Train

    chain = BridgeModel.from_beam(40.0, 2.87e9, 2303.0, 0.02, spans=(25.0, 15.0), n_modes=6)
    assert chain.spans == (25.0, 15.0)
    assert_allclose(chain.span_starts, [0.0, 25.0])
    one = BridgeModel.from_beam(25.0, 2.87e9, 2303.0, 0.02, n_modes=4)
    short = BridgeModel.from_beam(15.0, 2.87e9, 2303.0, 0.02, n_modes=2)
    assert_allclose(np.sort(chain.frequency_hz),
                    np.sort(np.r_[one.frequency_hz, short.frequency_hz])[:6])
    # each mode lives on its span
    phi = chain.shape(np.array([12.5, 32.5]))
    assert np.all((phi[0] == 0) | (chain.span_index == 0))
    assert np.all((phi[1] == 0) | (chain.span_index == 1))
    # a force crossing the chain: span 1 sees Fryba's case, span 2 the same later
    tr = Train("P", (MovingForce((0.0,), (100e3,)),))
    v = 27.78
    res = simulate(PassageModel(chain, tr, v), fs=1000.0, duration=2.5,
                   sensors=[("m1", 12.5, 0.0), ("m2", 32.5, 0.0)], quantity="displacement")
    r1 = simulate(PassageModel(one, tr, v), fs=1000.0, duration=2.5, sensors=[("m", 12.5, 0.0)],
                  quantity="displacement")
    r2 = simulate(PassageModel(short, tr, v, t_entry=25.0 / v), fs=1000.0, duration=2.5,
                  sensors=[("m", 7.5, 0.0)], quantity="displacement")
    assert_allclose(res.record["m1"], r1.record["m"], atol=1e-3 * np.abs(r1.record.data).max())
    assert_allclose(res.record["m2"], r2.record["m"], atol=2e-2 * np.abs(r2.record.data).max())
    # identified modes on two spans
    pos = np.array([(x, 0.0, 0.0) for x in (6.25, 12.5, 18.75, 28.75, 32.5, 36.25)])
    S = np.zeros((6, 2))
    S[:3, 0] = np.sin(np.pi * pos[:3, 0] / 25.0)
    S[3:, 1] = np.sin(np.pi * (pos[3:, 0] - 25.0) / 15.0)
    ms = ModalSet([2.8, 7.8], [0.02, 0.02], S.astype(complex), [f"s{i}" for i in range(6)], pos,
                  ["z"] * 6)
    b = BridgeModel.from_modal_set(ms, 40.0, mass_per_length=2303.0, spans=(25.0, 15.0))
    assert b.span_index.tolist() == [0, 1]
    assert_allclose(b.modal_mass, [2303 * 12.5, 2303 * 7.5], rtol=1e-6)
    assert_allclose(b.shape(np.array([12.5, 32.5])), [[1.0, 0.0], [0.0, 1.0]], atol=1e-6)


def test_a_mode_the_sensors_alias_onto_a_lower_one_is_left_out():
    """Sensors at the quarter points see sin(5 pi x/L) as -sin(3 pi x/L): the fifth torsion
    mode would get the third one's shape twice over (two modes cannot share a shape), so it
    is left out with a warning naming both; resolvable modes all stay."""
    L = 15.0
    xs = np.array([3.75, 7.5, 11.25])
    pos = np.array([(x, y, 0.0) for y in (-1.4, 1.4) for x in xs])
    chans = [f"{d}{i}" for d in "AB" for i in range(3)]
    tors = lambda k: np.sin(k * np.pi * pos[:, 0] / L) * pos[:, 1] / 1.4
    bend = lambda k: np.sin(k * np.pi * pos[:, 0] / L)
    shapes = np.array([bend(1), tors(1), tors(2), bend(2), tors(3), tors(5)]).T
    f = [6.0, 8.6, 17.5, 23.8, 27.2, 49.8]
    ms = ModalSet(f, [0.015] * 6, shapes.astype(complex), chans, pos, ["z"] * 6)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        b = BridgeModel.from_modal_set(ms, L, mass_per_length=12000.0,
                                       decks=(("A", -1.4), ("B", 1.4)))
    msgs = [str(w.message) for w in got if "aliasing" in str(w.message)]
    assert len(msgs) == 1 and "mode 6 (49.800 Hz)" in msgs[0] and "mode 5 (27.200 Hz)" in msgs[0]
    assert_allclose(b.frequency_hz, f[:5])
    # the kept torsion 3 shape is still (mostly) the third sine
    x = np.linspace(0.5, L - 0.5, 29)
    v, t = b.shape(x, 1.4)[:, 4], np.sin(3 * np.pi * x / L)
    assert (v @ t) ** 2 / ((v @ v) * (t @ t)) > 0.95
