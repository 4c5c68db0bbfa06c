"""Every reader under an address-space limit: bombs and declared-huge datasets give a clean
ReadError (refused by the read limit, or by the memory they would need), never MemoryError."""

import gzip
import json
import os
import struct
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

resource = pytest.importorskip("resource")

HEADROOM = 192 << 20  # bytes of address space above what the imports take


def _gzip_rows(path, n_bytes, head=b"time,A1\n", row=b"0.0,0.0\n"):
    block = row * (1 << 16)
    with gzip.open(path, "wb", compresslevel=1) as gz:
        gz.write(head)
        for _ in range(n_bytes // len(block)):
            gz.write(block)


def _zip_rows(path, n_bytes, row=b"0.0,0.0\n"):
    block = row * (1 << 16)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        with zf.open("r.csv", "w", force_zip64=True) as fh:
            fh.write(b"time,A1\n")
            for _ in range(n_bytes // len(block)):
                fh.write(block)


def _mat_v5_declared_huge(path):
    import scipy.io

    scipy.io.savemat(path, {"X": np.zeros((2, 2))}, do_compression=False)
    data = bytearray(path.read_bytes())
    dims = struct.pack("<iiii", 5, 8, 2, 2)
    k = data.find(dims)
    assert k > 0
    data[k:k + 16] = struct.pack("<iiii", 5, 8, 2, 10 ** 9)
    path.write_bytes(bytes(data))




def _cosmos_declared_huge(path):
    lines = ["Corrected acceleration   (Format v01.20 with 13 text lines) Src: x"]
    lines += ["x"] * 11 + ["Values used when parameter or data value is unknown/unspecified:   "
                           "-999, -999.0"]
    lines += ["100 Integer-header values follow on 10 lines, Format= (10I8)"]
    lines += ["".join("%8d" % 4 for _ in range(10))] * 10
    lines += ["100 Real-header values follow on 17 lines, Format = (6F13.6)"]
    lines += ["".join("%13.6f" % 10.0 for _ in range(6))] * 17
    lines += ["999999999 acceleration pts, approx 9999 secs, units=cm/sec2 (04), Format=(8F10.5)"]
    lines += ["".join("%10.5f" % 0.0 for _ in range(8))] * 3
    path.write_text("\n".join(lines) + "\n")


CHILD = textwrap.dedent(r"""
    import json, os, resource, sys, warnings
    warnings.simplefilter("ignore")
    import numpy, pandas, h5py, scipy.io
    import oma.io
    from oma.io import ReadError, read
    def vm():
        for line in open("/proc/self/status"):
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    limit = vm() + int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    out = {}
    for case in json.loads(sys.argv[1]):
        name, path, env = case["name"], case["path"], case.get("env")
        if env:
            os.environ["OMA_MAX_READ_BYTES"] = env
        else:
            os.environ.pop("OMA_MAX_READ_BYTES", None)
        try:
            read(path, **case.get("options", {}))
            out[name] = ["read", ""]
        except ReadError as exc:
            out[name] = ["ReadError", str(exc)[:300]]
        except MemoryError as exc:
            out[name] = ["MemoryError", str(exc)[:300]]
        except BaseException as exc:
            out[name] = [type(exc).__name__, str(exc)[:300]]
    print(json.dumps(out))
""")


def test_every_reader_under_a_memory_limit(tmp_path):
    import h5py

    d = tmp_path
    _gzip_rows(d / "bomb.csv.gz", 256 << 20)
    _zip_rows(d / "bomb.zip", 256 << 20)
    with zipfile.ZipFile(d / "nested.zip", "w") as zf:
        zf.write(d / "bomb.csv.gz", "inner.csv.gz")
    with h5py.File(d / "huge.h5", "w") as f:
        f.create_dataset("data", shape=(8, 10 ** 11), dtype="f8", chunks=(1, 4096))
    with h5py.File(d / "big.h5", "w") as f:
        f.create_dataset("data", shape=(1, 3 * 10 ** 8), dtype="f8", chunks=(1, 1 << 16))
    with h5py.File(d / "huge.mat", "w") as f:
        f.create_dataset("X", shape=(10 ** 10, 4), dtype="f8", chunks=(4096, 1))
    _mat_v5_declared_huge(d / "huge5.mat")
    _cosmos_declared_huge(d / "huge.v2")
    for f in d.iterdir():
        assert f.stat().st_size < 8 << 20, f  # small files, huge content
    cases = [
        dict(name="gz bomb, limit", path=str(d / "bomb.csv.gz"), env="16M"),
        dict(name="gz bomb, memory", path=str(d / "bomb.csv.gz")),
        dict(name="zip bomb, limit", path=str(d / "bomb.zip"), env="16M"),
        dict(name="zip bomb, memory", path=str(d / "bomb.zip")),
        dict(name="nested gz in zip, limit", path=str(d / "nested.zip"), env="16M"),
        dict(name="hdf5 declared huge", path=str(d / "huge.h5"), options={"fs": 10.0}),
        dict(name="hdf5 big, memory", path=str(d / "big.h5"), options={"fs": 10.0}),
        dict(name="mat v7.3 declared huge", path=str(d / "huge.mat"), options={"fs": 10.0}),
        dict(name="mat v5 declared huge", path=str(d / "huge5.mat"), options={"fs": 10.0}),
        dict(name="cosmos declared huge", path=str(d / "huge.v2")),
    ]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cases), str(HEADROOM)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    bad = {k: v for k, v in out.items() if v[0] != "ReadError"}
    assert not bad, bad
    assert "limit is 16 MiB" in out["gz bomb, limit"][1]
    assert "limit is 16 MiB" in out["zip bomb, limit"][1]
    assert "limit is 16 MiB" in out["nested gz in zip, limit"][1]
    assert "declared shape (8, 100000000000)" in out["hdf5 declared huge"][1]
    assert "not enough memory" in out["hdf5 big, memory"][1]
    assert "declares" in out["mat v5 declared huge"][1] and "limit" in out["mat v5 declared huge"][1]
    assert "not enough memory" in out["gz bomb, memory"][1]


def test_fuzzed_tdms_and_uff_under_a_memory_limit(tmp_path):
    """Formats without compression: mutated headers (lengths, counts, types) of a valid file
    never exhaust memory or crash the reader; each is read or refused with a ReadError."""
    pytest.importorskip("nptdms")
    pytest.importorskip("pyuff")
    from oma.core import Record
    from oma.io import write

    rng = np.random.default_rng(20261215)
    rec = Record(rng.standard_normal((3, 2048)), fs=256.0, channels=("A1", "A2", "A3"))
    cases = []
    for suffix in (".tdms", ".uff"):
        good = tmp_path / f"good{suffix}"
        write(rec, good)
        data = good.read_bytes()
        for k in range(25):
            buf = bytearray(data)
            head = min(len(buf), 600 if suffix == ".tdms" else 2000)
            for _ in range(int(rng.integers(1, 6))):
                i = int(rng.integers(0, head))
                if suffix == ".tdms":
                    buf[i] = int(rng.integers(0, 256))  # lengths, counts, type codes
                else:
                    buf[i] = int(rng.choice(np.frombuffer(b"0123456789 -+.E\n", np.uint8)))
            path = tmp_path / f"fuzz{k}{suffix}"
            path.write_bytes(bytes(buf))
            cases.append(dict(name=path.name, path=str(path), options={"fs": 256.0}
                              if suffix == ".uff" else {}))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cases), str(HEADROOM)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    bad = {k: v for k, v in out.items() if v[0] not in ("read", "ReadError")}
    assert not bad, bad
