"""The median and the unique values as numpy computes them, without loading :mod:`numpy.ma`.

numpy's median, percentile, quantile and unique check for a masked array, which
imports ``numpy.ma`` (18 ms) the first time one runs.  Reading a record and
identifying its modes use these instead: the same values (the median is the middle
element, or the mean of the two middle ones, NaN where a slice holds a NaN).
"""

from __future__ import annotations

import numpy as np

__all__ = ["median", "nanmedian", "unique"]


def median(a, axis: int | None = None):
    """:func:`numpy.median` of ``a`` over ``axis`` (all elements when None).

    Returns a float64 scalar for ``axis=None`` or 1-D input, else an array with
    ``axis`` removed; NaN for an empty input or a slice that holds a NaN.
    """
    a = np.asarray(a, dtype=np.float64)
    if axis is None:
        a, axis = a.ravel(), 0
    n = a.shape[axis]
    if n == 0:
        out = np.full(np.delete(a.shape, axis), np.nan)
        return out[()] if out.ndim == 0 else out
    k = n // 2
    kth = sorted({k, n - 1} | ({k - 1} if n % 2 == 0 else set()))
    part = np.partition(a, kth, axis=axis)      # NaNs sort last: the last element tells
    mid = np.take(part, k, axis=axis)
    if n % 2 == 0:
        mid = (np.take(part, k - 1, axis=axis) + mid) / 2
    return np.where(np.isnan(np.take(part, n - 1, axis=axis)), np.nan, mid)[()]


def nanmedian(a) -> float:
    """:func:`numpy.nanmedian` of all elements of ``a``: the median of its non-NaN
    values, NaN when there is none."""
    a = np.asarray(a, dtype=np.float64).ravel()
    return median(a[~np.isnan(a)])


def unique(a) -> np.ndarray:
    """:func:`numpy.unique` of all elements of ``a`` (sorted, NaNs collapsed to one), which
    would also load ``numpy.ma`` (see the module docstring)."""
    s = np.sort(np.asarray(a).ravel())
    if s.size < 2:
        return s
    keep = np.empty(s.size, dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    if s.dtype.kind in "fc" and np.isnan(s[-1]):
        nan = np.isnan(s)
        keep &= ~nan
        keep[np.argmax(nan)] = True
    return s[keep]
