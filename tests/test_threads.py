"""oma._threads: the per-channel work on two threads gives what one thread gives."""

import threading

import numpy as np
import pytest

from oma._threads import halves, map_threads, thread_count


def test_thread_count_rules(monkeypatch):
    monkeypatch.delenv("OMA_IDENTIFY_THREADS", raising=False)
    two = 2 if len(__import__("os").sched_getaffinity(0)) >= 2 else 1
    assert thread_count(6) == two and thread_count(1) == 1 and thread_count(10, 16) == 1
    monkeypatch.setenv("OMA_IDENTIFY_THREADS", "1")
    assert thread_count(60) == 1
    monkeypatch.setenv("OMA_IDENTIFY_THREADS", "not a number")
    assert thread_count(60) == two
    monkeypatch.delenv("OMA_IDENTIFY_THREADS")
    seen = []
    t = threading.Thread(target=lambda: seen.append(thread_count(60)))
    t.start()
    t.join()
    assert seen == [1]                      # from another thread: serial


def test_map_threads_keeps_the_order_and_raises():
    assert map_threads(lambda x: x * x, range(7)) == [x * x for x in range(7)]

    def bad(x):
        if x == 3:
            raise ValueError("channel 3")
        return x

    with pytest.raises(ValueError, match="channel 3"):
        map_threads(bad, range(6))
    assert halves(7) == [slice(0, 4), slice(4, 7)] and halves(1) == [slice(0, 1)]


def test_channel_work_is_the_same_on_one_thread_and_two(monkeypatch):
    from oma.core import Record
    from oma.identify._common import welch_psd
    from oma.identify.settings import clean_record
    from oma.signal.decimation import decimate_fft

    rng = np.random.default_rng(4)
    data = rng.standard_normal((5, 20000)).cumsum(axis=1) * 1e-3
    data[2, 5000] += 5.0                     # a spike to replace
    rec = Record(data, fs=200.0, channels=[f"c{k}" for k in range(5)])
    out = {}
    for threads in ("1", "2"):
        monkeypatch.setenv("OMA_IDENTIFY_THREADS", threads)
        cleaned, info = clean_record(rec)
        out[threads] = (decimate_fft(rec, 4).data, welch_psd(data, 200.0, 1024)[1],
                        cleaned.data, info["spikes"])
    a, b = out["1"], out["2"]
    assert a[3] == b[3] and a[3]
    for x, y in zip(a[:3], b[:3]):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-15)


def test_rows_apply_and_the_copies_the_identification_saves():
    from oma._threads import rows_apply
    from oma.core import Record
    from oma.identify._common import welch_psd
    from oma.signal.correlation import lagged_sums, segment_sums, sums_from_segments

    rng = np.random.default_rng(5)
    x = rng.standard_normal((7, 6000)) + 3.0
    assert np.array_equal(rows_apply(lambda a: a.std(axis=1), x), x.std(axis=1))
    # Welch about the rows' means without a demeaned copy: the same spectra
    m = x.mean(axis=1)
    f0, p0 = welch_psd(x - m[:, None], 100.0, 512, max_segments=9)
    f1, p1 = welch_psd(x, 100.0, 512, max_segments=9, center=m)
    assert np.array_equal(f0, f1) and np.array_equal(p0, p1)
    # the record's lagged sums from its segments' (threaded), boundaries about the mean
    rows = np.array([0, 3])
    sums, counts, edges = segment_sums(x, rows, 20, 6)
    np.testing.assert_allclose(sums_from_segments(x, rows, 20, edges, sums),
                               lagged_sums(x, rows, 20), rtol=1e-10, atol=1e-8)
    # a Record taking its samples over: no copy, still read-only
    y = np.ascontiguousarray(x[:, ::2])
    rec = Record(x, fs=100.0).with_data(y, fs=50.0, copy=False)
    assert np.shares_memory(rec.data, y) and not rec.data.flags.writeable
    assert not np.shares_memory(Record(x, fs=100.0).with_data(y, fs=50.0).data, y)
