"""Bad channels and samples change no mode and add none.

5-DOF chain (4, 11.7, 18.4, 23.6, 27.0 Hz), 5 min at 80 Hz, SNR 10.  Each case adds one
defect to the clean record: a single 1e6 sample, a dead channel, a channel clipped at half
its peak, a DC offset of 5 rms with a linear drift of 3 rms, electrical lines at 16.7 and
50 Hz (each 0.5 x the rms of every channel).  Without the cleaning in ``identify`` the
spike alone made FDD return one 64 Hz mode and SSI-data lose a mode.
"""

import warnings

import numpy as np
import pytest

from identify_systems import chain5
from oma.core import Record
from oma.identify import identify, select_modes, ssi_cov, stabilization

FS = 80.0


@pytest.fixture(scope="module")
def clean():
    y, truth = chain5(fs=FS, duration=300.0, seed=5)
    return y, truth


def _corrupt(y, case):
    d = y.copy()
    n = d.shape[1]
    t = np.arange(n) / FS
    rms = y.std(axis=1, keepdims=True)
    if case == "spike":
        d[2, 5000] = 1e6
    elif case == "dead":
        d[1] = 0.0
    elif case == "clipped":
        lim = 0.5 * np.abs(d[3]).max()
        d[3] = np.clip(d[3], -lim, lim)
    elif case == "drift":
        d[0] += 5 * rms[0] + 3 * rms[0] * t / t[-1]
    elif case == "lines":
        d += rms * (0.5 * np.sin(2 * np.pi * 16.7 * t + 0.3)
                    + 0.5 * np.sin(2 * np.pi * 50.0 * t + 1.0))[None]
    return d


_BASE = {}


def _base(clean, method):
    if method not in _BASE:
        y, truth = clean
        _BASE[method] = identify(Record(y, fs=FS, channels=truth.channels), method=method)
    return _BASE[method]


CASES = ["spike", "dead", "clipped", "drift", "lines"]


@pytest.mark.parametrize("method", ["ssi-cov", "fdd"])
@pytest.mark.parametrize("case", CASES)
def test_defect_changes_no_mode_and_adds_none(clean, case, method):
    y, truth = clean
    base = _base(clean, method)
    assert base.n_modes == 5
    rec = Record(_corrupt(y, case), fs=FS, channels=truth.channels)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ms = identify(rec, method=method)
    assert ms.n_modes == base.n_modes, (case, ms.frequency_hz, base.frequency_hz)
    assert np.allclose(ms.frequency_hz, base.frequency_hz, rtol=3e-3), (case, ms.frequency_hz)
    assert np.allclose(ms.frequency_hz, truth.frequency_hz, rtol=5e-3)
    text = " ".join(str(w.message) for w in caught)
    if case == "spike":
        assert "m3 at sample 5000" in text
        assert ms.meta["spikes"] == {"m3": [5000]}
    if case == "dead":
        assert "m2" in ms.meta["excluded_channels"] and "m2" not in ms.channels
        assert "left out channel(s) m2" in text
    if case == "clipped":
        assert "m4" in ms.meta["excluded_channels"]
        assert ms.meta["excluded_channels"]["m4"].startswith("clipped")


def test_spike_ssi_data_keeps_every_mode(clean):
    y, truth = clean
    rec = Record(_corrupt(y, "spike"), fs=FS, channels=truth.channels)
    with pytest.warns(UserWarning, match="m3 at sample 5000"):
        ms = identify(rec, method="ssi-data", orders=range(2, 61, 2))
    assert ms.n_modes == 5
    assert np.allclose(ms.frequency_hz, truth.frequency_hz, rtol=5e-3)


def test_lines_are_not_modes_for_every_state_space_method(clean):
    """A sinusoid is a pole of almost zero damping: below min_damping (0.05 %), never a mode."""
    y, truth = clean
    rec = Record(_corrupt(y, "lines"), fs=FS, channels=truth.channels)
    poles = stabilization(ssi_cov(rec, orders=range(2, 41, 2), n_block_rows=30))
    near = (np.abs(poles.frequency_hz - 16.7) < 0.05) | (np.abs(poles.frequency_hz - 50) < 0.1)
    assert near.any() and np.all(poles.damping_ratio[near] < 5e-4)
    assert not np.any(poles.indicators["admissible"][near])
    assert np.any(stabilization(poles, min_damping=0.0).indicators["admissible"][near])
    modes = select_modes(poles)
    assert not np.any(near_line(modes.frequency_hz))


def near_line(f):
    return (np.abs(f - 16.7) < 0.05) | (np.abs(f - 50) < 0.1)


def test_requested_frequencies_never_share_a_pole(clean):
    """--frequencies 4.0,4.1,11.7,11.75 (pairs within 5 % of one mode): each mode goes to
    the nearer request only; the other gets a different pole or nothing, never the same
    pole nor another cluster of the same mode."""
    y, truth = clean
    rec = Record(y, fs=FS, channels=truth.channels)
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        ms = identify(rec, frequencies=[4.0, 4.1, 11.7, 11.75])
    assert len(set(np.round(ms.frequency_hz, 9))) == ms.n_modes
    assert np.sum(np.abs(ms.frequency_hz - 4.0) < 0.02) == 1
    assert np.sum(np.abs(ms.frequency_hz - 11.68) < 0.05) == 1
    assert ms.n_modes >= 2


def test_oversampled_record_is_decimated_to_its_band():
    """A 200 Hz record with nothing above 40 Hz (a logger's anti-alias filter): the default
    orders work (before: 'exceed the numerical rank 95 ... use orders up to 94' and no mode
    at lower orders); the record is decimated to the band that holds energy."""
    from scipy.signal import butter, sosfiltfilt

    y, truth = chain5(fs=200.0, duration=300.0, seed=9)
    sos = butter(8, 40.0, fs=200.0, output="sos")
    y = sosfiltfilt(sos, y, axis=1)
    rec = Record(y, fs=200.0, channels=truth.channels)
    ms = identify(rec)
    assert ms.meta["settings"]["decimation"] >= 2
    sure = ms.certain()
    assert sure.n_modes == 5, ms
    assert np.allclose(sure.frequency_hz, truth.frequency_hz, rtol=2e-3)


def test_dead_reference_channel_is_dropped_from_the_references(clean):
    y, truth = clean
    d = _corrupt(y, "dead")                       # m2 dead
    rec = Record(d, fs=FS, channels=truth.channels)
    with pytest.warns(UserWarning, match=r"reference channel\(s\) \['m2'\] left out"):
        ms = identify(rec, ref_channels=["m2", "m4", "m5"], orders=range(2, 41, 2))
    assert ms.meta["settings"]["ref_channels"] == ["m4", "m5"]
    # the modes come from the reference orders 2:120 with two references: 18.35 Hz for 18.41
    assert np.allclose(ms.certain().frequency_hz[:3], truth.frequency_hz[:3], rtol=5e-3)
    with pytest.raises(ValueError, match="every reference channel was left out"):
        identify(rec, ref_channels=["m2"])
