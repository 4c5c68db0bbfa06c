"""``oma damping`` on the command line: outputs, refusals, --method all, free decays."""

import json

import numpy as np
import pandas as pd
import pytest

from oma.cli import main
from oma.core import Record

from test_damping_trust import passage  # noqa: E402 - the synthetic passage with known modes


def _csv(rec, path):
    rec.to_dataframe().reset_index().to_csv(path, index=False)
    return path


def _free_decay_csv(path, fs=200.0):
    t = np.arange(int(8 * fs)) / fs
    x = np.exp(-0.015 * 2 * np.pi * 6 * t) * np.cos(2 * np.pi * 6 * t)
    x += 0.002 * np.random.default_rng(0).standard_normal(t.size)
    return _csv(Record(np.vstack([x, 0.6 * x]), fs, channels=["A", "B"]), path)


def test_method_all_csv_json_and_plot(tmp_path, capsys):
    f = _csv(passage(), tmp_path / "p.csv")
    out, js, png = tmp_path / "d.csv", tmp_path / "d.json", tmp_path / "d.png"
    rc = main(["damping", str(f), "--t-entry", "2", "--t-exit", "6", "--method", "all",
               "-o", str(out), "--json", str(js), "--plot", str(png)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "quality" in text and "std_%" in text
    table = pd.read_csv(out)
    for col in ("damping_std", "frequency_std", "quality", "reasons", "method_spread",
                "excluded_channels", "error"):
        assert col in table.columns
    per = table[table["passage"] != "mean"]
    assert set(per["method"]) == {"prony", "matrix_pencil", "era", "log_decrement"}
    assert per["excluded_channels"].str.contains("DEAD").all()
    doc = json.loads(js.read_text())
    assert doc["rows"] and doc["passages"][0]["excluded_channels"] == ["DEAD", "CLIP"]
    assert png.stat().st_size > 10_000


def test_json_to_stdout(tmp_path, capsys):
    f = _free_decay_csv(tmp_path / "decay.csv")
    assert main(["damping", str(f), "--free-decay", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    row = doc["rows"][0]
    assert row["damping_ratio"] == pytest.approx(0.015, rel=0.05)
    assert row["quality"] == "good"
    assert doc["passages"][0]["segmentation"] == "free_decay"


@pytest.mark.parametrize("how", [["--free-decay"], ["--t-exit", "0"]])
def test_pure_free_decay(tmp_path, capsys, how):
    f = _free_decay_csv(tmp_path / "decay.csv")
    out = tmp_path / "d.csv"
    assert main(["damping", str(f), *how, "-o", str(out), "-q"]) == 0
    assert capsys.readouterr().out == ""
    per = pd.read_csv(out)
    per = per[per["passage"] != "mean"]
    assert per["damping_ratio"].iloc[0] == pytest.approx(0.015, rel=0.05)


def test_refuses_output_equal_to_input(tmp_path, capsys):
    f = _free_decay_csv(tmp_path / "decay.csv")
    before = f.read_bytes()
    for flag in ("-o", "--out", "--plot", "--json"):
        assert main(["damping", str(f), "--free-decay", flag, str(f)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("oma damping:") and "input" in err and err.count("\n") == 1
        assert f.read_bytes() == before
    same = tmp_path / "x.csv"
    assert main(["damping", str(f), "--free-decay", "-o", str(same), "--json", str(same)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("oma damping:") and "same" in err
    assert not same.exists()


def test_fs_advice_names_the_option(tmp_path, capsys):
    f = tmp_path / "m.asc"
    np.savetxt(f, np.random.default_rng(0).standard_normal((500, 2)))
    assert main(["damping", str(f), "--free-decay"]) == 2
    err = capsys.readouterr().err
    assert "--fs" in err and "read(path" not in err


def test_one_bad_file_keeps_the_others(tmp_path, capsys):
    good = _csv(passage(), tmp_path / "good.csv")
    short = _csv(passage().select(time=(0.0, 6.5)), tmp_path / "short.csv")
    out = tmp_path / "d.csv"
    assert main(["damping", str(good), str(short), "--t-entry", "2", "--t-exit", "6",
                 "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "short.csv" in err and "no free-vibration tail" in err
    table = pd.read_csv(out)
    bad = table[table["file"] == str(short)]
    assert len(bad) == 1 and bad["quality"].iloc[0] == "bad"
    assert len(table[table["file"] == str(good)]) == 2
    # every passage failing is exit 2
    assert main(["damping", str(short), "--t-entry", "2", "--t-exit", "6"]) == 2


def test_lines_option_and_help(capsys):
    with pytest.raises(SystemExit):
        main(["damping", "--help"])
    text = capsys.readouterr().out
    assert "default: prony" in text and "16.7" in text and "--free-decay" in text


def test_modal_set_flags_a_fit_far_from_every_mode(tmp_path):
    from oma.core.modal_set import ModalSet

    f = _free_decay_csv(tmp_path / "decay.csv")
    ms = tmp_path / "modes.json"
    ModalSet(np.array([7.5]), np.array([0.02]), np.ones((2, 1)), channels=("A", "B")).save(ms)
    out = tmp_path / "d.csv"
    assert main(["damping", str(f), "--free-decay", "--modal-set", str(ms), "-o", str(out),
                 "-q"]) == 0
    row = pd.read_csv(out).iloc[0]
    assert row["quality"] == "uncertain" and "identified mode" in row["reasons"]
