"""SSI-cov with a full stabilisation diagram: oma against pyOMA2, KOMA and modalyzer.

    python benchmarks/bench_identify.py              # everything (the 24 h stream writes ~1 GB to a temp dir)
    python benchmarks/bench_identify.py --no-stream  # only the side-by-side table
    python benchmarks/bench_identify.py --hours 2    # a shorter stream
    python benchmarks/bench_identify.py --oma-scaling 5   # oma only: SSI-data, 6..96 channels
    python benchmarks/bench_identify.py --startup    # fresh processes: import oma, oma identify

Peers are benchmark-only extras (never imported by oma or its tests); install
them next to oma, e.g. in a venv with ``--system-site-packages``::

    pip install pyoma-2 koma-python modalyzer

A peer that is not importable is reported as such in the table.

The test system: 12 vertical accelerometers (6 along each deck edge) of a
simply supported deck with 4 bending and 3 torsion modes between 3.2 and
51.2 Hz (damping 0.8-2 %), 10 minutes at 256 Hz, white-noise loads at the
sensors, white measurement noise at SNR 10 (rms ratio).  Every tool gets the
same data, model orders 2..120 (step 2) and the same number of block rows.

Accuracy columns: frequency / damping error of each true mode (max over modes),
missed and spurious modes.  oma's modes come from its automatic selection
(``oma.identify.identify``).  The peers' modes come from their own pole
computation and stabilisation; pyOMA2's from its ``mpe`` at the true
frequencies (an oracle: it cannot be spurious), KOMA's from the median of its
stable poles within 2 % of each true frequency (an oracle as well), modalyzer's
from its own automatic choice (``SSI_Alg``: every model order 1..120, stable poles
at ``order // 5`` orders make a mode).
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path

# One BLAS thread for every tool (set before numpy loads; override with BENCH_BLAS_THREADS):
# on a small shared machine OpenBLAS threads on ~100x100 LAPACK calls spin against each
# other and slow every tool down by 10x or more.
_THREADS = os.environ.get("BENCH_BLAS_THREADS", "1")
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = _THREADS

import numpy as np  # noqa: E402
from scipy.signal import cont2discrete, lfilter, lfilter_zi, ss2tf  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FS = 256.0
L = 30.0
HALF_WIDTH = 3.0
BENDING = [3.2, 12.8, 28.8, 51.2]
TORSION = [8.0, 16.0, 24.0]
ZETA_B = [0.008, 0.01, 0.015, 0.02]
ZETA_T = [0.01, 0.012, 0.015]


def system():
    """True frequencies, damping, shapes at the 12 sensors, channel names."""
    xs = np.linspace(L / 7, 6 * L / 7, 6)
    rows, names = [], []
    for side, y in (("L", HALF_WIDTH), ("R", -HALF_WIDTH)):
        for k, x in enumerate(xs):
            rows.append((x, y))
            names.append(f"{side}{k + 1}")
    freqs, zetas, shapes = [], [], []
    for n, (f, z) in enumerate(zip(BENDING, ZETA_B), 1):
        freqs.append(f)
        zetas.append(z)
        shapes.append([np.sin(n * np.pi * x / L) for x, _ in rows])
    for n, (f, z) in enumerate(zip(TORSION, ZETA_T), 1):
        freqs.append(f)
        zetas.append(z)
        shapes.append([np.sin(n * np.pi * x / L) * y / HALF_WIDTH for x, y in rows])
    order = np.argsort(freqs)
    return (np.array(freqs)[order], np.array(zetas)[order], np.array(shapes).T[:, order], names)


def _filters(freqs, zetas, fs):
    out = []
    for f, z in zip(freqs, zetas):
        w = 2 * np.pi * f
        a = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
        b = np.array([[0.0], [1.0]])
        c = np.array([[-w * w, -2 * z * w]])
        d = np.array([[1.0]])
        ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), 1 / fs, method="zoh")
        num, den = ss2tf(ad, bd, cd, dd)
        out.append((num[0], den))
    return out


class Simulator:
    """Chunk-by-chunk ambient response (filter states carried across chunks)."""

    def __init__(self, seed=0, snr=10.0):
        self.f, self.z, self.phi, self.names = system()
        self.filters = _filters(self.f, self.z, FS)
        self.rng = np.random.default_rng(seed)
        self.state = [None] * len(self.filters)
        self.snr = snr
        self.noise_rms = None

    def chunk(self, n):
        force = self.rng.standard_normal((self.phi.shape[0], n))
        modal = self.phi.T @ force
        q = np.empty_like(modal)
        for r, (num, den) in enumerate(self.filters):
            if self.state[r] is None:
                self.state[r] = lfilter_zi(num, den) * 0.0
            q[r], self.state[r] = lfilter(num, den, modal[r], zi=self.state[r])
        y = self.phi @ q
        if self.noise_rms is None:
            self.noise_rms = y.std(axis=1, keepdims=True) / self.snr
        return y + self.rng.standard_normal(y.shape) * self.noise_rms


def score(freqs, zetas, f_true, z_true, *, oracle=False):
    """Max |df|/f, max |dz|/z over found true modes, missed, spurious."""
    freqs = np.asarray(freqs, float)
    zetas = np.asarray(zetas, float)
    df, dz, missed = [], [], 0
    used = set()
    for ft, zt in zip(f_true, z_true):
        if freqs.size == 0:
            missed += 1
            continue
        i = int(np.argmin(np.abs(freqs - ft)))
        if abs(freqs[i] / ft - 1) > 0.02 or not np.isfinite(freqs[i]):
            missed += 1
            continue
        used.add(i)
        df.append(abs(freqs[i] / ft - 1))
        dz.append(abs(zetas[i] / zt - 1))
    spurious = "n/a (oracle)" if oracle else str(freqs.size - len(used))
    return (max(df) if df else np.nan, max(dz) if dz else np.nan, missed, spurious)


def run_oma(rec, orders, i):
    from oma.identify import identify

    t = time.perf_counter()
    modes = identify(rec, method="ssi-cov", orders=orders, n_block_rows=i)
    return time.perf_counter() - t, modes.frequency_hz, modes.damping_ratio


def run_pyoma2(data, orders, i, f_true):
    from pyoma2.algorithms import SSI
    from pyoma2.setup import SingleSetup

    t = time.perf_counter()
    ss = SingleSetup(data.T.copy(), fs=FS)
    alg = SSI(name="ssicov", method="cov", br=i, ordmin=int(orders[0]), ordmax=int(orders[-1]),
              step=int(orders[1] - orders[0]))
    ss.add_algorithms(alg)
    ss.run_by_name("ssicov")
    wall = time.perf_counter() - t
    ss.mpe("ssicov", sel_freq=list(f_true), order_in="find_min")
    res = ss["ssicov"].result
    return wall, np.asarray(res.Fn, float), np.asarray(res.Xi, float)


def run_koma(data, orders, i, f_true):
    from koma import oma as koma_oma

    t = time.perf_counter()
    lambd, phi, ords = _koma_covssi(koma_oma, data, orders, i)
    lam_s, phi_s, ord_s, _ = koma_oma.find_stable_poles(
        lambd, phi, ords, 2, stabcrit={"freq": 0.01, "damping": 0.05, "mac": 0.02},
        valid_range={"freq": [0, np.inf], "damping": [0, 0.2]}, indicator="freq")
    wall = time.perf_counter() - t
    fs_ = np.abs(lam_s) / (2 * np.pi)
    zs_ = -np.real(lam_s) / np.abs(lam_s)
    fo, zo = [], []
    for ft in f_true:
        m = np.abs(fs_ / ft - 1) < 0.02
        fo.append(np.median(fs_[m]) if m.any() else np.nan)
        zo.append(np.median(zs_[m]) if m.any() else np.nan)
    return wall, np.array(fo), np.array(zo)


def _koma_covssi(koma_oma, data, orders, i):
    out = koma_oma.covssi(data.T.copy(), FS, i, list(orders), showinfo=False)
    lambd, phi = out[0], out[1]
    ords = out[2] if len(out) > 2 else None
    if ords is None:
        raise RuntimeError("unexpected koma.covssi output")
    return lambd, phi, ords


def run_modalyzer(data, orders, i, f_true):
    from modalyzer import SSI_Alg

    t = time.perf_counter()
    out = SSI_Alg(data.T.copy(), int(orders[-1]), i, 1 / FS, criteria=[0.01, 0.05, 0.02],
                  alg="cov")
    wall = time.perf_counter() - t
    freqs, zetas = np.asarray(out[1], float).ravel(), np.asarray(out[2], float).ravel()
    return wall, freqs, zetas


def machine():
    cpu = platform.processor() or ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy
    import scipy

    try:
        load = "load average %.1f" % os.getloadavg()[0]
    except OSError:
        load = ""
    return (f"{cpu}, {os.cpu_count()} logical CPUs, Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, scipy {scipy.__version__}, {platform.system()} "
            f"{platform.release()}, BLAS threads {_THREADS}, {load}")


def side_by_side(repeats):
    from oma.core import Record

    f_true, z_true, _, names = system()
    sim = Simulator(seed=1)
    data = sim.chunk(int(600 * FS))
    rec = Record(data, fs=FS, channels=names)
    orders = range(2, 121, 2)
    i = 24
    rows = []
    for name, fn in (("oma", None), ("pyOMA2", run_pyoma2), ("KOMA", run_koma),
                     ("modalyzer", run_modalyzer)):
        try:
            walls = []
            for _ in range(repeats):
                gc.collect()
                if fn is None:
                    wall, fr, zr = run_oma(rec, orders, i)
                else:
                    wall, fr, zr = fn(data, orders, i, f_true)
                walls.append(wall)
            e_f, e_z, missed, spurious = score(fr, zr, f_true, z_true,
                                               oracle=name in ("pyOMA2", "KOMA"))
            rows.append((name, f"{min(walls):8.2f}", f"{100 * e_f:.3f}", f"{100 * e_z:.1f}",
                         str(missed), spurious))
        except ImportError as exc:
            rows.append((name, "not installed", "", "", "", str(exc).split("\n")[0][:50]))
        except Exception as exc:  # a peer failing is a result, not a crash
            rows.append((name, "failed", "", "", "", f"{type(exc).__name__}: {exc}"[:70]))
    print(f"\nSSI-cov, orders 2..120 step 2, {i} block rows, 12 channels x 10 min x 256 Hz, "
          f"{len(f_true)} true modes {np.round(f_true, 1).tolist()} Hz, SNR 10; best of "
          f"{repeats} run(s)\n")
    head = ("tool", "wall [s]", "max |df|/f [%]", "max |dz|/z [%]", "missed", "spurious")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    ours = float(rows[0][1])
    peers = [float(r[1]) for r in rows[1:] if r[1].strip().replace(".", "", 1).isdigit()]
    if peers:
        print(f"\noma is {min(peers) / ours:.1f}x faster than the fastest peer that ran")
    return rows


def oma_scaling(minutes):
    """oma alone: SSI-cov against SSI-data (Gram projection and tall-skinny QR) on the
    12-channel record, and both over 6..96 channels (random combinations of the 12
    sensors' signals plus 10 % noise; above 24 channels identify takes 8 references)."""
    from oma.core import Record
    from oma.identify import identify, ssi_data

    f_true, z_true, _, names = system()
    sim = Simulator(seed=2)
    data = sim.chunk(int(minutes * 60 * FS))
    rec = Record(data, fs=FS, channels=names)
    orders = range(2, 121, 2)
    print(f"\noma only, {minutes:g} min x 256 Hz, orders 2..120 (automatic settings)\n")
    print("| case | wall [s] | modes (certain) |")
    print("|---|---|---|")
    for label, kw in (("12 ch ssi-cov", dict(method="ssi-cov")),
                      ("12 ch ssi-data", dict(method="ssi-data"))):
        t = time.perf_counter()
        ms = identify(rec, orders=orders, **kw)
        print(f"| {label} | {time.perf_counter() - t:.2f} | {ms.n_modes} "
              f"({ms.certain().n_modes}) |")
    for alg in ("gram", "qr"):
        t = time.perf_counter()
        ssi_data(rec, orders=orders, n_block_rows=24, algorithm=alg)
        print(f"| 12 ch ssi_data poles only, algorithm={alg}, 24 block rows | "
              f"{time.perf_counter() - t:.2f} | - |")
    rng = np.random.default_rng(3)
    for n_ch in (6, 12, 24, 48, 96):
        mix = rng.standard_normal((n_ch, data.shape[0])) / np.sqrt(data.shape[0])
        y = mix @ data
        y += 0.1 * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)
        r = Record(y, fs=FS, channels=[f"c{k}" for k in range(n_ch)])
        for method in ("ssi-cov", "ssi-data"):
            t = time.perf_counter()
            ms = identify(r, method=method, orders=orders)
            print(f"| {n_ch} ch {method} | {time.perf_counter() - t:.2f} | {ms.n_modes} "
                  f"({ms.certain().n_modes}) |")


