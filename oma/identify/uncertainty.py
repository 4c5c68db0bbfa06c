"""Standard deviations of identified frequencies and damping ratios.

The statistical part comes from a delete-one-segment jackknife over the
record (Efron 1982): the record is cut into k segments (8 by default), the
lagged products of each segment are summed once, and for each j the
correlations of the record without segment j, ``(S - S_j) / (N_lag - N_lag,j)``,
give a block Hankel matrix whose SVD realises the system at the model order
where each mode sits (the median order of its cluster).  Each mode is matched
to the nearest pole (frequency and MAC) of that replicate, and

    var_jack = (k - 1) / k * sum_j (theta_j - mean(theta))^2

estimates the variance of the full-record estimate (each replicate uses
(k - 1) / k of the data, so its bias is that of the full record).  The
replicates are SSI-cov realisations for every state-space method (ERA/NExT
decomposes the same Hankel matrix of correlations; for SSI-data they stand in
for its own, costlier, projection): k SVDs of the Hankel matrix, no new
correlation pass.

The reported standard deviation adds, in quadrature, the spread of the
mode's poles over the model orders (the model-order part):
``std = sqrt(var_jack + std_orders^2)``.
"""

from __future__ import annotations

import numpy as np

from ..core import ModalSet, Record
from ..signal._kernels import block_hankel_from_lags
from .._threads import map_threads
from .._validation import check_finite
from ..signal.correlation import resolve_ref_channels, segment_sums
from ._blas import single_blas_thread
from .ssi import _leading_svd, _truncates

__all__ = ["jackknife_modes", "jackknife_segments", "JACKKNIFE_SEGMENTS"]

JACKKNIFE_SEGMENTS = 8



def jackknife_std(x: np.ndarray) -> np.ndarray:
    """Delete-one jackknife standard deviation of each column of ``x`` (replicates x columns).

    ``sqrt((n - 1) / n * sum((x_j - mean)^2))`` over the finite replicates of each
    column; NaN where fewer than 3 replicates are finite.
    """
    out = np.full(x.shape[1], np.nan)
    for m in range(x.shape[1]):
        v = x[np.isfinite(x[:, m]), m]
        if v.size >= 3:
            out[m] = np.sqrt((v.size - 1) / v.size * np.sum((v - v.mean()) ** 2))
    return out

