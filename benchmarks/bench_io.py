"""Reading a large CSV record: oma.io.read against pandas.read_csv, time and peak memory.

Writes a record CSV (``time`` + channels, the record format) of ``--rows`` rows in a
temporary folder, then reads it in a fresh process per reader and prints a table:
seconds, peak resident memory above the process's baseline after imports, and that
peak as a multiple of the record's in-memory float64 size (channels + time column).

    python benchmarks/bench_io.py                 # 10 million rows, 3 channels
    python benchmarks/bench_io.py --rows 1000000  # quicker
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHILD = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
import numpy as np, pandas as pd
import oma.io

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024

which, path = sys.argv[1], sys.argv[2]
base = status("VmRSS")
t = time.perf_counter()
if which == "oma":
    rec = oma.io.read(path)
    shape = rec.shape
else:
    df = pd.read_csv(path, comment="#")
    shape = (df.shape[1] - 1, df.shape[0])
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "peak": status("VmHWM") - base, "shape": shape}))
"""


def write_record(path: Path, rows: int, channels: int, seed: int = 0) -> None:
    """A record CSV: '# fs: 1000' comment, header time,A1.., rows of random values."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    fs = 1000.0
    block = 1_000_000
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write("# fs: 1000.0\n")
        fh.write(",".join(["time"] + [f"A{i + 1}" for i in range(channels)]) + "\n")
        for a in range(0, rows, block):
            n = min(block, rows - a)
            frame = pd.DataFrame(rng.normal(scale=0.01, size=(n, channels)),
                                 columns=[f"A{i + 1}" for i in range(channels)])
            frame.insert(0, "time", (a + np.arange(n)) / fs)
            frame.to_csv(fh, header=False, index=False, float_format="%.9g",
                         lineterminator="\n")


def run(which: str, path: Path) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", CHILD, which, str(path)], capture_output=True,
                         text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=10_000_000, help="rows of the CSV (default 1e7)")
    ap.add_argument("--channels", type=int, default=3, help="channels besides time (default 3)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "large.csv"
        t = time.perf_counter()
        write_record(path, args.rows, args.channels)
        size = path.stat().st_size
        print(f"wrote {args.rows} rows x {args.channels + 1} columns, {size / 2**20:.0f} MiB, "
              f"in {time.perf_counter() - t:.1f} s")
        f64 = args.rows * (args.channels + 1) * 8
        print(f"in-memory float64 size (channels + time): {f64 / 2**20:.0f} MiB\n")
        print(f"{'reader':<18}{'seconds':>10}{'peak MiB':>12}{'x float64':>12}")
        for which, label in (("oma", "oma.io.read"), ("pandas", "pandas.read_csv")):
            r = run(which, path)
            print(f"{label:<18}{r['seconds']:>10.1f}{r['peak'] / 2**20:>12.0f}"
                  f"{r['peak'] / f64:>12.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
