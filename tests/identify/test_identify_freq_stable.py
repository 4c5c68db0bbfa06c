"""Modes whose frequency and shape are stable over the orders but whose damping is not."""

import numpy as np

from oma.core import PoleSet
from oma.identify import select_modes, stabilization


def _poles(rng, f, zetas, orders, shape, jitter=1e-4):
    lam = [-z * 2 * np.pi * f + 1j * 2 * np.pi * f * np.sqrt(1 - z * z)
           * (1 + jitter * rng.standard_normal()) for z in zetas]
    shapes = np.array([shape + 1e-3 * rng.standard_normal(shape.size) for _ in orders]).T
    return np.array(lam), shapes, np.array(orders)


def _set(rng):
    orders = list(range(2, 81, 2))
    n = len(orders)
    parts = []
    # a stable mode at 3 Hz (damping 1 % at every order)
    parts.append(_poles(rng, 3.0, [0.01] * n, orders, np.array([1.0, 0.5, -0.3, 0.2])))
    # a lightly damped mode at 4.3 Hz: frequency within 0.01 %, the shape the same, the
    # damping jumping between 0.1 % and 0.9 % (more than the 5 % of the stabilisation)
    z = 0.003 * (1 + 0.6 * np.sin(np.arange(n) * 2.1))
    parts.append(_poles(rng, 4.3, z, orders, np.array([0.2, 1.0, 0.7, -0.4])))
    # noise: a frequency-stable cluster at 6 Hz only over the highest orders (64..80)
    top = [o for o in orders if o >= 64]
    zt = 0.01 * (1 + 0.6 * np.sin(np.arange(len(top)) * 2.1))
    parts.append(_poles(rng, 6.0, zt, top, np.array([0.3, -0.2, 1.0, 0.8])))
    lam = np.concatenate([p[0] for p in parts])
    shapes = np.concatenate([p[1] for p in parts], axis=1)
    ords = np.concatenate([p[2] for p in parts])
    return PoleSet(lam, shapes, ords, ("a", "b", "c", "d"), "ssi-cov", meta={"fs": 40.0})


def test_damping_unstable_mode_is_uncertain_not_dropped():
    rng = np.random.default_rng(0)
    stab = stabilization(_set(rng))
    cls = stab.indicators["stability"]
    at43 = np.abs(stab.frequency_hz - 4.3) < 0.01
    assert np.sum(cls[at43] == 2) < 10      # the damping test fails at most orders
    ms = select_modes(stab)
    assert ms.n_modes == 2, ms
    assert np.allclose(ms.frequency_hz, [3.0, 4.3], rtol=1e-3)
    assert ms.quality == ("certain", "uncertain")
    assert "damping not stable" in ms.meta["quality_reasons"][1]
    assert abs(ms.damping_ratio[1] - 0.003) < 0.0015
