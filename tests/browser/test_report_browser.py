"""The campaign report (report.html) in a real browser: loads cleanly, every figure renders,
the time plot zooms, and a screenshot is kept for a person to look at."""

from pathlib import Path

import pytest

from .chromium import ROOT, inspect_report

SCENARIO = ROOT / "sample_records" / "scenario.toml"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from oma.campaign import run_campaign
    from oma.html_report import write_html_report
    from oma.scenario import load_scenario

    result = run_campaign(load_scenario(SCENARIO), diagnose=False)
    path = tmp_path_factory.mktemp("report") / "report.html"
    write_html_report(result, path)
    return path, result


def test_report_is_self_contained(report):
    path, _ = report
    text = path.read_text(encoding="utf-8")
    import re

    assert not re.search(r"<script[^>]*\bsrc=", text), "the page loads a script from elsewhere"
    assert not re.search(r"<(img|link)[^>]*\b(src|href)=\"https?:", text)
    assert text.count("Plotly.newPlot") >= 3


def test_report_opens_in_chromium(report):
    path, result = report
    seen = inspect_report(path, "campaign_report.png", zoom_figure="fig1")
    assert seen["errors"] == []
    # three figures per passage: time, spectrum, residual map
    assert len(seen["figures"]) == 3 * len(result.comparisons)
    for fid, w, h in seen["figures"]:
        assert w > 300 and h > 200, (fid, w, h)
    before, after = seen["zoom"]
    assert after[1] - after[0] < 0.6 * (before[1] - before[0])
    assert seen["screenshot"].stat().st_size > 20_000
