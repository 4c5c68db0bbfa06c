"""Damping that says how much to trust it: a synthetic passage with known modes, a dead
and a clipped channel, and 16.7 Hz + 50 Hz electrical lines."""

import numpy as np
import pytest
from scipy import signal as sig

from oma.core import Record
from oma.damping import (DampingEstimate, damping_table, electrical_lines, passage_damping,
                         prony, rate_fit)
from oma.signal import segment_passage

# (f Hz, zeta, shape over channels A, B, C): a strong 6 Hz mode and a weak 8.8 Hz one
MODES = [(6.0, 0.015, (1.0, 0.7, 0.5)), (8.8, 0.020, (0.3, -0.4, 0.2))]
FS = 200.0


def _modal_acceleration(f, z, force):
    """Acceleration of a unit-mass oscillator under ``force`` (exact, via lsim)."""
    w = 2 * np.pi * f
    ss = sig.StateSpace([[0, 1], [-w * w, -2 * z * w]], [[0], [1]],
                        [[-w * w, -2 * z * w]], [[1]])
    t = np.arange(force.size) / FS
    return sig.lsim(ss, force, t)[1]


def passage(seed=0, t_entry=2.0, t_exit=6.0, duration=20.0, lines=True, bad_channels=True,
            offset=0.0):
    """Train on the span from t_entry to t_exit (a modulated force near each mode), then the
    exact free vibration of the two modes; noise, electrical lines over the whole record."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * FS)) / FS
    on = (t >= t_entry) & (t < t_exit)
    x = np.zeros((3, t.size))
    for f, z, shape in MODES:
        force = np.where(on, (0.6 + 0.4 * np.sin(2 * np.pi * 0.7 * t))
                         * np.sin(2 * np.pi * 0.97 * f * t), 0.0)
        a = _modal_acceleration(f, z, force)
        x += np.outer(shape, a)
    x /= np.abs(x).max()
    x += 0.002 * rng.standard_normal(x.shape)
    if lines:
        x += 0.02 * np.sin(2 * np.pi * 16.7 * t + 0.3) + 0.03 * np.sin(2 * np.pi * 50.0 * t)
    x += offset
    rows, names = list(x), ["A", "B", "C"]
    if bad_channels:
        rows.append(np.zeros(t.size))
        names.append("DEAD")
        rows.append(np.clip(1.5 * x[0], offset - 0.4, offset + 0.4))
        names.append("CLIP")
    return Record(np.array(rows), FS, channels=names, meta={"file": f"synthetic_{seed}"})


def _near(f, lines, tol=0.3):
    return np.min(np.abs(np.asarray(lines) - f)) < tol


@pytest.mark.parametrize("timing", [dict(t_entry=2.0, t_exit=6.0), dict()],
                         ids=["axles", "envelope"])
def test_free_decay_with_bad_channels_and_lines(timing):
    rec = passage()
    res = passage_damping(rec, **timing)
    df = res.to_dataframe()
    print(df[["frequency_hz", "damping_ratio", "damping_std", "quality", "reasons"]])
    # dead and clipped channels left out, with a note
    assert set(res.excluded) == {"DEAD", "CLIP"}
    assert any("DEAD (dead)" in n and "CLIP (clipped)" in n for n in res.notes)
    assert all(set(e.channels) == {"A", "B", "C"} for e in res.estimates)
    # the lines are never a band, and are reported as skipped
    lines = electrical_lines(FS / 2)
    for lo, hi in res.bands:
        assert not np.any((lines > lo) & (lines < hi)), (lo, hi)
    assert any("skipped: on the electrical line 16.70 Hz" in n for n in res.notes)
    assert any("50.00 Hz" in n and "skipped" in n for n in res.notes)
    # both modes found, the weak 8.8 Hz one too, damping within 10 % of the truth
    assert len(res.estimates) == 2
    for (f, z, _), est in zip(MODES, res.estimates):
        assert est.frequency_hz[0] == pytest.approx(f, rel=0.005)
        assert est.damping_ratio[0] == pytest.approx(z, rel=0.10)
        assert est.quality == "good", est.reasons
        assert 0 < est.damping_std[0] < 0.2 * z
    assert (df["quality"] == "good").all()


def test_method_all_side_by_side():
    res = passage_damping(passage(), t_entry=2.0, t_exit=6.0, method="all")
    df = res.to_dataframe()
    print(df[["frequency_hz", "damping_ratio", "damping_std", "quality", "method",
              "method_spread"]])
    assert sorted(set(df["method"])) == ["era", "log_decrement", "matrix_pencil", "prony"]
    assert len(df) == 8
    for f, z, _ in MODES:
        rows = df[np.abs(df["frequency_hz"] - f) < 0.3]
        assert len(rows) == 4
        np.testing.assert_allclose(rows["damping_ratio"], z, rtol=0.12)
        assert (rows["method_spread"] < 0.3).all()


def test_methods_that_disagree_are_flagged():
    """Two modes in one band fitted as one: the log decrement (the beating envelope)
    follows the other mode than Prony, matrix pencil and ERA."""
    fs = 200.0
    t = np.arange(int(8 * fs)) / fs
    x = np.exp(-0.02 * 2 * np.pi * 9.55 * t) * np.cos(2 * np.pi * 9.55 * t)
    x += 0.7 * np.exp(-0.01 * 2 * np.pi * 10.8 * t) * np.cos(2 * np.pi * 10.8 * t + 1)
    x += 1e-3 * np.random.default_rng(1).standard_normal(t.size)
    rec = Record(np.concatenate([1e-3 * np.random.default_rng(2).standard_normal(400), x])[None],
                 fs)
    res = passage_damping(rec, t_exit=2.0, band=(7.0, 14.0), method="all", n_modes=1)
    df = res.to_dataframe()
    print(df[["frequency_hz", "damping_ratio", "quality", "method", "method_spread", "reasons"]])
    assert (df["method_spread"] > 0.3).all()
    assert (df["quality"] != "good").all()
    assert df["reasons"].str.contains("methods disagree").all()


@pytest.mark.parametrize("early", [1.5, 3.0])
def test_forced_response_in_the_decay_is_flagged(early):
    """The stated exit is too early (the train still on the span, or braking so that
    the real decay starts later): the fits must not be rated good."""
    rec = passage(t_exit=6.0)
    res = passage_damping(rec, t_entry=2.0, t_exit=6.0 - early)
    df = res.to_dataframe()
    print(df[["frequency_hz", "damping_ratio", "quality", "reasons"]])
    assert len(df) and (df["quality"] != "good").all()
    strong = res.estimates[0]
    assert strong.quality == "bad"
    assert any("later start" in r or "envelope" in r or "residual" in r
               for r in strong.reasons)


def test_braking_train_forced_vibration_after_stated_exit():
    """A constant-amplitude vibration near the mode continues 2 s after the stated exit."""
    t = np.arange(int(16 * FS)) / FS
    w = 2 * np.pi * 6.0
    x = np.where(t >= 6.0, np.exp(-0.015 * w * (t - 6.0)) * np.sin(w * (t - 6.0)), 0.0)
    x += np.where((t >= 2.0) & (t < 6.0), np.sin(2 * np.pi * 5.7 * t), 0.0)
    x += 0.002 * np.random.default_rng(3).standard_normal(t.size)
    rec = Record(x[None], FS)
    good = passage_damping(rec, t_entry=2.0, t_exit=6.0, band=(4.5, 7.5))
    assert good.estimates[0].damping_ratio[0] == pytest.approx(0.015, rel=0.1)
    assert good.estimates[0].quality == "good", good.estimates[0].reasons
    early = passage_damping(rec, t_entry=1.0, t_exit=4.0, band=(4.5, 7.5))
    assert early.estimates[0].quality == "bad", early.estimates[0].reasons


def test_residual_and_tiny_damping_and_modes():
    est = DampingEstimate([5.0], [0.02], [[1.0]], [[0.0]], ("A",), "prony", 0.94, 100.0, 500)
    r = rate_fit(est)
    assert r.quality == "bad" and "relative residual 0.94" in r.reasons[0]
    line = DampingEstimate([16.7], [5e-6], [[1.0]], [[0.0]], ("A",), "prony", 0.01, 100.0, 500)
    assert rate_fit(line).quality == "bad"
    ok = DampingEstimate([6.0], [0.015], [[1.0]], [[0.0]], ("A",), "prony", 0.05, 100.0, 500)
    assert rate_fit(ok).quality == "good"
    far = rate_fit(ok, modes=[5.5, 8.8])
    assert far.quality == "uncertain" and "identified mode" in far.reasons[0]
    assert rate_fit(ok, modes=[6.1]).quality == "good"


def test_line_fitted_with_tiny_damping_is_skipped():
    """A 23 Hz machine line (no electrical frequency) fitted with zeta ~ 0: no band."""
    rec = passage(lines=False, bad_channels=False)
    t = rec.time
    rec = rec.with_data(np.asarray(rec.data) + 0.05 * np.sin(2 * np.pi * 23.0 * t))
    res = passage_damping(rec, t_entry=2.0, t_exit=6.0)
    assert all(not (b[0] < 23.0 < b[1]) for b in res.bands)
    assert any("23.0" in n or "before the train" in n for n in res.notes), res.notes
    assert len(res.estimates) == 2


def test_line_present_before_the_train_is_no_band():
    """A 23 Hz machine line over the whole record: as strong before the train as after."""
    rec = passage(lines=False, bad_channels=False)
    t = rec.time
    rec = rec.with_data(np.asarray(rec.data) + 0.05 * np.sin(2 * np.pi * 23.0 * t))
    res = passage_damping(rec, t_entry=2.0, t_exit=6.0)
    assert any("23.00 Hz skipped: a narrow line already present before the train" in n
               for n in res.notes), res.notes
    assert [round(e.frequency_hz[0], 1) for e in res.estimates] == [6.0, 8.8]
    # a line that starts with the train is not seen before it; its band must not
    # split it in two, and no fit of it may be rated good
    rec2 = passage(lines=False, bad_channels=False)
    rec2 = rec2.with_data(np.asarray(rec2.data)
                          + np.where(t > 6, 0.05 * np.sin(2 * np.pi * 23.0 * t), 0.0))
    res2 = passage_damping(rec2, t_entry=2.0, t_exit=6.0)
    assert sum(lo < 23.0 < hi for lo, hi in res2.bands) <= 1
    assert all(e.quality != "good" for e in res2.estimates if abs(e.frequency_hz[0] - 23) < 2)


def test_band_without_component_is_skipped_not_fatal():
    rec = passage(bad_channels=False)
    ok = passage_damping(rec, t_entry=2.0, t_exit=6.0)
    # a third automatic band over noise only: give the band search a peak that has no decay
    t = rec.time
    data = np.asarray(rec.data).copy()
    data += np.where(t > 17.0, 0.2 * np.sin(2 * np.pi * 30.0 * t), 0.0)  # a late burst
    res = passage_damping(rec.with_data(data), t_entry=2.0, t_exit=6.0)
    assert any("Hz (prony) skipped: prony: no physical component" in n for n in res.notes)
    assert [round(e.frequency_hz[0], 1) for e in res.estimates] == [6.0, 8.8]
    assert [round(e.frequency_hz[0], 1) for e in ok.estimates] == [6.0, 8.8]


def test_pure_free_decay_from_first_sample():
    t = np.arange(int(10 * FS)) / FS
    x = np.exp(-0.015 * 2 * np.pi * 6 * t) * np.cos(2 * np.pi * 6 * t)
    x += 0.002 * np.random.default_rng(0).standard_normal(t.size)
    rec = Record(np.vstack([x, 0.5 * x]), FS, channels=["A", "B"])
    for kw in (dict(t_exit=0.0), dict(free_decay=True)):
        seg = segment_passage(rec, **kw)
        assert seg.method == "free_decay" and seg.t_free == 0.0 and seg.forced is None
        res = passage_damping(rec, **kw)
        assert res.estimates[0].damping_ratio[0] == pytest.approx(0.015, rel=0.05)
        assert res.estimates[0].quality == "good", res.estimates[0].reasons


def test_t_exit_honoured_when_the_envelope_finds_no_passage():
    """Weak decay in noise: the envelope finds no passage, the given t_exit is used."""
    rng = np.random.default_rng(4)
    t = np.arange(int(30 * FS)) / FS
    x = 0.05 * rng.standard_normal(t.size)
    x += np.where(t >= 10, 0.12 * np.exp(-0.015 * 2 * np.pi * 6 * (t - 10))
                  * np.sin(2 * np.pi * 6 * (t - 10)), 0.0)
    rec = Record(x[None], FS)
    with pytest.raises(ValueError, match="no passage found"):
        segment_passage(rec)
    seg = segment_passage(rec, t_exit=10.0)
    assert seg.t_exit == 10.0 and seg.t_free == 10.0 and seg.method == "t_exit"
    res = passage_damping(rec, t_exit=10.0, band=(4.5, 7.5))
    assert res.segments.t_free == 10.0


def test_peak_acceleration_without_dc_offset():
    a = passage(bad_channels=False, lines=False)
    b = passage(bad_channels=False, lines=False, offset=9.81)  # a MEMS sensor sees gravity
    ra = passage_damping(a, t_entry=2.0, t_exit=6.0, uncertainty=False)
    rb = passage_damping(b, t_entry=2.0, t_exit=6.0, uncertainty=False)
    assert rb.peak_acceleration == pytest.approx(ra.peak_acceleration, rel=0.02)
    assert ra.peak_acceleration == pytest.approx(1.0, rel=0.05)
    # no approach phase: the whole-record median is the offset
    rc = passage_damping(b.select(time=(6.0, 20.0)), free_decay=True, uncertainty=False)
    assert rc.peak_acceleration < 1.5


def test_one_bad_passage_loses_only_its_own_damping():
    good = passage(bad_channels=False)
    short = good.select(time=(0.0, 6.5))          # no free-vibration tail
    dead = Record(np.zeros((2, 4000)), FS, channels=["A", "B"])
    table = damping_table([good, short, dead, good], t_entry=2.0, t_exit=6.0)
    print(table[["passage", "mode", "frequency_hz", "damping_ratio", "quality", "error"]])
    per = table[table["passage"] != "mean"]
    assert set(per["passage"]) == {1, 2, 3, 4}
    bad = per[per["passage"].isin([2, 3])]
    assert len(bad) == 2 and (bad["quality"] == "bad").all()
    assert bad["frequency_hz"].isna().all()
    assert "no free-vibration tail" in bad["error"].iloc[0]
    assert "flagged" in bad["error"].iloc[1]
    ok = per[per["passage"].isin([1, 4])]
    assert len(ok) == 4 and (ok["error"] == "").all()
    mean = table[table["passage"] == "mean"]
    assert len(mean) == 2 and (mean["n"] == 2).all()
    np.testing.assert_allclose(mean["damping_ratio"], [0.015, 0.02], rtol=0.1)
    with pytest.raises(ValueError):
        damping_table([short], t_entry=2.0, t_exit=6.0, on_error="raise")


def test_uncertainty_from_starts_and_channels():
    res = passage_damping(passage(bad_channels=False), t_entry=2.0, t_exit=6.0)
    est = res.estimates[0]
    assert est.meta["n_fits"] >= 4
    assert "later start" in est.meta["uncertainty"] and "single channel" in est.meta["uncertainty"]
    assert np.isfinite(est.damping_std).all() and np.isfinite(est.frequency_std).all()


def test_prony_alone_is_unrated():
    t = np.arange(1000) / 100.0
    x = np.exp(-0.02 * 2 * np.pi * 5 * t) * np.cos(2 * np.pi * 5 * t)
    assert prony(x, fs=100.0, n_modes=1).quality == "unrated"


def test_decay_figure_labels_only_channels_it_draws():
    from oma.plot.damping import plot_passage_damping

    res = passage_damping(passage(), t_entry=2.0, t_exit=6.0, uncertainty=False)
    failed = passage_damping(passage().select(time=(0.0, 6.5)), t_entry=2.0, t_exit=6.0,
                             on_error="record")
    fig, axes = plot_passage_damping([res, failed])
    assert axes.shape == (2, 2)
    for j, est in enumerate(res.estimates):
        ax = axes[0, j]
        label = ax.get_ylabel().split(" (")[0]
        assert label in est.channels and label not in res.excluded
        assert all(t.get_text().split()[-1] in est.channels
                   for t in ax.get_legend().get_texts() if t.get_text().startswith("measured"))
    assert "no fit" in axes[1, 0].texts[0].get_text()
    assert fig.canvas is not None
