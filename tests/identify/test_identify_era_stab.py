import numpy as np
import pytest

from oma.core import Record
from oma.identify import STABLE, UNSTABLE, era, select_modes, ssi_cov, stabilization
from oma.signal import correlation


def _free_decay(fs=100.0, n=2000, noise=0.0, seed=0):
    """Two-mode free decay at 3 channels, known poles."""
    t = np.arange(n) / fs
    modes = [(5.0, 0.02), (12.0, 0.01)]
    shapes = np.array([[1.0, 0.5], [0.6, -1.0], [0.2, 0.8]])
    y = np.zeros((3, n))
    for k, (f, z) in enumerate(modes):
        wd = 2 * np.pi * f * np.sqrt(1 - z * z)
        y += shapes[:, [k]] * (np.exp(-z * 2 * np.pi * f * t) * np.cos(wd * t + 0.3 * k))
    y += noise * np.random.default_rng(seed).standard_normal(y.shape)
    return Record(y, fs=fs, channels=["a", "b", "c"]), modes, shapes


def test_noise_free_decay_rank_limit():
    rec, _, _ = _free_decay()
    with pytest.warns(UserWarning, match="numerical rank 4 .* used orders 4..4"):
        poles = era(rec, markov="free_decay", orders=[4, 8], n_block_rows=20, n_block_cols=100)
    assert poles.meta["orders_used"] == [4] and set(poles.orders) == {4}


def test_era_free_decay_exact():
    rec, modes, shapes = _free_decay()
    poles = era(rec, markov="free_decay", orders=[4], n_block_rows=20, n_block_cols=200)
    good = poles.indicators["emac"] > 0.9
    f, z = poles.frequency_hz[good], poles.damping_ratio[good]
    assert good.sum() == 2
    order = np.argsort(f)
    assert np.allclose(f[order], [5.0, 12.0], rtol=1e-6)
    assert np.allclose(z[order], [0.02, 0.01], rtol=1e-4)
    mac = np.abs(np.vdot(poles.shapes[:, good][:, order[0]], shapes[:, 0])) ** 2 / (
        np.vdot(poles.shapes[:, good][:, order[0]], poles.shapes[:, good][:, order[0]]).real
        * shapes[:, 0] @ shapes[:, 0])
    assert mac > 0.9999


def test_emac_separates_noise_poles():
    rec, _, _ = _free_decay(noise=0.02)
    poles = era(rec, markov="free_decay", orders=[20], n_block_rows=20, n_block_cols=200)
    emac = poles.indicators["emac"]
    phys = np.isclose(poles.frequency_hz, 5.0, rtol=0.01) | np.isclose(poles.frequency_hz, 12.0,
                                                                       rtol=0.01)
    assert np.all(emac[phys] > 0.8)
    assert np.median(emac[~phys]) < 0.5
    assert np.all((poles.indicators["mpc"] >= 0) & (poles.indicators["mpc"] <= 1 + 1e-12))


def test_era_dc_agrees_with_era(chain_case):
    rec, truth = chain_case
    sel = []
    for dc in (False, True):
        modes = select_modes(stabilization(era(rec, data_correlation=dc, orders=range(2, 61, 2))))
        sel.append(modes)
        assert modes.n_modes == truth.n_modes
    assert np.allclose(sel[0].frequency_hz, sel[1].frequency_hz, rtol=2e-3)
    assert sel[1].method == "era-dc"


def test_ssi_cov_accepts_precomputed_correlation(chain_case):
    rec, _ = chain_case
    c = correlation(rec, max_lag=2 * 25 - 1)
    a = ssi_cov(rec, n_block_rows=25, orders=range(2, 41, 2))
    b = ssi_cov(c, n_block_rows=25, orders=range(2, 41, 2))
    assert np.allclose(np.sort(a.poles), np.sort(b.poles))


def test_reference_channels(chain_case):
    rec, truth = chain_case
    modes = select_modes(stabilization(ssi_cov(rec, ref_channels=["m1", "m5"],
                                               orders=range(2, 61, 2))))
    assert modes.n_modes == truth.n_modes
    assert np.allclose(modes.frequency_hz, truth.frequency_hz, rtol=3e-3)


def test_stabilization_classes():
    rec, _, _ = _free_decay(noise=0.01, n=4000)
    poles = stabilization(era(rec, markov="free_decay", orders=range(4, 41, 4), n_block_rows=20,
                              n_block_cols=300))
    cls = poles.indicators["stability"]
    assert set(np.unique(cls)) <= {0, 1, 2}
    phys = np.isclose(poles.frequency_hz, 12.0, rtol=0.005) & (poles.orders > 4)
    assert np.all(cls[phys] == STABLE)
    assert np.all(cls[poles.orders == 4] == UNSTABLE)          # nothing to compare with
    assert np.all(cls[~poles.indicators["admissible"]] == UNSTABLE)
    strict = stabilization(poles, freq_tol=1e-9)
    assert not np.any(strict.indicators["stability"] == STABLE)
    assert poles.meta["stabilization"]["mac_tol"] == 0.98


def test_stabilization_option_errors():
    rec, _, _ = _free_decay(noise=0.01)
    poles = era(rec, markov="free_decay", orders=[4, 8], n_block_rows=20, n_block_cols=100)
    with pytest.raises(ValueError, match="mac_tol"):
        stabilization(poles, mac_tol=1.5)
    with pytest.raises(ValueError, match="freq_tol"):
        stabilization(poles, freq_tol=-0.1)


def test_emac_criterion_makes_noise_poles_inadmissible():
    rec, _, _ = _free_decay(noise=0.02)
    poles = era(rec, markov="free_decay", orders=[16, 20], n_block_rows=20, n_block_cols=200)
    st = stabilization(poles, min_emac=0.8)
    adm = st.indicators["admissible"]
    phys = np.isclose(st.frequency_hz, 5.0, rtol=0.01) | np.isclose(st.frequency_hz, 12.0,
                                                                     rtol=0.01)
    assert np.all(adm[phys])
    assert not np.any(adm[~phys & (st.indicators["emac"] < 0.8)])
    assert adm.sum() < stabilization(poles).indicators["admissible"].sum()
