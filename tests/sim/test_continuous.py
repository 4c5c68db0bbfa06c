"""Girders continuous over intermediate supports: closed forms, an independent FE check,
identified shapes along the whole girder, and the static response under a parked load."""

import math

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from oma.core import ModalSet
from oma.sim import BridgeModel, Parked, PassageModel, simulate
from oma.sim.bridge import continuous_beam_modes
from oma.sim.vehicles import MovingForce, Train

EI, M = 1.0e10, 1.0e4


def _ss_f1(L):
    return math.pi / (2 * L * L) * math.sqrt(EI / M)


def _fe_modes(spans, n_el_per_m=4, n_modes=6):
    """Independent check: Hermite beam elements, vertical DOFs fixed at every support."""
    spans = np.asarray(spans, float)
    L = spans.sum()
    n_el = int(round(L * n_el_per_m))
    h = L / n_el
    nd = 2 * (n_el + 1)
    K = np.zeros((nd, nd))
    Mm = np.zeros((nd, nd))
    ke = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                 [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = M * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                 [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    for e in range(n_el):
        idx = slice(2 * e, 2 * e + 4)
        K[idx, idx] += ke
        Mm[idx, idx] += me
    supports = np.concatenate([[0.0], np.cumsum(spans)])
    fixed = [2 * int(round(x / h)) for x in supports]
    free = np.setdiff1d(np.arange(nd), fixed)
    w, V = scipy.linalg.eigh(K[np.ix_(free, free)], Mm[np.ix_(free, free)])
    f = np.sqrt(w[:n_modes]) / (2 * np.pi)
    full = np.zeros((nd, n_modes))
    full[free] = V[:, :n_modes]
    x = np.linspace(0, L, n_el + 1)
    return f, x, full[0::2]


def test_two_equal_spans_closed_form():
    """First mode = the simply supported span's f1; second = clamped-pinned, (3.9266/pi)^2 f1."""
    b = BridgeModel.from_beam(40.0, EI, M, 0.02, spans=(20.0, 20.0), continuous=True, n_modes=4)
    f1 = _ss_f1(20.0)
    assert b.frequency_hz[0] == pytest.approx(f1, rel=5e-3)
    assert b.frequency_hz[1] == pytest.approx((3.926602 / math.pi) ** 2 * f1, rel=5e-3)
    assert b.frequency_hz[1] / f1 == pytest.approx(1.5622, abs=5e-3)
    # the third and fourth pair up again: 4 f1 and (7.0686/pi)^2 f1
    assert b.frequency_hz[2] == pytest.approx(4 * f1, rel=5e-3)
    assert b.frequency_hz[3] == pytest.approx((7.068583 / math.pi) ** 2 * f1, rel=5e-3)
    # a chain of simply supported spans is not the continuous girder
    chain = BridgeModel.from_beam(40.0, EI, M, 0.02, spans=(20.0, 20.0), n_modes=4)
    assert chain.frequency_hz[1] == pytest.approx(f1, rel=1e-9)


def test_three_spans_against_an_independent_fe_model():
    spans = (15.0, 18.0, 15.0)
    b = BridgeModel.from_beam(48.0, EI, M, 0.02, spans=spans, continuous=True, n_modes=6)
    f_fe, x, phi_fe = _fe_modes(spans)
    assert_allclose(b.frequency_hz, f_fe, rtol=5e-3)
    phi = b.shape(x)
    for j in range(6):
        mac = (phi[:, j] @ phi_fe[:, j]) ** 2 / ((phi[:, j] @ phi[:, j]) * (phi_fe[:, j] @ phi_fe[:, j]))
        assert mac > 0.999
    # zero at every support, unit max, modal mass of the unit-max shape
    assert np.abs(b.shape(b.support_x)).max() < 1e-3
    assert_allclose(b.shape_max, 1.0, rtol=1e-3)
    assert_allclose(b.modal_mass, M * np.trapezoid(phi ** 2, x, axis=0), rtol=2e-3)
    assert b.continuous and b.spans == spans
    assert "continuous over 3 spans" in repr(b)
    assert b.description.startswith("a girder continuous over 3 spans (15 + 18 + 15 m); 6 modes of "
                                    "an analytical beam")


def test_ritz_converges_to_the_closed_form():
    lam, A = continuous_beam_modes((10.0, 10.0), 2, n_ritz=400)
    assert math.sqrt(lam[1] / lam[0]) == pytest.approx((3.926602 / math.pi) ** 2, rel=1e-5)
    with pytest.raises(ValueError, match="n_modes"):
        continuous_beam_modes((10.0, 10.0), 0)


def test_default_modes_follow_the_en1991_cutoff():
    b = BridgeModel.from_beam(48.0, EI, M, 0.02, spans=(15.0, 18.0, 15.0), continuous=True)
    assert b.frequency_hz.max() <= max(30.0, 1.5 * b.frequency_hz[0], b.frequency_hz[2]) + 1e-9
    assert b.n_modes >= 3
    b12 = BridgeModel.from_beam(48.0, EI, M, 0.02, spans=(15.0, 18.0, 15.0), continuous=True,
                                max_frequency=12.0)
    assert b12.frequency_hz.max() <= 12.0 and b12.n_modes == np.sum(b.frequency_hz <= 12.0)


def test_identified_shapes_are_interpolated_along_the_whole_girder():
    spans = (15.0, 18.0, 15.0)
    beam = BridgeModel.from_beam(48.0, EI, M, 0.02, spans=spans, continuous=True, n_modes=4)
    xs = np.array([5.0, 10.0, 20.0, 24.0, 29.0, 38.0, 43.0, 7.5])  # sensors on every span
    S = beam.shape(xs)
    pos = np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])
    ms = ModalSet(beam.frequency_hz, beam.damping_ratio, S.astype(complex),
                  [f"s{i}" for i in range(xs.size)], pos, ["z"] * xs.size)
    b = BridgeModel.from_modal_set(ms, 48.0, mass_per_length=M, spans=spans, continuous=True)
    assert b.continuous
    assert_allclose(b.frequency_hz, beam.frequency_hz)
    xq = np.linspace(0, 48, 241)
    # (an antisymmetric mode's two equal peaks leave its sign to the fit)
    sign = np.sign(np.sum(b.shape(xq) * beam.shape(xq), axis=0))
    assert_allclose(b.shape(xq) * sign, beam.shape(xq), atol=2e-2)
    assert_allclose(b.modal_mass, beam.modal_mass, rtol=2e-2)
    # the same sensors as a chain of simply supported spans cannot hold the girder's modes
    with pytest.warns(UserWarning, match="continuous"):
        BridgeModel.from_modal_set(ms, 48.0, mass_per_length=M, spans=spans)
    # a sensor off the girder is an error naming it
    bad = ModalSet(beam.frequency_hz, beam.damping_ratio,
                   np.vstack([S, S[:1]]).astype(complex), [f"s{i}" for i in range(xs.size)] + ["far"],
                   np.vstack([pos, [[50.0, 0.0, 0.0]]]), ["z"] * (xs.size + 1))
    with pytest.raises(ValueError, match="'far' at x=50"):
        BridgeModel.from_modal_set(bad, 48.0, mass_per_length=M, spans=spans, continuous=True)


