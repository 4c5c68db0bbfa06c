"""What importing oma and reading a numeric text record load (not a timing test).

scipy.signal (~0.5 s CPU to import: its functions' docstrings are parsed at
import), pandas (~0.3 s), numba (~0.15 s plus its cache) and matplotlib are
not needed to import oma, its identifiers, or to read a numeric CSV record:
each check runs in a fresh interpreter and lists the heavy modules it found.
"""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

HEAVY = ("scipy.signal", "pandas", "numba", "matplotlib", "sklearn", "dask", "pyarrow")


def _loaded_after(code: str) -> list[str]:
    probe = textwrap.dedent(code) + textwrap.dedent(f"""
        import sys
        print(",".join(m for m in {HEAVY!r} if m in sys.modules))
    """)
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return [m for m in out.stdout.strip().split(",") if m]


@pytest.mark.parametrize("code", ["import oma", "import oma.io", "import oma.signal",
                                  "import oma.identify", "import oma.cli"])
def test_imports_load_no_heavy_module(code):
    assert _loaded_after(code) == []


def test_filters_are_imported_at_first_use():
    loaded = _loaded_after("""
        import oma.signal
        from oma.signal import decimate, correlation
        assert callable(decimate) and callable(correlation)
        assert oma.signal.chebyshev is oma.signal.filters.chebyshev
    """)
    assert loaded == ["scipy.signal"]


def test_numeric_csv_is_read_without_pandas(tmp_path):
    rng = np.random.default_rng(0)
    data = rng.standard_normal((3, 500))
    path = tmp_path / "r.csv"
    with open(path, "w") as fh:
        fh.write("# fs: 100\ntime,a,b,c\n")
        for k in range(500):
            fh.write(f"{k / 100:.2f}," + ",".join(f"{v:.17g}" for v in data[:, k]) + "\n")
    loaded = _loaded_after(f"""
        import numpy as np
        from oma.io import read
        r = read({str(path)!r})
        assert r.channels == ("a", "b", "c") and r.fs == 100.0
        want = np.loadtxt({str(path)!r}, delimiter=",", skiprows=2)[:, 1:].T
        assert np.array_equal(r.data, want)
    """)
    assert "pandas" not in loaded


def test_irregular_csv_still_read_by_the_fallbacks(tmp_path):
    """A decimal comma and a gap take pandas' parser / the line-by-line path: same values."""
    from oma.io import read

    p = tmp_path / "eu.csv"
    p.write_text("time;a;b\n" + "".join(f"{k / 10:.1f};{k},5;-{k},25\n".replace(".", ",", 1)
                                         for k in range(200)))
    r = read(p)
    assert r.fs == pytest.approx(10.0)
    assert np.allclose(r.data[0], np.arange(200) + 0.5)
    assert np.allclose(r.data[1], -np.arange(200) - 0.25)
