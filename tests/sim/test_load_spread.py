"""How the track hands an axle load to the deck: EN 1991-2 over the sleepers, a rail on
elastic pads, point loads; the spread in the passage model and in the shape tables."""

import importlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from oma.sim import BridgeModel, Parked, PassageModel, load_spread, simulate
from oma.sim.track import LoadSpread, _boef_beta
from oma.sim.vehicles import MovingForce, Train

simulate_module = importlib.import_module("oma.sim.simulate")

L, EI, M = 20.0, 5.0e9, 1.0e4
P = 2.0e5


def _ss_deflection(x, a):
    """Simply supported beam, unit load at a, deflection (down positive) at x per EI."""
    b = L - a
    if x <= a:
        return b * x * (L * L - b * b - x * x) / (6 * L)
    return _ss_deflection(L - x, L - a)


def test_en1991_distribution_sums_to_the_axle_load():
    sp = load_spread("ballasted", 0.6)
    off, w = sp  # unpacks as before
    assert isinstance(sp, LoadSpread) and sp.kind == "sleepers"
    assert_allclose(off, [-0.6, 0.0, 0.6])
    assert_allclose(w, [0.25, 0.5, 0.25])
    assert w.sum() == pytest.approx(1.0)
    assert "EN 1991-2 6.3.6.2" in sp.description and "0.6 m" in sp.description
    # and through the ballast at 4:1 (6.3.6.3): each sleeper's share over b + d/2
    bal = load_spread("sleepers", 0.6, ballast_depth=0.4, sleeper_width=0.25)
    assert bal.weights.sum() == pytest.approx(1.0)
    assert bal.n_points == 15
    assert np.sum(bal.weights[bal.offsets < -0.3]) == pytest.approx(0.25)
    assert bal.extent == pytest.approx(0.6 + 0.45 * 2 / 5)
    assert "6.3.6.3" in bal.description
    # slab: rail on elastic pads (beam on elastic foundation)
    slab = load_spread("slab", 0.6, rail_EI=6.4e6, foundation_modulus=1e8)
    assert slab.weights.sum() == pytest.approx(1.0)
    assert slab.offsets[np.argmax(slab.weights)] == 0.0
    beta = _boef_beta(6.4e6, 1e8)
    assert slab.extent == pytest.approx(0.6 * np.floor(2 * np.pi / beta / 0.6))
    assert f"{1 / beta:.2f} m" in slab.description
    none = load_spread("none")
    assert_allclose(none.weights, [1.0]) and "point loads" in none.description
    with pytest.raises(ValueError, match="sleeper_spacing=5 m is implausible"):
        load_spread("sleepers", 5.0)
    with pytest.raises(ValueError, match="sum to 0.9"):
        LoadSpread([-0.6, 0.0, 0.6], [0.2, 0.5, 0.2])


def test_spread_load_static_midspan_deflection_against_the_point_load():
    """Parked axle at midspan: the spread deflects 1/2 w(L/2; L/2) + 1/4 (w(L/2; L/2 +- s))."""
    b = BridgeModel.from_beam(L, EI, M, 0.02, n_modes=25)
    force = Train("P", (MovingForce((0.0,), (P,)),))
    mid = [("mid", L / 2, 0.0)]
    base = PassageModel(b, force, Parked(L / 2))
    point = simulate(base, fs=100.0, duration=0.1, sensors=mid, quantity="displacement")
    spread = simulate(base.replace(load_spread=load_spread("sleepers", 0.6)), fs=100.0,
                      duration=0.1, sensors=mid, quantity="displacement")
    w_point = P * _ss_deflection(L / 2, L / 2) / EI
    w_spread = P / EI * (0.5 * _ss_deflection(L / 2, L / 2) + 0.25 * _ss_deflection(L / 2, L / 2 - 0.6)
                         + 0.25 * _ss_deflection(L / 2, L / 2 + 0.6))
    assert -point.record.data[0, -1] == pytest.approx(w_point, rel=2e-3)
    assert -spread.record.data[0, -1] == pytest.approx(w_spread, rel=2e-3)
    assert w_spread < w_point  # and the difference is what the closed form says
    assert (point.record.data[0, -1] - spread.record.data[0, -1]) == pytest.approx(
        -(w_point - w_spread), rel=5e-2)


def test_spread_filters_the_moving_load_acceleration():
    """A fast point load excites the high modes at entry; the spread over the sleepers
    lowers them (3-point transfer 1/2 + 1/2 cos(2 pi f s / v) < 1 for each mode)."""
    b = BridgeModel.from_beam(L, EI, M, 0.02, max_frequency=120.0)
    force = Train("P", (MovingForce((0.0, -3.0), (P, P)),))
    m = PassageModel(b, force, 80.0)
    kw = dict(fs=1000.0, duration=0.6, sensors=[("q", L / 4, 0.0)])
    a_point = simulate(m, **kw).record.data[0]
    a_spread = simulate(m.replace(load_spread=load_spread("sleepers", 0.6)), **kw).record.data[0]
    assert np.std(a_spread) < np.std(a_point)


