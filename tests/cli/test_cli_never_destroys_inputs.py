"""Every command refuses, before any work, an output that is an input or a bad path (exit 2).

The data-loss cases assert that the input file's bytes are unchanged; the
bad-path cases replace the heavy function by one that fails if it is called,
so they prove the refusal comes before any computation.
"""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

import oma.campaign
import oma.io
import oma.sim
from oma.cli import main
from oma.core import Record
from oma.io import write

SCENARIO = """\
[bridge]
span = 15.0
mass_per_length = 12000.0
decks = [ { name = "A", y = 0.0 } ]

[bridge.beam]
EI = 2.87e9
m = 12000.0
zeta = 0.02
max_frequency = 30.0

[[sensors]]
name = "A1"
x = 7.5
y = 0.0
z = 0.0
deck = "A"
direction = "z"
units = "m/s^2"

[[passages]]
file = "passage_1.csv"
speed = 30.0
t_entry = 1.0
direction = "x+"
train = "t"

[trains.t]
[[trains.t.vehicles]]
model = "moving_force"
axle_positions = [0.0, -2.5]
axle_loads = [100000.0, 100000.0]
"""


def _digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _not_called(*args, **kwargs):
    raise AssertionError("the computation started although an output path was bad")


@pytest.fixture
def record(tmp_path):
    rng = np.random.default_rng(3)
    rec = Record(rng.standard_normal((3, 2000)), 100.0, ["A1", "A2", "A3"])
    return write(rec, tmp_path / "passage_1.csv")


@pytest.fixture
def scenario(tmp_path):
    rng = np.random.default_rng(4)
    write(Record(0.01 * rng.standard_normal((1, 2560)), 256.0, ["A1"]), tmp_path / "passage_1.csv")
    p = tmp_path / "scenario.toml"
    p.write_text(SCENARIO)
    return p


def _err_line(capsys, command):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    lines = err.splitlines()
    assert lines and lines[-1].startswith(f"oma {command}: error: ")
    return lines[-1]


# ----------------------------------------------------------------------------- data loss
@pytest.mark.parametrize("option", ["--out", "-o", "--json"])
def test_identify_output_equal_to_the_record(record, option, capsys, monkeypatch):
    before = _digest(record)
    monkeypatch.setattr(oma.io, "read", _not_called)
    assert main(["identify", str(record), option, str(record), "--fs", "100"]) == 2
    line = _err_line(capsys, "identify")
    assert "is an input of this run" in line and str(record) in line
    assert _digest(record) == before


def test_identify_output_equal_to_the_layout(record, tmp_path, capsys, monkeypatch):
    layout = tmp_path / "sensors.csv"
    layout.write_text("name,x,y,z,direction\nA1,1,0,0,z\n")
    before = _digest(layout)
    monkeypatch.setattr(oma.io, "read", _not_called)
    assert main(["identify", str(record), "--layout", str(layout), "-o", str(layout)]) == 2
    assert "is an input of this run" in _err_line(capsys, "identify")
    assert _digest(layout) == before


