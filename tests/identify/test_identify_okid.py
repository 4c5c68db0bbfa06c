"""OKID-ERA on a simulated structure under a measured base motion.

A 4-storey shear frame (storey mass 1, storey stiffnesses 4, 3.5, 3, 2.5 scaled to a first
mode of 1.5 Hz, modal damping 1 / 1.5 / 2 / 2.5 %) on a moving ground: the ground
acceleration is filtered white noise (a band-limited, non-white input, as a recorded
earthquake or traffic ground motion is); the outputs are the absolute floor
accelerations, with 2 % white measurement noise on every channel.  The response is exact
for a zero-order-hold input (scipy cont2discrete + dlsim).  Every mode within 0.5 % in
frequency and 15 % in damping.
"""

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.signal import butter, cont2discrete, dlsim, lfilter

from oma.core import Record
from oma.identify import METHODS, identify
from oma.identify.okid import okid_markov

FS = 50.0


def _frame(seed=1, duration=300.0, noise=0.02):
    k_st = np.array([4.0, 3.5, 3.0, 2.5])
    n = k_st.size
    m = np.eye(n)
    k = np.zeros((n, n))
    for i in range(n):
        k[i, i] += k_st[i]
        if i + 1 < n:
            k[i, i] += k_st[i + 1]
            k[i, i + 1] = k[i + 1, i] = -k_st[i + 1]
    lam, phi = eigh(k, m)
    scale = (2 * np.pi * 1.5) ** 2 / lam[0]
    k *= scale
    lam, phi = eigh(k, m)
    w = np.sqrt(lam)
    zeta = np.array([0.01, 0.015, 0.02, 0.025])
    # modal damping -> C = M Phi diag(2 zeta w) Phi^T M (mass-normalised Phi)
    c = m @ phi @ np.diag(2 * zeta * w) @ phi.T @ m
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])
    b = np.vstack([np.zeros((n, 1)), -np.ones((n, 1))])            # relative coordinates
    # absolute acceleration = relative acceleration + ground acceleration
    cc = np.hstack([-minv @ k, -minv @ c])
    dd = np.zeros((n, 1))
    ad, bd, cd, ddd, _ = cont2discrete((a, b, cc, dd), 1 / FS, method="zoh")
    rng = np.random.default_rng(seed)
    ns = int(duration * FS)
    bb, aa = butter(2, [0.5, 15.0], btype="band", fs=FS)
    ug = lfilter(bb, aa, rng.standard_normal(ns))
    _, y_rel, _ = dlsim((ad, bd, cd, ddd, 1 / FS), ug[:, None])
    y = y_rel.T + ug[None, :]
    y += noise * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)
    ug_meas = ug + noise * ug.std() * rng.standard_normal(ns)
    data = np.vstack([ug_meas, y])
    channels = ["ground"] + [f"floor{i + 1}" for i in range(n)]
    return Record(data, fs=FS, channels=channels), w / (2 * np.pi), zeta, phi


@pytest.fixture(scope="module")
def frame():
    return _frame()


def test_okid_era_every_mode(frame):
    rec, f_true, z_true, phi = frame
    assert "okid-era" in METHODS
    ms = identify(rec, method="okid-era", inputs=["ground"], orders=range(2, 41, 2))
    assert ms.channels == ("floor1", "floor2", "floor3", "floor4")
    assert ms.method == "okid-era" and ms.meta["inputs"] == ["ground"]
    sure = ms.certain()
    assert sure.n_modes == 4, ms
    assert np.allclose(sure.frequency_hz, f_true, rtol=5e-3), (sure.frequency_hz, f_true)
    assert np.allclose(sure.damping_ratio, z_true, rtol=0.15), (sure.damping_ratio, z_true)
    mac = np.abs(np.sum(sure.shapes.real * phi, axis=0)) ** 2 / (
        np.sum(np.abs(sure.shapes) ** 2, axis=0) * np.sum(phi ** 2, axis=0))
    assert np.all(mac > 0.99), mac
    assert np.all(sure.frequency_std > 0) and np.all(sure.frequency_std < 0.005 * f_true)
    assert "jackknife" in ms.meta["uncertainty"]


def test_okid_markov_parameters_are_the_impulse_response():
    """Noise-free: the recovered Y_k equal the simulated impulse response C A^(k-1) B."""
    rec, f_true, z_true, _ = _frame(seed=2, duration=120.0, noise=0.0)
    mk = okid_markov(rec, ["ground"], n_observer=30, n_markov=60)
    y_imp = _impulse()
    assert mk.values.shape == (60, 4, 1)
    err = np.abs(mk.values[:60, :, 0] - y_imp[:60]).max() / np.abs(y_imp[:60]).max()
    assert err < 1e-6, err


def _impulse():
    """Impulse response (absolute acceleration per unit ground-acceleration sample)."""
    # rebuild the system as in _frame and apply a unit pulse
    k_st = np.array([4.0, 3.5, 3.0, 2.5])
    n = 4
    m = np.eye(n)
    k = np.zeros((n, n))
    for i in range(n):
        k[i, i] += k_st[i]
        if i + 1 < n:
            k[i, i] += k_st[i + 1]
            k[i, i + 1] = k[i + 1, i] = -k_st[i + 1]
    lam, phi = eigh(k, m)
    k *= (2 * np.pi * 1.5) ** 2 / lam[0]
    lam, phi = eigh(k, m)
    w = np.sqrt(lam)
    c = phi @ np.diag(2 * np.array([0.01, 0.015, 0.02, 0.025]) * w) @ phi.T
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-k, -c]])
    b = np.vstack([np.zeros((n, 1)), -np.ones((n, 1))])
    cc = np.hstack([-k, -c])
    ad, bd, cd, ddd, _ = cont2discrete((a, b, cc, np.zeros((n, 1))), 1 / FS, method="zoh")
    u = np.zeros(100)
    u[0] = 1.0
    _, y, _ = dlsim((ad, bd, cd, ddd, 1 / FS), u[:, None])
    y = y + u[:, None]          # plus the ground acceleration itself (D = 1)
    return y


def test_okid_input_errors(frame):
    rec = frame[0]
    with pytest.raises(ValueError, match="needs inputs=.*channels are"):
        identify(rec, method="okid-era")
    with pytest.raises(ValueError, match=r"\['nope'\] not channel"):
        identify(rec, method="okid-era", inputs=["nope"])
