"""The small functions of the diagnosis, each against a known answer."""

import json
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from oma import Record
from oma.compare import compare
from oma.compare.diagnose import DiagnoseOptions, free_decay_evidence
from oma.compare.fitting import at_bound, coordinate_descent, grid_then_brent
from oma.compare.passages import alignment_limit
from oma.compare.result import strict_json
from oma.compare.sanity import (inverted_sensor_warnings, sensor_correlations,
                                speed_spread_warning, unit_conflicts)
from oma.compare.selection import seed_from_evidence
from oma.compare.verdict import decide_verdict, matches_within_noise, residual_location
from oma.sim.effects import Parameter

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _compare_synthetic import T_ENTRY, T_EXIT, record  # noqa: E402


# ------------------------------------------------------------------ fitting
def test_grid_then_brent_finds_the_global_minimum_of_a_multimodal_line():
    # local minima every 0.2; the global one at 0.61 (the envelope's minimum)
    def f(x):
        return (x - 0.61) ** 2 - 0.05 * math.cos(2 * math.pi * (x - 0.61) / 0.2)

    x = grid_then_brent(f, -0.9, -1.0, 1.0, 30, n_grid=41)
    assert x == pytest.approx(0.61, abs=2e-3)


def test_coordinate_descent_on_a_bounded_quadratic():
    def f(z):
        return (z[0] - 0.2) ** 2 + 3 * (z[1] + 0.4) ** 2

    x, fx = coordinate_descent(f, [0.0, 0.0], np.array([-1.0, -1.0]), np.array([1.0, 1.0]),
                               rounds=3, evaluations=30)
    np.testing.assert_allclose(x, [0.2, -0.4], atol=2e-3)
    # the minimum outside the box ends on the bound
    x, _ = coordinate_descent(f, [0.0, 0.0], np.array([-1.0, 0.0]), np.array([1.0, 1.0]),
                              rounds=3, evaluations=30)
    assert x[1] == pytest.approx(0.0, abs=2e-3)


def test_at_bound_in_the_search_coordinates():
    p = Parameter("scale", 0.5, 2.0, 1.0, log=True)
    q = Parameter("depth", 0.0, 0.02, 0.0)
    assert at_bound([p, q], [0.5, 0.01]) == ["scale"]
    assert at_bound([p, q], [1.0, 0.01]) == []
    assert at_bound([p, q], [1.99, 0.0]) == ["scale", "depth"]   # 0.7 % of the log range


# ------------------------------------------------------------------ passages / sanity
def test_alignment_limit_is_a_quarter_of_the_first_period():
    assert alignment_limit([6.0, 8.6]) == pytest.approx(0.25 / 6.0)
    assert alignment_limit([1.0]) == pytest.approx(0.1)      # capped
    assert alignment_limit([]) == pytest.approx(0.1)


def _comparison(sign_s2=1.0):
    meas = record(noise=0.01, seed=1)
    data = meas.data.copy()
    data[1] *= sign_s2
    meas = meas.with_data(data)
    sim = record()
    return compare(sim, meas, t_entry=T_ENTRY, t_exit=T_EXIT, lowpass=None, max_shift=0.0)


def test_an_inverted_sensor_is_anti_correlated_and_warned():
    c = _comparison(-1.0)
    r = sensor_correlations(c)
    assert r["S1"] == pytest.approx(1.0, abs=0.01)
    assert r["S2"] == pytest.approx(-1.0, abs=0.01)
    warns, per = inverted_sensor_warnings({"1": c, "2": c})
    assert len(warns) == 1 and warns[0].startswith("S2:") and "inverted" in warns[0]
    assert per["S2"]["2"] == pytest.approx(-1.0, abs=0.01)
    assert inverted_sensor_warnings({"1": _comparison(1.0)})[0] == []


def test_speed_spread_and_unit_conflicts():
    w = speed_spread_warning([20.0, 20.5, 21.0])
    assert "passages[*].speed" in w and "20.0-21.0 m/s" in w
    assert speed_spread_warning([20.0, 40.0]) == ""
    assert speed_spread_warning([20.0]) == ""
    bad = unit_conflicts({"A1": "m/s^2", "A2": "g"}, {"A1": "m/s^2", "A2": "m/s^2", "A3": "g"},
                         file="p1.csv")
    assert bad == ["sensor A2: the scenario says units = 'g' but p1.csv states 'm/s^2'; "
                   "correct [[sensors]] units or the file"]


