"""Passage segmentation: given axle times, times from the speed, the energy envelope."""

import json
from pathlib import Path

import numpy as np
import pytest

from oma.core import Record
from oma.signal import chebyshev, energy_envelope, segment_passage

SAMPLES = Path(__file__).resolve().parents[2] / "sample_records"


def synthetic_passage(t_entry=2.0, t_exit=6.0, duration=16.0, fs=256.0, seed=0):
    """Forced response of two modes while a 'train' is on, free decay afterwards."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    x = np.zeros((2, t.size))
    for f, z, shape in ((5.0, 0.02, (1.0, 0.6)), (13.0, 0.015, (0.4, -1.0))):
        w = 2 * np.pi * f
        on = (t >= t_entry) & (t < t_exit)
        forced = np.where(on, (0.6 + 0.4 * np.sin(2 * np.pi * 0.7 * t)) * np.sin(w * t), 0.0)
        te = t - t_exit
        free = np.where(t >= t_exit, np.exp(-z * w * te) * np.sin(w * t), 0.0)
        for c in range(2):
            x[c] += shape[c] * (forced + free)
    x += 0.002 * rng.standard_normal(x.shape)
    return Record(x, fs, channels=["A", "B"])


def test_given_axle_times():
    rec = synthetic_passage()
    seg = segment_passage(rec, t_entry=2.0, t_exit=6.0)
    assert seg.method == "axles"
    assert seg.approach.n_samples == int(2.0 * rec.fs)
    assert seg.forced.duration == pytest.approx(4.0, abs=1 / rec.fs)
    assert seg.t_free == 6.0 and seg.t_end == pytest.approx(rec.duration)
    assert seg.free.n_samples == rec.n_samples - int(6.0 * rec.fs)
    assert seg.free.channels == rec.channels


def test_exit_from_speed_span_and_train_length():
    rec = synthetic_passage()
    seg = segment_passage(rec, t_entry=2.0, speed=25.0, span=15.0, train_length=85.0, margin=0.1)
    assert seg.method == "speed"
    assert seg.t_exit == pytest.approx(2.0 + 100.0 / 25.0)
    assert seg.t_free == pytest.approx(6.1)
    assert seg.speed == 25.0


def test_envelope_finds_a_conservative_free_decay():
    rec = synthetic_passage()
    seg = segment_passage(rec)
    assert seg.method == "envelope"
    assert seg.t_entry == pytest.approx(2.0, abs=0.6)
    assert 6.0 - 0.1 <= seg.t_free <= 6.0 + 2.0
    assert seg.t_end > seg.t_free + 3.0
    env = energy_envelope(rec)
    assert env.shape == (rec.n_samples,)


def test_cut_a_filtered_copy():
    rec = synthetic_passage()
    seg = segment_passage(rec, t_entry=2.0, t_exit=6.0)
    filt = chebyshev(rec, btype="bandpass", cutoff=(3.0, 8.0), order=4, kind=2)
    cut = seg.cut(filt)
    assert "chebyshev" in [p["step"] for p in cut.free.provenance]
    assert (cut.t_free, cut.t_end) == (seg.t_free, seg.t_end)
    with pytest.raises(ValueError, match="same passage"):
        seg.cut(rec.select(time=(0.0, 10.0)))


def test_no_free_vibration_tail_is_an_error():
    rec = synthetic_passage()
    with pytest.raises(ValueError, match="no free-vibration tail.*min_free=1"):
        segment_passage(rec, t_entry=2.0, t_exit=15.5)
    short = rec.select(time=(0.0, 6.3))
    with pytest.raises(ValueError, match="no free-vibration tail"):
        segment_passage(short)


def test_bad_times():
    rec = synthetic_passage()
    with pytest.raises(ValueError, match="t_exit=1 s must come after"):
        segment_passage(rec, t_entry=2.0, t_exit=1.0)
    with pytest.raises(ValueError, match="train_length"):
        segment_passage(rec, t_entry=2.0, speed=20.0, span=15.0)
    with pytest.raises(ValueError, match="outside the record"):
        segment_passage(rec, t_entry=20.0, t_exit=21.0)
    quiet = Record(np.random.default_rng(1).standard_normal((1, 2000)) * 1e-3, 200.0)
    with pytest.raises(ValueError, match="no passage found"):
        segment_passage(quiet)


def test_sample_passages_envelope_segmentation():
    if not (SAMPLES / "truth.json").exists():
        pytest.skip("sample_records/ not generated")
    from oma.io import read

    truth = json.loads((SAMPLES / "truth.json").read_text())
    for p in truth["passages"]:
        rec = read(SAMPLES / f"{p['file']}.csv")
        seg = segment_passage(rec)
        # never more than a tenth of a second early (the last axle is then
        # within a metre or two of the support, where the shapes vanish)
        assert p["t_exit"] - 0.1 <= seg.t_free <= p["t_exit"] + 1.5
        spec = segment_passage(rec, t_entry=p["t_entry"], speed=p["speed"], span=15.0,
                               train_length=91.0)
        assert spec.t_exit == pytest.approx(p["t_exit"], abs=1e-6)


def _decay_record(fs=100.0, duration=10.0, t0=0.0):
    t = np.arange(int(duration * fs)) / fs
    x = np.where(t >= t0, np.exp(-0.1 * (t - t0)) * np.cos(2 * np.pi * 5 * (t - t0)), 0.0)
    return Record(x[None], fs)


def test_pure_free_decay_from_the_first_sample():
    rec = _decay_record()
    for kw in (dict(free_decay=True), dict(t_exit=0.0), dict(t_exit=0, t_entry=0)):
        seg = segment_passage(rec, **kw)
        assert seg.method == "free_decay"
        assert seg.t_entry == seg.t_exit == seg.t_free == 0.0
        assert seg.forced is None and seg.approach is None
        assert seg.t_end == pytest.approx(rec.duration)
    with pytest.raises(ValueError, match="omit t_entry"):
        segment_passage(rec, free_decay=True, t_entry=1.0)


def test_free_decay_of_an_impact_starts_at_the_blow():
    rec = _decay_record(t0=0.5)
    seg = segment_passage(rec, free_decay=True)
    assert seg.t_free == pytest.approx(0.5, abs=0.011)


def test_t_exit_alone_is_honoured():
    rec = _decay_record(duration=20.0, t0=5.0)
    seg = segment_passage(rec, t_exit=7.0)
    assert seg.method == "t_exit" and seg.t_exit == 7.0 and seg.t_free == 7.0
    noise = Record(np.random.default_rng(0).standard_normal((1, 2000)), 100.0)
    with pytest.raises(ValueError, match="no passage found"):
        segment_passage(noise)
    seg = segment_passage(noise, t_exit=5.0, margin=0.5)
    assert seg.t_entry == 0.0 and seg.t_free == 5.5 and seg.t_end == pytest.approx(20.0)
