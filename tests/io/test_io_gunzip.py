"""Gzip records inflated in one call (and ahead, on a thread) give what the stream gives."""

import gzip
import os
import zlib

import numpy as np
import pytest

from oma import _gunzip
from oma.io import ReadError, read

ROWS = "".join(f"{k / 100:.2f},{np.sin(k / 7):.6f},{np.cos(k / 5):.6f}\n" for k in range(3000))
TEXT = ("# fs: 100\ntime,A1,A2\n" + ROWS).encode()


@pytest.fixture
def gz(tmp_path):
    p = tmp_path / "r.csv.gz"
    p.write_bytes(gzip.compress(TEXT))
    return p


def _streamed(path):
    """The record as gzip's stream reads it (the one-call path switched off)."""
    old = _gunzip.INFLATE_WHOLE
    _gunzip.INFLATE_WHOLE = 0
    try:
        return read(path)
    finally:
        _gunzip.INFLATE_WHOLE = old


def test_one_call_inflation_is_the_stream(gz):
    assert _gunzip.inflate_whole(gz, _gunzip.declared_size(gz), 1 << 30) == TEXT
    a, b = read(gz), _streamed(gz)
    assert a.channels == b.channels == ("A1", "A2") and a.fs == b.fs == 100.0
    assert np.array_equal(a.data, b.data)


def test_other_layouts_are_left_to_the_stream(tmp_path):
    """Two members, zero padding, a trailer that lies: no one-call result, the same
    record as before (the stream's error for the liar)."""
    half = len(TEXT) // 2
    cut = TEXT.rfind(b"\n", 0, half) + 1
    two = tmp_path / "two.csv.gz"
    two.write_bytes(gzip.compress(TEXT[:cut]) + gzip.compress(TEXT[cut:]))
    padded = tmp_path / "pad.csv.gz"
    padded.write_bytes(gzip.compress(TEXT) + b"\x00" * 16)
    for p in (two, padded):
        assert _gunzip.inflate_whole(p, _gunzip.declared_size(p), 1 << 30) is None
        assert np.array_equal(read(p).data, _streamed(p).data)
    liar = tmp_path / "liar.csv.gz"
    data = bytearray(gzip.compress(TEXT))
    data[-4:] = (100).to_bytes(4, "little")
    liar.write_bytes(bytes(data))
    # at most the declared size + 1 byte is inflated before giving up; the stream says why
    assert _gunzip.inflate_whole(liar, 100, 1 << 30) is None
    with pytest.raises(ReadError, match="Incorrect length of data produced"):
        read(liar)


def test_corrupt_and_truncated_files_keep_their_errors(tmp_path):
    data = gzip.compress(TEXT)
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(ReadError, match="the gzip stream is not complete.*truncated"):
        read(cut)
    bad = bytearray(data)
    bad[-8] ^= 0xFF                         # the CRC
    crc = tmp_path / "crc.csv.gz"
    crc.write_bytes(bytes(bad))
    with pytest.raises(zlib.error):
        zlib.decompress(bytes(bad), 31)
    with pytest.raises(ReadError, match="not complete|cannot be inflated"):
        read(crc)


def test_inflated_ahead_is_taken_once_and_only_for_the_same_file(gz, tmp_path):
    _gunzip.inflate_ahead(gz)
    taken, out = _gunzip.take(gz)
    assert taken and out == TEXT
    assert _gunzip.take(gz) == (False, None)          # once
    _gunzip.inflate_ahead(gz)
    other = TEXT.replace(b"A1,A2", b"B1,B2")
    gz.write_bytes(gzip.compress(other))
    os.utime(gz, ns=(1, 1))                           # changed since: not taken
    assert _gunzip.take(gz) == (False, None)
    assert not _gunzip._pending                       # the stale inflation is dropped
    assert read(gz).channels == ("B1", "B2")
    _gunzip.inflate_ahead(tmp_path / "missing.csv.gz")   # nothing to inflate, no error
    assert _gunzip.take(tmp_path / "missing.csv.gz") == (False, None)


def test_read_takes_what_was_inflated_ahead(gz, monkeypatch):
    calls = []
    real = _gunzip.inflate_whole
    monkeypatch.setattr(_gunzip, "inflate_whole", lambda *a: calls.append(a) or real(*a))
    _gunzip.inflate_ahead(gz)
    rec = read(gz)
    assert len(calls) == 1                            # the thread's; the reader took it
    assert np.array_equal(rec.data, _streamed(gz).data)
    assert _gunzip.take(gz) == (False, None)
