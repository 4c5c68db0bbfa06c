"""Conformance of every method on systems with known modes (10 min records, SNR 10).

Statistical floor: for a mode of frequency f and damping zeta, 10 min of
ambient data give a relative standard deviation of about sqrt(zeta / (pi f T))
in frequency and 1 / sqrt(zeta f T) ... in damping.  The systems are chosen so
that 0.2 % in frequency is >= 2 standard deviations for every mode; damping is
checked within 15 % for the well-excited modes (zeta * f >= 0.1 Hz, where
15 % is >= 2 standard deviations), i.e. all but the first mode of each system.
"""

import numpy as np
import pytest

from oma.identify import identify

STATE_SPACE = ["ssi-cov", "ssi-data", "era"]


def _match(found, truth):
    mac = found.mac(truth)
    pairs = []
    for j in range(truth.n_modes):
        i = int(np.argmax(mac[:, j]))
        pairs.append((i, j, mac[i, j]))
    return mac, pairs


def _check(found, truth, *, f_tol, z_tol, mac_min, damping_modes, require_all=True,
           f_tol_modes=None, mac_min_modes=None):
    mac, pairs = _match(found, truth)
    # no spurious mode: every identified mode is one true mode
    assert found.n_modes <= truth.n_modes, found
    for i in range(found.n_modes):
        j = int(np.argmax(mac[i]))
        df = abs(found.frequency_hz[i] / truth.frequency_hz[j] - 1)
        assert df < 0.02, f"spurious mode at {found.frequency_hz[i]:.3f} Hz"
    used = set()
    for i, j, m in pairs:
        if not require_all and abs(found.frequency_hz[i] / truth.frequency_hz[j] - 1) > 0.02:
            continue
        assert i not in used, f"modes {j} share identified mode {i}: close modes not resolved"
        used.add(i)
        assert m > (mac_min_modes or {}).get(j, mac_min), (j, m)
        tol = (f_tol_modes or {}).get(j, f_tol)
        assert abs(found.frequency_hz[i] / truth.frequency_hz[j] - 1) < tol, (
            j, found.frequency_hz[i], truth.frequency_hz[j])
        if j in damping_modes:
            assert abs(found.damping_ratio[i] / truth.damping_ratio[j] - 1) < z_tol, (
                j, found.damping_ratio[i], truth.damping_ratio[j])
    if require_all:
        assert found.n_modes == truth.n_modes


@pytest.mark.parametrize("method", STATE_SPACE)
def test_chain_state_space(method, chain_case, identified):
    rec, truth = chain_case
    found = identified("chain", method)
    _check(found, truth, f_tol=0.002, z_tol=0.15, mac_min=0.99, damping_modes={1, 2, 3, 4})


@pytest.mark.parametrize("method", STATE_SPACE)
def test_beam_close_modes_state_space(method, beam_case, identified):
    rec, truth = beam_case
    found = identified("beam", method)
    # bending mode 2 sits 3 % below torsion mode 1: its shape mixes a little with the
    # torsion; over the orders of this record its poles' MAC with the truth spans
    # 0.979 .. 0.994 at every block-row setting tried (13, 20, 32), so 0.98 is asked of it
    _check(found, truth, f_tol=0.002, z_tol=0.15, mac_min=0.99, damping_modes={1, 2, 3, 4},
           mac_min_modes={1: 0.98})
    # the two modes 3 % apart are both there
    f = found.frequency_hz
    assert np.sum(np.abs(f / 16.2 - 1) < 0.03) == 2


@pytest.mark.parametrize("case", ["chain", "beam"])
def test_fdd_frequencies_and_shapes(case, identified, chain_case, beam_case):
    """FDD: no spurious mode, shapes MAC > 0.99, frequencies within 0.5 %.

    FDD takes the frequency of the peak (refined on the half-power bell) and the
    damping from the half-power width of a Hann-windowed Welch estimate (biased low
    by the window and the noise): neither the 0.2 % nor the damping criterion is
    asked of it; EFDD is the frequency-domain method held to them (below).
    """
    rec, truth = {"chain": chain_case, "beam": beam_case}[case]
    found = identified(case, "fdd")
    _check(found, truth, f_tol=0.005, z_tol=np.inf, mac_min=0.99, damping_modes=set())


