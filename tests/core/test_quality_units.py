"""Units with their letter case, every alias; clipping needs a flat run; spikes; select keeps t0."""

import datetime as dt
import re

import numpy as np
import pytest

from oma.core import Record
from oma.core.quality import find_spikes
from oma.core.units import (G, UNIT_ALIASES, UNIT_FACTORS, VOLT_UNITS, canonical_unit,
                            parse_sensitivity, to_si)


@pytest.mark.parametrize("spelling", sorted(set(UNIT_FACTORS) | set(UNIT_ALIASES)))
def test_every_unit_in_the_table_is_accepted(spelling):
    values, si = to_si(np.array([2.0]), spelling)
    canon = canonical_unit(spelling)
    assert si == UNIT_FACTORS[canon][0]
    assert values[0] == pytest.approx(2.0 * UNIT_FACTORS[canon][1])


@pytest.mark.parametrize("spelling,factor", [
    ("µε", 1e-6), ("με", 1e-6), ("cm/s²", 1e-2), ("cm/s2", 1e-2), ("cm/s^2", 1e-2),
    ("in/s²", 0.0254), ("in/s2", 0.0254), ("mm/s2", 1e-3), ("g", G), ("G", G), ("mg", 1e-3 * G),
    ("mG", 1e-3 * G), ("µg", 1e-6 * G), ("m/s²", 1.0), ("m s^-2", 1.0), ("Gal", 1e-2),
    ("STRAIN", 1.0), ("microstrain", 1e-6), ("um/m", 1e-6), ("kN", 1e3), ("MPa", 1e6),
    ("mm", 1e-3), ("m", 1.0)])
def test_aliases_and_their_factors(spelling, factor):
    assert to_si(np.array([1.0]), spelling)[0][0] == pytest.approx(factor)


@pytest.mark.parametrize("spelling,meant", [("M", "m"), ("MV", "mV"), ("Mg", "mg"), ("MG", "mg"),
                                            ("MM", "mm"), ("MM/S^2", "mm/s^2")])
def test_prefix_case_matters(spelling, meant):
    with pytest.raises(ValueError, match=rf"unit '{re.escape(spelling)}' is not understood: unit "
                                         rf"prefixes are case-sensitive.*write '{re.escape(meant)}'"):
        to_si(np.array([1.0]), spelling)


def test_voltages_case_sensitive():
    assert to_si(np.array([10.0]), "mV", "10 mV/g")[0][0] == pytest.approx(G)
    assert canonical_unit("Volts") == "V" and "uV" in VOLT_UNITS
    with pytest.raises(ValueError, match="megavolt"):
        parse_sensitivity("100 MV/g")


def test_unknown_unit_lists_the_table():
    with pytest.raises(ValueError, match="unit 'furlong' is not understood; use one of"):
        to_si(np.array([1.0]), "furlong")


# -------------------------------------------------------------------- clipping

def test_clean_sine_is_not_clipped():
    t = np.arange(2000) / 100.0
    x = np.sin(2 * np.pi * 5.0 * t)  # reaches exactly +-1 at many samples, never twice in a row
    assert not Record(x, 100.0).quality()


def test_quantised_16_bit_ambient_record_is_not_clipped():
    from scipy.signal import butter, sosfilt

    rng = np.random.default_rng(0)
    sos = butter(4, [0.5, 8.0], btype="band", fs=200.0, output="sos")
    amb = sosfilt(sos, rng.standard_normal(40000)) * 0.01          # in g
    q = 4.0 / 2 ** 16                                                    # 16 bit over +-2 g
    x = np.round(amb / q) * q * G
    slow = np.round(0.01 * np.sin(2 * np.pi * np.arange(40000) / 400.0) / q) * q * G
    rec = Record(np.vstack([x, slow]), 200.0, ["amb", "slow"])
    assert not rec.quality(), rec.quality().to_list()


def test_clipped_signal_is_flagged():
    rng = np.random.default_rng(1)
    t = np.arange(4000) / 200.0
    x = np.clip(np.sin(2 * np.pi * 2.0 * t) + 0.1 * rng.standard_normal(t.size), -0.8, 0.8)
    q = Record(x, 200.0, ["c"]).quality()
    assert q.channels("clipped") == ("c",)


