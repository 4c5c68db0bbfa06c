"""Eigensystem Realization Algorithm (Juang & Pappa 1985), with NExT for ambient records.

The Markov parameters are either the output correlations of an ambient
record (Natural Excitation Technique, James et al. 1993) or the samples of a
free decay.  Their block Hankel matrix H(0) is decomposed once,
``H(0) = U S V^T``; the realisation of order n is

    A_n = S_n^{-1/2} U_n^T H(1) V_n S_n^{-1/2},   C_n = (U_n S_n^{1/2})[:l]

so every order comes from the truncation of one SVD.  ERA/DC (data
correlations, Juang, Cooper & Wright 1988) decomposes R(0) = H(0) H(0)^T and
uses R(1) = H(1) H(0)^T instead, which averages noise further.

Each pole carries its EMAC (extended modal amplitude coherence, Pappa, Elliott &
Schenk 1993: the product of the output and input coherences between the
identified modal observability / controllability and their one-step
extrapolations from the first block) and its MPC.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_option, check_positive_int
from ..core import PoleSet, Record
from ..signal._kernels import block_hankel_from_lags
from ..signal.correlation import Correlation, correlation, resolve_ref_channels
from ._blas import single_blas_thread
from ._common import (check_orders, check_record, default_block_rows, feasible_orders,
                      make_poleset, poles_of_realisations)

__all__ = ["era"]


def _emac_coherence(identified: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Amplitude-and-phase coherence per column (rows are the components)."""
    a, b = predicted, identified
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(a) / np.abs(b)
        ratio = np.where(ratio > 1, 1 / ratio, ratio)
        ratio = np.nan_to_num(ratio)
        dphi = np.abs(np.angle(a * np.conj(b)))
    weight = np.clip(1 - dphi / (np.pi / 4), 0, 1)
    w = np.abs(b) ** 2
    den = w.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, np.sum(ratio * weight * w, axis=0) / den, 0.0)


