"""The loop from a scenario file: identify -> damping -> baseline -> compare -> report/JSON."""

import json
from pathlib import Path

import numpy as np
import pytest

from oma import campaign
from oma.campaign import run_campaign
from oma.cli import main

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_records" / "scenario.toml"
TRUTH = json.loads((ROOT / "sample_records" / "truth.json").read_text())


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    with pytest.warns(UserWarning, match="sensor position"):
        return run_campaign(SAMPLE, diagnose=False, report_dir=out, json_path=out / "d.json")


def test_modes_and_damping_match_the_truth(result):
    true_f = np.array([m["frequency_hz"] for m in TRUTH["modes"]])
    true_z = np.array([m["damping_ratio"] for m in TRUTH["modes"]])
    f = result.modes.frequency_hz
    assert f.size == true_f.size
    np.testing.assert_allclose(f, true_f, rtol=0.005)
    mean = result.damping[result.damping["passage"] == "mean"]
    np.testing.assert_allclose(mean["frequency_hz"].to_numpy(), true_f, rtol=0.005)
    np.testing.assert_allclose(mean["damping_ratio"].to_numpy(), true_z, rtol=0.10)


def test_baseline_reproduces_the_moving_force_passages(result):
    # the sample passages are point forces over the true modes: with point loads the
    # baseline is the right physics, so only identification error and noise remain
    sc = result.scenario
    for i in result.comparisons:
        model = sc.passage_model(i, result.bridge, load_spread=None)
        c = campaign.compare_passage(sc, campaign.simulate_passage(sc, model, i), i,
                                     modes_hz=result.bridge.frequency_hz)
        assert c.nmae < 0.15
        assert c.nmae_dtw < 0.1


def test_baseline_says_how_the_loads_are_spread(result):
    j = result.to_json()
    dist = j["baseline"]["load_distribution"]
    assert dist and dist in j["baseline"]["description"]
    # the sample scenario states point loads ([track] kind = "none")
    assert result.scenario.track.kind == "none" and "point" in dist
    assert j["verdict"] == "not_diagnosed" and "--no-diagnose" in j["reason"]
    assert j["added"] == [] and j["ranking"] == []
    json.loads(result.json_text())                              # strict JSON
    assert "NaN" not in result.json_text()


def test_same_passage_for_fit_and_validation_is_refused():
    with pytest.raises(ValueError, match="both 1"):
        run_campaign(SAMPLE, fit_passage=1, validation_passage=1)
    with pytest.raises(ValueError, match="numbered 1..2"):
        run_campaign(SAMPLE, fit_passage=3)


def test_cli_refuses_same_passage_and_output_over_input(tmp_path, capsys):
    assert main(["diagnose", str(SAMPLE), "--fit", "1", "--validate", "1", "--quiet"]) == 2
    assert "same passage" in capsys.readouterr().err
    before = SAMPLE.read_bytes()
    assert main(["diagnose", str(SAMPLE), "--json", str(SAMPLE), "--quiet"]) == 2
    assert "input" in capsys.readouterr().err
    assert SAMPLE.read_bytes() == before


def test_one_passage_is_not_diagnosed(tmp_path):
    from oma.scenario import load_scenario

    lines = SAMPLE.read_text().splitlines()
    second = [k for k, ln in enumerate(lines) if ln.startswith("[[passages]]")][1]
    end = next(k for k in range(second + 1, len(lines)) if lines[k].startswith("["))
    one = "\n".join(lines[:second] + lines[end:])
    one = one.replace('file = "', f'file = "{SAMPLE.parent.as_posix()}/')
    path = tmp_path / "one.toml"
    path.write_text(one)
    sc = load_scenario(path)
    assert sc.n_passages == 1
    with pytest.warns(UserWarning):
        r = run_campaign(sc, diagnose=True)
    j = r.to_json()
    assert j["verdict"] == "not_diagnosed"
    assert "1 passage" in j["reason"] and "two" in j["reason"]


def test_report_and_json(result):
    report = result.report
    text = report.read_text()
    assert "## Modes" in text and "## Baseline" in text
    for line in text.splitlines():
        if line.startswith("!["):
            assert (report.parent / line.split("(")[1].rstrip(")")).is_file()
    d = json.loads((report.parent / "d.json").read_text())
    assert {"modes", "damping", "baseline", "ranking", "verdict"} <= set(d)
    assert set(d["baseline"]["error"]) == {"1", "2"}
    assert all({"frequency_hz", "damping_ratio", "source"} <= set(m) for m in d["modes"])
    assert all({"passage", "frequency_hz", "damping_ratio"} <= set(m) for m in d["damping"])


