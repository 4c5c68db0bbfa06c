"""``oma simulate`` on the sample scenario: the record reads back and matches the measured one."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from oma.cli import main
from oma.core import ModalSet

SAMPLES = Path(__file__).resolve().parents[2] / "sample_records"
SCENARIO = SAMPLES / "scenario.toml"

pytestmark = pytest.mark.skipif(not (SAMPLES / "truth.json").exists(),
                                reason="sample_records/ not generated")


@pytest.fixture()
def modes_file(tmp_path):
    d = json.loads((SAMPLES / "truth.json").read_text())
    ch = [s["name"] for s in d["sensors"]]
    pos = np.array([(s["x"], s["y"], s["z"]) for s in d["sensors"]])
    S = np.array([[m["shape"][c] for m in d["modes"]] for c in ch], dtype=complex)
    ms = ModalSet([m["frequency_hz"] for m in d["modes"]], [m["damping_ratio"] for m in d["modes"]],
                  S, ch, pos, ["z"] * len(ch))
    return ms.save(tmp_path / "modes.json")


def _point_load_scenario(tmp_path):
    """The sample scenario with ``[track] kind = "none"``: the samples are point-load passages
    (a scenario without [track] spreads the loads over the sleepers)."""
    import re

    text = SCENARIO.read_text()
    if "[track]" in text:
        return SCENARIO
    text = re.sub(r'file = "([^"]+)"', lambda m: f'file = "{(SAMPLES / m.group(1)).as_posix()}"',
                  text)
    # a top-level table must come before the array tables
    first = text.index("[bridge]")
    text = text[:first] + '[track]\nkind = "none"\n\n' + text[first:]
    f = tmp_path / "scenario_point_loads.toml"
    f.write_text(text)
    return f


@pytest.mark.parametrize("passage", [1, 2])
def test_simulate_cli_reproduces_the_sample_passage(tmp_path, modes_file, passage, capsys):
    from oma.io import read

    out = tmp_path / "sim.csv"
    scenario = _point_load_scenario(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # 3 sensor positions along x for 4 modes
        rc = main(["simulate", str(scenario), "--passage", str(passage), "--modes", str(modes_file),
                   "--out", str(out)])
    assert rc == 0
    assert "wrote" in capsys.readouterr().out
    sim = read(out)
    meas = read(SAMPLES / f"passage_{passage}.csv")
    assert sim.channels == meas.channels and sim.n_samples == meas.n_samples
    assert sim.fs == meas.fs
    # the samples are exact moving-force passages plus 2e-3 m/s^2 of noise
    resid = np.std(sim.data - meas.data)
    assert resid < 3e-3
    assert np.abs(sim.data).max() > 1.0


def test_simulate_cli_without_a_bridge_names_the_fix(tmp_path, capsys):
    text = SCENARIO.read_text().replace('[ambient]\nfile = "ambient.csv.gz"\n', "")
    assert "[ambient]" not in text
    sc = tmp_path / "no_bridge.toml"
    sc.write_text(text)
    for f in SAMPLES.glob("passage_*.csv"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    rc = main(["simulate", str(sc), "--passage", "1", "--out", str(tmp_path / "x.csv")])
    assert rc == 2
    err = capsys.readouterr().err
    # the scenario parser already refuses a campaign with neither modes source
    assert "[ambient]" in err and "[bridge.beam]" in err


def test_simulate_cli_bad_passage(tmp_path, modes_file, capsys):
    rc = main(["simulate", str(SCENARIO), "--passage", "7", "--modes", str(modes_file),
               "--out", str(tmp_path / "x.csv")])
    assert rc == 2
    assert "passage 7 does not exist" in capsys.readouterr().err


def test_simulate_cli_beam_scenario_displacement(tmp_path, capsys):
    from oma.io import read

    text = SCENARIO.read_text().replace("[bridge]\n", "[bridge]\nbeam = { EI = 6e9, m = 12000.0, "
                                        "zeta = 0.02 }\n", 1)
    sc = tmp_path / "beam.toml"
    sc.write_text(text)
    for f in SAMPLES.iterdir():
        if f.suffix in (".csv", ".gz"):
            (tmp_path / f.name).write_bytes(f.read_bytes())
    out = tmp_path / "d.csv"
    rc = main(["simulate", str(sc), "--passage", "2", "--out", str(out), "--quantity",
               "displacement", "--fs", "200", "--duration", "6"])
    assert rc == 0, capsys.readouterr().err
    rec = read(out)
    assert rec.units[0] == "m" and rec.fs == 200.0 and rec.n_samples == 1200
    assert rec.data.min() < -1e-4
