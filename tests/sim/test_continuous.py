"""Girders continuous over intermediate supports: closed forms, an independent FE check,
identified shapes along the whole girder, and the static response under a parked load."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq
from numpy.testing import assert_allclose

from oma.core import ModalSet
from oma.sim import BridgeModel, Parked, PassageModel, simulate
from oma.sim.bridge import continuous_beam_modes, fit_tension
from oma.sim.vehicles import MovingForce, Train

EI, M = 1.0e10, 1.0e4


def _ss_f1(L):
    return math.pi / (2 * L * L) * math.sqrt(EI / M)


def _fe_modes(spans, n_el_per_m=4, n_modes=6, tension=0.0):
    """Independent check: Hermite beam elements, vertical DOFs fixed at every support;
    ``tension`` r (1/m^2) adds the geometric stiffness ``r EI integral w'^2``."""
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
    kg = tension * EI / (30 * h) * np.array([[36, 3 * h, -36, 3 * h], [3 * h, 4 * h * h, -3 * h, -h * h],
                                             [-36, -3 * h, 36, -3 * h], [3 * h, -h * h, -3 * h, 4 * h * h]])
    for e in range(n_el):
        idx = slice(2 * e, 2 * e + 4)
        K[idx, idx] += ke + kg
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



def _sensed(truth, seed):
    """The modes of ``truth`` seen by sensors at x = 6, 9, 19.5 m on both deck lines, with
    1 % noise on the shapes (seeded)."""
    xs = np.array([6.0, 9.0, 19.5] * 2)
    ys = np.array([-1.4] * 3 + [1.4] * 3)
    rng = np.random.default_rng(seed)
    S = truth.shape(xs, ys) + 0.01 * rng.standard_normal((6, truth.n_modes))
    return ModalSet(truth.frequency_hz, truth.damping_ratio, S.astype(complex),
                    [f"s{i}" for i in range(6)], np.column_stack([xs, ys, 0 * xs]), ["z"] * 6)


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
    # two torsion modes with the pure-bending girder's shapes along x, at the frequencies such
    # a girder has (8.7 Hz and 8.7 sqrt(lam2 / lam1) Hz)
    for j, f in enumerate((8.7, 8.7 * math.sqrt(lam[1] / lam[0]))):
        truth = truth.with_mode(f, 0.02, coefficients=A[j], transverse=(0.0, 1 / 1.4),
                                modal_mass=3e4)
    ms = _sensed(truth, seed=4)
    with pytest.warns(UserWarning, match="3 distinct sensor position"):
        b = BridgeModel.from_modal_set(ms, 27.0, mass_per_length=1.2e4, spans=sp, continuous=True,
                                       decks=decks)
    xq = np.linspace(0, 27, 271)
    for y in (-1.4, 1.4):
        P, Q = b.shape(xq, y), truth.shape(xq, y)
        mac = np.sum(P * Q, axis=0) ** 2 / (np.sum(P * P, axis=0) * np.sum(Q * Q, axis=0))
        assert np.all(mac > 0.99), mac
    bend = [0, 2, 4]  # 7.4, 13.4, 28.5 Hz
    assert_allclose(b.modal_mass[bend], truth.modal_mass[bend], rtol=0.03)
    assert b.meta["tension"][0] < 1e-3 and b.meta["tension"][1] < 1e-3


# ------------------------------------------------------------------ girders under tension
def _two_span_roots(r, l1, l2, n):
    """The frequency equation of two spans under tension r, poles cleared:
    ``p (coth p l1 + coth p l2) sin q l1 sin q l2 - q sin q (l1 + l2) = 0`` with
    ``p^2 = q^2 + r``; returns ``lam = p^2 q^2`` of the lowest n roots."""
    def g(q):
        p = math.sqrt(q * q + r)
        return (p * (1 / math.tanh(p * l1) + 1 / math.tanh(p * l2)) * math.sin(q * l1)
                * math.sin(q * l2) - q * math.sin(q * (l1 + l2)))
    qs = np.linspace(1e-3, 1.5, 30001)
    v = np.array([g(q) for q in qs])
    roots = [brentq(g, a, b, xtol=1e-14) for a, b, va, vb in zip(qs[:-1], qs[1:], v[:-1], v[1:])
             if va * vb < 0]
    return np.array([(q * q + r) * q * q for q in roots[:n]])


@pytest.mark.parametrize("r", [0.0, 0.05, 2.9])
def test_two_unequal_spans_under_tension_against_the_frequency_equation(r):
    lam = continuous_beam_modes((12.0, 15.0), 6, tension=r)[0]
    assert_allclose(np.sqrt(lam), np.sqrt(_two_span_roots(r, 12.0, 15.0, 6)), rtol=3e-5)