@pytest.mark.parametrize("bridge", [
    BridgeModel.from_beam(L, EI, M, 0.02, n_modes=6),
    BridgeModel.from_beam(L, EI, M, 0.02, spans=(8.0, 12.0), n_modes=6),
    BridgeModel.from_beam(L, EI, M, 0.02, spans=(8.0, 12.0), continuous=True, n_modes=4),
], ids=["one span", "two simply supported spans", "continuous girder"])
def test_spread_table_is_the_sum_over_the_points(bridge):
    """The modulated sine series equals the plain sum of the shapes at every spread point."""
    # (a grid that puts no spread point exactly on a support, where the slope jumps)
    x = np.linspace(-5.0123, L + 5.0071, 1601)
    for spread in (load_spread("sleepers", 0.6), load_spread("slab", 0.6, dx=0.05),
                   load_spread("sleepers", 0.6, ballast_depth=0.35)):
        off, w = spread
        for d in range(3):
            plain = sum(wk * bridge.along(x + o, derivative=d) for o, wk in zip(off, w))
            fast = bridge.along_spread(x, off, w, derivative=d)
            assert np.abs(fast - plain).max() <= 1e-9 * np.abs(plain).max()
    tab = simulate_module.shape_table(bridge, 0.0, load_spread("sleepers", 0.6))
    assert tab[3] == pytest.approx(-0.6)


def test_passage_model_carries_the_spread_and_says_it():
    b = BridgeModel.from_beam(L, EI, M, 0.02)
    force = Train("P", (MovingForce((0.0,), (P,)),))
    m = PassageModel(b, force, 40.0)
    assert m.load_spread is None and "point loads" in m.load_distribution
    m2 = m.replace(load_spread=([-0.6, 0.0, 0.6], [0.25, 0.5, 0.25]))
    assert isinstance(m2.load_spread, LoadSpread)
    m3 = m.replace(load_spread=load_spread("ballasted"))
    assert "EN 1991-2" in m3.load_distribution and "EN 1991-2" in m3.description
    assert "40 m/s" in m3.description and "moving forces" in m3.description
    with pytest.raises(ValueError, match="load_spread weights sum to 0.9"):
        m.replace(load_spread=([-0.6, 0.0, 0.6], [0.2, 0.5, 0.2]))


def test_fixed_sleepers_static_deflection_is_the_sum_over_the_sleepers():
    """Sleepers fixed on the deck: a parked axle deflects the deck as the sleepers' shares
    (BOEF pressure times the spacing, by distance) at their own x say, whatever the
    axle's position between two sleepers; the shares of all sleepers sum to 1."""
    b = BridgeModel.from_beam(L, EI, M, 0.02, n_modes=25)
    sp = load_spread("boef", 0.6, foundation_modulus=1.4e8, rail_EI=1.28e7, fixed_sleepers=True)
    assert sp.sleepers == (0.6, 0.3)
    xs = sp.sleeper_x(L)
    force = Train("P", (MovingForce((0.0,), (P,)),))
    mid = [("mid", L / 2, 0.0)]
    for a in (L / 2, L / 2 + 0.15, 0.1):   # on a sleeper, between two, near the support
        share = sp.sleeper_shares([a], xs, L)[0]
        assert share.sum() == pytest.approx(1.0)
        want = P / EI * sum(s * _ss_deflection(L / 2, x) for s, x in zip(share, xs) if 0 < x < L)
        m = PassageModel(b, force, Parked(a), load_spread=sp)
        got = -simulate(m, fs=100.0, duration=0.1, sensors=mid,
                        quantity="displacement").record.data[0, -1]
        assert got == pytest.approx(want, rel=3e-3, abs=1e-9 * P / EI)
    # before the support part of the load is on the approach: less than the whole axle
    share = sp.sleeper_shares([0.0], xs, L)[0]
    assert 0.4 < share[(xs > 0) & (xs < L)].sum() < 0.7


