"""oma demo from any folder: the sample records are found, or generated (seeded) into the cache."""

import json

import numpy as np
import pytest

from oma.cli import demo


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    return demo.generate_samples(tmp_path_factory.mktemp("samples"))


def test_generated_campaign_reads_as_a_scenario(generated):
    from oma.scenario import load_scenario

    sc = load_scenario(generated / "scenario.toml")
    assert sc.n_passages == 2 and sc.sensor_names == ["A1", "A2", "A3", "B1", "B2", "B3"]
    amb = sc.read_ambient()
    assert amb.fs == pytest.approx(128.0) and amb.duration == pytest.approx(600.0, abs=0.01)
    for i in (1, 2):
        rec = sc.read_passage(i)  # timing checked against the train and the span
        assert rec.fs == pytest.approx(512.0)
    assert (generated / ".complete").is_file()


def test_generated_records_are_seeded(generated, tmp_path):
    again = demo.generate_samples(tmp_path / "again")
    for name in ("ambient.csv", "passage_1.csv", "scenario.toml"):
        assert (again / name).read_bytes() == (generated / name).read_bytes()


def test_generated_ambient_has_the_stated_modes(generated):
    from oma.identify import identify
    from oma.io import read

    modes = identify(read(generated / "ambient.csv"), "ssi-cov", orders=range(2, 41, 2))
    f = np.asarray(modes.frequency_hz)
    for _n, ft, zt in demo._MODES:
        k = int(np.argmin(np.abs(f - ft)))
        assert abs(f[k] / ft - 1) < 0.005
        assert abs(modes.damping_ratio[k] / zt - 1) < 0.35


def test_passage_peak_matches_the_static_deflection_scale(generated):
    """Sanity of the moving-force generator: the quasi-static midspan displacement of one axle
    load P on a simply supported span, P L^3 / (48 EI), fixes the first-mode amplitude; the
    acceleration of a slow passage stays far below the load's static scale g * P / (m L)."""
    from oma.io import read

    rec = read(generated / "passage_1.csv")
    peak = float(np.max(np.abs(rec.data)))
    total = sum(q for _, q in demo._AXLES)
    assert 0.01 < peak < 9.81 * total / (demo._MASS * demo._SPAN)


def test_demo_finds_or_generates_samples_from_an_empty_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    calls = []
    real = demo.generate_samples

    def counted(folder, seed=demo.SEED):
        calls.append(folder)
        return real(folder, seed)

    monkeypatch.setattr(demo, "generate_samples", counted)
    d, origin = demo.find_samples(None, generate=True)
    assert origin == "generated" and d.parent == tmp_path / "cache" / "oma"
    assert (d / "scenario.toml").is_file()
    d2, _ = demo.find_samples(None, generate=True)  # generated once, then reused
    assert d2 == d and len(calls) == 1
    # a sample_records folder in the working directory wins
    (tmp_path / "sample_records").mkdir()
    (tmp_path / "sample_records" / "scenario.toml").write_text("")
    assert demo.find_samples(None) == (tmp_path / "sample_records", "here")


def test_demo_out_is_an_alias_of_report(tmp_path, monkeypatch, capsys):
    """--out DIR (the old name) becomes --report DIR; the report folder is oma's."""
    import oma.campaign
    from oma.cli import main

    seen = {}

    class Result:
        report = None

        def to_json(self):
            return {"modes": [], "baseline": {"error": {}}, "verdict": "none"}

    def fake(scenario, report_dir=None, json_path=None, progress=None, **kw):
        seen["report_dir"] = report_dir
        (report_dir / "report.md").write_text("# report")
        json_path.write_text(json.dumps({"verdict": "none"}))
        Result.report = report_dir / "report.md"
        return Result()

    monkeypatch.setattr(oma.campaign, "run_campaign", fake)
    sc = tmp_path / "s" / "scenario.toml"
    sc.parent.mkdir()
    sc.write_text("")
    assert main(["demo", "--samples", str(sc.parent), "--scenario", str(sc), "--out",
                 str(tmp_path / "rep"), "-q"]) == 0
    assert seen["report_dir"] == tmp_path / "rep"
    man = json.loads((tmp_path / "rep" / ".oma-manifest.json").read_text())
    assert [f["name"] for f in man["files"]] == ["diagnosis.json", "report.md"]
    out = capsys.readouterr()
    assert "verdict: none" in out.out
