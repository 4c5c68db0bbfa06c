"""Real measured records read with the right shapes and rates (skipped when absent)."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from oma.io import read

REALDATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "realdata"

pytestmark = pytest.mark.realdata

HTC = REALDATA / "htc_heritage_court_tower"
UFJF = REALDATA / "ufjf_lab_frame_impact"
UNIBW = REALDATA / "unibw_munich_test_bridge" / "UniBw_2022-04-11_ref_support_load_01AllM100Hz.csv.zip"


def _need(path):
    if not path.exists():
        pytest.skip(f"real data not available: {path.name} is absent")


@pytest.mark.parametrize("setup,n_channels", [(1, 6), (2, 8), (3, 8), (4, 8)])
def test_heritage_court_tower_setups(setup, n_channels):
    path = HTC / f"dherita{setup}.asc"
    _need(path)
    rec = read(path, fs=40.0)
    assert rec.shape == (n_channels, 13108)
    assert rec.fs == 40.0
    assert rec.duration == pytest.approx(327.7)
    assert np.isfinite(rec.data).all()
    rms = np.sqrt(np.mean(rec.data**2, axis=1))
    assert 0.01 < rms.mean() < 1.0  # README: rms about 0.1
    assert not rec.quality()


def test_heritage_court_tower_needs_fs():
    path = HTC / "dherita1.asc"
    _need(path)
    with pytest.raises(ValueError, match="pass fs="):
        read(path)


@pytest.mark.parametrize("name", ["M0_001.mat", "M1_003.mat", "M2_005.mat"])
def test_lab_frame_decays(name):
    path = UFJF / name
    _need(path)
    rec = read(path, fs=500.0)
    assert rec.shape == (4, 4096)
    assert rec.duration == pytest.approx(8.192)
    assert rec.meta["variable"] == "X"
    # an impact near samples 37-52 (README), then free decay
    peak = np.argmax(np.abs(rec.data).max(axis=0))
    assert 20 <= peak <= 80
    first, last = np.abs(rec.data[:, :500]).max(), np.abs(rec.data[:, -500:]).max()
    assert last < 0.5 * first


def test_unibw_bridge_csv_in_zip():
    _need(UNIBW)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no quality warnings on this record
        rec = read(UNIBW)
    assert rec.shape == (4, 72000)
    assert rec.fs == pytest.approx(100.0)
    assert rec.duration == pytest.approx(720.0)
    assert rec.channels == ("ACC01_z", "DMS_AS", "FRC-01", "INC01")
    assert rec.units == ("m/s^2", "strain", "N", "rad")
    assert rec.t0.year == 2022 and rec.t0.hour == 8
    acc = rec.channel("ACC01_z")
    # README: std 1.5e-4 g of the accelerometer; jack force 234..246 kN
    assert np.std(acc) / 9.80665 == pytest.approx(1.5e-4, rel=0.3)
    force = rec.channel("FRC-01")
    assert 230e3 < force.min() < force.max() < 250e3


def test_unibw_channel_subset():
    _need(UNIBW)
    rec = read(UNIBW, channels="ACC01_z")
    assert rec.shape == (1, 72000)
