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


def test_import_oma_and_the_command_parser_load_no_numpy():
    """The nouns load at first use; the ``oma`` command parses its arguments (and starts
    inflating a gzip record) before numpy loads."""
    code = textwrap.dedent("""
        import sys
        import oma, oma.cli
        oma.cli.build_parser().parse_args(["identify", "r.csv.gz"])
        print("numpy" in sys.modules)
        from oma import Record
        print("numpy" in sys.modules, Record.__module__, "Record" in dir(oma))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True", "oma.core.record", "True"]


def test_identify_on_the_sample_loads_no_masked_arrays():
    """numpy's median and unique import numpy.ma (18 ms); the read and identify path uses
    oma._stats instead."""
    from pathlib import Path

    sample = Path(__file__).resolve().parents[1] / "sample_records" / "ambient.csv.gz"
    code = textwrap.dedent(f"""
        import sys
        sys.argv = ["oma", "identify", {str(sample)!r}, "--quiet"]
        from oma.cli import main
        code = main()
        sys.stderr.write(f"exit {{code}} ma {{'numpy.ma' in sys.modules}}")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stderr.strip().endswith("exit 0 ma False")


def test_the_command_lists_the_identification_methods():
    import oma.cli.identify as cli_identify
    import oma.identify as identify

    assert sorted(cli_identify.METHODS) == sorted(identify.METHODS)