def _leading_left_vectors(h: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` leading left singular vectors of ``h`` (columns, by decreasing singular
    value).  Where :func:`~oma.identify.ssi._leading_svd` would take the full SVD (up
    to 400 rows, or ``k`` above a quarter of them), the full eigenproblem of ``h h^T``
    when ``h`` is square or wider than tall (half the time of the SVD); else
    :func:`~oma.identify.ssi._leading_svd` (its truncated decomposition for large
    matrices).  The signs are arbitrary, as an SVD's."""
    if h.shape[0] > h.shape[1] or k >= h.shape[0] or _truncates(h.shape, k + 10):
        return _leading_svd(h, k + 10)[0][:, :k]
    w, v = np.linalg.eigh(h @ h.T)
    return v[:, ::-1][:, :k]


def jackknife_segments(n_samples: int, n_block_rows: int,
                       n_segments: int = JACKKNIFE_SEGMENTS) -> int:
    """Segments of the jackknife of a record of ``n_samples`` with ``n_block_rows``:
    at most ``n_segments``, each at least 10 x the lags; below 4 there is no jackknife."""
    return min(int(n_segments), int(n_samples) // (10 * (2 * int(n_block_rows) - 1)))


@single_blas_thread()
def jackknife_modes(record: Record, modes: ModalSet, *, n_block_rows: int, ref_channels=None,
                    orders=None, n_segments: int = JACKKNIFE_SEGMENTS, segments=None):
    """Jackknife standard deviations of the modes of a record (see the module docstring).

    Parameters
    ----------
    record : Record
        The record the modes were identified from (after cleaning and
        decimation; channels as ``modes.channels``).
    modes : ModalSet
        With ``meta['order_range']`` (from :func:`select_modes`).
    n_block_rows : int
        Block rows of the Hankel matrix (as in the identification).
    ref_channels : optional
        Reference channels (as in the identification).
    orders : sequence of int, optional
        The orders evaluated (the median order of each mode is snapped to them).
    n_segments : int
        k at most; fewer are used when a segment would hold less than 10 x
        the lags; None is returned below 4.  Segments should be several
        correlation times ``1 / (2 pi f zeta)`` of the slowest mode long
        (neighbouring replicates are then nearly independent): with shorter
        ones the jackknife underestimates the variance.
    segments : (sums, counts), optional
        The segments' lagged sums and pair counts
        (:func:`~oma.signal.correlation.segment_sums` of this record with these
        references), as many segments as :func:`jackknife_segments` gives and at
        least ``2 n_block_rows - 1`` lags; computed here when not given.

    Returns
    -------
    dict or None
        ``{'frequency_std', 'damping_std', 'found' (fraction of replicates
        that found the mode), 'n_segments'}`` (arrays over the modes), or None
        when the record is too short for 4 segments.
    """
    i = int(n_block_rows)
    max_lag = 2 * i - 1
    k = jackknife_segments(record.n_samples, i, n_segments)
    if k < 4 or modes.n_modes == 0:
        return None
    rows = resolve_ref_channels(record.channels, ref_channels)
    data = np.asarray(record.data, dtype=float)
    if not np.isfinite(np.sum(data)):
        check_finite(data, "record.data", fix="remove or interpolate the NaN samples first")
    # each segment's mean is removed in its sums (no demeaned copy of the record)
    if segments is None:
        sums, counts, _ = segment_sums(data, rows, max_lag, k)
    else:
        sums, counts = segments
        if sums.shape[0] != k or sums.shape[1] <= max_lag or sums.shape[3] != rows.size:
            raise ValueError(f"segments: sums of shape {sums.shape} do not fit {k} segments, "
                             f"{max_lag + 1} lags and {rows.size} references; pass "
                             "segment_sums(data, rows, max_lag, k) of this record")
        sums, counts = sums[:, :max_lag + 1], counts[:, :max_lag + 1]
    s_tot, c_tot = sums.sum(axis=0), counts.sum(axis=0)
    n_ch = record.n_channels
    rng = modes.meta.get("order_range") or []
    ords_avail = np.asarray(sorted(orders)) if orders is not None else None
    mode_orders = []
    for m in range(modes.n_modes):
        o = int(rng[m][1]) if m < len(rng) else int(ords_avail[-1] if ords_avail is not None
                                                     else 2 * modes.n_modes + 2)
        if ords_avail is not None:
            o = int(ords_avail[np.argmin(np.abs(ords_avail - o))])
        mode_orders.append(max(o, 2))
    n_max = min(max(mode_orders), (i - 1) * n_ch, i * rows.size)
    mode_orders = np.minimum(np.asarray(mode_orders), n_max)
    orders_needed = sorted(set(mode_orders.tolist()))
    f_rep = np.full((k, modes.n_modes), np.nan)
    z_rep = np.full((k, modes.n_modes), np.nan)
    fm, shp = modes.frequency_hz, modes.shapes

    def replicate(j):
        """Eigenpairs of segment j's replicate at each order a mode needs."""
        r = (s_tot - sums[j]) / (c_tot - counts[j])[:, None, None]
        h = block_hankel_from_lags(np.ascontiguousarray(r), i, i, 1)
        u = _leading_left_vectors(h, n_max)
        q_, r_ = np.linalg.qr(u[:-n_ch], mode="reduced")
        mm = q_.T @ u[n_ch:]
        out = {}
        for o in orders_needed:
            try:
                a = np.linalg.solve(r_[:o, :o], mm[:o, :o])
                out[o] = (u[:n_ch, :o],) + tuple(np.linalg.eig(a))
            except (np.linalg.LinAlgError, ValueError):
                continue
        return out

    # the replicates are independent: two threads from the main thread (oma._threads)
    reps = map_threads(replicate, range(k))
    for j, rep in enumerate(reps):
        for o, (c_o, mu, psi) in rep.items():
            keep = mu.imag > 1e-12
            lam = np.log(mu[keep]) * record.fs
            phi = c_o @ psi[:, keep]
            f = np.abs(lam) / (2 * np.pi)
            z = -lam.real / np.abs(lam)
            if f.size == 0:
                continue
            at = np.flatnonzero(mode_orders == o)
            num = np.abs(phi.conj().T @ shp[:, at]) ** 2
            den = np.sum(np.abs(phi) ** 2, axis=0)[:, None] * np.sum(np.abs(shp[:, at]) ** 2,
                                                                     axis=0)
            mac = np.where(den > 0, num / np.where(den > 0, den, 1), 0.0)
            for col, m in enumerate(at):
                df = np.abs(f - fm[m]) / fm[m]
                b = int(np.argmin(df + (1 - mac[:, col])))
                if df[b] <= 0.05 and mac[b, col] >= 0.8 and z[b] > 0:
                    f_rep[j, m], z_rep[j, m] = f[b], z[b]
    found = np.mean(np.isfinite(f_rep), axis=0)

    return {"frequency_std": jackknife_std(f_rep), "damping_std": jackknife_std(z_rep),
            "found": found,
            "n_segments": k}
