"""Identification with default settings on measured records (laboratory frame under impact,
a bridge load test), checked against the records' own spectral peaks."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from oma.identify import identify
from oma.io import read

REALDATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "realdata"
UFJF = REALDATA / "ufjf_lab_frame_impact"
UNIBW = (REALDATA / "unibw_munich_test_bridge"
         / "UniBw_2022-04-11_ref_support_load_01AllM100Hz.csv.zip")

pytestmark = pytest.mark.realdata


def _need(path):
    if not path.exists():
        pytest.skip(f"measured record {path.name} not present")


def _quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*a, **k)


# spectral peaks of the frame (Welch, nperseg 1024, lines 0.49 Hz apart) per damage state
UFJF_PEAKS = {"M0": (4.39, 15.14, 41.50, 60.55), "M1": (4.39, 14.65, 37.60, 55.18),
              "M2": (4.39, 14.65, 33.20, 53.22)}


@pytest.mark.parametrize("state", ["M0", "M1", "M2"])
def test_frame_impact_modes_by_ssi_cov(state):
    """SSI-cov with its defaults on each of the 5 impact repeats of a damage state: the
    four spectral peaks within 0.5 Hz (one Welch line; the first, 4.4 Hz, within 20 %)
    in every repeat, the repeats agreeing within 1 % (the third mode of the intact
    frame spreads 41.34 .. 41.66 Hz over the repeats).

    Measured (repeat 001): M0 4.484, 14.935, 41.629, 60.516 Hz; M1 4.327, 14.683,
    37.320, 55.223 Hz; M2 4.203, 14.551, 33.272, 53.178 Hz.
    """
    files = [UFJF / f"{state}_{k:03d}.mat" for k in range(1, 6)]
    _need(files[0])
    got = []
    for p in files:
        ms = _quiet(identify, read(p, fs=500.0))
        row = []
        for f in UFJF_PEAKS[state]:
            j = int(np.argmin(np.abs(ms.frequency_hz - f)))
            assert abs(ms.frequency_hz[j] - f) < 0.5 or (f < 5 and abs(ms.frequency_hz[j] - f)
                                                         < 0.2 * f), (p.name, f, ms.frequency_hz)
            row.append(ms.frequency_hz[j])
        got.append(row)
    got = np.array(got)
    assert np.all(got.max(axis=0) / got.min(axis=0) - 1 < 0.01), got.round(3)


def test_frame_damage_lowers_the_upper_modes():
    _need(UFJF / "M0_001.mat")
    f = {}
    for s in ("M0", "M1", "M2"):
        ms = _quiet(identify, read(UFJF / f"{s}_001.mat", fs=500.0))
        f[s] = [ms.frequency_hz[int(np.argmin(np.abs(ms.frequency_hz - v)))]
                for v in UFJF_PEAKS[s][2:]]
    assert f["M0"][0] > f["M1"][0] > f["M2"][0]
    assert f["M0"][1] > f["M1"][1] > f["M2"][1]


def test_bridge_load_test_mixed_units():
    """The bridge record holds an accelerometer (g), a strain gauge, a load cell and an
    inclinometer.  With the channels weighed alike (each divided by its std), SSI-cov
    finds the accelerometer's spectral peaks 5.8, 10.8, 12.5, 16.3, 17.2 and 18.8 Hz
    within 1.5 % (the record's own Welch peaks, lines 0.012 Hz apart; 12.5 Hz shows
    in the first 4 minutes only), and FDD no longer returns only the load cell's
    quasi-static content (3.1 Hz before the channels were weighed)."""
    _need(UNIBW)
    rec = read(UNIBW)
    ms = _quiet(identify, rec)
    assert ms.meta["settings"]["channel_scaling"]
    for f in (5.85, 10.8, 12.5, 16.3, 17.2, 18.8):
        assert np.min(np.abs(ms.frequency_hz / f - 1)) < 0.015, (f, ms.frequency_hz.round(2))
    fd = _quiet(identify, rec, method="fdd")
    for f in (5.85, 10.8):
        assert np.min(np.abs(fd.frequency_hz / f - 1)) < 0.015, (f, fd.frequency_hz.round(2))