@single_blas_thread()
def era(record: Record | Correlation, *, orders=range(2, 121, 2), n_block_rows: int | None = None,
        n_block_cols: int | None = None, ref_channels=None, markov: str = "correlation",
        data_correlation: bool = False, progress=None) -> PoleSet:
    """ERA poles for a range of model orders from one SVD.

    Parameters
    ----------
    record : Record or Correlation
        Ambient record (NExT correlations are computed), a free decay (with
        ``markov='free_decay'``) or correlations already computed.
    orders : int or sequence of int
        Model orders; default 2, 4, ..., 120.
    n_block_rows, n_block_cols : int, optional
        Block rows p and columns q of the Hankel matrix; defaults
        ``max(ceil((max(orders) + 2) / n_channels), 10)`` rows and enough
        columns for the orders (``q * n_refs >= max(orders) + 2``, and
        ``q >= p``).
    ref_channels : sequence of str or int, optional
        Reference channels of the correlations (NExT); default all.
    markov : {'correlation', 'free_decay'}
        Markov parameters: the correlations from lag 1 (ambient), or the
        record samples themselves from the first one (a free decay, one
        'input').
    data_correlation : bool
        ERA/DC: realise from R(0) = H(0) H(0)^T and R(1) = H(1) H(0)^T.
    progress : callable(done, total), optional

    Returns
    -------
    PoleSet
        Method 'era' (or 'era-dc'), indicators ``'emac'`` (in [0, 1]; output
        EMAC only for ERA/DC), ``'emac_output'``, ``'emac_input'`` and ``'mpc'``.
    """
    check_option(markov, ("correlation", "free_decay"), "markov")
    orders = check_orders(orders)
    requested = orders
    n_max = int(orders[-1])
    if isinstance(record, Correlation):
        if markov != "correlation":
            raise ValueError("markov='free_decay' needs a Record, not a Correlation")
        channels, fs = record.channels, record.fs
    else:
        check_record(record)
        channels, fs = record.channels, record.fs
    n_ch = len(channels)
    if markov == "correlation":
        if isinstance(record, Correlation):
            n_refs = len(record.ref_channels)
        else:
            n_refs = resolve_ref_channels(channels, ref_channels).size
    else:
        n_refs = 1
    p = (default_block_rows(n_max, n_ch, n_ch) if n_block_rows is None
         else check_positive_int(n_block_rows, "n_block_rows", minimum=2))
    q = (max(int(np.ceil((n_max + 2) / n_refs)), p) if n_block_cols is None
         else check_positive_int(n_block_cols, "n_block_cols", minimum=2))
    shift = 1 if markov == "correlation" else 0
    max_lag = shift + p + q - 1          # H(1) needs one more lag
    if markov == "correlation":
        if isinstance(record, Correlation):
            corr = record
            if corr.max_lag < max_lag:
                raise ValueError(f"the correlation has lags up to {corr.max_lag}; ERA with "
                                 f"{p} x {q} blocks needs {max_lag}; compute more lags or use "
                                 "fewer block rows/columns")
        else:
            if record.n_samples < 10 * max_lag:
                raise ValueError(f"the record has {record.n_samples} samples; ERA with {p} x {q} "
                                 f"blocks needs lags up to {max_lag} and at least "
                                 f"{10 * max_lag} samples; use a longer record, fewer block "
                                 "rows/columns or lower orders")
            corr = correlation(record, max_lag=max_lag, ref_channels=ref_channels)
        markov_values = corr.values
        meta_refs = list(corr.ref_channels)
        positions, directions = corr.positions, corr.directions
    else:
        if record.n_samples < max_lag + 1:
            raise ValueError(f"the free decay has {record.n_samples} samples; ERA with {p} x {q} "
                             f"blocks needs {max_lag + 1}; use fewer block rows/columns "
                             "(n_block_rows, n_block_cols) or lower orders")
        markov_values = np.ascontiguousarray(record.data.T[:, :, None])
        meta_refs = []
        positions, directions = record.positions, record.directions
    mv = np.ascontiguousarray(markov_values[:max_lag + 1], dtype=np.float64)
    h0 = block_hankel_from_lags(mv, p, q, shift)
    h1 = block_hankel_from_lags(mv, p, q, shift + 1)
    if data_correlation:
        r0 = h0 @ h0.T
        r1 = h1 @ h0.T
        u, s, vt = np.linalg.svd(r0)
        v = vt.T
        what = "data-correlation matrix R(0)"
        orders, note = feasible_orders(orders, r0.shape[0], r0.shape[1],
                                       np.sqrt(np.maximum(s, 0)), what)
        n_max = int(orders[-1])
        g = u.T @ r1 @ v
    else:
        u, s, vt = np.linalg.svd(h0, full_matrices=False)
        v = vt.T
        what = "block Hankel matrix H(0)"
        orders, note = feasible_orders(orders, h0.shape[0], h0.shape[1], s, what)
        n_max = int(orders[-1])
        g = u[:, :n_max].T @ h1 @ v[:, :n_max]
    sq = np.sqrt(s[:n_max])

    def realise(n):
        a = g[:n, :n] / sq[:n, None] / sq[None, :n]
        c = u[:n_ch, :n] * sq[:n]
        return a, c

    def extra(n, a, c, mu, psi, keep):
        # modal observability (p block rows) and controllability (first / last block)
        obs = (u[:, :n] * sq[:n]) @ psi
        first, last = obs[:n_ch], obs[(p - 1) * n_ch:p * n_ch]
        oe = _emac_coherence(last, first * mu[None, :] ** (p - 1))
        if data_correlation:
            ie = np.ones_like(oe)
        else:
            try:
                ctrl = np.linalg.solve(psi, (v[:, :n] * sq[:n]).T)
            except np.linalg.LinAlgError:
                ctrl = np.linalg.lstsq(psi, (v[:, :n] * sq[:n]).T, rcond=None)[0]
            r = ctrl.shape[1] // q
            c_first, c_last = ctrl[:, :r].T, ctrl[:, (q - 1) * r:].T
            ie = _emac_coherence(c_last, c_first * mu[None, :] ** (q - 1))
        return {"emac": (oe * ie)[keep], "emac_output": oe[keep], "emac_input": ie[keep]}

    lam, shapes, ords, ind = poles_of_realisations(realise, orders, fs, progress=progress,
                                                   extra=extra)
    meta = {"n_block_rows": p, "n_block_cols": q, "markov": markov, "ref_channels": meta_refs,
            "fs": fs, "singular_values": s[:n_max + 10].tolist(),
            "orders_requested": requested.tolist(), "orders_used": orders.tolist(),
            "orders_note": note,
            "positions": np.asarray(positions).tolist(), "directions": list(directions)}
    return make_poleset(lam, shapes, ords, ind, channels, "era-dc" if data_correlation else "era",
                        meta)
