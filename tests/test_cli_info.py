"""`oma info`: table and JSON summaries, exit status 2 on a read error, every real record."""

import json
from pathlib import Path

import numpy as np
import pytest

from oma.cli import main
from oma.core import Record
from oma.io import write

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata"


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(11)
    t = np.arange(1000) / 250.0
    clipped = np.clip(np.sin(2 * np.pi * 3 * t), -0.7, 0.7)
    rec = Record(np.vstack([rng.normal(size=t.size), clipped, np.zeros(t.size)]), 250.0,
                 ["A1", "A2", "A3"], positions=[[1, 0, 0], [2, 0, 0], [3, 0, 0]])
    return write(rec, tmp_path / "r.csv"), write(rec, tmp_path / "r.h5"), rec


def _json_lines(capsys):
    out = capsys.readouterr().out.strip().splitlines()
    return [json.loads(line) for line in out]


def test_json_one_object_per_file(files, capsys):
    csv, h5, rec = files
    assert main(["info", "--json", str(csv), str(h5)]) == 0
    objs = _json_lines(capsys)
    assert len(objs) == 2
    for o in objs:
        assert o["fs"] == 250.0
        assert o["n_samples"] == 1000
        assert o["duration"] == 4.0
        assert o["channels"] == ["A1", "A2", "A3"]
        assert o["units"] == ["m/s^2"] * 3
        assert o["stats"]["A2"]["max"] == pytest.approx(0.7)
        assert o["stats"]["A3"]["rms"] == 0.0
        x = rec.channel("A1")
        assert o["stats"]["A1"]["rms"] == pytest.approx(np.sqrt(np.mean(x**2)))
        kinds = {(q["channel"], q["kind"]) for q in o["quality"]}
        assert kinds == {("A2", "clipped"), ("A3", "dead")}
    assert [o["format"] for o in objs] == ["csv", "hdf5"]


def test_table(files, capsys):
    csv, _, _ = files
    assert main(["info", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "fs 250 Hz, 1000 samples, 4 s, 3 channels" in out
    assert "A2: clipped" in out and "A3: dead" in out


def test_read_error_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,A1\n0,1\n0.01,x\n")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "line 3, column 2" in err


def test_missing_file_among_good_ones(files, tmp_path, capsys):
    csv, _, _ = files
    assert main(["info", "--json", str(tmp_path / "missing.csv"), str(csv)]) == 2
    captured = capsys.readouterr()
    assert "missing.csv: file not found" in captured.err
    assert len(captured.out.strip().splitlines()) == 1


def test_fs_only_for_files_without_rate(files, tmp_path, capsys):
    csv, _, _ = files
    asc = tmp_path / "m.asc"
    asc.write_text("1 2\n3 5\n2 1\n")
    assert main(["info", str(asc)]) == 2
    assert "--fs HZ" in capsys.readouterr().err
    assert main(["info", "--json", "--fs", "40", str(asc), str(csv)]) == 0
    a, c = _json_lines(capsys)
    assert a["fs"] == 40.0 and c["fs"] == 250.0


def test_layout_option(files, tmp_path, capsys):
    csv, _, _ = files
    lay = tmp_path / "layout.csv"
    lay.write_text("name,x,y,z,direction\nA1,9.5,1.0,0.0,y\n")
    assert main(["info", "--json", "--layout", str(lay), str(csv)]) == 0
    (o,) = _json_lines(capsys)
    assert o["positions"][0] == [9.5, 1.0, 0.0]
    assert o["directions"][0] == "y"


REAL = [("htc_heritage_court_tower/dherita1.asc", ["--fs", "40"], 40.0, 6, 13108),
        ("htc_heritage_court_tower/dherita2.asc", ["--fs", "40"], 40.0, 8, 13108),
        ("htc_heritage_court_tower/dherita3.asc", ["--fs", "40"], 40.0, 8, 13108),
        ("htc_heritage_court_tower/dherita4.asc", ["--fs", "40"], 40.0, 8, 13108),
        ("ufjf_lab_frame_impact/M0_001.mat", ["--fs", "500"], 500.0, 4, 4096),
        ("ufjf_lab_frame_impact/M1_001.mat", ["--fs", "500"], 500.0, 4, 4096),
        ("ufjf_lab_frame_impact/M2_001.mat", ["--fs", "500"], 500.0, 4, 4096),
        ("unibw_munich_test_bridge/UniBw_2022-04-11_ref_support_load_01AllM100Hz.csv.zip", [],
         100.0, 4, 72000)]


@pytest.mark.realdata
@pytest.mark.parametrize("rel,extra,fs,n_ch,n", REAL, ids=[r[0].split("/")[-1] for r in REAL])
def test_info_json_on_real_records(rel, extra, fs, n_ch, n, capsys):
    path = REALDATA / rel
    if not path.exists():
        pytest.skip(f"real data not available: {path.name} is absent (public records are optional)")
    assert main(["info", "--json", *extra, str(path)]) == 0
    (o,) = _json_lines(capsys)
    assert o["fs"] == pytest.approx(fs)
    assert len(o["channels"]) == n_ch and o["n_samples"] == n
    assert isinstance(o["quality"], list)