# ------------------------------------------------------------------ evidence
def test_free_decay_frequencies_seed_the_stiffness_factors():
    model = SimpleNamespace(bridge=SimpleNamespace(frequency_hz=np.array([6.0, 8.6, 17.6])))
    params = (Parameter("frequency_scale_1", 0.85, 1.1, 1.0),
              Parameter("frequency_scale_2", 0.85, 1.1, 1.0),
              Parameter("frequency_scale_3", 0.85, 1.1, 1.0),
              Parameter("other", 0.0, 1.0, 0.5))
    ev = {"free_decay": {"1": [(5.64, 0.02), (7.74, 0.03)], "2": [(5.70, 0.02)]}}
    out = seed_from_evidence(None, params, model, ev, ["1"])
    assert out[0].start == pytest.approx(5.64 / 6.0)
    assert out[1].start == pytest.approx(7.74 / 8.6)
    assert out[2].start == 1.0 and out[3].start == 0.5        # no evidence near mode 3
    both = seed_from_evidence(None, params[:1], model, ev, ["1", "2"])
    assert both[0].start == pytest.approx(5.67 / 6.0)         # median of the passages
    deep = seed_from_evidence(None, params[:1], model, {"free_decay": {"1": [(5.2, 0.02)]}},
                              ["1"])
    assert deep[0].start == pytest.approx(0.866666, abs=1e-5)  # 13 % within the 15 % window


def test_free_decay_evidence_from_a_damping_table():
    table = pd.DataFrame({"passage": [1, 1, 2, "mean"], "frequency_hz": [6.0, np.nan, 5.9, 5.95],
                          "damping_ratio": [0.02, np.nan, 0.021, 0.0205]})
    ev = free_decay_evidence(table)
    assert ev == {"free_decay": {"1": [(6.0, 0.02)], "2": [(5.9, 0.021)]}}
    assert free_decay_evidence(None) == {}


# ------------------------------------------------------------------ verdict / output
def test_none_only_within_the_noise():
    assert matches_within_noise(0.21, 0.01)            # 1.5 x 0.01 + 0.2 = 0.215
    assert not matches_within_noise(0.22, 0.01)
    assert matches_within_noise(0.11, 0.01, margin=0.1)
    assert not matches_within_noise(0.12, 0.01, margin=0.1)
    assert not matches_within_noise(float("nan"), 0.01)
    assert matches_within_noise(0.19, float("nan"))


def test_decide_verdict():
    c = _comparison(1.0)
    assert decide_verdict(["axle_load_scale", "damping"], {"2": 0.9}, {"2": 0.01},
                          {"2": c}) == ("axle_load_scale", "")
    assert decide_verdict([], {"2": 0.15}, {"2": 0.01}, {"2": c}) == ("none", "")
    v, reason = decide_verdict([], {"2": 0.7, "3": 0.05}, {"2": 0.01, "3": 0.01},
                               {"2": c, "3": c})
    assert v == "unexplained"
    assert "passage 2 by nMAE 0.700" in reason and "phase" in reason and "sensor" in reason
    assert residual_location(c).startswith("the residual lies mostly in the ")


def test_strict_json_writes_null_for_non_finite():
    text = strict_json({"a": float("nan"), "b": [float("inf"), 1.5], "c": np.float64(2.0),
                        "d": "x", "e": True, "f": None})
    assert json.loads(text) == {"a": None, "b": [None, 1.5], "c": 2.0, "d": "x", "e": True,
                                "f": None}
    assert "NaN" not in text and "Infinity" not in text


def test_options_refuse_unknown_names():
    assert DiagnoseOptions.make(min_improvement=0.3).min_improvement == 0.3
    with pytest.raises(TypeError, match="unknown diagnosis option"):
        DiagnoseOptions.make(min_improvment=0.3)
