"""Stochastic subspace identification: covariance-driven (SSI-cov) and data-driven (SSI-data).

Both build one matrix whose column space is the observability matrix of the
stochastic state-space model, decompose it once (SVD), and read the system
matrices of every model order from the truncated decomposition:

- SSI-cov (Peeters & De Roeck 1999): block Hankel of the output correlations
  R_1 ... R_{2i-1} (lag 0 holds the measurement noise and is left out).
- SSI-data (Van Overschee & De Moor 1996): LQ (QR of the transpose) of the
  block Hankel of the data, past block from the reference channels; the
  projection of the future on the past is L21 Q1^T and its SVD is that of L21.

A_n comes from the shift structure of the observability matrix,
``A = O_up^+ O_down``.  One QR of the upper block ``U_up`` (all columns at once)
gives every order's least-squares solution as a triangular solve, so the cost
per order is one n x n triangular solve and one eigen-decomposition.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_option, check_positive_int
from ..core import PoleSet, Record
from ..signal._kernels import block_hankel_from_lags, data_hankel_block
from ..signal.correlation import Correlation, correlation, resolve_ref_channels
from ._blas import single_blas_thread
from ._common import (check_orders, check_record, default_block_rows, feasible_orders,
                      make_poleset, poles_of_realisations)

__all__ = ["ssi_cov", "ssi_data", "ssi_data_from_chunks"]


def _shift_realiser(u: np.ndarray, n_channels: int, n_max: int):
    """Return ``(realise, n_ok)``: realise(n) -> (A, C) from the left singular vectors
    (observability basis), and the largest order whose shifted basis has full rank."""
    u = u[:, :n_max]
    u_up = u[:-n_channels]
    u_down = u[n_channels:]
    q, r = np.linalg.qr(u_up, mode="reduced")
    m = q.T @ u_down
    c_full = u[:n_channels]
    diag = np.abs(np.diag(r))
    n_ok = n_max
    if diag.size and diag.min() < 1e-12 * diag.max():
        n_ok = int(np.argmax(diag < 1e-12 * diag.max()))

    def realise(n):
        # r is upper triangular: numpy's LU solve takes it as it is (no scipy.linalg import
        # on the identification path)
        a = np.linalg.solve(r[:n, :n], m[:n, :n])
        return a, c_full[:, :n]

    return realise, n_ok


def _truncates(shape, k: int) -> bool:
    """Whether ``_leading_svd(h, k)`` of an ``h`` of this shape takes the truncated route:
    more than 400 rows and columns, ``k`` below a quarter of them."""
    m = min(shape)
    return m > 400 and k < m // 4


def _leading_svd(h: np.ndarray, k: int, method: str = "auto"):
    """Left singular vectors and singular values of ``h``: all, or the leading ``k``.

    ``method='truncated'`` (chosen by 'auto' when ``k`` is below a quarter of
    the smaller dimension and that dimension exceeds 400) computes only the
    leading ``k`` from the symmetric eigenproblem of the smaller Gram matrix
    (LAPACK ``syevr`` on a subset of eigenvalues); the energy left out,
    ``||h||_F^2 - sum(s_k^2)``, is returned as a fraction of ``||h||_F^2``
    (0 for the full decomposition).
    """
    m = min(h.shape)
    if method == "auto":
        method = "truncated" if _truncates(h.shape, k) else "full"
    if method == "full" or k >= m:
        u, s, _ = np.linalg.svd(h, full_matrices=False)
        return u, s, 0.0
    from scipy.linalg import eigh

    total = float(np.sum(h * h))
    if h.shape[0] <= h.shape[1]:
        g = h @ h.T
        w, u = eigh(g, subset_by_index=[m - k, m - 1], driver="evr", check_finite=False)
        w, u = w[::-1], u[:, ::-1]
        s = np.sqrt(np.maximum(w, 0.0))
    else:
        g = h.T @ h
        w, v = eigh(g, subset_by_index=[m - k, m - 1], driver="evr", check_finite=False)
        w, v = w[::-1], v[:, ::-1]
        s = np.sqrt(np.maximum(w, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (h @ v) / np.where(s > 0, s, 1.0)
    discarded = max(total - float(np.sum(s * s)), 0.0) / total if total > 0 else 0.0
    return u, s, discarded


def _poles_of_subspace(h: np.ndarray, what: str, orders, i: int, n_ch: int, fs: float,
                       progress, svd: str = "auto"):
    """One SVD of ``h`` (the Hankel of correlations or the data projection), then the poles
    of every feasible order from its truncations.

    Returns ``(s, poles, shapes, orders, indicators, orders_used, note, discarded)``.
    """
    u, s, discarded = _leading_svd(h, int(orders[-1]) + 10, svd)
    orders, note = feasible_orders(orders, h.shape[0], h.shape[1], s, what,
                                   limit=(i - 1) * n_ch,
                                   limit_text=f"(n_block_rows - 1) * n_channels = "
                                              f"{(i - 1) * n_ch} (raise n_block_rows above "
                                              f"{int(np.ceil(orders[-1] / n_ch)) + 1})")
    realise, n_ok = _shift_realiser(u, n_ch, int(orders[-1]))
    if n_ok < orders[-1]:
        orders, note2 = feasible_orders(orders, h.shape[0], h.shape[1], s, what, limit=n_ok,
                                        limit_text=f"the order {n_ok} where the shifted "
                                                   "observability matrix loses rank")
        note = "; ".join(t for t in (note, note2) if t)
    out = poles_of_realisations(realise, orders, fs, progress=progress)
    return (s,) + tuple(out) + (orders, note, discarded)


def _projection_by_gram(y: np.ndarray, rows: np.ndarray, i: int, n_cols: int):
    """``L21`` of the LQ decomposition of SSI-data's data Hankel matrix, without forming it.

    H stacks the past rows ``y_ref[t + a]`` (a < i) over the future rows
    ``y[t + i + a]`` (a < i), t = 0 .. J - 1 (J = n_cols).  With
    ``H H^T / J = L L^T``, ``L11 = chol(G_pp)`` and ``L21 = G_fp L11^-T``: only
    the past-past and future-past blocks of the Gram matrix are needed.  With
    ``P(o1, o2) = sum_t y_ref[t + o1] y[t + o2]^T`` (r x l) the first block row
    costs 2i lagged products over the record, and ``P(o1 + 1, o2 + 1) = P(o1, o2)
    - y_ref[o1] y[o2]^T + y_ref[o1 + J] y[o2 + J]^T`` gives the others by running
    sums along each block diagonal.  Cost ~ 2i r l J: linear in the channels.

    Returns ``L21`` (i l x i r), or None when ``G_pp`` is not numerically
    positive definite.
    """
    l_ = y.shape[0]
    r_ = rows.size
    n_off = 2 * i
    j = n_cols
    yr = y[rows]
    first = np.empty((n_off, r_, l_))
    base = yr[:, :j]
    for o in range(n_off):
        first[o] = base @ y[:, o:o + j].T
    p = np.empty((i, n_off, r_, l_))
    head_r, head = yr[:, :n_off].T, y[:, :n_off].T
    tail_r, tail = yr[:, j:j + n_off].T, y[:, j:j + n_off].T
    for d in range(n_off):
        m = min(i, n_off - d)             # o1 = 0 .. m - 1 (past offsets only)
        upd = (np.einsum("si,sj->sij", tail_r[:m - 1], tail[d:d + m - 1])
               - np.einsum("si,sj->sij", head_r[:m - 1], head[d:d + m - 1]))
        blocks = np.concatenate([first[d][None], first[d][None] + np.cumsum(upd, axis=0)])
        for o1 in range(m):
            p[o1, o1 + d] = blocks[o1]
    return _l21_from_blocks(p, rows, i, j)


def _l21_from_blocks(p: np.ndarray, rows: np.ndarray, i: int, n_cols: int):
    """``L21`` from the blocks ``P(o1, o2)`` (o1 < i, o1 <= o2 < 2i) of the data Hankel's
    Gram matrix (see :func:`_projection_by_gram`); None when ``G_pp`` is not positive
    definite."""
    from scipy.linalg import LinAlgError, cholesky, solve_triangular

    r_, l_ = p.shape[2], p.shape[3]
    g_pp = np.empty((i * r_, i * r_))
    g_fp = np.empty((i * l_, i * r_))
    for o1 in range(i):
        for o2 in range(o1, 2 * i):
            blk = p[o1, o2]
            if o2 < i:                                       # past-past
                pp = blk[:, rows]
                g_pp[o1 * r_:(o1 + 1) * r_, o2 * r_:(o2 + 1) * r_] = pp
                g_pp[o2 * r_:(o2 + 1) * r_, o1 * r_:(o1 + 1) * r_] = pp.T
            else:                                            # future-past
                f = o2 - i
                g_fp[f * l_:(f + 1) * l_, o1 * r_:(o1 + 1) * r_] = blk.T
    g_pp /= n_cols
    g_fp /= n_cols
    try:
        l11 = cholesky(g_pp, lower=True, check_finite=False)
    except LinAlgError:
        return None
    return solve_triangular(l11, g_fp.T, lower=True, check_finite=False).T


def ssi_data_from_chunks(chunks, *, fs: float, n_block_rows: int, orders=range(2, 121, 2),
                         channels=None, ref_channels=None, positions=None, directions=None,
                         progress=None, svd: str = "auto") -> PoleSet:
    """SSI-data of a record read chunk by chunk (e.g. 24 h from an HDF5 dataset).

    The blocks ``P(o1, o2)`` of the data Hankel's Gram matrix (see
    :func:`ssi_data`, algorithm 'gram') are the lagged sums of the whole record
    (:func:`oma.signal.correlation_from_chunks`, which carries only the last
    lags from chunk to chunk) minus the products at its first and last 2i
    samples, which are kept aside; so the memory is that of one chunk, and the
    poles equal those of :func:`ssi_data` on the whole record (to rounding).

    Parameters
    ----------
    chunks : iterable of ndarray, each (n_channels, n_samples_chunk)
        Consecutive pieces of the record.
    fs : float
        Sampling rate, Hz.
    n_block_rows : int
        Block rows i of the past and of the future.
    orders, ref_channels, progress, svd
        As :func:`ssi_data`.
    channels, positions, directions : optional
        Channel names (default ``ch0``, ...), sensor positions and directions.

    Returns
    -------
    PoleSet
        Method 'ssi-data'.
    """
    from ..signal.correlation import correlation_from_chunks

    orders = check_orders(orders)
    i = check_positive_int(n_block_rows, "n_block_rows", minimum=2)
    n_off = 2 * i
    keep = {"head": None, "tail": None, "sum": None, "n": 0}

    def watch():
        for c in chunks:
            x = np.ascontiguousarray(c, dtype=np.float64)
            if x.ndim != 2 or x.shape[1] == 0:
                yield x
                continue
            keep["sum"] = x.sum(axis=1) if keep["sum"] is None else keep["sum"] + x.sum(axis=1)
            keep["n"] += x.shape[1]
            if keep["head"] is None:
                keep["head"] = x[:, :n_off]
            elif keep["head"].shape[1] < n_off:
                keep["head"] = np.concatenate([keep["head"], x[:, :n_off]], axis=1)[:, :n_off]
            t = x if keep["tail"] is None else np.concatenate([keep["tail"], x], axis=1)
            keep["tail"] = t[:, -n_off:]
            yield x

    corr = correlation_from_chunks(watch(), fs=fs, max_lag=n_off - 1, channels=channels,
                                   ref_channels=ref_channels, estimator="unbiased",
                                   positions=positions, directions=directions)
    n = keep["n"]
    names = corr.channels
    rows = np.array([names.index(c) for c in corr.ref_channels], dtype=np.int64)
    l_, r_ = len(names), rows.size
    j = n - 2 * i + 1
    width = i * r_ + i * l_
    if j < 2 * width:
        raise ValueError(f"the chunks hold {n} samples; SSI-data with n_block_rows={i} on "
                         f"{l_} channels ({r_} references) needs at least "
                         f"{2 * width + 2 * i - 1}; use a longer record or fewer block rows")
    mu = keep["sum"] / n
    head = keep["head"] - mu[:, None]
    tail = keep["tail"] - mu[:, None]          # samples n - 2i .. n - 1
    # S_d[a, b] = sum_{s=0}^{n-1-d} y_a[s + d] y_ref_b[s]
    sums = corr.values * (n - np.arange(n_off))[:, None, None]
    p = np.empty((i, n_off, r_, l_))
    for d in range(n_off):
        for o1 in range(min(i, n_off - d)):
            # keep s in [o1, o1 + J - 1]: drop s < o1 (head) and s >= o1 + J (tail)
            blk = sums[d].T.copy()
            for s_ in range(o1):
                blk -= np.outer(head[rows, s_], head[:, s_ + d])
            for s_ in range(o1 + j, n - d):
                k = s_ - (n - n_off)
                blk -= np.outer(tail[rows, k], tail[:, k + d])
            p[o1, o1 + d] = blk
    l21 = _l21_from_blocks(p, rows, i, j)
    if l21 is None:
        raise ValueError("the Gram matrix of the past block is not positive definite (the "
                         "reference channels are linearly dependent); use other "
                         "ref_channels or fewer block rows")
    s, lam, shapes, ords, ind, used, note, disc = _poles_of_subspace(
        l21, "projection matrix", orders, i, l_, fs, progress, svd)
    meta = {"n_block_rows": i, "ref_channels": list(corr.ref_channels), "fs": fs,
            "n_samples": n, "singular_values": s[:orders[-1] + 10].tolist(),
            "orders_requested": orders.tolist(), "orders_used": used.tolist(),
            "orders_note": note, "svd_discarded_energy": disc, "chunked": True,
            "positions": np.asarray(corr.positions).tolist(),
            "directions": list(corr.directions)}
    return make_poleset(lam, shapes, ords, ind, names, "ssi-data", meta)


def _prepare_corr(record, max_lag, ref_channels):
    if isinstance(record, Correlation):
        corr = record
        if ref_channels is not None:
            rows = resolve_ref_channels(corr.channels, ref_channels)
            names = tuple(corr.channels[i] for i in rows)
            if names != corr.ref_channels:
                raise ValueError(f"ref_channels={list(names)} differ from the correlation's "
                                 f"references {list(corr.ref_channels)}; recompute the "
                                 "correlation with these references")
        if corr.max_lag < max_lag:
            raise ValueError(f"the correlation has lags up to {corr.max_lag}, SSI-cov with these "
                             f"block rows needs {max_lag}; compute it with max_lag={max_lag} or "
                             "use fewer block rows (n_block_rows)")
        return corr
    return correlation(record, max_lag=max_lag, ref_channels=ref_channels)


@single_blas_thread()
def ssi_cov(record: Record | Correlation, *, n_block_rows: int | None = None,
            orders=range(2, 121, 2), ref_channels=None, progress=None,
            svd: str = "auto") -> PoleSet:
    """Covariance-driven stochastic subspace identification.

    Parameters
    ----------
    record : Record or Correlation
        Ambient record (channels x samples), or correlations already computed
        (e.g. accumulated chunk-wise with
        :func:`oma.signal.correlation_from_chunks` for a record too long to hold).
    n_block_rows : int, optional
        Block rows i of the Hankel matrix (lags 1 .. 2i - 1 are used).  Needs
        ``i * n_refs >= max(orders)``; default ``max(ceil((max(orders) + 2) /
        n_refs), 10)``.  Larger i helps low frequencies (``i / fs`` of about a
        period of the lowest mode or more).
    orders : int or sequence of int
        Model orders (state dimension; two per mode); default 2, 4, ..., 120.
    ref_channels : sequence of str or int, optional
        Reference channels (columns of the Hankel matrix); default all.
    progress : callable(done, total), optional
        Called after each order (e.g. to print progress).
    svd : {'auto', 'full', 'truncated'}
        Decomposition of the Hankel matrix: every singular triplet ('full'), or
        only the ``max(orders) + 10`` leading ones ('truncated', from the
        eigenproblem of the smaller Gram matrix; the energy left out is in
        ``meta['svd_discarded_energy']``).  'auto' truncates when the matrix
        has more than 400 rows and columns and the orders use less than a
        quarter of them.

    Returns
    -------
    PoleSet
        Poles of every order (Im > 0 of each conjugate pair), shapes at all
        channels normalised to a largest component of +1, indicator ``'mpc'``.

    Raises
    ------
    ValueError
        Too few samples for the lags, NaN samples.

    Warns
    -----
    UserWarning
        Orders beyond the numerical rank of the Hankel matrix (or beyond
        ``(n_block_rows - 1) * n_channels``): the feasible orders are used and
        listed in ``meta['orders_used']``, the reason in ``meta['orders_note']``.
    """
    orders = check_orders(orders)
    if isinstance(record, Correlation):
        channels, fs = record.channels, record.fs
        n_refs = len(record.ref_channels) if ref_channels is None else \
            resolve_ref_channels(channels, ref_channels).size
    else:
        check_record(record)
        channels, fs = record.channels, record.fs
        n_refs = resolve_ref_channels(channels, ref_channels).size
    n_ch = len(channels)
    i = (default_block_rows(orders[-1], n_refs, n_ch) if n_block_rows is None
         else check_positive_int(n_block_rows, "n_block_rows", minimum=2))
    max_lag = 2 * i - 1
    if not isinstance(record, Correlation) and record.n_samples < 10 * max_lag:
        raise ValueError(f"the record has {record.n_samples} samples; SSI-cov with "
                         f"n_block_rows={i} needs at least 10 x {max_lag} = {10 * max_lag} "
                         f"(lags up to {max_lag}); use a longer record, fewer block rows or "
                         "lower orders")
    corr = _prepare_corr(record, max_lag, ref_channels)
    h = block_hankel_from_lags(np.ascontiguousarray(corr.values[:max_lag + 1]), i, i, 1)
    s, lam, shapes, ords, ind, used, note, disc = _poles_of_subspace(
        h, "block Hankel matrix of correlations", orders, i, n_ch, fs, progress, svd)
    meta = {"n_block_rows": i, "ref_channels": list(corr.ref_channels), "fs": fs,
            "n_samples": corr.n_samples, "singular_values": s[:orders[-1] + 10].tolist(),
            "orders_requested": orders.tolist(), "orders_used": used.tolist(),
            "orders_note": note, "svd_discarded_energy": disc,
            "positions": corr.positions.tolist(), "directions": list(corr.directions)}
    return make_poleset(lam, shapes, ords, ind, channels, "ssi-cov", meta)


@single_blas_thread()
def ssi_data(record: Record, *, n_block_rows: int | None = None, orders=range(2, 121, 2),
             ref_channels=None, progress=None, chunk_columns: int = 8192,
             svd: str = "auto", algorithm: str = "gram") -> PoleSet:
    """Data-driven stochastic subspace identification (projection by LQ decomposition).

    Parameters
    ----------
    record : Record
        Ambient record; each channel's mean is removed.
    n_block_rows : int, optional
        Block rows i of the past and of the future; default as in :func:`ssi_cov`.
    orders : int or sequence of int
        Model orders; default 2, 4, ..., 120.
    ref_channels : sequence of str or int, optional
        Channels of the past block (reference-based SSI); default all.
    progress : callable(done, total), optional
    chunk_columns : int
        The R factor is accumulated over blocks of this many Hankel columns
        (tall-skinny QR), so the Hankel matrix is never held whole.
    svd : {'auto', 'full', 'truncated'}
        As :func:`ssi_cov`.
    algorithm : {'gram', 'qr'}
        How the block ``L21`` of the LQ decomposition ``H = L Q^T`` of the
        data Hankel matrix H is found.  'gram' (default): from the Cholesky
        factor of the past-past block of ``H H^T`` and its future-past block,
        both built from 2i lagged products of the record and running sums
        (never H itself; linear in the channels, about as fast as SSI-cov).  'qr': a tall-skinny QR of H^T accumulated over blocks of
        ``chunk_columns`` columns.  Both give the same L up to the signs of its
        columns, hence the same poles (to rounding; the Gram form squares the
        condition number, so 'qr' is the reference for nearly rank-deficient
        data, and 'gram' falls back to it when the Cholesky fails).

    Returns
    -------
    PoleSet
        As :func:`ssi_cov`, method 'ssi-data'.
    """
    orders = check_orders(orders)
    check_record(record)
    rows = resolve_ref_channels(record.channels, ref_channels)
    n_ch, n_refs = record.n_channels, rows.size
    i = (default_block_rows(orders[-1], n_refs, n_ch) if n_block_rows is None
         else check_positive_int(n_block_rows, "n_block_rows", minimum=2))
    chunk_columns = check_positive_int(chunk_columns, "chunk_columns", minimum=16)
    n = record.n_samples
    n_cols = n - 2 * i + 1
    width = i * n_refs + i * n_ch
    if n_cols < 2 * width:
        raise ValueError(f"the record has {n} samples; SSI-data with n_block_rows={i} on "
                         f"{n_ch} channels ({n_refs} references) needs at least "
                         f"{2 * width + 2 * i - 1}; use a longer record, fewer block rows or "
                         "lower orders")
    check_option(algorithm, ("gram", "qr"), "algorithm")
    y = np.ascontiguousarray(record.data - record.data.mean(axis=1, keepdims=True))
    l21 = _projection_by_gram(y, rows, i, n_cols) if algorithm == "gram" else None
    if l21 is None:           # 'qr', or a Gram matrix that is not positive definite
        from scipy.linalg import qr

        r_fac = np.zeros((0, width))
        for start in range(0, n_cols, chunk_columns):
            m = min(chunk_columns, n_cols - start)
            blk = data_hankel_block(y, rows, i, i, start, m)
            r_fac = qr(np.vstack([r_fac, blk]), mode="r", check_finite=False)[0][:width]
        l_fac = r_fac.T / np.sqrt(n_cols)
        l21 = l_fac[i * n_refs:, :i * n_refs]
    s, lam, shapes, ords, ind, used, note, disc = _poles_of_subspace(
        l21, "projection matrix", orders, i, n_ch, record.fs, progress, svd)
    meta = {"n_block_rows": i, "ref_channels": [record.channels[k] for k in rows],
            "fs": record.fs, "n_samples": n, "singular_values": s[:orders[-1] + 10].tolist(),
            "orders_requested": orders.tolist(), "orders_used": used.tolist(),
            "orders_note": note, "svd_discarded_energy": disc,
            "positions": np.asarray(record.positions).tolist(),
            "directions": list(record.directions)}
    return make_poleset(lam, shapes, ords, ind, record.channels, "ssi-data", meta)
