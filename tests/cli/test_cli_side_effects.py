"""No process-wide side effects: BLAS thread counts, matplotlib backend, numba's cache folder."""

import os
import re
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest

OMA = Path(__file__).resolve().parents[2] / "oma"


def _blas_threads():
    from threadpoolctl import threadpool_info

    return sorted(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")


@pytest.fixture
def two_blas_threads():
    import scipy.linalg  # noqa: F401  (load every BLAS the identifiers use first)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=2, user_api="blas"):
        start = _blas_threads()
        if not start or max(start) < 2:
            pytest.skip("this BLAS cannot run two threads here")
        yield start


def test_blas_limit_restored_when_callers_overlap(two_blas_threads):
    """The main thread and a worker overlap, in both orders: the counts come back whole.

    (The old per-call limit, entered by A then B and left by A then B, left one thread.)
    """
    from oma.identify._blas import active_blocks, single_blas_thread

    seen = {}
    w_in, w_go, w_out = threading.Event(), threading.Event(), threading.Event()

    def worker():
        with single_blas_thread():
            w_in.set()
            w_go.wait(10)
        w_out.set()

    t = threading.Thread(target=worker)
    with single_blas_thread():                    # main enters first
        t.start()
        w_in.wait(10)
        seen["both"] = _blas_threads()
    seen["worker_only"] = _blas_threads()         # main left, the worker still runs
    w_go.set()
    w_out.wait(10)
    t.join(30)
    assert set(seen["both"]) == {1}
    assert seen["worker_only"] == two_blas_threads
    assert _blas_threads() == two_blas_threads and active_blocks() == 0

    # the worker enters first and leaves last, the main thread in between
    w_in.clear(), w_go.clear(), w_out.clear()
    t = threading.Thread(target=worker)
    t.start()
    w_in.wait(10)
    assert _blas_threads() == two_blas_threads    # a worker never changes the counts
    with single_blas_thread():
        assert set(_blas_threads()) == {1}
    w_go.set()
    t.join(30)
    assert _blas_threads() == two_blas_threads and active_blocks() == 0


def test_blas_counts_unchanged_after_worker_threads_overlap_in_a_fresh_process():
    """The reported case: two threads call the identifiers at once (A in, B in, A out, B out)
    in a fresh process; the old per-call limit left the process at one BLAS thread."""
    code = textwrap.dedent("""
        import threading
        import numpy, scipy.linalg
        from threadpoolctl import threadpool_info
        from oma.identify._blas import single_blas_thread

        def n():
            return sorted(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

        start = n()
        ev = {k: threading.Event() for k in ("a_in", "b_in", "a_out")}

        def a():
            with single_blas_thread():
                ev["a_in"].set(); ev["b_in"].wait(10)
            ev["a_out"].set()

        def b():
            ev["a_in"].wait(10)
            with single_blas_thread():
                ev["b_in"].set(); ev["a_out"].wait(10)

        ts = [threading.Thread(target=a), threading.Thread(target=b)]
        [t.start() for t in ts]; [t.join(30) for t in ts]
        print(start, n())
    """)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="2")
    env.pop("OMA_BLAS_THREADS_UNTOUCHED", None)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    start, end = out.stdout.strip().split("] [")
    if "2" not in start:
        pytest.skip("this BLAS runs one thread here")
    assert start + "]" == "[" + end, out.stdout


def test_blas_limit_restored_after_many_concurrent_identifications(two_blas_threads):
    from oma.identify._blas import single_blas_thread

    errors = []

    def work(k):
        try:
            for _ in range(4):
                with single_blas_thread():
                    np.linalg.svd(np.random.default_rng(k).standard_normal((60, 60)))
        except Exception as exc:  # pragma: no cover
            errors.append(exc)

    ts = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(60)
    assert not errors
    assert _blas_threads() == two_blas_threads


def test_blas_limit_nests_and_survives_an_exception(two_blas_threads):
    from oma.identify._blas import single_blas_thread

    with pytest.raises(RuntimeError):
        with single_blas_thread():
            with single_blas_thread():
                assert set(_blas_threads()) == {1}
            assert set(_blas_threads()) == {1}
            raise RuntimeError
    assert _blas_threads() == two_blas_threads


def test_no_matplotlib_use_in_the_package():
    offenders = []
    for path in OMA.rglob("*.py"):
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#", 1)[0]
            if re.search(r"\b(matplotlib|mpl)\.use\(|pyplot\.switch_backend\(|plt\.switch_backend\(",
                         code):
                offenders.append(f"{path.relative_to(OMA.parent)}:{i}: {line.strip()}")
    assert not offenders, "process-wide backend changes:\n" + "\n".join(offenders)