def peak_rss_mb():
    """Peak resident memory of this process, MB (VmHWM; ru_maxrss survives exec on Linux)."""
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def stream(hours, tmpdir):
    import h5py

    from oma.identify import select_modes, ssi_cov, stabilization
    from oma.signal import correlation_from_chunks

    f_true, z_true, _, names = system()
    n_total = int(hours * 3600 * FS)
    chunk = int(600 * FS)
    path = Path(tmpdir) / "ambient_24h.h5"
    t = time.perf_counter()
    sim = Simulator(seed=2)
    with h5py.File(path, "w") as h5:
        ds = h5.create_dataset("data", shape=(len(names), n_total), dtype="f4",
                               chunks=(len(names), chunk))
        ds.attrs["fs"] = FS
        for a in range(0, n_total, chunk):
            m = min(chunk, n_total - a)
            ds[:, a:a + m] = sim.chunk(m).astype(np.float32)
    t_write = time.perf_counter() - t
    size_gb = path.stat().st_size / 1e9
    del sim
    gc.collect()
    rss_before = peak_rss_mb()
    i = 24
    t = time.perf_counter()
    with h5py.File(path, "r") as h5:
        ds = h5["data"]

        def chunks():
            for a in range(0, ds.shape[1], chunk):
                yield np.asarray(ds[:, a:a + chunk], dtype=np.float64)

        corr = correlation_from_chunks(chunks(), fs=float(ds.attrs["fs"]), max_lag=2 * i - 1,
                                       channels=names)
    t_corr = time.perf_counter() - t
    poles = ssi_cov(corr, n_block_rows=i, orders=range(2, 121, 2))
    modes = select_modes(stabilization(poles))
    t_all = time.perf_counter() - t
    rss = peak_rss_mb()
    e_f, e_z, missed, spurious = score(modes.frequency_hz, modes.damping_ratio, f_true, z_true)
    print(f"\nStreaming identification: {hours:g} h x 12 channels x 256 Hz "
          f"({n_total} samples/channel) from HDF5 ({size_gb:.2f} GB float32, written in "
          f"{t_write:.0f} s), chunks of 10 min")
    print(f"  correlations {t_corr:.1f} s, + SSI-cov orders 2..120 + selection: {t_all:.1f} s")
    print(f"  modes {np.round(modes.frequency_hz, 3).tolist()}")
    print(f"  max |df|/f {100 * e_f:.3f} %, max |dz|/z {100 * e_z:.1f} %, missed {missed}, "
          f"spurious {spurious}")
    print(f"  peak memory (max RSS of the process, which also wrote the file chunk by chunk) "
          f"{rss:.0f} MB (before reading: {rss_before:.0f} MB)")