def test_two_equal_spans_under_tension_closed_forms():
    """Antisymmetric mode: the simply supported span, lam = k^4 + r k^2; symmetric mode:
    the pinned-clamped span, tan(q l) / q = tanh(p l) / p."""
    r, l = 0.8, 10.0
    lam = continuous_beam_modes((l, l), 2, tension=r, n_ritz=400)[0]
    k = math.pi / l
    assert lam[0] == pytest.approx(k ** 4 + r * k * k, rel=1e-6)

    def h(q):
        p = math.sqrt(q * q + r)
        return math.tan(q * l) / q - math.tanh(p * l) / p
    q = brentq(h, 1.0001 * math.pi / l, 1.4999 * math.pi / l)
    assert lam[1] == pytest.approx((q * q + r) * q * q, rel=2e-5)
    # the string limit: the two spans vibrate on their own, the symmetric mode joins the
    # antisymmetric one
    lam_s = continuous_beam_modes((l, l), 2, tension=400.0)[0]
    assert math.sqrt(lam_s[1] / lam_s[0]) == pytest.approx(1.0, abs=0.01)


def test_three_spans_under_tension_against_the_independent_fe_model():
    spans, r = (15.0, 18.0, 15.0), 1.5
    lam, A = continuous_beam_modes(spans, 6, tension=r)
    f = np.sqrt(lam * EI / M) / (2 * np.pi)
    f_fe, x, phi_fe = _fe_modes(spans, tension=r)
    assert_allclose(f, f_fe, rtol=5e-3)
    b = BridgeModel(48.0, f, 0.02, M * 48.0 / 2 * np.sum(A ** 2, axis=1), A, np.tile([1.0, 0.0], (6, 1)),
                    spans=spans, continuous=True)
    phi = b.shape(x)
    mac = np.sum(phi * phi_fe, axis=0) ** 2 / (np.sum(phi ** 2, axis=0) * np.sum(phi_fe ** 2, axis=0))
    assert np.all(mac > 0.999), mac
    assert np.abs(b.shape(b.support_x)).max() < 1e-3
    with pytest.raises(ValueError, match="tension"):
        continuous_beam_modes(spans, 2, tension=-1.0)


def test_fit_tension_recovers_the_tension_from_the_frequency_ratios():
    sp = (12.0, 15.0)
    for r in (0.3, 2.9, 20.0):
        lam = continuous_beam_modes(sp, 6, tension=r)[0]
        f = 4.0 * np.sqrt(lam)
        got, rms = fit_tension(sp, f)
        assert got == pytest.approx(r, rel=1e-2)
        assert rms < 1e-4
        # two modes fix it as well
        assert fit_tension(sp, f[:2])[0] == pytest.approx(r, rel=1e-2)
        # a mode the identification missed is skipped, not matched to the wrong girder mode
        for drop in (0, 1, 3):
            assert fit_tension(sp, np.delete(f, drop))[0] == pytest.approx(r, rel=1e-2)
    lam = continuous_beam_modes(sp, 5)[0]
    assert fit_tension(sp, 3.0 * np.sqrt(lam))[0] < 1e-3     # pure bending
    # frequencies that no uniform girder has: the pure-bending basis, with its misfit
    r, rms = fit_tension(sp, [5.0, 5.5, 16.0, 17.0, 40.0])
    assert r == 0.0 and rms > 0.03
    assert fit_tension(sp, [5.0])[0] == 0.0
    assert fit_tension((27.0,), [5.0, 20.0])[0] == 0.0


def _two_line_girder(r_t=2.9):
    """Bending (no tension) and torsion (tension ``r_t``, the St Venant stiffness of a
    girder on two deck lines) of the 12 + 15 m girder, each family at its own frequencies."""
    sp = (12.0, 15.0)
    decks = (("A", -1.4), ("B", 1.4))
    m = 1.2e4
    lam_b, A_b = continuous_beam_modes(sp, 3)
    lam_t, A_t = continuous_beam_modes(sp, 5, tension=r_t)
    f_b = 6.9 * np.sqrt(lam_b / lam_b[0])
    f_t = 8.7 * np.sqrt(lam_t / lam_t[0])
    nt = max(A_b.shape[1], A_t.shape[1])
    A = np.vstack([np.pad(A_b, ((0, 0), (0, nt - A_b.shape[1]))),
                   np.pad(A_t, ((0, 0), (0, nt - A_t.shape[1])))])
    B = np.vstack([np.tile([1.0, 0.0], (3, 1)), np.tile([0.0, 1 / 1.4], (5, 1))])
    f = np.concatenate([f_b, f_t])
    mm = m * 27.0 / 2 * np.sum(A ** 2, axis=1) * np.array([1.0] * 3 + [1 / 3] * 5)
    order = np.argsort(f)
    return BridgeModel(27.0, f[order], 0.02, mm[order], A[order], B[order], decks=decks,
                       width=(-1.4, 1.4), mass_per_length=m, spans=sp, continuous=True)