def test_sweep_figure_does_not_touch_pyplot():
    code = textwrap.dedent("""
        import sys
        import numpy as np
        from types import SimpleNamespace
        from oma.plot.sweep import plot_sweep
        res = SimpleNamespace(speeds=np.linspace(20, 60, 5), max_acceleration=np.ones((5, 1)),
                              max_displacement=np.ones((5, 1)), points=("mid",), train="t",
                              bridge=SimpleNamespace(n_modes=1, frequency_hz=np.array([3.0])),
                              meta={"spacing": 20.0})
        fig, ax = plot_sweep(res)
        import io
        buf = io.BytesIO(); fig.savefig(buf, format="png")
        assert buf.tell() > 1000
        print("pyplot" if "matplotlib.pyplot" in sys.modules else "no pyplot")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "no pyplot"


def _nb_files(folder):
    return {p: p.stat().st_mtime for p in Path(folder).rglob("*.nb[ic]")}


def test_numba_cache_goes_to_the_user_cache_folder_never_the_package(tmp_path):
    pytest.importorskip("numba")
    before = _nb_files(OMA)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",
                                                            "NUMBA_DISABLE_JIT")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    code = textwrap.dedent("""
        import sys
        import numpy as np
        import oma.signal._kernels
        assert "numba" not in sys.modules, "importing a kernel module imported numba"
        import oma.compare._kernels as k
        print(k.dtw_band_l1(np.arange(20.0), np.arange(20.0) + 1.0, 3)[0])
        from oma._numba import cache_dir
        print(cache_dir())
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    value, folder = out.stdout.split()
    assert float(value) >= 0
    assert Path(folder) == tmp_path / "cache" / "oma" / "numba"
    assert list(Path(folder).rglob("*.nbi")), "nothing was cached in the user folder"
    after = _nb_files(OMA)
    new = [p for p, t in after.items() if p not in before or before[p] != t]
    assert not new, f"numba wrote into the package folder: {new}"


def test_numba_cache_dir_honours_the_environment(tmp_path, monkeypatch):
    from oma._numba import cache_dir

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nb"))
    assert cache_dir() == tmp_path / "nb"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    if sys.platform.startswith("linux"):
        assert cache_dir() == tmp_path / "x" / "oma" / "numba"


def test_lazy_kernels_agree_with_their_python_function():
    pytest.importorskip("numba")
    import oma.compare._kernels as k

    kernel = k.dtw_band_l1
    rng = np.random.default_rng(2)
    x, y = rng.standard_normal(50), rng.standard_normal(50)
    py = getattr(kernel, "py_func", kernel)
    got, want = kernel(x, y, 5), py(x, y, 5)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=1e-12)
    # the module now holds the compiled dispatcher, not the stand-in
    assert type(k.dtw_band_l1).__name__ != "_LazyKernel"


def test_import_oma_and_the_cli_stay_light():
    code = textwrap.dedent("""
        import sys, time
        t = time.perf_counter()
        import oma, oma.cli
        from oma.cli import build_parser
        build_parser("identify")
        heavy = [m for m in ("matplotlib", "pandas", "numba", "scipy.signal", "dask", "sklearn")
                 if m in sys.modules]
        print(",".join(heavy) or "-")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "-"


def test_installed_copy_writes_nothing_into_its_package_folder(tmp_path):
    """oma copied as an installed package (not the source tree) and run from an empty folder:
    compiled kernels are cached in the user folder, nothing appears under the package."""
    import shutil

    pytest.importorskip("numba")
    site = tmp_path / "site"
    shutil.copytree(OMA, site / "oma", ignore=shutil.ignore_patterns("__pycache__"))
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",
                                                            "NUMBA_DISABLE_JIT")}
    env.update(PYTHONPATH=str(site), XDG_CACHE_HOME=str(tmp_path / "cache"),
               PYTHONDONTWRITEBYTECODE="1")
    code = textwrap.dedent("""
        import numpy as np
        import oma
        assert oma.__file__.startswith(%r), oma.__file__
        from oma.compare._kernels import dtw_band_l1
        print(dtw_band_l1(np.zeros(30), np.ones(30), 4)[0])
    """ % str(site))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=work, timeout=300)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) > 0
    written = [p.relative_to(site) for p in (site / "oma").rglob("*")
               if p.is_file() and (p.suffix in (".nbi", ".nbc") or "__pycache__" in p.parts)]
    assert not written, written
    assert list((tmp_path / "cache" / "oma" / "numba").rglob("*.nbi"))
    assert not any(work.iterdir())