# ---------------------------------------------------------------------- spikes

def _ambient(n=60000, seed=4):
    from scipy.signal import butter, sosfilt

    rng = np.random.default_rng(seed)
    sos = butter(4, [1.0, 20.0], btype="band", fs=200.0, output="sos")
    return sosfilt(sos, rng.standard_normal(n)) * 1e-3


def test_one_spike_is_flagged_with_its_index():
    x = _ambient()
    x[12345] = 1e6
    flags = Record(x, 200.0, ["A1"]).quality()
    (f,) = [f for f in flags if f.kind == "spike"]
    assert f.channel == "A1" and f.samples == (12345,)
    assert "12345" in f.detail
    assert f.to_dict()["samples"] == [12345]


def test_spikes_in_several_channels_and_a_double_spike():
    a, b = _ambient(seed=1), _ambient(seed=2)
    a[100] += 0.5
    b[40000] -= 0.3
    b[40001] -= 0.3
    q = Record(np.vstack([a, b]), 200.0, ["a", "b"]).quality()
    spikes = {f.channel: f.samples for f in q if f.kind == "spike"}
    assert spikes == {"a": (100,), "b": (40000, 40001)}


def test_train_passage_and_impact_onset_are_not_spikes():
    x = _ambient()
    t = np.arange(x.size) / 200.0
    env = np.exp(-((t - 150.0) / 8.0) ** 2)
    rng = np.random.default_rng(9)
    x = x + env * (0.05 * np.sin(2 * np.pi * 3.1 * t) + 0.02 * rng.standard_normal(t.size))
    onset = np.zeros_like(x)
    k = 30000
    onset[k:] = 0.2 * np.exp(-(t[k:] - t[k]) / 2.0) * np.sin(2 * np.pi * 9.0 * (t[k:] - t[k]) + 1.2)
    assert find_spikes(x).size == 0
    assert find_spikes(x + onset).size == 0


def test_white_noise_has_no_spikes():
    x = np.random.default_rng(5).standard_normal(200000)
    assert find_spikes(x).size == 0


# ---------------------------------------------------------------------- select

def test_select_keeps_the_time_origin():
    rec = Record(np.arange(1000.0), 100.0)
    part = rec.select(time=(2.0, 3.0))
    assert part.t0 == pytest.approx(2.0)
    assert part.provenance[-1]["step"] == "select"
    assert part.provenance[-1]["first_sample"] == 200
    later = part.select(time=(0.5, 1.0))
    assert later.t0 == pytest.approx(2.5)
    assert later.data[0, 0] == 250.0
    start = dt.datetime(2024, 5, 1, 10, 0, 0)
    rec2 = Record(np.arange(2000.0), 100.0, t0=start)
    assert rec2.select(time=(10.0, 12.0)).t0 == start + dt.timedelta(seconds=10)
    assert Record(np.arange(1000.0), 100.0, t0=5.0).select(time=(1.0, 2.0)).t0 == pytest.approx(6.0)


def test_with_layout_matching_nothing_is_an_error():
    from oma.core.layout import SensorLayout

    rec = Record(np.zeros((1, 10)), 10.0, ["A1"])
    lay = SensorLayout.from_rows([{"name": "Z9", "x": 1.0}])
    with pytest.raises(ValueError, match="matches no channel"):
        rec.with_layout(lay)


def test_a_smooth_signal_clipped_without_a_step_is_clipped():
    """A slow signal running gently into the converter's limit (no step into the plateau)
    dwells there far longer than at the level below: clipped; a quantised record is not."""
    from oma.core.quality import assess_quality

    t = np.arange(60000) / 100.0
    smooth = np.clip(np.round(np.sin(2 * np.pi * 0.2 * t) * 1e5) / 1e5, -0.5, 0.5)
    assert [f.kind for f in assess_quality(smooth[None, :], ["A"]).flags] == ["clipped"]
    q = 4 / 65536
    amb = np.round(0.01 * np.random.default_rng(0).standard_normal(60000) / q) * q
    assert assess_quality(amb[None, :], ["A"]).flags == ()