def test_fixed_sleepers_load_the_deck_at_the_sleepers_only():
    """The wheel shape table with fixed sleepers is sum_s share(x_s - x) phi(x_s): zero
    where no sleeper on the deck is within reach, the plain shape far from the ends
    (the kernel's transfer at the first mode's wavenumber is 1 within 1e-3)."""
    b = BridgeModel.from_beam(L, EI, M, 0.02, n_modes=3)
    sp = load_spread("boef", 0.6, foundation_modulus=1.4e8, rail_EI=1.28e7, fixed_sleepers=True,
                     first_sleeper=0.2)
    tab, tab1, tab2, x0, dx = simulate_module.shape_table(b, 0.0, sp)
    x = x0 + dx * np.arange(tab.shape[0])
    xs = sp.sleeper_x(L)
    plain = sp.sleeper_shares(x, xs, L) @ np.where(((xs > 0) & (xs < L))[:, None], b.along(xs), 0.0)
    assert_allclose(tab, plain, atol=1e-12)
    far = np.abs(x - L / 2) < 2.0
    assert_allclose(tab[far, 0], b.along(x[far])[:, 0], rtol=2e-3)
    assert np.all(tab[x < -sp.extent - 0.6] == 0.0)
    assert_allclose(tab1[far, 0], np.gradient(tab[:, 0], dx)[far], rtol=1e-6)


def test_rail_on_sleepers_against_a_dense_solution():
    """The banded rail-on-springs reactions equal a plain dense solve of the same beam, and
    a softer approach takes less of an axle standing on the abutment."""
    from oma.sim.track import rail_on_sleepers

    xs = 0.3 + 0.6 * np.arange(-20, 21)
    k = np.where(xs > 0, 8.57e7, 0.7 * 8.57e7)
    got = rail_on_sleepers([0.0, 0.3, 2.05], xs, k, 1.28e7)
    # dense reference: the same Hermite beam, unit load at x, reactions k w(x_s)
    h, EI = 0.05, 1.28e7
    x0 = xs[0] - 12.0
    ne = int(round((xs[-1] + 12.0 - x0) / h))
    n = 2 * (ne + 1)
    ke = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                 [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    K = np.zeros((n, n))
    for e in range(ne):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
    nodes = np.rint((xs - x0) / h).astype(int)
    K[2 * nodes, 2 * nodes] += k
    free = np.setdiff1d(np.arange(n), [0, 1, n - 2, n - 1])
    for row, xl in zip(got, [0.0, 0.3, 2.05]):
        e = int((xl - x0) // h)
        u = (xl - x0) / h - e
        F = np.zeros(n)
        F[2 * e:2 * e + 4] = [1 - 3 * u ** 2 + 2 * u ** 3, h * (u - 2 * u ** 2 + u ** 3),
                              3 * u ** 2 - 2 * u ** 3, h * (u ** 3 - u ** 2)]
        w = np.zeros(n)
        w[free] = np.linalg.solve(K[np.ix_(free, free)], F[free])
        assert_allclose(row, k * w[2 * nodes], atol=2e-4)
        assert row.sum() == pytest.approx(1.0, abs=1e-6)
    assert got[0][xs > 0].sum() > 0.5     # the softer approach takes less than half


def test_soft_sleepers_at_an_approach():
    """Sleepers with a fifth of the support stiffness: the rail under a load over them
    sags by what a rail on those discrete supports gives (BOEF far from them), the deck
    takes more of an axle standing on the softened approach, and the wheel profile of
    SoftSupport is that extra sag times the axle load."""
    from oma.sim.track import SoftSupport, rail_sag

    EI_r, k = 1.28e7, 1.4e8
    base = load_spread("boef", 0.6, rail_EI=EI_r, foundation_modulus=k, fixed_sleepers=True)
    hard = LoadSpread(base.offsets, base.weights, "boef", sleepers=base.sleepers,
                      rail=(EI_r, k, k))
    soft = LoadSpread(base.offsets, base.weights, "boef", sleepers=base.sleepers,
                      rail=(EI_r, k, k), soft=((-1.8, -1e-6, 0.2),))
    xs = hard.sleeper_x(L)
    beta = (k / (4 * EI_r)) ** 0.25
    # far from the soft zone the sag is the BOEF value beta / (2 k) per unit load
    assert rail_sag([L / 2], xs, hard.supports(xs, L), EI_r)[0] == pytest.approx(
        beta / (2 * k), rel=2e-2)
    on_deck = (xs > 0) & (xs < L)
    at = [-0.3]
    assert soft.sleeper_shares(at, xs, L)[0][on_deck].sum() > \
        hard.sleeper_shares(at, xs, L)[0][on_deck].sum() + 0.05
    prof = SoftSupport(soft, L).profile(60e3)
    x = -0.9
    want = -120e3 * (rail_sag([x], xs, soft.supports(xs, L), EI_r)[0]
                     - rail_sag([x], xs, hard.supports(xs, L), EI_r)[0])
    assert prof(np.array([x]))[0] == pytest.approx(want, rel=1e-2)
    assert -2e-3 < want < -2e-4            # a fraction of a millimetre to a millimetre
    assert abs(prof(np.array([L / 2]))[0]) < 1e-9 * abs(want)  # nothing on the deck far away
    with pytest.raises(ValueError, match="soft supports need the rail model"):
        LoadSpread(base.offsets, base.weights, soft=((-1.0, 0.0, 0.5),))