def test_cli_diagnose_bad_scenario_exits_2(tmp_path, capsys):
    bad = tmp_path / "s.toml"
    bad.write_text('[bridge]\nspan = 10.0\n[[sensors]]\nname = "A1"\nx = 5.0\n'
                   '[ambient]\nfile = "missing.csv"\n')
    assert main(["diagnose", str(bad), "--quiet"]) == 2
    assert "missing.csv" in capsys.readouterr().err


def test_cli_compare_effect_lowers_the_error(capsys):
    """The true stiffness factors of the hidden campaign, given by hand, lower the error."""
    case = ROOT / "sample_records" / "hidden" / "traffic_stiffness"
    truth = json.loads((case / "truth.json").read_text())
    params = (truth["effects"][0]["parameters"] if "effects" in truth
              else truth["parameters"])
    effect = "traffic_stiffness:" + ",".join(f"{k}={v}" for k, v in params.items())
    errors = []
    for extra in ([], ["--effect", effect]):
        assert main(["compare", str(case / "scenario.toml"), "--passage", "2", "--json",
                     "--quiet"] + extra) == 0
        out = json.loads(capsys.readouterr().out)
        errors.append(out["error"]["nmae"]["response"])
        assert "model" in out
    assert errors[1] < 0.8 * errors[0]          # measured on the FE campaign: 0.87 -> 0.63


def test_cli_compare_bad_effect_parameter(capsys):
    scen = str(ROOT / "sample_records" / "hidden" / "traffic_stiffness" / "scenario.toml")
    assert main(["compare", scen, "--effect", "traffic_stiffness:stiffness=0.9", "--quiet"]) == 2
    assert "frequency_scale" in capsys.readouterr().err


def test_cli_compare_refuses_to_write_over_its_scenario(tmp_path, capsys):
    scen = ROOT / "sample_records" / "hidden" / "control" / "scenario.toml"
    before = scen.read_bytes()
    assert main(["compare", str(scen), "--json", str(scen), "--quiet"]) == 2
    assert "input" in capsys.readouterr().err
    assert scen.read_bytes() == before


def test_model_with_effect_is_the_effect_applied():
    from oma.scenario import load_scenario
    from oma.sim import BridgeModel

    sc = load_scenario(SAMPLE)
    bridge = BridgeModel.from_beam(sc.span, 2.0e9, 12000.0, 0.015, decks=(("A", -1.4), ("B", 1.4)))
    model = campaign.passage_model(sc, 1, bridge)
    new = model.with_effect("traffic_stiffness", {"frequency_scale": 0.96})
    np.testing.assert_allclose(new.bridge.frequency_hz, 0.96 * bridge.frequency_hz)
    assert model.bridge is bridge  # values: the original is unchanged
    assert model.with_effect("vehicle_dynamics").vehicle_model == "full"
    with pytest.raises(ValueError, match="unknown effect"):
        model.with_effect("gremlins")


def test_cli_demo_writes_the_report(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "demo"
    assert main(["demo", "--scenario", "control", "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "verdict: none" in text
    assert (out / "report.md").is_file()
    d = json.loads((out / "diagnosis.json").read_text())
    assert d["verdict"] == "none"


def _tiny_scenario(tmp_path, header_unit: str, scenario_unit: str):
    t = np.arange(0, 12.0, 1 / 128.0)
    rows = "\n".join(f"{x:.6f},{0.001 * np.sin(2 * np.pi * 5 * x):.6e}" for x in t)
    (tmp_path / "p1.csv").write_text(f"time,A1 [{header_unit}]\n{rows}\n")
    (tmp_path / "s.toml").write_text(
        '[bridge]\nspan = 15.0\n[bridge.beam]\nEI = 8.2e9\nm = 12000.0\nzeta = 0.015\n'
        f'[[sensors]]\nname = "A1"\nx = 7.5\nunits = "{scenario_unit}"\n'
        '[[passages]]\nfile = "p1.csv"\nspeed = 30.0\nt_entry = 1.0\ntrain = "t"\n'
        '[trains.t]\n[[trains.t.vehicles]]\nmodel = "moving_force"\n'
        'axle_positions = [0.0, -2.5]\naxle_loads = [100e3, 100e3]\n')
    from oma.scenario import load_scenario

    return load_scenario(tmp_path / "s.toml")


def test_a_unit_that_contradicts_the_file_is_an_error_naming_both(tmp_path):
    sc = _tiny_scenario(tmp_path, "g", "m/s^2")
    with pytest.raises(ValueError, match=r"A1: the scenario says units = 'm/s\^2' but .*p1.csv "
                                         r"states 'g'"):
        campaign.check_units(sc)
    campaign.check_units(_tiny_scenario(tmp_path, "m/s^2", "m/s^2"))   # agreeing: no error
