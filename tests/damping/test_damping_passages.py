"""Many passages: the damping table, the CLI, and the sample passages' true damping."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from oma.cli import main
from oma.core import Record
from oma.damping import auto_bands, band_energy_fraction, damping_table, passage_damping

SAMPLES = Path(__file__).resolve().parents[2] / "sample_records"
MODES = [(5.0, 0.02, (1.0, 0.6)), (13.0, 0.015, (0.4, -1.0))]


def synthetic_passage(t_entry=2.0, t_exit=6.0, duration=14.0, fs=256.0, seed=0, scale=1.0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    x = np.zeros((2, t.size))
    for f, z, shape in MODES:
        w = 2 * np.pi * f
        on = (t >= t_entry) & (t < t_exit)
        forced = np.where(on, (0.6 + 0.4 * np.sin(2 * np.pi * 0.7 * t)) * np.sin(w * t), 0.0)
        free = np.where(t >= t_exit, np.exp(-z * w * (t - t_exit)) * np.sin(w * t), 0.0)
        for c in range(2):
            x[c] += scale * shape[c] * (forced + free)
    x += 0.002 * rng.standard_normal(x.shape)
    return Record(x, fs, channels=["A", "B"], meta={"file": f"synthetic_{seed}.csv"})


def test_table_per_passage_and_mean():
    recs = [synthetic_passage(seed=s, scale=1 + 0.5 * s) for s in range(3)]
    table = damping_table(recs, speeds=[20.0, 25.0, 30.0], t_entry=2.0, t_exit=6.0)
    for col in ("file", "passage", "speed", "peak_acceleration", "mode", "frequency_hz",
                "damping_ratio", "method"):
        assert col in table.columns
    per = table[table["passage"] != "mean"]
    mean = table[table["passage"] == "mean"]
    assert len(per) == 6 and len(mean) == 2
    assert list(per["file"][:2]) == ["synthetic_0.csv"] * 2
    assert list(per["speed"].unique()) == [20.0, 25.0, 30.0]
    for k, (f, z, _) in enumerate(MODES, start=1):
        rows = per[per["mode"] == k]
        np.testing.assert_allclose(rows["frequency_hz"], f, rtol=0.005)
        np.testing.assert_allclose(rows["damping_ratio"], z, rtol=0.05)
        m = mean[mean["mode"] == k].iloc[0]
        assert m["n"] == 3
        assert m["damping_ratio"] == pytest.approx(rows["damping_ratio"].mean())
        assert m["damping_std"] == pytest.approx(rows["damping_ratio"].std(ddof=1))
    assert per["peak_acceleration"].is_monotonic_increasing


@pytest.mark.parametrize("method", ["prony", "matrix_pencil", "era", "log_decrement"])
def test_methods_on_one_passage(method):
    if method == "era":
        pytest.importorskip("oma.identify.era")
    res = passage_damping(synthetic_passage(), t_entry=2.0, t_exit=6.0, method=method)
    assert len(res.estimates) == 2
    assert res.bands[0][0] < 5.0 < res.bands[0][1] < 13.0 < res.bands[1][1]
    z = [e.damping_ratio[0] for e in res.estimates]
    np.testing.assert_allclose(z, [0.02, 0.015], rtol=0.08)
    assert "chebyshev" in [p["step"] for p in res.decays[0].provenance]


def test_band_and_modes_options():
    rec = synthetic_passage()
    res = passage_damping(rec, band=(3.0, 16.0), n_modes=2, t_entry=2.0, t_exit=6.0)
    assert len(res.estimates) == 1 and res.estimates[0].n_components == 2
    bands = auto_bands(res.segments.free, n_modes=1)
    assert len(bands) == 1 and bands[0][0] < 5.0 < bands[0][1]
    assert band_energy_fraction(res.segments.free, (40.0, 60.0)) < 1e-4


def test_start_check_moves_past_forced_vibration():
    """The stated exit is 0.6 s early: an 8.7 Hz forced vibration still runs over the
    8 Hz free decay.  Refitting from later starts until two agree recovers zeta."""
    fs = 256.0
    t = np.arange(int(14 * fs)) / fs
    w = 2 * np.pi * 8.0
    x = np.where(t >= 6.0, np.exp(-0.02 * w * (t - 6.0)) * np.sin(w * (t - 6.0)), 0.0)
    x += np.where((t >= 2.0) & (t < 6.6), 0.4 * np.sin(2 * np.pi * 8.7 * t), 0.0)
    x += 0.002 * np.random.default_rng(0).standard_normal(t.size)
    rec = Record(x, fs)
    plain = passage_damping(rec, t_entry=2.0, t_exit=6.0, band=(6.0, 11.0))
    assert plain.meta["start_check"] is False          # axle times given: trusted
    assert abs(plain.estimates[0].damping_ratio[0] / 0.02 - 1) > 0.10
    assert plain.estimates[0].quality != "good"        # ... but the checks see the forcing
    checked = passage_damping(rec, t_entry=2.0, t_exit=6.0, band=(6.0, 11.0), start_check=True)
    assert checked.meta["t_fit"][0] > 6.0
    assert checked.estimates[0].damping_ratio[0] == pytest.approx(0.02, rel=0.07)
    assert checked.to_dataframe()["t_fit"].iloc[0] == checked.meta["t_fit"][0]


def test_bad_passages():
    rec = synthetic_passage()
    with pytest.raises(ValueError, match="holds .* of the free decay's power"):
        passage_damping(rec, band=(40.0, 60.0), t_entry=2.0, t_exit=6.0)
    with pytest.raises(ValueError, match="no free-vibration tail"):
        passage_damping(rec, t_entry=2.0, t_exit=13.5)
    with pytest.raises(ValueError, match="method"):
        passage_damping(rec, method="guess")
    with pytest.raises(ValueError, match="one mode per band"):
        passage_damping(rec, band=(3.0, 16.0), n_modes=2, t_exit=6.0, t_entry=2.0,
                        method="log_decrement")


def _write_csv(rec, path):
    df = rec.to_dataframe().reset_index()
    df.to_csv(path, index=False)


def test_cli_writes_csv_and_figure(tmp_path, capsys):
    f = tmp_path / "p1.csv"
    _write_csv(synthetic_passage(), f)
    out, png = tmp_path / "damping.csv", tmp_path / "decay.png"
    rc = main(["damping", str(f), "--t-exit", "6.0", "--out", str(out), "--plot", str(png)])
    assert rc == 0
    table = pd.read_csv(out)
    assert {"file", "mode", "frequency_hz", "damping_ratio", "method"} <= set(table.columns)
    per = table[table["passage"] != "mean"]
    np.testing.assert_allclose(per["damping_ratio"], [0.02, 0.015], rtol=0.08)
    assert png.stat().st_size > 10_000
    assert "damping_%" in capsys.readouterr().out


def test_table_from_paths(tmp_path):
    f = tmp_path / "p1.csv"
    _write_csv(synthetic_passage(), f)
    table = damping_table([f], t_entry=2.0, t_exit=6.0, with_mean=False)
    assert list(table["file"]) == [str(f)] * 2
    np.testing.assert_allclose(table["damping_ratio"], [0.02, 0.015], rtol=0.08)


def test_cli_bad_input_exit_status(tmp_path, capsys):
    f = tmp_path / "p1.csv"
    _write_csv(synthetic_passage(), f)
    assert main(["damping", str(f), "--t-exit", "13.5"]) == 2
    assert "no free-vibration tail" in capsys.readouterr().err
    assert main(["damping", str(f), "--t-exit", "6", "--band", "40", "60"]) == 2
    assert "no mode to fit" in capsys.readouterr().err
    assert main(["damping", str(f), str(f), "--t-exit", "6", "7", "8"]) == 2


def _truth():
    path = SAMPLES / "truth.json"
    if not path.exists():
        pytest.skip("sample_records/ not generated (run sample_records/make_samples.py)")
    return json.loads(path.read_text())


@pytest.mark.parametrize("timing", ["envelope", "axles"])
def test_cli_on_sample_passages_recovers_true_damping(tmp_path, timing):
    truth = _truth()
    files = [str(SAMPLES / f"{p['file']}.csv") for p in truth["passages"]]
    out, png = tmp_path / "damping.csv", tmp_path / "decay.png"
    args = ["damping", *files, "--out", str(out), "--plot", str(png)]
    if timing == "axles":
        args += ["--t-exit", *[str(p["t_exit"]) for p in truth["passages"]]]
    assert main(args) == 0
    table = pd.read_csv(out)
    per = table[table["passage"] != "mean"]
    assert png.exists()
    for i, p in enumerate(truth["passages"], start=1):
        rows = per[per["passage"].astype(str) == str(i)]
        for mode in truth["modes"]:
            k = int(np.argmin(np.abs(rows["frequency_hz"] - mode["frequency_hz"])))
            row = rows.iloc[k]
            assert row["frequency_hz"] == pytest.approx(mode["frequency_hz"], rel=0.01)
            assert row["damping_ratio"] == pytest.approx(mode["damping_ratio"], rel=0.10), (
                p["file"], mode["name"], row["damping_ratio"])