SAMPLE = ROOT / "sample_records" / "ambient.csv.gz"


def _timed_child(cmd, env):
    """Wall and CPU time (user + sys) of one fresh process, s; raises on a failure."""
    import subprocess

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {out.stderr.strip()[-300:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def startup(repeats=3):
    """Fresh processes: ``import oma`` and ``oma identify`` on the sample ambient record.

    Each command runs ``1 + repeats`` times in a new Python process; the table
    gives the first run and the median of the others (wall and CPU = user +
    sys), with the load average before and after (on a shared machine the wall
    time follows the load, the CPU time much less).
    """
    import statistics

    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    with tempfile.TemporaryDirectory() as d:
        out = str(Path(d) / "modes.json")
        cases = [("import oma", [sys.executable, "-c", "import oma"]),
                 ("oma identify sample_records/ambient.csv.gz",
                  [sys.executable, "-m", "oma.cli", "identify", str(SAMPLE), "-q", "-o", out])]
        load0 = os.getloadavg()[0]
        rows = []
        for label, cmd in cases:
            runs = [_timed_child(cmd, env) for _ in range(1 + repeats)]
            med_w = statistics.median(w for w, _ in runs[1:])
            med_c = statistics.median(c for _, c in runs[1:])
            rows.append((label, runs[0][0], runs[0][1], med_w, med_c))
        load1 = os.getloadavg()[0]
    print(f"\nStart-up in fresh processes (first run, then the median of {repeats}); load "
          f"average {load0:.1f} before, {load1:.1f} after\n")
    head = ("command", "first wall [s]", "first CPU [s]", f"median wall [s]",
            f"median CPU [s]")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for label, fw, fc, mw, mc in rows:
        print(f"| `{label}` | {fw:.2f} | {fc:.2f} | {mw:.2f} | {mc:.2f} |")
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--no-stream", action="store_true")
    p.add_argument("--hours", type=float, default=24.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--oma-scaling", type=float, default=None, metavar="MINUTES",
                   help="only oma: SSI-cov vs SSI-data and 6..96 channels on a record of "
                        "MINUTES minutes")
    p.add_argument("--stream-only", action="store_true",
                   help="only the streaming run (the full run starts it in a fresh process so "
                        "that its peak memory is its own)")
    p.add_argument("--startup", action="store_true",
                   help="only the start-up table: import oma and oma identify on the sample "
                        "ambient record, each in fresh processes")
    args = p.parse_args(argv)
    if args.startup:
        print("machine:", machine())
        startup(args.repeats)
        return
    if args.oma_scaling:
        print("machine:", machine())
        oma_scaling(args.oma_scaling)
        return
    if args.stream_only:
        with tempfile.TemporaryDirectory() as d:
            stream(args.hours, d)
        return
    print("machine:", machine())
    side_by_side(args.repeats)
    if not args.no_stream:
        import subprocess

        sys.stdout.flush()
        subprocess.run([sys.executable, __file__, "--stream-only", "--hours", str(args.hours)],
                       check=True)


if __name__ == "__main__":
    main()
