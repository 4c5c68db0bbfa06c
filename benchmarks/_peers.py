"""One tool, one grid point, in a fresh process: the child of ``bench_identify.py --grid``.

    python benchmarks/_peers.py TOOL DATA.npy MAX_ORDER BLOCK_ROWS [--warm-limit S]

TOOL is ``oma``, ``pyOMA2``, ``KOMA`` or ``modalyzer``.  The record is loaded
first (not timed), then the tool is imported and called (the *first* call,
import included), then called again in the same process (the *warm* call,
skipped when the first took longer than ``--warm-limit`` seconds), each with
its wall and CPU time (user + sys of the process, all threads).  Each event
is one JSON line on stdout, flushed at once, so that the parent can stop a
run at its timeout and still keep what was measured.

Every tool uses its own automatic selection of physical modes:

- oma: :func:`oma.identify.identify` (stabilisation, clustering, its default
  reference channels: 8 of highest response above 24 channels);
- pyOMA2: ``SSI(method='cov')`` then its clustering preset ``'Neu'`` (hard
  criteria, then hierarchical clustering; Neu et al. 2017), the selected mode
  of each cluster as the preset chooses.  Of its presets tried on 6 channels x
  10 min (Magalhaes, Reynders, Neu, Kvaale, Dederichs, hdbscan, hier_avg), Neu
  and hier_avg found all 7 modes with no spurious one (Magalhaes kept 23
  spurious modes, Reynders and Kvaale missed 5-6);
- KOMA: ``covssi``, ``find_stable_poles`` (s = 2, its default criteria), then
  ``PoleClusterer`` (HDBSCAN, min_samples = min_cluster_size = 10) and
  ``postprocess(prob_threshold=0.99)`` as in KOMA's documentation, the median
  of each cluster;
- modalyzer: ``SSI_COV`` (its API realises every order 1 .. max), then its
  ``modal_parameters`` and ``Stable_Poles`` on the even orders only (the same
  orders as the others; its ``SSI_Alg`` would pass all of them), a mode when
  stable at ``n_orders // 5`` orders (``SSI_Alg``'s ``'auto'`` rule).

The peers are benchmark-only: oma never imports them.
"""

from __future__ import annotations

import json
import os
import sys
import time

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

FS = 256.0


def rss_mb(field="VmRSS"):
    """Resident (``VmRSS``) or peak resident (``VmHWM``) memory of this process, MB."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def emit(**kw):
    sys.stdout.write(json.dumps(kw) + "\n")
    sys.stdout.flush()


def run_oma(data, orders, i):
    from oma.core import Record
    from oma.identify import identify

    rec = Record(data, fs=FS, channels=[f"c{k}" for k in range(data.shape[0])])
    # every tool computes the orders asked: oma decides on them (no reference orders 2:120)
    modes = identify(rec, method="ssi-cov", orders=orders, n_block_rows=i,
                     reference_orders=None)
    return modes.frequency_hz, modes.damping_ratio


def run_pyoma2(data, orders, i):
    import logging

    from pyoma2.algorithms import SSI
    from pyoma2.algorithms.data.run_params import Clustering
    from pyoma2.setup import SingleSetup

    logging.getLogger("pyoma2").setLevel(logging.WARNING)
    ss = SingleSetup(data.T.copy(), fs=FS)
    alg = SSI(name="ssicov", method="cov", br=i, ordmin=int(orders[0]),
              ordmax=int(orders[-1]), step=int(orders[1] - orders[0]))
    ss.add_algorithms(alg)
    ss.run_by_name("ssicov")
    alg.add_clustering(Clustering(name="auto", quick="Neu"))
    alg.run_clustering(name="auto")
    res = alg.result.clustering_results["auto"]
    return np.asarray(res.Fn, float).ravel(), np.asarray(res.Xi, float).ravel()


def run_koma(data, orders, i):
    from koma import clustering as kc
    from koma import oma as ko

    out = ko.covssi(data.T.copy(), FS, i, list(orders), showinfo=False)
    lambd, phi, ords = out[0], out[1], out[2]
    lam_s, phi_s, ord_s, _ = ko.find_stable_poles(lambd, phi, ords, 2)
    if len(lam_s) == 0:
        return np.zeros(0), np.zeros(0)
    pc = kc.PoleClusterer(lam_s, phi_s, ord_s, min_samples=10, min_cluster_size=10)
    args = pc.postprocess(prob_threshold=0.99, normalize_and_maxreal=True)
    if len(args[0]) == 0:
        return np.zeros(0), np.zeros(0)
    xi, omega_n = kc.group_clusters(*args)[:2]
    return (np.array([np.median(w) for w in omega_n]) / (2 * np.pi),
            np.array([np.median(x) for x in xi]))


def run_modalyzer(data, orders, i):
    import torch
    from modalyzer import SSI as ms

    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "1")))
    y = torch.tensor(np.asarray(data).copy())
    a, c, _, _ = ms.SSI_COV(y, int(orders[-1]), i)
    keep = [int(n) - 1 for n in orders]            # a[k] is order k + 1
    f, zeta, phi, _, _, _ = ms.modal_parameters([a[k] for k in keep], [c[k] for k in keep],
                                                1 / FS)
    _, info = ms.Stable_Poles(f, zeta, phi, [0.01, 0.05, 0.02], max(len(keep) // 5, 2),
                              check_unc=False)
    freqs, zetas, _ = info.values()
    return (np.asarray([float(v) for v in np.ravel(freqs)]),
            np.asarray([float(v) for v in np.ravel(zetas)]))


TOOLS = {"oma": run_oma, "pyOMA2": run_pyoma2, "KOMA": run_koma, "modalyzer": run_modalyzer}
IMPORTS = {"oma": ["oma.identify"], "pyOMA2": ["pyoma2.algorithms", "pyoma2.setup"],
           "KOMA": ["koma.oma", "koma.clustering"], "modalyzer": ["torch", "modalyzer.SSI"]}


def main(argv=None):
    import argparse
    import importlib

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("tool", choices=sorted(TOOLS))
    p.add_argument("data")
    p.add_argument("max_order", type=int)
    p.add_argument("block_rows", type=int)
    p.add_argument("--warm-limit", type=float, default=60.0)
    a = p.parse_args(argv)
    data = np.load(a.data)
    base = rss_mb()
    emit(event="loaded", rss_mb=base, shape=list(data.shape))
    orders = range(2, a.max_order + 1, 2)
    fn = TOOLS[a.tool]
    t, c = time.perf_counter(), time.process_time()
    for m in IMPORTS[a.tool]:
        importlib.import_module(m)
    t_import = time.perf_counter() - t
    f, z = fn(data, orders, a.block_rows)
    first = time.perf_counter() - t
    emit(event="first", wall=first, cpu=time.process_time() - c, import_s=t_import,
         freqs=[float(v) for v in f], zetas=[float(v) for v in z],
         peak_mb=rss_mb("VmHWM") - base)
    if first <= a.warm_limit:
        t, c = time.perf_counter(), time.process_time()
        f, z = fn(data, orders, a.block_rows)
        emit(event="warm", wall=time.perf_counter() - t, cpu=time.process_time() - c,
             freqs=[float(v) for v in f], zetas=[float(v) for v in z],
             peak_mb=rss_mb("VmHWM") - base)


if __name__ == "__main__":
    main()