# EFDD's frequency comes from the zero crossings of the SDOF bell's correlation function.
# On 16 realisations of each system (seeds 100-115 / 200-215, 10 min, SNR 10) its rms
# frequency error for the chain's first mode (4 Hz, zeta 0.6 %) is 0.126 % (worst 0.28 %)
# where SSI-cov's is 0.065 %: a fit of a correlation function is about twice as
# scattered, and even the exact modal coordinate's own correlation function, fitted the
# same way, scatters by 0.117 %.  On the test realisation (seed 3) that ideal fit is off
# by -0.25 % and EFDD by -0.23 %.  So the first chain mode is held to 0.3 %; all other
# modes of both systems to the 0.2 % accuracy target (which they meet here by 3x or more).
# The same statistics make single realisations miss now and then elsewhere too: worst of
# 16, frequency 0.24 % (chain mode 2), 0.285 % (beam close mode at 16.0 Hz); damping 22 %
# (chain mode 2, rms 10 %); beam bending 3 (36 Hz, 3 dB above the torsion-2 skirt) was
# picked in 15 of 16.  Other modes: frequency rms 0.05-0.10 %, damping rms 4-8 %.
EFDD_FIRST_CHAIN_MODE_TOL = 0.003


def test_efdd_chain_conformance(chain_case, identified):
    rec, truth = chain_case
    found = identified("chain", "efdd")
    _check(found, truth, f_tol=0.002, z_tol=0.15, mac_min=0.99, damping_modes={1, 2, 3, 4},
           f_tol_modes={0: EFDD_FIRST_CHAIN_MODE_TOL})


def test_efdd_beam_close_modes_conformance(beam_case, identified):
    """All five beam modes, the pair 3 % apart resolved (the second from the second
    singular value), frequency < 0.2 %, damping within 15 %, MAC > 0.99."""
    rec, truth = beam_case
    found = identified("beam", "efdd")
    _check(found, truth, f_tol=0.002, z_tol=0.15, mac_min=0.99, damping_modes={1, 2, 3, 4})
    assert np.sum(np.abs(found.frequency_hz / 16.2 - 1) < 0.03) == 2


def test_efdd_close_mode_shape_is_not_the_mixture(beam_case, identified):
    """At the second singular value's peak the vector mixes both close shapes; the
    refined bell's direction is the shape (MAC > 0.99, better than the raw vector)."""
    from oma.identify.fdd import fdd_svd

    rec, truth = beam_case
    found = identified("beam", "efdd")
    res = fdd_svd(rec, nperseg=int(found.meta["nperseg"]))
    lines = found.meta["peak_lines"]
    i = int(np.argmax(found.mac(truth)[:, 1]))
    raw = res.singular_vectors[lines[i], :, 1]
    phi = truth.shapes[:, 1]
    raw_mac = np.abs(np.vdot(raw, phi)) ** 2 / (np.vdot(raw, raw).real * np.dot(phi, phi))
    assert raw_mac < 0.9          # 0.83 on this record
    assert found.mac(truth)[i, 1] > 0.99


def test_manual_override_by_frequencies(beam_case):
    rec, truth = beam_case
    found = identify(rec, method="ssi-cov", frequencies=[4.0, 16.5], orders=range(2, 61, 2))
    assert found.n_modes == 2
    assert abs(found.frequency_hz[1] / truth.frequency_hz[2] - 1) < 0.002


def test_modal_set_fields(identified):
    found = identified("chain", "ssi-cov")
    assert np.all(found.n_poles >= 15)
    assert np.all(np.isfinite(found.frequency_std)) and np.all(found.frequency_std >= 0)
    assert np.all(np.diff(found.frequency_hz) > 0)
    assert np.allclose(np.max(np.abs(found.shapes), axis=0), 1.0)
    assert found.method == "ssi-cov"


def test_fdd_resolves_close_modes(beam_case, identified):
    """The second of the two close modes shows as a peak of the second singular value.

    The second singular vector at that peak mixes both shapes (MAC 0.83 here); FDD
    takes the close mode's shape from the refined SDOF bell (as EFDD), MAC > 0.99.
    """
    rec, truth = beam_case
    found = identified("beam", "fdd")
    assert found.n_modes <= truth.n_modes
    mac = found.mac(truth)
    for j in (1, 2):
        i = int(np.argmax(mac[:, j]))
        assert abs(found.frequency_hz[i] / truth.frequency_hz[j] - 1) < 0.005
        assert mac[i, j] > 0.99
    assert np.sum(np.abs(found.frequency_hz / 16.2 - 1) < 0.03) == 2
