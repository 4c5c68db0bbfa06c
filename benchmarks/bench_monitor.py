"""oma monitor: records per second on 1 and 2 Dask workers against a plain serial loop,
driver and worker peak memory, and a projection to a large monitoring network.

    python benchmarks/bench_monitor.py                 # 64 records of 150 s (a few minutes)
    python benchmarks/bench_monitor.py --records 32    # shorter

Every variant identifies the same generated records with the same settings
(``oma.monitor.identify_record``: read, clean, SSI-cov at orders 2..40 with the
automatic selection and its uncertainty).  The Dask runs go through
``oma.monitor.run`` in a fresh driver process each (so its peak memory is its
own); the rate is the steady one, from the first to the last record done
(cluster start-up and the workers' warm-up reported apart).  Two CPU times per
record, which a busy machine inflates much less than wall times: the task's
(``time.thread_time`` of the thread that identifies, in the loop or in a
worker) and that of all processes (the loop process; or the driver with its
scheduler and nannies plus the worker processes, between the first and the
last record done).  The projection scales the measured CPU cost of one
10-minute record of 50 sensors (times the measured all-process Dask overhead
per record on 1 worker) to a year of hourly records on 100 bridges on N
workers of one core each.  A paired run identifies the same records
alternately in the loop process and in one Dask worker, record by record, so
that both CPU times per record are taken under the same load.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDERS = (2, 41, 2)
#: the modes decided on the orders 2..40 themselves (identify's reference orders 2..120
#: would cost several times more per record: the benchmark measures the monitor's machinery)
OPTIONS = {"orders": range(*ORDERS), "reference_orders": None}


def _generator():
    spec = importlib.util.spec_from_file_location(
        "make_monitoring", ROOT / "sample_records" / "monitoring" / "make_monitoring.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cpu_all() -> float:
    """CPU seconds so far of this process and every live process it started (the
    local cluster's workers), s."""
    import psutil

    me = psutil.Process()
    total = 0.0
    for p in [me] + me.children(recursive=True):
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.Error:
            pass
    return total


def driver(args) -> int:
    """One monitoring run in this process; prints a JSON line."""
    from oma.monitor import run

    paths = sorted(Path(args.folder).glob("*.csv.gz"))[: args.n]
    stamps, cpu = [], []

    def progress(done, total, failed, elapsed):
        stamps.append(time.perf_counter())
        if len(stamps) == 1 or done == total:
            cpu.append(_cpu_all())

    t0 = time.perf_counter()
    res = run(paths, out=Path(args.out), temperature=Path(args.folder) / "temperature.csv",
              workers=args.workers, identify_options=dict(OPTIONS), report=False,
              train_records=max(8, len(paths) // 4), progress=progress)
    wall = time.perf_counter() - t0
    from oma.monitor.store import read_parts

    parts = read_parts(args.out)
    steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 2 else float("nan")
    print(json.dumps({"workers": args.workers, "n": len(paths), "wall_s": wall,
                      "cpu_per_record": float(parts["cpu_seconds"].mean()),
                      "task_wall": float(parts["seconds"].mean()),
                      "startup_s": stamps[0] - t0 if stamps else float("nan"),
                      "steady_rate": steady, "driver_rss_mb": _rss_mb(),
                      "cpu_all_per_record": ((cpu[-1] - cpu[0]) / (len(stamps) - 1)
                                             if len(cpu) == 2 else float("nan")),
                      "worker_rss_mb": float(parts["worker_rss_mb"].max()),
                      "failed": int((res.records["error"] != "").sum())}))
    return 0


def _run_driver(folder, n, workers, out):
    cmd = [sys.executable, __file__, "--driver", "--folder", str(folder), "--n", str(n),
           "--workers", str(workers), "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"driver run failed:\n{r.stderr[-3000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def paired(args) -> int:
    """CPU time of the same records identified alternately in this process and in
    one warmed Dask worker, record by record (so both see the same load); prints JSON."""
    import numpy as np

    from oma.monitor import dask_client, identify_record
    from oma.monitor.execute import warm_workers

    opts = dict(OPTIONS)
    paths = [str(p) for p in sorted(Path(args.folder).glob("*.csv.gz"))[: args.n]]
    identify_record(paths[0], "ssi-cov", opts)
    here, there = [], []
    with dask_client(None, 1) as client, warm_workers(client, "ssi-cov", opts):
        for p in paths:
            here.append(identify_record(p, "ssi-cov", opts)["cpu_seconds"])
            fut = client.submit(identify_record, p, "ssi-cov", opts, pure=False)
            there.append(fut.result()["cpu_seconds"])
    ratio = np.asarray(there) / np.asarray(here)
    print(json.dumps({"n": len(paths), "loop": float(np.mean(here)),
                      "worker": float(np.mean(there)), "median_ratio": float(np.median(ratio)),
                      "q25": float(np.quantile(ratio, 0.25)),
                      "q75": float(np.quantile(ratio, 0.75))}))
    return 0


def _big_record_cost(gen, tmp: Path) -> tuple[float, float]:
    """Seconds and peak MB to identify one 10-minute record of 50 sensors at 50 Hz."""
    import numpy as np

    from oma.core import Record
    from oma.monitor import identify_record

    rng = np.random.default_rng(1)
    pos = np.column_stack([np.tile(np.linspace(1.5, 28.5, 25), 2),
                           np.repeat([3.0, -3.0], 25), np.zeros(50)])
    data = gen.simulate(gen.BASE_FREQUENCIES, gen.BASE_DAMPING, 600.0, 50.0, rng,
                        positions=pos)
    rec = Record(np.round(data, 6), 50.0, [f"S{i:02d}" for i in range(50)], positions=pos)
    path = tmp / "big" / "2026-01-05T00-00.csv.gz"
    path.parent.mkdir()
    gen._csv_gz(rec, path)
    before = _rss_mb()
    t = time.perf_counter()
    res = identify_record(str(path), "ssi-cov", dict(OPTIONS))
    sec = time.perf_counter() - t
    if res["error"]:
        raise RuntimeError(res["error"])
    return sec, res["cpu_seconds"], max(_rss_mb() - before, 0.0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--records", type=int, default=64, help="records in the campaign (default 64)")
    p.add_argument("--duration", type=float, default=150.0, help="record length, s (default 150)")
    p.add_argument("--driver", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--paired", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--folder", help=argparse.SUPPRESS)
    p.add_argument("--n", type=int, help=argparse.SUPPRESS)
    p.add_argument("--workers", type=int, help=argparse.SUPPRESS)
    p.add_argument("--out", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.driver:
        return driver(a)
    if a.paired:
        return paired(a)
    from oma.monitor import identify_record

    gen = _generator()
    with tempfile.TemporaryDirectory(prefix="bench-monitor-") as tmpd:
        tmp = Path(tmpd)
        camp = tmp / "campaign"
        t = time.perf_counter()
        info = gen.make_campaign(camp, n_records=a.records, duration=a.duration, fs=50.0,
                                 anomalies=False)
        print(f"generated {a.records} records of {a.duration:g} s x 6 channels at 50 Hz in "
              f"{time.perf_counter() - t:.1f} s", flush=True)
        paths = [str(x) for x in info["records"]]
        identify_record(paths[0], "ssi-cov", dict(OPTIONS))  # warm: imports
        load0 = os.getloadavg()[0]
        t = time.perf_counter()
        c = time.process_time()
        ser = [identify_record(x, "ssi-cov", dict(OPTIONS)) for x in paths]
        serial = len(paths) / (time.perf_counter() - t)
        serial_all = (time.process_time() - c) / len(ser)
        serial_cpu = sum(r["cpu_seconds"] for r in ser) / len(ser)
        serial_rss = _rss_mb()
        print(f"serial loop: {serial:.2f} records/s", flush=True)
        rows = []
        for w in (1, 2):
            r = _run_driver(camp, len(paths), w, tmp / f"out{w}")
            rows.append(r)
            print(f"dask {w} worker(s): {r['steady_rate']:.2f} records/s", flush=True)
        quarter = _run_driver(camp, max(16, len(paths) // 4), 2, tmp / "outq")
        r = subprocess.run([sys.executable, __file__, "--paired", "--folder", str(camp), "--n",
                            str(min(24, len(paths)))], capture_output=True, text=True)
        if r.returncode:
            raise RuntimeError(f"paired run failed:\n{r.stderr[-3000:]}")
        pair = json.loads(r.stdout.strip().splitlines()[-1])
        big_s, big_cpu, big_mb = _big_record_cost(gen, tmp)
        load1 = os.getloadavg()[0]
    print()
    print(f"load average of the machine (2 cores, shared) {load0:.1f} at the start, "
          f"{load1:.1f} at the end: wall-clock rates are what this machine gave then")
    print()
    print("| variant | records | records/s (steady) | vs serial | CPU s per record (task) "
          "| CPU s per record (all processes) | start-up s | wall s | driver peak MB "
          "| worker peak MB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(f"| serial loop | {len(paths)} | {serial:.2f} | 1.00x | {serial_cpu:.3f} | "
          f"{serial_all:.3f} | - | {len(paths) / serial:.1f} | {serial_rss:.0f} (loop process) "
          "| - |")
    for r in rows + [quarter]:
        print(f"| dask, {r['workers']} worker(s) | {r['n']} | {r['steady_rate']:.2f} | "
              f"{r['steady_rate'] / serial:.2f}x | {r['cpu_per_record']:.3f} | "
              f"{r['cpu_all_per_record']:.3f} | {r['startup_s']:.1f} | {r['wall_s']:.1f} | "
              f"{r['driver_rss_mb']:.0f} | {r['worker_rss_mb']:.0f} |")
    print()
    print(f"the same {pair['n']} records identified alternately in the loop process and in one "
          f"Dask worker: {pair['loop']:.3f} and {pair['worker']:.3f} CPU s per record, "
          f"worker / loop median {pair['median_ratio']:.2f} (quartiles {pair['q25']:.2f}-"
          f"{pair['q75']:.2f})")
    eff = rows[1]["steady_rate"] / (2 * serial)
    overhead = rows[0]["cpu_all_per_record"] / serial_all
    n_rec = 8760 * 100
    cpu = n_rec * big_cpu * overhead
    print()
    print(f"one 10-minute record of 50 sensors at 50 Hz: {big_cpu:.2f} CPU s ({big_s:.1f} s wall "
          f"here) to read and identify (+{big_mb:.0f} MB peak); CPU per record of the Dask run "
          f"(driver, scheduler and worker processes) / of the serial loop: {overhead:.2f}; "
          f"wall-clock efficiency of 2 workers here {eff:.2f}")
    print(f"a year of hourly records on 100 bridges = {n_rec:,} records = "
          f"{cpu / 3600:,.0f} CPU hours")
    print()
    print("| workers (one core each) | wall time for one year of 100 bridges | records/s |")
    print("|---|---|---|")
    for n in (8, 32, 128, 512):
        wall = cpu / n
        print(f"| {n} | {wall / 3600:,.1f} h ({wall / 86400:,.2f} days) | {n_rec / wall:.1f} |")
    print()
    print(f"driver peak memory: {quarter['driver_rss_mb']:.0f} MB for {quarter['n']} records, "
          f"{rows[1]['driver_rss_mb']:.0f} MB for {rows[1]['n']} records "
          "(the driver holds the modes only, about 1 kB per record)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
