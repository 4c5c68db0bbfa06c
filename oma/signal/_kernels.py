"""Block Hankel assembly from correlations and data (numpy and numba).

Plain contiguous float64 arrays in and out; the public functions validate.
Plain-numpy twins live in ``tests/reference/identify_kernels.py``.

:func:`block_hankel_from_lags` is one fancy-indexing copy in numpy: 0.2-0.7 ms
for the Hankel matrices of 6-96 channels, against 0.02-0.1 ms compiled, but
the compiled one costs 0.3-0.6 s to import numba and load it from the cache at
the first call of a process, which is more than a whole identification of a
small record.  :func:`data_hankel_block` (the tall-skinny QR of SSI-data) stays
compiled: 4-16 ms against 16-34 ms per block of 8192 columns, and a record
needs many blocks.
"""

from __future__ import annotations

import numpy as np

from .._numba import njit

__all__ = ["block_hankel_from_lags", "data_hankel_block"]


def block_hankel_from_lags(values, n_rows, n_cols, shift):
    """Block Hankel matrix of lagged matrices.

    Parameters
    ----------
    values : float64 array, shape (n_lags, l, r)
        ``values[k]`` is the matrix at lag k.
    n_rows, n_cols : int
        Number of block rows and block columns.
    shift : int
        Lag of the top-left block.

    Returns
    -------
    float64 array, shape (n_rows * l, n_cols * r)
        Block (a, b) is ``values[shift + a + b]``.
    """
    values = np.asarray(values, dtype=np.float64)
    _, l, r = values.shape
    lag = shift + np.arange(n_rows)[:, None] + np.arange(n_cols)[None, :]
    return np.ascontiguousarray(
        values[lag].transpose(0, 2, 1, 3).reshape(n_rows * l, n_cols * r))


@njit
def data_hankel_block(data, ref_rows, n_past, n_future, start, n_cols):
    """Columns ``start .. start + n_cols`` of the block Hankel matrix of data.

    Parameters
    ----------
    data : float64 array, shape (l, n_samples)
    ref_rows : int64 array, shape (r,)
        Rows of ``data`` used in the past block.
    n_past, n_future : int
        Block rows of the past (reference channels) and future (all channels).
    start, n_cols : int
        First column and number of columns.

    Returns
    -------
    float64 array, shape (n_cols, n_past * r + n_future * l)
        The *transpose* of the Hankel block (columns as rows), ready for a QR.
        Past rows are ``y_ref[t + a]``, a < n_past; future rows ``y[t + n_past + a]``.
    """
    l = data.shape[0]
    r = ref_rows.shape[0]
    width = n_past * r + n_future * l
    out = np.empty((n_cols, width))
    for c in range(n_cols):
        t = start + c
        for a in range(n_past):
            for j in range(r):
                out[c, a * r + j] = data[ref_rows[j], t + a]
        base = n_past * r
        for a in range(n_future):
            for i in range(l):
                out[c, base + a * l + i] = data[i, t + n_past + a]
    return out