def test_parked_load_on_a_two_span_girder_gives_the_static_deflection():
    """Load P at the middle of span 1 of two equal spans: w = 23 P L^3 / (1536 EI) under it."""
    L, P = 20.0, 1.0e5
    b = BridgeModel.from_beam(2 * L, EI, M, 0.02, spans=(L, L), continuous=True, n_modes=40)
    force = Train("P", (MovingForce((0.0,), (P,)),))
    res = simulate(PassageModel(b, force, Parked(L / 2)), fs=100.0, duration=0.2,
                   sensors=[("under", L / 2, 0.0), ("other", 1.5 * L, 0.0)], quantity="displacement")
    assert res.record.data[0, -1] == pytest.approx(-23 * P * L ** 3 / (1536 * EI), rel=1e-2)
    # the unloaded span lifts under the support moment 3 P L / 32: w(3L/2) = M L^2 / (16 EI)
    m_sup = 3 * P * L / 32
    assert res.record.data[1, -1] == pytest.approx(m_sup * L ** 2 / (16 * EI), rel=2e-2)


def test_three_sensor_positions_keep_the_girders_own_shapes_bending_and_torsion():
    """Two spans 12 + 15 m, sensors at x = 6, 9, 19.5 m on both deck lines: with so few
    positions a minimum-curvature interpolant turns the higher modes into the smoothest
    curve through three points; taking each mode as the girder's own (bending or torsion,
    in frequency order) keeps them."""
    sp = (12.0, 15.0)
    decks = (("A", -1.4), ("B", 1.4))
    lam, A = continuous_beam_modes(sp, 3)
    truth = BridgeModel.from_beam(27.0, EI, 1.2e4, 0.02, spans=sp, continuous=True, n_modes=3,
                                  decks=decks)
    for j, f in enumerate((8.7, 11.0)):  # two torsion modes with the girder's shapes along x
        truth = truth.with_mode(f, 0.02, coefficients=A[j], transverse=(0.0, 1 / 1.4),
                                modal_mass=3e4)
    xs = np.array([6.0, 9.0, 19.5] * 2)
    ys = np.array([-1.4] * 3 + [1.4] * 3)
    rng = np.random.default_rng(4)
    S = truth.shape(xs, ys) + 0.01 * rng.standard_normal((6, truth.n_modes))
    ms = ModalSet(truth.frequency_hz, truth.damping_ratio, S.astype(complex),
                  [f"s{i}" for i in range(6)], np.column_stack([xs, ys, 0 * xs]), ["z"] * 6)
    with pytest.warns(UserWarning, match="3 distinct sensor position"):
        b = BridgeModel.from_modal_set(ms, 27.0, mass_per_length=1.2e4, spans=sp, continuous=True,
                                       decks=decks)
    xq = np.linspace(0, 27, 271)
    for y in (-1.4, 1.4):
        P, Q = b.shape(xq, y), truth.shape(xq, y)
        mac = np.sum(P * Q, axis=0) ** 2 / (np.sum(P * P, axis=0) * np.sum(Q * Q, axis=0))
        assert np.all(mac > 0.99), mac
    bend = [0, 3, 4]  # 7.4, 13.4, 28.5 Hz
    assert_allclose(b.modal_mass[bend], truth.modal_mass[bend], rtol=0.03)
