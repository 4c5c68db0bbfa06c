"""Field files as they come: time columns by content, logger comments, truncation, archives."""

import gzip
import io
import zipfile

import numpy as np
import pytest

from oma.io import ReadError, read
from oma.io import text as text_module


def _write(tmp_path, text, name="r.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _ni_export(n=2048, fs=1024.0, decimals=6):
    """An NI cDAQ-style text export: '#' comments with the rate, no header row, time first."""
    t = np.arange(n) / fs
    rng = np.random.default_rng(3)
    x = 0.01 * np.sin(2 * np.pi * 6.0 * t) + 1e-3 * rng.standard_normal(n)
    y = 0.02 * np.cos(2 * np.pi * 3.0 * t)
    head = ("# NI cDAQ-9178 export\n# Channels: cDAQ1Mod1/ai0, cDAQ1Mod1/ai1\n"
            f"# Data sampled at {fs:g} Hz\n# Start: 2024-05-01 10:00:00\n")
    body = "\n".join(f"{ti:.{decimals}f}\t{a:.6e}\t{b:.6e}" for ti, a, b in zip(t, x, y))
    return head + body + "\n", x, y


def test_ni_cdaq_export_reads_as_it_is(tmp_path):
    text, x, y = _ni_export()
    rec = read(_write(tmp_path, text, "ni.txt"))
    assert rec.fs == pytest.approx(1024.0)
    assert rec.channels == ("ch0", "ch1")          # the time ramp is not a channel
    np.testing.assert_allclose(rec.channel("ch0"), x, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(rec.channel("ch1"), y, rtol=1e-6, atol=1e-12)
    assert "recognised" in rec.meta["time_column"]


def test_time_ramp_with_coarse_print_resolution_is_uniform(tmp_path):
    # 1/1024 s printed with 4 decimals: steps of 0.0009 and 0.0010 s
    text, _, _ = _ni_export(decimals=4)
    rec = read(_write(tmp_path, text, "ni.txt"))
    assert rec.fs == pytest.approx(1024.0, rel=1e-3)
    assert rec.n_channels == 2


def test_time_column_by_content_with_a_header_not_named_time(tmp_path):
    t = np.arange(64) / 200.0
    body = "\n".join(f"{ti!r},{float(np.sin(ti * 30))!r}" for ti in t.tolist())
    rec = read(_write(tmp_path, "X_Value,Voltage_0\n" + body + "\n"))
    assert rec.fs == pytest.approx(200.0)
    assert rec.channels == ("Voltage_0",)


def test_time_column_option_index_zero_and_false(tmp_path):
    body = "\n".join(f"{i * 0.01!r},{(-1) ** i}" for i in range(10))
    p = _write(tmp_path, "a,b\n" + body + "\n")
    rec = read(p, time_column=0)
    assert rec.channels == ("b",) and rec.fs == pytest.approx(100.0)
    rec = read(p, time_column=False, fs=10.0)
    assert rec.channels == ("a", "b")
    assert read(p, time_column="none", fs=10.0).channels == ("a", "b")
    assert read(p, time_column="0").channels == ("b",)
    with pytest.raises(ReadError, match=r"time_column=5 is not a column index: the file has 2 "
                                        r"columns \['a', 'b'\]"):
        read(p, time_column=5)
    with pytest.raises(ReadError, match=r"time_column='zz' is not a column"):
        read(p, time_column="zz")


def test_sample_counter_is_not_a_time_in_seconds(tmp_path):
    body = "\n".join(f"{i}\t{np.sin(i / 3):.5f}" for i in range(20))
    p = _write(tmp_path, body + "\n", "c.txt")
    with pytest.raises(ReadError, match=r"counts samples \(0, 1, 2, \.\.\.\).*fs=<Hz>"):
        read(p)
    rec = read(p, fs=50.0)
    assert rec.channels == ("ch0",) and rec.fs == 50.0


def test_unitless_time_column_below_1_hz_refused_with_hint(tmp_path):
    body = "\n".join(f"{i * 10},{float(np.sin(i / 3))!r}" for i in range(20))
    p = _write(tmp_path, "time,A1\n" + body + "\n")
    with pytest.raises(ReadError, match=r"states no unit .* 0.1 Hz .*ms \(that would be 100 Hz\).*"
                                        r"time_unit='ms'"):
        read(p)
    assert read(p, time_unit="ms").fs == pytest.approx(100.0)
    p2 = _write(tmp_path, "time [ms],A1\n" + body + "\n", "ms.csv")
    assert read(p2).fs == pytest.approx(100.0)
    p3 = _write(tmp_path, "time [min],A1\n" + "\n".join(f"{i},{i % 3}" for i in range(10)) + "\n",
                "min.csv")
    assert read(p3).fs == pytest.approx(1 / 60)
    with pytest.raises(ReadError, match="unit 'fortnights' is not understood"):
        read(_write(tmp_path, "time [fortnights],A1\n0,1\n1,2\n", "f.csv"))


@pytest.mark.parametrize("comment,fs", [("# sampled at 1024", 1024.0),
                                        ("# Sampling rate: 2.5 kHz", 2500.0),
                                        ("# sample rate = 200 Hz", 200.0),
                                        ("# Scan rate 512 S/s", 512.0)])
def test_logger_comment_gives_the_rate(tmp_path, comment, fs):
    p = _write(tmp_path, comment + "\nA1,A2\n" + "\n".join(f"{i % 3},{i % 5}" for i in range(9))
               + "\n")
    assert read(p).fs == fs


def test_csv_cut_inside_the_last_field(tmp_path):
    rng = np.random.default_rng(1)
    rows = [f"{i / 100:.2f},{v:.6e}" for i, v in enumerate(rng.normal(size=50) * 1e-4)]
    full = "time,A1\n" + "\n".join(rows)
    cut = full[:-7]  # '-1.4e-04' becomes '-1.4'-like: a number, but a wrong one
    p = _write(tmp_path, cut)
    with pytest.raises(ReadError, match=r"line 51: the file ends inside its last value"):
        read(p)
    assert read(_write(tmp_path, full, "ok.csv")).n_samples == 50  # no final newline, complete


def test_csv_cut_in_a_row_names_the_line(tmp_path):
    rows = [f"{i / 100:.2f},{i},{-i}" for i in range(30)]
    p = _write(tmp_path, "time,A1,A2\n" + "\n".join(rows) + "\n0.30,5")
    with pytest.raises(ReadError, match="line 32 has 2 fields where the header has 3; the file "
                                        "looks truncated"):
        read(p)


def test_regular_csv_takes_the_chunked_parser(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("line-by-line path used for a regular file")
    monkeypatch.setattr(text_module, "parse_text", boom)
    body = "\n".join(f"{i / 256!r},{float(np.sin(i))!r},{float(np.cos(i))!r}" for i in range(3000))
    rec = read(_write(tmp_path, "# fs: 256\ntime,A1,A2\n" + body + "\n"))
    assert rec.shape == (2, 3000)
    np.testing.assert_array_equal(rec.channel("A2"), np.cos(np.arange(3000)))


def test_decimal_comma_option(tmp_path):
    p = _write(tmp_path, "time\tA1\n" + "\n".join(f"{i / 10:.1f}\t{i / 4:.2f}".replace(".", ",")
                                                   for i in range(8)) + "\n")
    rec = read(p, decimal=",")
    np.testing.assert_allclose(rec.channel("A1"), np.arange(8) / 4)


# ----------------------------------------------------------------- archives

def _gzip_bomb(n_bytes, line=b"0.0,0.0\n"):
    buf = io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", compresslevel=9) as gz:
        gz.write(b"time,A1\n")
        block = line * (1 << 16)
        for _ in range(n_bytes // len(block)):
            gz.write(block)
    return buf.getvalue()


def test_gzip_bomb_refused_with_the_limit(tmp_path):
    p = tmp_path / "b.csv.gz"
    p.write_bytes(_gzip_bomb(64 << 20))  # 64 MiB of rows
    assert p.stat().st_size < 1 << 20
    with pytest.raises(ReadError, match=r"the gzip stream declares 64 MiB .* once inflated, more "
                                        r"than the read limit.*limit is 8 MiB"):
        read(p, max_bytes="8M")
    data = bytearray(p.read_bytes())
    data[-4:] = (100).to_bytes(4, "little")  # a lying size field: the stream is still cut
    p.write_bytes(bytes(data))
    with pytest.raises(ReadError, match=r"the gzip stream inflates to more than the read limit .*"
                                        r"limit is 8 MiB"):
        read(p, max_bytes="8M")


def test_zip_member_declared_too_large_refused_before_inflating(tmp_path):
    p = tmp_path / "b.zip"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("r.csv", b"time,A1\n" + b"0.0,0.0\n" * (4 << 20))
    with pytest.raises(ReadError, match=r"member 'r.csv' declares 32 MiB .* once inflated, more "
                                        r"than the read limit"):
        read(p, max_bytes="1M")


def test_zip_member_lying_about_its_size_still_stopped(tmp_path):
    p = tmp_path / "b.zip"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("r.csv", b"time,A1\n" + b"0.0,0.0\n" * (1 << 20))
    data = bytearray(p.read_bytes())
    # patch the declared size (central directory and local header) to 100 bytes
    import struct
    cd = data.rfind(b"PK\x01\x02")
    struct.pack_into("<I", data, cd + 24, 100)
    struct.pack_into("<I", data, 22, 100)
    p.write_bytes(bytes(data))
    with pytest.raises(ReadError):
        read(p, max_bytes="1M")


def test_zip_and_gz_stream_regular_records(tmp_path, record):
    from oma.io import write

    csv = write(record, tmp_path / "r.csv")
    z = tmp_path / "r.zip"
    with zipfile.ZipFile(z, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(csv, "inner/r.csv")
    assert read(z) == record
    gz = tmp_path / "r.csv.gz"
    gz.write_bytes(gzip.compress(csv.read_bytes()))
    zz = tmp_path / "rr.zip"
    with zipfile.ZipFile(zz, "w") as zf:
        zf.write(gz, "r.csv.gz")
    assert read(zz) == record


def test_layout_matching_no_channel_is_an_error(tmp_path):
    p = _write(tmp_path, "time,A1,A2\n0,1,2\n0.01,2,1\n0.02,1,2\n")
    lay = _write(tmp_path, "name,x,y,z\nS1,1,0,0\nS2,2,0,0\n", "lay.csv")
    with pytest.raises(ReadError, match=r"the sensor layout matches no channel of the file: it names "
                                        r"\['S1', 'S2'\], the file's channels are \['A1', 'A2'\]"):
        read(p, layout=lay)


@pytest.mark.parametrize("unit,factor", [("MV", None), ("Mg", None), ("M", None),
                                         ("cm/s2", 1e-2), ("µε", 1e-6), ("in/s²", 0.0254)])
def test_header_units_case_sensitive_and_aliases(tmp_path, unit, factor):
    p = _write(tmp_path, f"time,A1 [{unit}]\n0,1\n0.01,2\n0.02,3\n")
    if factor is None:
        with pytest.raises(ReadError, match="case-sensitive"):
            read(p, sensitivity="10 V/g")
    else:
        np.testing.assert_allclose(read(p).channel("A1"), np.array([1, 2, 3]) * factor)


def test_spike_in_a_file_is_reported_with_its_index(tmp_path):
    rng = np.random.default_rng(2)
    x = np.sin(np.arange(4000) / 7.0) * 1e-3 + 1e-5 * rng.standard_normal(4000)
    x[1234] = 1e6
    body = "\n".join(f"{i / 100!r},{float(v)!r}" for i, v in enumerate(x))
    from oma.io import QualityWarning
    with pytest.warns(QualityWarning, match=r"A1: spike .*sample\(s\) 1234"):
        rec = read(_write(tmp_path, "time,A1\n" + body + "\n"))
    assert [f.samples for f in rec.quality() if f.kind == "spike"] == [(1234,)]


# ----------------------------------------------------------------------- UFF

@pytest.mark.parametrize("fraction", [0.3, 0.5, 0.7, 0.9, 0.99])
def test_truncated_uff_is_an_error_not_fewer_channels(tmp_path, fraction):
    pytest.importorskip("pyuff")
    from oma.core import Record
    from oma.io import write

    rng = np.random.default_rng(0)
    rec = Record(rng.standard_normal((6, 500)), 100.0, [f"A{i}" for i in range(6)])
    p = write(rec, tmp_path / "r.uff")
    data = p.read_bytes()
    assert read(p).n_channels == 6
    cut = tmp_path / "cut.uff"
    cut.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(ReadError, match=r"truncated"):
        read(cut)


def test_uff_cut_message_names_the_line(tmp_path):
    pytest.importorskip("pyuff")
    from oma.core import Record
    from oma.io import write

    rec = Record(np.random.default_rng(1).standard_normal((3, 200)), 50.0, ["a", "b", "c"])
    p = write(rec, tmp_path / "r.uff")
    data = p.read_bytes()
    (tmp_path / "cut.uff").write_bytes(data[:-100])
    with pytest.raises(ReadError, match=r"the file ends at line \d+ inside a dataset that began "
                                        r"near line \d+"):
        read(tmp_path / "cut.uff")


def test_column_store_grows_and_compacts():
    store = text_module._Columns(3, rows_hint=10, with_time=True)
    store.cap = 10  # force growth below the floor
    store.buf = np.empty(30)
    store.time = np.empty(10)
    full = np.arange(3 * 95, dtype=float).reshape(95, 3)
    for a in range(0, 95, 7):
        store.add(full[a:a + 7], full[a:a + 7, 0] * 0.5)
    data, t = store.result()
    np.testing.assert_array_equal(data, full.T)
    np.testing.assert_array_equal(t, full[:, 0] * 0.5)
    assert data.flags.c_contiguous


def test_rows_getting_longer_than_the_first_ones(tmp_path):
    rows = [f"{i / 1000!r},{i}" for i in range(20000)] + \
           [f"{i / 1000!r},{i}.123456789012" for i in range(20000, 60000)]
    rec = read(_write(tmp_path, "time,A1\n" + "\n".join(rows) + "\n"))
    assert rec.n_samples == 60000
    assert rec.channel("A1")[-1] == pytest.approx(59999.123456789012)


def test_headerless_export_named_with_channels_and_units(tmp_path):
    text, x, y = _ni_export()
    p = _write(tmp_path, text, "ni.txt")
    rec = read(p, channels=["deck_z", "pier_y"], units="g")
    assert rec.channels == ("deck_z", "pier_y")
    np.testing.assert_allclose(rec.channel("pier_y"), y * 9.80665, rtol=1e-6, atol=1e-12)
    assert read(p, channels=["ch1"]).channels == ("ch1",)   # selection still works


def test_guessed_time_column_that_breaks_later_says_how_to_undo(tmp_path):
    vals = list(np.arange(300) * 0.01) + list(3.0 + np.arange(100) * 0.05)
    body = "\n".join(f"{float(v)!r},{i % 7}" for i, v in enumerate(vals))
    p = _write(tmp_path, "pos,A1\n" + body + "\n")
    with pytest.raises(ReadError, match=r"not uniform.*taken as the time column because its first "
                                        r"values increase uniformly; pass time_column=False"):
        read(p)
    assert read(p, time_column=False, fs=100.0).channels == ("pos", "A1")


def test_oma_info_reads_a_headerless_export_whose_rate_comment_has_no_unit(tmp_path, capsys):
    """'# ... sampled at 1024' without 'Hz', no header row, the time first: `oma info` shows
    1024 Hz and two channels, the time ramp not among them."""
    from oma.cli import main

    text, _, _ = _ni_export()
    text = text.replace("# Data sampled at 1024 Hz\n", "# data sampled at 1024\n")
    p = _write(tmp_path, text, "export.txt")
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "1024" in out and "ch0" in out and "ch1" in out
    rec = read(p)
    assert rec.fs == pytest.approx(1024.0) and rec.channels == ("ch0", "ch1")
