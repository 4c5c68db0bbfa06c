"""The hidden-effect campaigns of sample_records/hidden/, read through their truth.json.

Generic over the campaigns: whatever the generator made, each campaign's ``truth.json``
says what is hidden (``effects``), what the diagnosis must answer (``expected_verdict``)
and which warnings it must give (``warnings_expected``).

- every scenario loads with its records checked, and nothing in a scenario file or a
  record header names the hidden effect;
- the whole loop (slow; skipped with ``OMA_SKIP_HIDDEN_LOOP=1``): the expected verdict;
  a single-effect campaign names its effect first and its validation error falls to half
  or less; a two-effect campaign names one of its effects first (the one that explains
  most), has both in ``added`` and the error falls to half or less; a control says ``none``; one passage says ``not_diagnosed``; the
  expected warnings (e.g. an inverted sensor) are given.

Where the diagnosis does not yet reach a campaign, the case is marked
``xfail(strict=True)`` with the measured numbers: it turns red the day it passes.
"""

from __future__ import annotations

import gzip
import json
import os
from functools import lru_cache
from pathlib import Path

import pytest

from oma.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
HIDDEN = ROOT / "sample_records" / "hidden"
CASES = sorted(p.parent.name for p in HIDDEN.glob("*/scenario.toml")
               if (p.parent / "truth.json").is_file())
VERDICTS = {"none", "unexplained", "not_diagnosed"}

#: campaigns the diagnosis does not reach yet: case -> what was measured
KNOWN_MISSES: dict[str, str] = {}


def _truth(case: str) -> dict:
    return json.loads((HIDDEN / case / "truth.json").read_text())


def truth_effects(truth: dict) -> list:
    """[(effect, parameters)] of a truth.json (the list layout, or one 'effect')."""
    if "effects" in truth:
        return [(e["effect"], dict(e.get("parameters") or {})) for e in truth["effects"]]
    if truth.get("effect") and truth["effect"] != "none":
        return [(truth["effect"], dict(truth.get("parameters") or {}))]
    return []


def expected_verdict(truth: dict) -> str:
    if "expected_verdict" in truth:
        return truth["expected_verdict"]
    eff = truth_effects(truth)
    return eff[0][0] if eff else "none"


def _param(case):
    if case in KNOWN_MISSES:
        return pytest.param(case, marks=pytest.mark.xfail(strict=True,
                                                          reason=KNOWN_MISSES[case]))
    return case


# ------------------------------------------------------------------------ files
def test_there_are_campaigns_and_a_control():
    assert len(CASES) >= 7, CASES
    assert "control" in CASES
    for case in CASES:
        t = _truth(case)
        assert t.get("case", case) == case


@pytest.mark.parametrize("case", CASES)
def test_scenario_loads_with_records_checked(case):
    sc = load_scenario(HIDDEN / case / "scenario.toml", check_records=True)
    truth = _truth(case)
    from oma.sim.effects import EFFECT_NAMES

    expected = expected_verdict(truth)
    assert expected in VERDICTS or expected in EFFECT_NAMES
    for name, _ in truth_effects(truth):
        assert name in EFFECT_NAMES, (case, name)
    if expected != "not_diagnosed":
        assert sc.n_passages >= 2
        speeds = [p.speed for p in sc.passages]
        assert max(speeds) / min(speeds) > 1.15      # effects need distinct speeds
    else:
        assert sc.n_passages == 1


@pytest.mark.parametrize("case", CASES)
def test_files_do_not_name_the_hidden_effect(case):
    truth = _truth(case)
    words = {name for name, _ in truth_effects(truth)} | ({case} - {"control"})
    words |= {w.replace("_", " ") for w in words}
    sc = load_scenario(HIDDEN / case / "scenario.toml")
    text = (HIDDEN / case / "scenario.toml").read_text().lower()
    for p in sc.passages:
        opener = gzip.open if p.file.suffix == ".gz" else open
        with opener(p.file, "rt") as fh:
            text += "".join(line for line, _ in zip(fh, range(12))
                            if line.startswith("#")).lower()
    for w in sorted(words):
        if w in ("control",):
            continue
        assert w not in text, f"{case}: {w!r} appears in its scenario or record headers"


# ------------------------------------------------------------------------ the whole loop
@lru_cache(maxsize=None)
def _diagnosis(case: str) -> dict:
    import warnings

    from oma.campaign import run_campaign

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_campaign(HIDDEN / case / "scenario.toml", diagnose=True)
    text = result.json_text()                          # strict JSON, no NaN
    return json.loads(text)


@pytest.mark.skipif(bool(os.environ.get("OMA_SKIP_HIDDEN_LOOP")),
                    reason="OMA_SKIP_HIDDEN_LOOP is set (the whole diagnosis of every hidden "
                           "campaign takes a minute or more each)")
@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_the_loop_finds_what_is_hidden(case):
    truth = _truth(case)
    j = _diagnosis(case)
    expected = expected_verdict(truth)
    added = [a["effect"] for a in j["added"]]
    effects = [name for name, _ in truth_effects(truth)]
    allowed = set(effects) if len(effects) > 1 else {expected}
    assert j["verdict"] in allowed, (j["verdict"], expected, j.get("reason"), added,
                                     [r["effect"] for r in j["ranking"][:3]])
    for w in truth.get("warnings_expected", []):
        assert any(w in x for x in j["warnings"]), (w, j["warnings"])
    if expected in VERDICTS:
        assert added == []
        if expected != "none":
            assert j["reason"]
        return
    effects = [name for name, _ in truth_effects(truth)]
    if len(effects) == 1:
        assert added and added[0] == expected
    else:
        # two hidden effects: the verdict is the one that explains most, either of them
        assert added and added[0] in effects, (added, effects)
    if len(effects) == 1:
        first = j["added"][0]["judged_on"]
        assert first["after"]["validation"] <= 0.5 * first["before"]["validation"], first
    else:
        assert set(effects) <= set(added), (effects, added)
        before = j["added"][0]["error_before"]["validation"]
        after = j["added"][-1]["error_after"]["validation"]
        assert after <= 0.5 * before, (before, after)