def test_torsion_of_a_two_line_girder_keeps_each_span_twisting_on_its_own():
    """Sensors at x = 6, 9, 19.5 m on both lines of a 12 + 15 m girder whose torsion modes
    are nearly those of each span alone: the torsion basis under the tension fitted to the
    torsion frequencies keeps them (the pure-bending basis spreads them over both spans)."""
    truth = _two_line_girder()
    ms = _sensed(truth, seed=7)
    kw = dict(mass_per_length=1.2e4, spans=(12.0, 15.0), continuous=True,
              decks=(("A", -1.4), ("B", 1.4)))
    xq = np.linspace(0, 27, 271)

    def macs(b):
        out = []
        for y in (-1.4, 1.4):
            P, Q = b.shape(xq, y), truth.shape(xq, y)
            out.append(np.sum(P * Q, axis=0) ** 2 / (np.sum(P * P, axis=0) * np.sum(Q * Q, axis=0)))
        return np.min(out, axis=0)

    with pytest.warns(UserWarning, match="3 distinct sensor position"):
        b = BridgeModel.from_modal_set(ms, 27.0, **kw)
    assert b.meta["tension"][0] < 0.05
    assert b.meta["tension"][1] == pytest.approx(2.9, rel=0.05)
    assert np.all(macs(b) > 0.99), macs(b)
    assert_allclose(b.modal_mass, truth.modal_mass, rtol=0.05)
    # the share of each torsion mode on the span it does not twist: as in the truth
    tors = np.flatnonzero(truth.transverse[:, 1] != 0)
    for j in tors:
        for lo, hi in ((0, 12), (12, 27)):
            on = (xq >= lo) & (xq <= hi)
            assert np.abs(b.shape(xq[on], 1.4)[:, j]).max() == pytest.approx(
                np.abs(truth.shape(xq[on], 1.4)[:, j]).max(), abs=0.05)
    # the pure-bending basis for every mode does not keep them
    with pytest.warns(UserWarning):
        b0 = BridgeModel.from_modal_set(ms, 27.0, tension=0.0, **kw)
    assert macs(b0)[tors].min() < 0.97
    with pytest.raises(ValueError, match="tension"):
        BridgeModel.from_modal_set(ms, 27.0, tension=(1.0, 2.0, 3.0), **kw)


# ------------------------------------------------------- the independent FE two-span girder
_HIDDEN = Path(__file__).resolve().parents[2] / "sample_records" / "hidden"


def _load(name):
    path = _HIDDEN / f"{name}.py"
    if not path.exists():
        pytest.skip(f"{path.name} of the sample campaigns is not in this checkout")
    spec = importlib.util.spec_from_file_location(f"_oma_test_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_fe_two_span_girder_modes_at_six_sensors_give_its_shapes_along_the_girder():
    """The finite-element girder of the two-span campaign (12 + 15 m, two deck lines with
    in-phase bending EI_s, anti-phase bending EI_a and St Venant torsion GJ): its modes
    below 60 Hz read at the six sensors (x = 6, 9, 19.5 m on both lines) give back its
    shapes along the whole girder; the torsion basis carries r = GJ / (b^2 EI_a)."""
    fe = _load("fe_model")
    mh = _load("make_hidden")
    br = mh.bridge("two_span")
    st = fe.build_structure(br)
    f, phi, mm = fe.modes(st, fmax=60.0, n=40)
    xs = np.array([6.0, 9.0, 19.5] * 2)
    ys = np.array([-1.4] * 3 + [1.4] * 3)
    S = np.array([st.deck_vector(x, y) for x, y in zip(xs, ys)]) @ phi
    ms = ModalSet(f, np.full(f.size, 0.02), S.astype(complex), [f"s{i}" for i in range(6)],
                  np.column_stack([xs, ys, 0 * xs]), ["z"] * 6)
    kw = dict(mass_per_length=br.mass, spans=br.spans, continuous=True,
              decks=(("A", -1.4), ("B", 1.4)))
    xq = st.deck_x
    ref = {}
    for line, y in enumerate((-1.4, 1.4)):
        dof = st.deck_dof[:, line, 0]
        w = np.zeros((xq.size, f.size))
        w[dof >= 0] = phi[dof[dof >= 0]]
        ref[y] = w

    def macs(b):
        out = []
        for y in (-1.4, 1.4):
            P, Q = b.shape(xq, y), ref[y]
            out.append(np.sum(P * Q, axis=0) ** 2 / (np.sum(P * P, axis=0) * np.sum(Q * Q, axis=0)))
        return np.min(out, axis=0)

    with pytest.warns(UserWarning, match="3 distinct sensor position"):
        b = BridgeModel.from_modal_set(ms, br.length, **kw)
    assert b.n_modes == f.size == 14
    r_bend, r_tors = b.meta["tension"]
    assert r_tors == pytest.approx(br.GJ / (br.half_width ** 2 * br.EI_a), rel=0.05)
    assert r_bend < 0.01
    assert np.all(macs(b) > 0.999), macs(b)
    low = f < 30.0
    assert_allclose(b.modal_mass[low], mm[low], rtol=0.07)
    # the pure-bending basis for every mode spreads the torsion modes over both spans
    with pytest.warns(UserWarning):
        b0 = BridgeModel.from_modal_set(ms, br.length, tension=0.0, **kw)
    assert macs(b0).min() < 0.96
