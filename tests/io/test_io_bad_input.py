"""Every bad input gets a ReadError naming the file, the channel or line, and the fix."""

import gzip
import zipfile

import numpy as np
import pytest

from oma.core import Record
from oma.io import QualityWarning, ReadError, read, write


def _csv(tmp_path, text, name="r.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = "time,A1,A2\n0.0,1.0,2.0\n0.01,1.5,2.5\n0.02,1.2,2.2\n0.03,1.1,2.1\n"


def test_read_error_is_value_error():
    assert issubclass(ReadError, ValueError)
    assert issubclass(QualityWarning, UserWarning)


def test_missing_file(tmp_path):
    with pytest.raises(ReadError, match=r"nope\.csv: file not found"):
        read(tmp_path / "nope.csv")


def test_empty_file(tmp_path):
    p = _csv(tmp_path, "")
    with pytest.raises(ReadError, match=r"r\.csv: the file is empty \(0 bytes\)"):
        read(p)


def test_only_comments_is_empty(tmp_path):
    p = _csv(tmp_path, "# fs: 100\n# nothing else\n\n")
    with pytest.raises(ReadError, match="the file is empty .no data rows"):
        read(p)


def test_header_without_rows(tmp_path):
    p = _csv(tmp_path, "time,A1\n")
    with pytest.raises(ReadError, match="header .line 1. but no data rows"):
        read(p)


def test_truncated_last_row(tmp_path):
    p = _csv(tmp_path, GOOD + "0.04,1.0")
    with pytest.raises(ReadError, match=r"line 6 has 2 fields where the header has 3; the file looks "
                                        r"truncated"):
        read(p)


def test_short_row_inside(tmp_path):
    p = _csv(tmp_path, "time,A1,A2\n0.0,1.0,2.0\n0.01,1.5\n0.02,1.2,2.2\n")
    with pytest.raises(ReadError, match="line 3 has 2 fields where the header has 3; every row"):
        read(p)


def test_truncated_hdf5(tmp_path, record):
    p = write(record, tmp_path / "r.h5")
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(ReadError, match="r.h5: .*(truncated|not a readable)"):
        read(p)


def test_unknown_suffix(tmp_path):
    p = _csv(tmp_path, GOOD, name="r.xyz")
    with pytest.raises(ReadError, match=r"r\.xyz: unknown format: the suffix '\.xyz'.*format="):
        read(p)


def test_unknown_format_option(tmp_path):
    p = _csv(tmp_path, GOOD)
    with pytest.raises(ValueError, match="format='parquet' is not known"):
        read(p, format="parquet")


def test_non_numeric_cell(tmp_path):
    p = _csv(tmp_path, "# a comment\ntime,A1,A2\n0.0,1.0,2.0\n0.01,1.5,oops\n0.02,1.2,2.2\n")
    with pytest.raises(ReadError, match=r"line 4, column 3 \('A2'\): 'oops' is not a number"):
        read(p)


def test_decreasing_time(tmp_path):
    p = _csv(tmp_path, "time,A1\n0.0,1\n0.01,2\n0.005,3\n0.03,4\n")
    with pytest.raises(ReadError, match=r"time stamps must increase: the time decreases at sample 2 "
                                        r"\(line 4"):
        read(p)


def test_repeated_time(tmp_path):
    p = _csv(tmp_path, "time,A1\n0.0,1\n0.01,2\n0.01,3\n0.03,4\n")
    with pytest.raises(ReadError, match="the time repeats at sample 2"):
        read(p)


def test_non_uniform_time_and_resample(tmp_path):
    p = _csv(tmp_path, "time,A1\n0.0,0\n0.01,1\n0.02,2\n0.035,3.5\n0.04,4\n0.05,5\n")
    with pytest.raises(ReadError, match=r"not uniform: the step before sample 3 \(line 5\) is 0.015 s.*"
                                        r"resample=True"):
        read(p)
    rec = read(p, resample=True)
    assert rec.fs == pytest.approx(100.0)
    np.testing.assert_allclose(rec.channel("A1"), [0, 1, 2, 3, 4, 5], atol=1e-12)
    assert rec.provenance[-1]["step"] == "resample"


def test_nan_gap_refused_then_filled(tmp_path):
    a = np.sin(np.arange(20) / 5)
    cells = [repr(float(v)) for v in a]
    cells[6] = cells[7] = ""
    cells[8] = "NaN"  # samples 6, 7, 8 missing: a 3-sample gap
    rows = "\n".join(f"{i / 100},{c},{i}" for i, c in enumerate(cells))
    p = _csv(tmp_path, "time,A1,A2\n" + rows + "\n")
    with pytest.raises(ReadError, match=r"channel 'A1' has a gap of 3 NaN/missing/infinite samples \(0.03 s\) "
                                        r"starting at sample 6 \(line 8\).*fill_gaps=3"):
        read(p, fill_gaps=2)
    rec = read(p, fill_gaps=3)
    x = rec.channel("A1")
    assert np.isfinite(x).all()
    assert x[7] == pytest.approx(a[5] + (a[9] - a[5]) * 2 / 4)


def test_unequal_channel_lengths_tdms(tmp_path):
    nptdms = pytest.importorskip("nptdms")
    p = tmp_path / "u.tdms"
    with nptdms.TdmsWriter(str(p)) as w:
        w.write_segment([nptdms.ChannelObject("g", "A1", np.arange(10.0), {"wf_increment": 0.01}),
                         nptdms.ChannelObject("g", "A2", np.arange(8.0), {"wf_increment": 0.01})])
    with pytest.raises(ReadError, match=r"channels of unequal length \('A1': 10, 'A2': 8 samples\)"):
        read(p)


def test_duplicate_channel_names(tmp_path):
    p = _csv(tmp_path, "time,A1,A1\n0,1,2\n0.01,1,2\n")
    with pytest.raises(ReadError, match=r"duplicate channel name 'A1' \(columns 2 and 3\)"):
        read(p)


@pytest.mark.parametrize("fs", [0.0, -5.0, float("nan")])
def test_fs_not_positive(tmp_path, fs):
    p = _csv(tmp_path, "A1,A2\n1,2\n3,4\n")
    with pytest.raises(ReadError, match=r"fs= .* must be a sampling rate > 0 Hz"):
        read(p, fs=fs)


def test_fs_in_file_not_positive(tmp_path):
    p = _csv(tmp_path, "# fs: 0\nA1,A2\n1,2\n3,4\n")
    with pytest.raises(ReadError, match=r"the file states a sampling rate fs=0, which is not > 0 Hz"):
        read(p)


def test_no_rate_at_all(tmp_path):
    p = _csv(tmp_path, "A1,A2\n1,2\n3,4\n")
    with pytest.raises(ReadError, match="no sampling rate.*pass fs="):
        read(p)


def test_ascii_needs_fs(tmp_path):
    p = _csv(tmp_path, "1 2\n3 4\n", name="m.asc")
    with pytest.raises(ReadError, match=r"m\.asc: a plain ASCII matrix does not store its sampling "
                                        r"rate; pass fs="):
        read(p)


def test_unit_not_understood(tmp_path):
    p = _csv(tmp_path, "time,A1 [furlong/fortnight]\n0,1\n0.01,2\n")
    with pytest.raises(ReadError, match=r"channel 'A1': unit 'furlong/fortnight' is not understood"):
        read(p)


def test_unit_option_not_understood(tmp_path):
    p = _csv(tmp_path, GOOD)
    with pytest.raises(ReadError, match=r"channel 'A2': unit 'parsec' is not understood"):
        read(p, units={"A2": "parsec"})


def test_voltage_needs_sensitivity(tmp_path):
    p = _csv(tmp_path, "time,A1 [V]\n0,1\n0.01,2\n")
    with pytest.raises(ReadError, match=r"channel 'A1': unit 'V' is a voltage: give the sensor "
                                        r"sensitivity"):
        read(p)


def test_channels_option_names_missing_channel(tmp_path):
    p = _csv(tmp_path, GOOD)
    with pytest.raises(ReadError, match=r"channels \['B9'\] are not in the file"):
        read(p, channels=["A1", "B9"])


def test_unknown_option(tmp_path):
    p = _csv(tmp_path, GOOD)
    with pytest.raises(TypeError, match="unknown option"):
        read(p, colour="blue")


def test_not_text(tmp_path):
    p = tmp_path / "b.csv"
    p.write_bytes(b"\x00\x01\x02garbage")
    with pytest.raises(ReadError, match="not a text file"):
        read(p)


def test_zip_with_two_members_needs_member(tmp_path):
    p = tmp_path / "two.zip"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("a.csv", GOOD)
        z.writestr("b.csv", GOOD)
    with pytest.raises(ReadError, match="the zip holds 2 files .* member="):
        read(p)
    assert read(p, member="b.csv").channels == ("A1", "A2")


def test_truncated_gzip(tmp_path):
    p = tmp_path / "r.csv.gz"
    data = gzip.compress(GOOD.encode() * 50)
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(ReadError, match="the gzip stream is not complete.*truncated"):
        read(p)


def test_layout_unit_conflict(tmp_path):
    p = _csv(tmp_path, "time,A1 [g]\n0,1\n0.01,2\n")
    lay = _csv(tmp_path, "name,x,units\nA1,2.5,m/s^2\n", name="layout.csv")
    with pytest.raises(ReadError, match=r"channel 'A1': the file says its unit is 'g' but the sensor "
                                        r"layout says 'm/s\^2'"):
        read(p, layout=lay)


def test_mat_several_arrays_needs_variable(tmp_path):
    import scipy.io

    p = tmp_path / "two.mat"
    rng = np.random.default_rng(0)
    scipy.io.savemat(p, {"a": rng.normal(size=(10, 2)), "b": rng.normal(size=(10, 3))})
    with pytest.raises(ReadError, match=r"several arrays \['a', 'b'\]; pick one with variable="):
        read(p, fs=10.0)
    assert read(p, fs=10.0, variable="b").shape == (3, 10)


def test_hdf5_foreign_needs_dataset(tmp_path):
    import h5py

    p = tmp_path / "f.h5"
    with h5py.File(p, "w") as f:
        f["x/a"] = np.random.default_rng(0).normal(size=(2, 10))
        f["x/b"] = np.random.default_rng(1).normal(size=(3, 10))
    with pytest.raises(ReadError, match="pick one with dataset="):
        read(p, fs=10.0)
    assert read(p, dataset="x/b", fs=10.0).shape == (3, 10)


def test_clipped_and_dead_channels_flagged(tmp_path):
    rng = np.random.default_rng(3)
    t = np.arange(2000) / 200.0
    clipped = np.clip(np.sin(2 * np.pi * 1.3 * t) + 0.05 * rng.normal(size=t.size), -0.8, 0.8)
    good = rng.normal(size=t.size)
    dead = np.full(t.size, 0.25)
    rec = Record(np.vstack([good, clipped, dead]), 200.0, ["ok", "clip", "dead"])
    p = write(rec, tmp_path / "q.csv")
    with pytest.warns(QualityWarning) as caught:
        back = read(p)
    q = back.quality()
    assert q.channels("clipped") == ("clip",)
    assert q.channels("dead") == ("dead",)
    assert "ok" not in q.channels()
    text = " ".join(str(w.message) for w in caught)
    assert "clip: clipped" in text and "dead: dead" in text


def test_all_nan_channel_is_dead_not_refused(tmp_path):
    p = _csv(tmp_path, "time,A1,A2\n0,1,\n0.01,2,\n0.02,1.5,\n")
    with pytest.warns(QualityWarning, match="A2: dead"):
        rec = read(p)
    assert rec.quality().channels("dead") == ("A2",)


def test_reader_never_writes_input(tmp_path, record):
    p = write(record, tmp_path / "r.csv")
    p.chmod(0o444)
    before = p.read_bytes()
    read(p)
    assert p.read_bytes() == before
