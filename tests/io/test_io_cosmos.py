"""COSMOS / CSMIP Volume-2 files: a synthetic generator written from the format, read back."""

import zipfile

import numpy as np
import pytest

from oma.io import ReadError, read

UNKNOWN = -999


def _fixed(values, per_line, fmt):
    out = []
    for k in range(0, len(values), per_line):
        out.append("".join(fmt % v for v in values[k:k + per_line]))
    return out


def v2_channel(values_cm, *, dt=0.01, number=1, azimuth=90, location="Deck, midspan",
               station="24700", network="CE", units_code=4, start=(2024, 5, 1, 10, 0, 12.5),
               data_fmt=(8, 10, 5), vel_disp=True, end=True):
    """One channel of a COSMOS v01.20 Volume-2 file (text, integer, real headers, data)."""
    n = len(values_cm)
    text = [
        "Corrected acceleration   (Format v01.20 with 13 text lines) Src: synthetic",
        "Record of                 Earthquake of Wed May  1, 2024 03:00:00 PDT",
        "Hypocenter: 34.213  -118.537   H= 18km(ALL) ML=4.4",
        "Origin: 05/01/2024, 10:00:00.0 UTC (ALL)",
        f"Statn No: 05- 24700  Code:{network}-{station:<6}  CGS  Test overpass",
        "Coords: 34.0620 -118.1980   Site geology: alluvium",
        "Recorder: K2  s/n: 1234 (12 Chns of 12 at Sta) Sensor: FBA-11",
        "Rcrd start time:05/01/2024, 10:00:12.500 UTC (Q=5) RcrdId: 24700-S1",
        f"Sta Chan {number:3d}: {azimuth:3d} deg (Rcrdr Chan {number:2d}) Location: {location}",
        f"Raw record length = {n * dt:8.3f} sec, Uncor max = 12.3 cm/sec2 at 5.2 sec",
        "Processed: 05/02/24 12:00 PST",
        "Record filtered below  0.10 Hz (periods over  10.0 secs), and above 40.0 Hz",
        f"Values used when parameter or data value is unknown/unspecified:   {UNKNOWN}, "
        f"{float(UNKNOWN):.1f}",
    ]
    ints = [UNKNOWN] * 100
    ints[0], ints[1], ints[2] = 2, 1, units_code        # V2, acceleration, physical units
    ints[10], ints[18] = 5, 11                           # network, station type: bridge
    ints[39], ints[41], ints[42], ints[43], ints[44] = start[:5]
    ints[49] = number                                    # Int(50): station channel number
    ints[53] = azimuth                                   # Int(54): orientation
    reals = [float(UNKNOWN)] * 100
    reals[0], reals[1], reals[2] = 34.062, -118.198, 120.0
    reals[29] = start[5]                                 # Real(30): seconds
    reals[61] = dt * 1000.0                              # Real(62): sampling interval, ms
    reals[62] = n * dt                                   # Real(63): length, s
    lines = text + ["100 Integer-header values follow on 10 lines, Format= (10I8)"]
    lines += _fixed(ints, 10, "%8d")
    lines += ["100 Real-header values follow on 17 lines, Format = (6F13.6)"]
    lines += _fixed(reals, 6, "%13.6f")
    lines += ['  1 Comment line(s) follow, each starting with a "|":', "| synthetic record"]
    per, w, d = data_fmt
    unit = {4: "cm/sec2", 2: "g", 10: "gal"}.get(units_code, "cm/sec2")
    lines += [f"{n:8d} acceleration pts, approx {int(n * dt):4d} secs, units={unit} "
              f"({units_code:02d}), Format=({per}F{w}.{d})"]
    lines += _fixed(list(values_cm), per, f"%{w}.{d}f")
    if vel_disp:
        for kind, u in (("velocity", "cm/sec (05)"), ("displacement", "cm (06)")):
            lines += [f"{n:8d} {kind} pts, approx {int(n * dt):4d} secs, units={u}, "
                      f"Format=({per}F{w}.{d})"]
            lines += _fixed([0.0] * n, per, f"%{w}.{d}f")
    if end:
        lines += [f"End-of-data for Chan {number:3d} acceleration"]
    return "\n".join(lines) + "\n"


