"""oma._stats gives numpy's medians and unique values (without loading numpy.ma)."""

import subprocess
import sys
import warnings

import numpy as np

from oma._stats import median, nanmedian, unique


def test_median_is_numpys_on_random_arrays():
    rng = np.random.default_rng(0)
    for _ in range(1500):
        shape = tuple(rng.integers(1, 7, size=rng.integers(1, 4)))
        a = rng.standard_normal(shape)
        if rng.random() < 0.3:
            a = np.round(a, 1)                       # ties
        if rng.random() < 0.2:
            a.flat[rng.integers(a.size)] = np.nan
        axis = None if rng.random() < 0.3 else int(rng.integers(a.ndim))
        with np.errstate(all="ignore"):
            want = np.median(a, axis=axis)
        got = median(a, axis=axis)
        assert np.array_equal(want, got, equal_nan=True)
        assert np.shape(want) == np.shape(got) and type(want) is type(got)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            assert np.array_equal(np.nanmedian(a), nanmedian(a), equal_nan=True)
    assert np.isnan(median([])) and median([1, 2, 3, 4]) == 2.5


def test_unique_is_numpys():
    rng = np.random.default_rng(1)
    for k in range(1500):
        a = rng.integers(-5, 5, size=rng.integers(0, 30))
        if k % 2:
            a = a.astype(float)
            if k % 4 == 1 and a.size:
                a[rng.integers(a.size, size=3)] = np.nan
        want, got = np.unique(a), unique(a)
        assert np.array_equal(want, got, equal_nan=True) and want.dtype == got.dtype


def test_reading_and_identifying_load_no_masked_arrays():
    code = ("import sys, numpy as np\n"
            "from oma._stats import median, unique\n"
            "median(np.arange(7.0)); median(np.ones((3, 4)), axis=1); unique([3, 1, 3])\n"
            "print('numpy.ma' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