def test_identify_plot_and_out_the_same_file(record, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(oma.io, "read", _not_called)
    out = tmp_path / "x.png"
    assert main(["identify", str(record), "-o", str(out), "--plot", str(out)]) == 2
    assert "are the same file" in _err_line(capsys, "identify")


def test_simulate_out_equal_to_a_passage_record(scenario, capsys, monkeypatch):
    passage = scenario.parent / "passage_1.csv"
    before = _digest(passage)
    monkeypatch.setattr("oma.cli.simulate.bridge_from_scenario", _not_called)
    monkeypatch.chdir(scenario.parent)
    assert main(["simulate", "scenario.toml", "--passage", "1", "--out", "passage_1.csv"]) == 2
    line = _err_line(capsys, "simulate")
    assert "is an input of this run" in line and str(passage) in line
    assert _digest(passage) == before


def test_simulate_out_equal_to_the_scenario(scenario, capsys, monkeypatch):
    before = _digest(scenario)
    monkeypatch.setattr("oma.cli.simulate.bridge_from_scenario", _not_called)
    assert main(["simulate", str(scenario), "-o", str(scenario)]) == 2
    assert "is an input of this run" in _err_line(capsys, "simulate")
    assert _digest(scenario) == before


def test_sweep_outputs_equal_to_inputs(scenario, capsys, monkeypatch):
    passage = scenario.parent / "passage_1.csv"
    before = _digest(scenario), _digest(passage)
    monkeypatch.setattr(oma.sim, "sweep", _not_called)
    for opt, target in (("--out", passage), ("--csv", passage), ("--json", scenario),
                        ("--plot", scenario)):
        assert main(["sweep", str(scenario), "--train", "t", opt, str(target)]) == 2
        assert "is an input of this run" in _err_line(capsys, "sweep")
    assert (_digest(scenario), _digest(passage)) == before


def test_info_never_writes_over_a_record(record, capsys):
    before = _digest(record)
    # -o/--out (the table) equal to the record: refused
    assert main(["info", str(record), "-o", str(record)]) == 2
    assert "is an input of this run" in _err_line(capsys, "info")
    # --json FILE equal to the record: a record name after --json is the old flag form, so the
    # JSON goes to stdout and the record is read, never written
    assert main(["info", str(record), "--json", str(record)]) == 0
    for line in capsys.readouterr().out.strip().splitlines():
        assert json.loads(line)["file"] == str(record)
    assert _digest(record) == before


def test_info_json_to_a_json_input_is_refused(tmp_path, capsys):
    # a JSON-named input given as the output
    rec = Record(np.random.default_rng(0).standard_normal((2, 500)), 50.0, ["a", "b"])
    h5 = write(rec, tmp_path / "r.h5")
    out = tmp_path / "summary.json"
    assert main(["info", str(h5), "--json", str(out), "-o", str(out)]) == 2
    assert "are the same file" in _err_line(capsys, "info")


def test_demo_report_and_json_never_inputs(scenario, tmp_path, capsys, monkeypatch):
    before = _digest(scenario)
    monkeypatch.setattr(oma.campaign, "run_campaign", _not_called)
    assert main(["demo", "--samples", str(tmp_path), "--scenario", str(scenario),
                 "--json", str(scenario)]) == 2
    assert "is an input of this run" in _err_line(capsys, "demo")
    assert _digest(scenario) == before


# ----------------------------------------------------------------------------- bad paths, early
def test_identify_folder_for_a_file(record, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(oma.io, "read", _not_called)
    assert main(["identify", str(record), "-o", str(tmp_path)]) == 2
    assert "is a folder where a file is expected" in _err_line(capsys, "identify")


def test_identify_unwritable_output(record, capsys, monkeypatch):
    monkeypatch.setattr(oma.io, "read", _not_called)
    assert main(["identify", str(record), "--plot", "/proc/oma-test/stab.png"]) == 2
    assert "cannot write into the folder" in _err_line(capsys, "identify")


def test_identify_output_below_a_file(record, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(oma.io, "read", _not_called)
    assert main(["identify", str(record), "-o", str(record) + "/modes.json"]) == 2
    assert "is a file, not a folder" in _err_line(capsys, "identify")


def test_demo_report_that_is_a_file(scenario, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(oma.campaign, "run_campaign", _not_called)
    f = tmp_path / "report"
    f.write_text("not a folder")
    assert main(["demo", "--samples", str(tmp_path), "--scenario", str(scenario),
                 "--report", str(f)]) == 2
    assert "is a file where a folder is expected" in _err_line(capsys, "demo")
    assert f.read_text() == "not a folder"


def test_demo_refuses_a_foreign_report_folder_without_force(scenario, tmp_path, capsys,
                                                             monkeypatch):
    def fake_campaign(*a, report_dir=None, json_path=None, **k):
        raise AssertionError("should not run")

    monkeypatch.setattr(oma.campaign, "run_campaign", fake_campaign)
    d = tmp_path / "mine"
    d.mkdir()
    (d / "thesis.tex").write_text("precious")
    assert main(["demo", "--samples", str(tmp_path), "--scenario", str(scenario),
                 "--report", str(d), "-q"]) == 2
    assert "not written by oma" in _err_line(capsys, "demo")
    assert (d / "thesis.tex").read_text() == "precious"


def test_simulate_folder_for_file_and_unwritable(scenario, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("oma.cli.simulate.bridge_from_scenario", _not_called)
    assert main(["simulate", str(scenario), "-o", str(tmp_path)]) == 2
    assert "is a folder where a file is expected" in _err_line(capsys, "simulate")
    assert main(["simulate", str(scenario), "-o", "/proc/oma-test/sim.csv"]) == 2
    assert "cannot write into the folder" in _err_line(capsys, "simulate")


def test_sweep_too_many_speeds_refused_before_work(scenario, capsys, monkeypatch):
    monkeypatch.setattr(oma.sim, "sweep", _not_called)
    assert main(["sweep", str(scenario), "--train", "t", "--speeds", "100:400:0.001"]) == 2
    assert "more than the limit" in _err_line(capsys, "sweep")


# ----------------------------------------------------------------------------- real runs
def test_simulate_creates_missing_parents_and_writes_atomically(scenario, tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "sim.csv"
    assert main(["simulate", str(scenario), "-o", str(out), "-q"]) == 0
    rec = oma.io.read(out)
    assert list(rec.channels) == ["A1"] and rec.fs == pytest.approx(256.0)
    assert sorted(p.name for p in out.parent.iterdir()) == ["sim.csv"]  # no temporary left


def test_sweep_json_is_strict_and_progress_chunks_change_nothing(scenario, tmp_path, capsys):
    from oma.cli.simulate import bridge_from_scenario
    from oma.cli.sweep import _sweep_with_progress
    from oma.scenario import load_scenario

    out = tmp_path / "sweep.json"
    assert main(["sweep", str(scenario), "--train", "t", "--speeds", "100:200:2", "--json",
                 str(out), "-o", str(tmp_path / "sweep.csv"), "-q"]) == 0

    def refuse(c):
        raise ValueError(c)

    d = json.loads(out.read_text(), parse_constant=refuse)
    assert len(d["speeds_kmh"]) == 51 and len(d["max_acceleration"]) == 51
    sc = load_scenario(scenario)
    bridge = bridge_from_scenario(sc)
    v = np.arange(100, 201, 2) / 3.6
    whole = oma.sim.sweep(bridge, sc.train("t"), v)
    parts = _sweep_with_progress(oma.sim.sweep, bridge, sc.train("t"), v, points=None,
                                 track_y=0.0, quiet=True)
    np.testing.assert_array_equal(parts.max_acceleration, whole.max_acceleration)
    np.testing.assert_array_equal(parts.speeds, whole.speeds)