def _signal(n=1500, f=2.3, seed=0):
    t = np.arange(n) * 0.01
    rng = np.random.default_rng(seed)
    return np.round(12.0 * np.sin(2 * np.pi * f * t) + rng.normal(0, 1.0, n), 5)


def test_single_v2_file_round_trip(tmp_path):
    acc = _signal()
    p = tmp_path / "CE24700.V2"
    p.write_text(v2_channel(acc, number=3, azimuth=90, location="Deck, midspan"))
    rec = read(p)
    assert rec.fs == pytest.approx(100.0)
    assert rec.channels == ("ch3",)
    assert rec.units == ("m/s^2",)
    np.testing.assert_allclose(rec.data[0], acc * 1e-2, rtol=0, atol=1e-12)   # cm/s^2 -> m/s^2
    meta = rec.meta["cosmos"]
    assert meta["locations"] == ["Deck, midspan"]
    assert meta["azimuth_deg"] == [90]
    assert meta["station"] == ["24700"] and meta["network"] == "CE"
    assert rec.directions == ("",)       # a compass azimuth: no structure axis
    assert rec.t0.year == 2024 and rec.t0.second == 12 and rec.t0.microsecond == 500000


def test_zip_of_an_event_gives_one_multichannel_record(tmp_path):
    chans = [(1, 402, "Abutment 1, ground", 1.1), (2, 600, "Deck, midspan", 2.3),
             (3, 601, "Deck, midspan", 3.4), (4, 401, "Pier 2, top", 4.0)]
    z = tmp_path / "event.zip"
    truth = {}
    with zipfile.ZipFile(z, "w", zipfile.ZIP_DEFLATED) as zf:
        for num, orient, loc, f in reversed(chans):
            acc = _signal(f=f, seed=num)
            truth[num] = acc
            zf.writestr(f"CE24700_{num:02d}.v2", v2_channel(acc, number=num, azimuth=orient,
                                                            location=loc))
    rec = read(z)
    assert rec.channels == ("ch1", "ch2", "ch3", "ch4")
    assert rec.directions == ("z", "x", "y", "z")
    np.testing.assert_allclose(rec.channel("ch2"), truth[2] * 1e-2, atol=1e-12)
    np.testing.assert_allclose(rec.channel("ch4"), -truth[4] * 1e-2, atol=1e-12)  # 'down' -> +z
    meta = rec.meta["cosmos"]
    assert meta["locations"] == ["Abutment 1, ground", "Deck, midspan", "Deck, midspan",
                                 "Pier 2, top"]
    assert meta["orientation_kind"] == ["vertical", "longitudinal", "tangential", "down"]
    assert meta["sign_flipped"] == [False, False, False, True]
    assert read(z, channels=["ch3"]).shape == (1, 1500)


def test_several_channels_in_one_file_and_units_in_g(tmp_path):
    a, b = _signal(seed=1) / 1000.0, _signal(seed=2) / 1000.0
    p = tmp_path / "two.v2"
    p.write_text(v2_channel(a, number=1, azimuth=0, units_code=2, data_fmt=(5, 15, 8))
                 + v2_channel(b, number=2, azimuth=400, units_code=2, data_fmt=(5, 15, 8)))
    rec = read(p)
    np.testing.assert_allclose(rec.channel("ch1"), a * 9.80665, atol=1e-9)
    assert rec.directions == ("", "z")


def test_truncated_v2_names_the_line(tmp_path):
    text = v2_channel(_signal(), vel_disp=False)
    lines = text.splitlines()
    p = tmp_path / "cut.v2"
    p.write_text("\n".join(lines[:60]) + "\n")
    with pytest.raises(ReadError, match=r"line 60: the file ends inside the acceleration data"):
        read(p)
    p.write_text(v2_channel(_signal(), vel_disp=False, end=False))
    with pytest.raises(ReadError, match="ends before the 'End-of-data' line"):
        read(p)


def test_not_a_cosmos_file(tmp_path):
    p = tmp_path / "x.v2"
    p.write_text("time,A1\n0,1\n")
    with pytest.raises(ReadError, match="does not start a COSMOS channel"):
        read(p)


def test_different_sampling_intervals_refused(tmp_path):
    p = tmp_path / "two.v2"
    p.write_text(v2_channel(_signal(), number=1) + v2_channel(_signal(), number=2, dt=0.005))
    with pytest.raises(ReadError, match="different sampling intervals"):
        read(p)
