"""SSI-cov with a full stabilisation diagram: oma against pyOMA2, KOMA and modalyzer.

    python benchmarks/bench_identify.py              # everything (the 24 h stream writes ~1 GB to a temp dir)
    python benchmarks/bench_identify.py --no-stream  # only the side-by-side table
    python benchmarks/bench_identify.py --hours 2    # a shorter stream
    python benchmarks/bench_identify.py --oma-scaling 5   # oma only: SSI-data, 6..96 channels
    python benchmarks/bench_identify.py --startup [--python VENV/bin/python]   # fresh processes: import oma, oma identify
    python benchmarks/bench_identify.py --grid --python VENV/bin/python   # the fair grid
    python benchmarks/bench_identify.py --table RUN.jsonl [RUN2.jsonl ...]  # its table again

The grid (``--grid``): every tool with its own automatic mode selection
(oma's ``identify``, pyOMA2's clustering, KOMA's HDBSCAN clustering,
modalyzer's ``Stable_Poles``; see ``benchmarks/_peers.py``), model orders 2,
4, ..., 40 or 120 for every tool, channels 6 / 12 / 24 / 48 / 96 x 10 / 60
minutes, each tool in a fresh process per point (first call with its import,
then a warm call), peak memory, accuracy, a per-call timeout and a memory
limit; the table goes to ``benchmarks/results/identify_grid.md`` (the tables quoted in the
README: ``identify_grid_10min.md`` and ``identify_grid_60min.md`` there).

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


def system(n_channels=12):
    """True frequencies, damping, shapes at the sensors (half along each deck edge),
    channel names; 12 sensors by default."""
    xs = np.linspace(L / 7, 6 * L / 7, n_channels // 2)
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

    def __init__(self, seed=0, snr=10.0, n_channels=12):
        self.f, self.z, self.phi, self.names = system(n_channels)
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
    # every tool computes the orders asked: oma decides on them (no reference orders 2:120)
    modes = identify(rec, method="ssi-cov", orders=orders, n_block_rows=i,
                     reference_orders=None)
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


def _timed_child(cmd, env, cwd=None):
    """Wall and CPU time (user + sys) of one fresh process, s; raises on a failure."""
    import subprocess

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300, cwd=cwd)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {out.stderr.strip()[-300:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def subprocess_check(cmd, env, cwd) -> str:
    """The standard output of ``cmd`` (stripped); raises with its error on a failure."""
    import subprocess

    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=120)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {out.stderr.strip()[-300:]}")
    return out.stdout.strip()


def _machine_probe(repeats: int = 3) -> float:
    """Seconds for the 60 eigen-decompositions of a default identification (orders 2..120
    of a fixed 120 x 120 matrix, one BLAS thread), best of ``repeats``: how fast the
    machine runs right now (a shared virtual machine can change pace by 20 % from one
    hour to the next)."""
    a = np.random.default_rng(0).standard_normal((120, 120))
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for n in range(2, 121, 2):
            np.linalg.eig(a[:n, :n])
        best = min(best, time.perf_counter() - t)
    return best


def startup(repeats=3, python=None):
    """Fresh processes: the interpreter alone, ``import oma`` (the nouns load at first
    use), ``from oma import Record`` (numpy included) and ``oma identify`` on the sample
    ambient record.

    Each command runs ``1 + repeats`` times in a new Python process (``python``, default
    this interpreter; e.g. a virtual environment where ``pip install .`` put oma, as a
    user has it), started in an empty folder so that the oma imported is the installed
    one; the table gives the first run and the median of the others (wall and CPU =
    user + sys), with the load average and the machine's pace before and after (on a
    shared machine the wall time follows both).
    """
    import statistics

    python = python or sys.executable
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    env.pop("PYTHONPATH", None)
    # as on an ordinary install: the first run writes the bytecode caches, the others use
    # them (a machine with PYTHONDONTWRITEBYTECODE set compiles every module every time)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    with tempfile.TemporaryDirectory() as d:
        out = str(Path(d) / "modes.json")
        where = subprocess_check([python, "-c", "import oma; print(oma.__file__)"], env, d)
        cases = [("python -c pass", [python, "-c", "pass"]),
                 ("import oma", [python, "-c", "import oma"]),
                 ("from oma import Record", [python, "-c", "from oma import Record"]),
                 ("oma identify sample_records/ambient.csv.gz",
                  [python, "-m", "oma.cli", "identify", str(SAMPLE), "-q", "-o", out])]
        load0 = os.getloadavg()[0]
        probe0 = _machine_probe()
        rows = []
        for label, cmd in cases:
            runs = [_timed_child(cmd, env, d) for _ in range(1 + repeats)]
            med_w = statistics.median(w for w, _ in runs[1:])
            med_c = statistics.median(c for _, c in runs[1:])
            rows.append((label, runs[0][0], runs[0][1], med_w, med_c))
        load1 = os.getloadavg()[0]
        probe1 = _machine_probe()
    print(f"\n{python}: oma from {where}")
    print(f"\nStart-up in fresh processes (first run, then the median of {repeats}); load "
          f"average {load0:.1f} before, {load1:.1f} after; the machine's pace: the 60 "
          f"eigen-decompositions of orders 2..120 (one thread, best of 3) take "
          f"{probe0:.3f} s before, {probe1:.3f} s after\n")
    head = ("command", "first wall [s]", "first CPU [s]", f"median wall [s]",
            f"median CPU [s]")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for label, fw, fc, mw, mc in rows:
        print(f"| `{label}` | {fw:.2f} | {fc:.2f} | {mw:.2f} | {mc:.2f} |")
    return rows


GRID_TOOLS = ("oma", "pyOMA2", "KOMA", "modalyzer")
GRID_CHANNELS = (6, 12, 24, 48, 96)
GRID_ORDERS = (40, 120)
GRID_MINUTES = (10, 60)
GRID_BLOCK_ROWS = 24


def _grid_data(n_ch, minutes, folder):
    """The simulated record of a grid point, saved once as .npy (seed from its size)."""
    path = Path(folder) / f"ambient_{n_ch}ch_{minutes}min.npy"
    if not path.exists():
        sim = Simulator(seed=1000 + n_ch + minutes, n_channels=n_ch)
        n = int(minutes * 60 * FS)
        data = np.empty((n_ch, n))
        step = int(600 * FS)
        for a in range(0, n, step):
            m = min(step, n - a)
            data[:, a:a + m] = sim.chunk(m)
        np.save(path, data)
        del data
    return path


def _rss_gb(pid):
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 2 ** 20
    except OSError:
        pass
    return 0.0


def _run_child(python, tool, data, max_order, i, timeout, warm_limit, mem_limit_gb=8.0):
    """Run one tool at one grid point in a fresh process; the events it printed.

    The child is stopped at its timeout, or when its resident memory passes
    ``mem_limit_gb`` (the machine is shared: a tool must not push others out)."""
    import json
    import queue
    import subprocess
    import threading

    cmd = ["nice", "-n", "5", python, str(ROOT / "benchmarks" / "_peers.py"), tool, str(data),
           str(max_order), str(i), "--warm-limit", str(warm_limit)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue = queue.Queue()
    err = []

    def pump():
        for line in proc.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    threading.Thread(target=lambda: err.append(proc.stderr.read()), daemon=True).start()
    events = {}
    deadline = time.monotonic() + timeout + 120      # + the load of the record
    while True:
        try:
            line = lines.get(timeout=min(max(deadline - time.monotonic(), 0.01), 0.5))
        except queue.Empty:
            rss = _rss_gb(proc.pid)
            if rss > mem_limit_gb:
                proc.kill()
                proc.wait()
                events["memory"] = round(rss, 1)
                break
            if time.monotonic() < deadline:
                continue
            proc.kill()
            proc.wait()
            events["timeout"] = True
            break
        if line is None:
            break
        try:
            ev = json.loads(line)
        except ValueError:
            continue
        events[ev["event"]] = ev
        # each call gets its own timeout, from the moment the previous event came
        deadline = time.monotonic() + timeout
    proc.wait()
    if proc.returncode not in (0, None) and not events.get("timeout") and "first" not in events:
        msg = (err[0] if err else "").strip().splitlines()
        events["error"] = msg[-1][:90] if msg else f"exit {proc.returncode}"
    return events


def _cell(ev, key, fmt):
    return fmt.format(ev[key]) if ev and key in ev else ""


def grid(python, folder, out_md, *, timeout=300.0, warm_limit=60.0, tools=GRID_TOOLS,
         channels=GRID_CHANNELS, orders=GRID_ORDERS, minutes=GRID_MINUTES, mem_limit_gb=8.0,
         raw_path=None):
    """The fair benchmark grid: every tool with its own automatic selection, fresh process.

    For each record (channels x minutes, simulated deck, SNR 10) and max model
    order (orders 2, 4, ..., max for every tool, the same block rows), each
    tool runs in its own fresh process (``benchmarks/_peers.py``): *first* =
    import of the tool + first call, *warm* = a second call in the same
    process, *peak* = the process's peak resident memory above what it held
    after loading the record.  A call longer than ``timeout`` is stopped, and
    so is a process whose resident memory passes ``mem_limit_gb``; a tool
    stopped so is not run on the larger records (same or higher order, as many
    minutes or more, as many channels or more).  Rows are printed as they come
    and written, as JSON lines, to ``raw_path`` (default beside ``out_md``);
    :func:`grid_table` makes the table.
    """
    import json

    f_true_all = {}
    rows = []
    timed_out = {}   # (tool, order) -> smallest (minutes, channels) that timed out
    head = ("channels", "minutes", "max order", "tool", "first [s]", "warm [s]",
            "peak [MB]", "max |df|/f [%]", "max |dz|/z [%]", "missed", "spurious", "load",
            "note")
    lines_out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    print("\n".join(lines_out))
    raw_path = Path(raw_path) if raw_path else Path(out_md).with_suffix(".jsonl")
    raw = open(raw_path, "w")
    for mins in minutes:
        for n_ch in channels:
            data = _grid_data(n_ch, mins, folder)
            f_true, z_true, _, _ = system(n_ch)
            f_true_all[n_ch] = f_true
            for max_order in orders:
                i = max(GRID_BLOCK_ROWS, int(np.ceil((max_order + 2) / n_ch)))
                for tool in tools:
                    load = os.getloadavg()[0]
                    pace = _machine_probe(1)
                    prior = min((v for (t, o), v in timed_out.items()
                                 if t == tool and o <= max_order and v[0] <= mins
                                 and v[1] <= n_ch), default=None)
                    if prior is not None:
                        row = (str(n_ch), str(mins), str(max_order), tool, "not run", "",
                               "", "", "", "", "", "", f"stopped at {prior[1]} ch x "
                               f"{prior[0]} min (time or memory)")
                        ev = {"skipped": True}
                    else:
                        ev = _run_child(python, tool, data, max_order, i, timeout, warm_limit,
                                        mem_limit_gb)
                        first, warm = ev.get("first"), ev.get("warm")
                        note = []
                        if ev.get("timeout") or ev.get("memory"):
                            timed_out.setdefault((tool, max_order), (mins, n_ch))
                        if first is None:
                            label = (f"timeout >{timeout:.0f} s" if ev.get("timeout")
                                     else f"memory >{ev['memory']:.0f} GB" if ev.get("memory")
                                     else "failed")
                            if ev.get("error"):
                                note.append(ev["error"])
                            row = (str(n_ch), str(mins), str(max_order), tool, label, "", "",
                                   "", "", "", "", f"{load:.1f}", "; ".join(note))
                        else:
                            res = warm or first
                            e_f, e_z, missed, spurious = score(res["freqs"], res["zetas"],
                                                               f_true, z_true)
                            if warm is None:
                                note.append(f"timeout >{timeout:.0f} s" if ev.get("timeout")
                                            else f"warm not run (first > {warm_limit:.0f} s)")
                            note.append(f"import {first['import_s']:.2f} s")
                            note.append(f"pace {pace:.2f} s")
                            peak = max(first["peak_mb"], (warm or first)["peak_mb"])
                            row = (str(n_ch), str(mins), str(max_order), tool,
                                   f"{first['wall']:.2f}",
                                   "" if warm is None else f"{warm['wall']:.2f}",
                                   f"{peak:.0f}", f"{100 * e_f:.3f}", f"{100 * e_z:.1f}",
                                   str(missed), spurious, f"{load:.1f}", "; ".join(note))
                    raw.write(json.dumps({"channels": n_ch, "minutes": mins,
                                          "max_order": max_order, "tool": tool,
                                          "block_rows": i, "load": load, "pace_s": pace,
                                          "events": ev}) + "\n")
                    raw.flush()
                    rows.append(row)
                    line = "| " + " | ".join(row) + " |"
                    lines_out.append(line)
                    print(line, flush=True)
                    Path(out_md).write_text(_grid_header(timeout, warm_limit, f_true_all)
                                            + "\n".join(lines_out) + "\n")
    raw.close()
    return rows


def _fmt(v, spec="{:.2f}"):
    return "" if v is None else spec.format(v)


def grid_table(jsonl_paths, out_md=None, *, timeout=300.0, warm_limit=60.0, notes=None):
    """The grid table from the JSON lines of one or more ``--grid`` runs (later lines for
    the same point and tool replace earlier ones), with oma's speed-up over the fastest
    peer at each point, and the text of ``notes`` (a file) after it; written to
    ``out_md`` when given (with the merged runs as JSON lines beside it), and returned."""
    import json

    recs = {}
    for path in jsonl_paths:
        for line in Path(path).read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                recs[(r["minutes"], r["channels"], r["max_order"], r["tool"])] = r
    head = ("channels", "minutes", "max order", "tool", "first [s]", "first CPU [s]",
            "warm [s]", "warm CPU [s]", "peak [MB]", "max |df|/f [%]", "max |dz|/z [%]",
            "missed", "spurious", "load", "note")
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    points = sorted({k[:3] for k in recs})
    summary = []
    for mins, n_ch, order in points:
        f_true, z_true, _, _ = system(n_ch)
        best = {}
        for tool in GRID_TOOLS:
            r = recs.get((mins, n_ch, order, tool))
            if r is None:
                continue
            ev = r["events"]
            first, warm = ev.get("first"), ev.get("warm")
            note = []
            cells = [""] * 11
            if ev.get("skipped"):
                cells[0] = "not run"
                note.append("timed out or out of memory on a smaller record or order")
            elif ev.get("memory") and first is None:
                cells[0] = f"memory >{ev['memory']:.0f} GB"
                note.append("stopped: resident memory above the limit")
            elif first is None:
                cells[0] = f"timeout >{timeout:.0f} s" if ev.get("timeout") else "failed"
                if ev.get("error"):
                    note.append(ev["error"])
            else:
                res = warm or first
                e_f, e_z, missed, spurious = score(res["freqs"], res["zetas"], f_true, z_true)
                if warm is None:
                    note.append(f"warm: timeout >{timeout:.0f} s" if ev.get("timeout")
                                else "warm not run (first call > 30 s)")
                note.append(f"import {first['import_s']:.2f} s")
                if r.get("pace_s") is not None:
                    note.append(f"pace {r['pace_s']:.2f} s")
                peak = max(first["peak_mb"], res["peak_mb"])
                cells = [_fmt(first["wall"]), _fmt(first.get("cpu")),
                         _fmt(warm and warm["wall"]), _fmt(warm and warm.get("cpu")),
                         f"{peak:.0f}", f"{100 * e_f:.3f}", f"{100 * e_z:.1f}", str(missed),
                         spurious, "", ""]
                best[tool] = (first["wall"], warm["wall"] if warm else None,
                              first.get("cpu"), warm.get("cpu") if warm else None)
            cells[9] = "" if r.get("load") is None else f"{r['load']:.1f}"
            cells[10] = "; ".join(note)
            out.append("| " + " | ".join([str(n_ch), str(mins), str(order), tool] + cells)
                       + " |")
        if "oma" in best:
            peers = {t: v for t, v in best.items() if t != "oma"}
            ours = best["oma"]
            cells = []
            for k in range(4):     # first wall, warm wall, first CPU, warm CPU
                have = {t: v[k] for t, v in peers.items() if v[k] is not None}
                if not have or ours[k] is None:
                    cells.append("n/a")
                    continue
                t_best = min(have, key=have.get)
                cells.append(f"{have[t_best] / ours[k]:.1f}x ({t_best})")
            summary.append(f"| {n_ch} | {mins} | {order} | " + " | ".join(
                [cells[0], cells[2], cells[1], cells[3]])
                + f" | {len(peers)}/{len(GRID_TOOLS) - 1} |")
    text = "\n".join(out) + "\n"
    if summary:
        text += ("\noma's speed-up over the fastest peer that finished, in wall time and in "
                 "CPU time (user + sys; less sensitive to the load of the shared machine; n/a "
                 "where a run has no CPU time or no peer made a warm call).  First call: fresh "
                 "process, import included; warm: second call in the same process.\n\n"
                 "| channels | minutes | max order | first (wall) | first (CPU) | warm (wall) "
                 "| warm (CPU) | peers finished |\n"
                 "|---|---|---|---|---|---|---|---|\n" + "\n".join(summary) + "\n")
    if notes:
        text += "\n" + Path(notes).read_text()
    if out_md is not None:
        Path(out_md).write_text(_grid_header(timeout, warm_limit, None) + text)
        merged = Path(out_md).with_suffix(".jsonl")
        if merged.resolve() not in [Path(q).resolve() for q in jsonl_paths]:
            merged.write_text("".join(json.dumps(r) + "\n" for r in recs.values()))
    return text


def _grid_header(timeout, warm_limit, f_true_all):
    f12 = np.round(system(12)[0], 1).tolist()
    return (f"# SSI-cov with automatic mode selection: oma and its peers\n\n"
            f"machine: {machine().rsplit(', load average', 1)[0]} (the load of each run is in "
            f"its row)\n\n"
            f"Simulated deck (7 modes {f12} Hz, damping 0.8-2 %), sensors half along "
            f"each edge, white-noise loads, SNR 10, 256 Hz; model orders 2, 4, ..., max for "
            f"every tool, {GRID_BLOCK_ROWS} block rows (more when the orders need them). "
            f"Each tool in a fresh process, one BLAS thread, nice 5, one run at a time: "
            f"first = import + first call, warm = second call in the same process (not run "
            f"when the first took more than {warm_limit:.0f} s), peak = peak resident memory "
            f"above the loaded record. A call is stopped after {timeout:.0f} s. Accuracy "
            f"of the warm call's modes (else the first's): a true mode is found when a mode "
            f"lies within 2 % of it; spurious = selected modes matching no true mode. "
            f"load = 1-minute load average when the run started (2 cores shared with other "
            f"jobs); pace (in the note, where measured) = the machine's pace just before the "
            f"run: seconds for the 60 eigen-decompositions of orders 2..120, one thread "
            f"(0.24-0.27 s at its usual pace).\n\n")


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
    p.add_argument("--grid", action="store_true",
                   help="only the fair grid: every tool with its own automatic selection, "
                        "channels 6..96 x orders 40/120 x 10/60 min, fresh processes")
    p.add_argument("--python", default=sys.executable,
                   help="--grid: the interpreter that has the peers installed; --startup: the "
                        "interpreter to time (default this one)")
    p.add_argument("--timeout", type=float, default=300.0, help="--grid: per-call timeout, s")
    p.add_argument("--mem-limit-gb", type=float, default=8.0,
                   help="--grid: stop a tool whose resident memory passes this, GB")
    p.add_argument("--raw", default=None, help="--grid: the JSON lines file (default beside "
                   "--out-md)")
    p.add_argument("--warm-limit", type=float, default=60.0,
                   help="--grid: skip the warm call when the first took longer, s")
    p.add_argument("--channels", default=",".join(map(str, GRID_CHANNELS)))
    p.add_argument("--orders", default=",".join(map(str, GRID_ORDERS)))
    p.add_argument("--minutes", default=",".join(map(str, GRID_MINUTES)))
    p.add_argument("--tools", default=",".join(GRID_TOOLS))
    p.add_argument("--data-dir", default=None, help="--grid: where the records are kept "
                   "(default a temporary folder)")
    p.add_argument("--out-md", default=str(ROOT / "benchmarks" / "results" /
                                           "identify_grid.md"))
    p.add_argument("--table", nargs="+", default=None, metavar="RUN.jsonl",
                   help="only rebuild the grid table from the JSON lines of --grid runs "
                        "(later runs replace earlier rows of the same tool and point)")
    p.add_argument("--notes", default=None, metavar="FILE",
                   help="--table: a text appended after the table")
    args = p.parse_args(argv)
    if args.table:
        Path(args.out_md).parent.mkdir(parents=True, exist_ok=True)
        print(grid_table(args.table, args.out_md, timeout=args.timeout,
                         warm_limit=args.warm_limit, notes=args.notes))
        return
    if args.grid:
        Path(args.out_md).parent.mkdir(parents=True, exist_ok=True)
        print("machine:", machine())
        ints = (lambda t: tuple(int(v) for v in t.split(",")))
        kw = dict(timeout=args.timeout, warm_limit=args.warm_limit,
                  tools=tuple(args.tools.split(",")), channels=ints(args.channels),
                  orders=ints(args.orders), minutes=ints(args.minutes),
                  mem_limit_gb=args.mem_limit_gb, raw_path=args.raw)
        if args.data_dir:
            Path(args.data_dir).mkdir(parents=True, exist_ok=True)
            grid(args.python, args.data_dir, args.out_md, **kw)
        else:
            with tempfile.TemporaryDirectory() as d:
                grid(args.python, d, args.out_md, **kw)
        return
    if args.startup:
        print("machine:", machine())
        startup(args.repeats, args.python)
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
