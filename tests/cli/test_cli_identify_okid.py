"""oma identify --method okid-era --inputs CH: input-output identification from the command line."""

import json

import numpy as np
import pytest

from oma.cli import main


def _bilinear_frequency(f, fs):
    """Where the bilinear (Tustin) discretisation without prewarping puts a mode of f Hz."""
    return fs / np.pi * np.arctan(np.pi * f / fs)


@pytest.fixture(scope="module")
def base_motion_record(tmp_path_factory):
    from scipy import signal

    from oma.core import Record
    from oma.io import write

    rng = np.random.default_rng(7)
    fs, n = 50.0, 30000
    g = rng.standard_normal(n)  # the measured base acceleration
    modal = []
    for f, z in ((2.0, 0.02), (5.0, 0.01)):
        w = 2 * np.pi * f
        b, a, _ = signal.cont2discrete(([-1.0, 0.0, 0.0], [1.0, 2 * z * w, w * w]), 1 / fs,
                                       method="bilinear")
        modal.append(signal.lfilter(b.ravel(), a, g))
    y = np.vstack([modal[0] + 0.6 * modal[1], 0.8 * modal[0] - 0.5 * modal[1]])
    y += 0.01 * y.std() * rng.standard_normal(y.shape)
    path = tmp_path_factory.mktemp("okid") / "base.csv"
    write(Record(np.vstack([g, y]), fs, ["G", "A1", "A2"]), path)
    return path, fs


def test_okid_era_from_the_command_line(base_motion_record, tmp_path):
    import oma.identify.auto as auto

    if "okid-era" not in auto.METHODS:
        pytest.skip("the identifier has no okid-era yet")
    path, fs = base_motion_record
    out = tmp_path / "modes.json"
    assert main(["identify", str(path), "--method", "okid-era", "--inputs", "G", "--orders",
                 "2:20", "-o", str(out), "-q"]) == 0
    d = json.loads(out.read_text())
    assert d["method"] == "okid-era" and d["inputs"] == ["G"]
    f = np.array([m["frequency_hz"] for m in d["modes"]])
    z = np.array([m["damping_ratio"] for m in d["modes"]])
    assert f.size == 2
    for k, (ft, zt) in enumerate(((2.0, 0.02), (5.0, 0.01))):
        assert f[k] == pytest.approx(_bilinear_frequency(ft, fs), rel=0.005)
        assert z[k] == pytest.approx(zt, rel=0.15)
