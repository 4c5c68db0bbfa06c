"""Observer/Kalman filter identification (OKID) followed by ERA, for records with a measured input.

OKID (Juang, Phan, Horta & Longman 1993) fits the observer form of the
discrete state-space model

    x[k+1] = (A + G C) x[k] + [B + G D, -G] v[k],   v[k] = [u[k]; y[k]]

whose Markov parameters decay fast (the observer gain G places its poles
near the origin), so that

    y[k] = D u[k] + sum_{j=1..p} Ybar_j v[k - j]

holds with ``p`` lags.  ``[D, Ybar_1, ..., Ybar_p]`` comes from one linear
least-squares problem (normal equations accumulated over blocks of samples);
writing ``Ybar_j = [Y1_j, Y2_j]`` (input and output columns), the Markov
parameters of the system are recovered as

    Y_0 = D,   Y_k = Y1_k + sum_{i=1..min(k, p)} Y2_i Y_{k-i}

(``Y1_k = 0`` for k > p).  They are the impulse response ``C A^{k-1} B``, so
ERA on them (:func:`oma.identify.era`, one SVD for every model order) gives
the poles; stabilisation, automatic selection and the quality classes are
those of the output-only methods.  Uncertainty: a delete-one-segment
jackknife (8 segments): the normal equations of one segment are taken out,
the Markov parameters and the ERA poles at each mode's median order
recomputed, and the spread of the replicates combined in quadrature with the
spread over model orders (as :mod:`oma.identify.uncertainty`).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive_int
from ..core import PoleSet, Record
from ..signal.correlation import Correlation
from ._blas import single_blas_thread
from ._common import check_orders, check_record, default_block_rows

__all__ = ["okid_markov", "okid_era", "run_okid"]


def _split(record: Record, inputs):
    if inputs is None:
        raise ValueError("okid-era needs inputs=[...]: the names of the channels that hold "
                         f"the measured input (ground motion or force); channels are "
                         f"{list(record.channels)}")
    if isinstance(inputs, str):
        inputs = [c.strip() for c in inputs.split(",") if c.strip()]
    inputs = list(inputs)
    missing = [c for c in inputs if c not in record.channels]
    if missing:
        raise ValueError(f"inputs={inputs}: {missing} not channel(s) of the record; channels "
                         f"are {list(record.channels)}")
    if len(set(inputs)) != len(inputs):
        raise ValueError(f"inputs={inputs} repeats a channel")
    outputs = [c for c in record.channels if c not in inputs]
    if not inputs or not outputs:
        raise ValueError(f"inputs={inputs}: give at least one input channel and leave at "
                         "least one output channel")
    return inputs, outputs


def _normal_equations(u: np.ndarray, y: np.ndarray, p: int, edges, block: int = 4096):
    """Per segment: (Phi^T Phi, Phi^T Y) of the OKID regression, rows k = p .. n-1."""
    r, l_ = u.shape[0], y.shape[0]
    v = np.vstack([u, y])
    width = r + p * (r + l_)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        a = max(a, p)
        g = np.zeros((width, width))
        h = np.zeros((width, l_))
        for s in range(a, b, block):
            e = min(b, s + block)
            rows = [u[:, s:e]]
            for j in range(1, p + 1):
                rows.append(v[:, s - j:e - j])
            phi = np.vstack(rows).T                     # (m, width)
            g += phi.T @ phi
            h += phi.T @ y[:, s:e].T
        out.append((g, h))
    return out


def _markov_from_observer(theta: np.ndarray, r: int, l_: int, p: int, n_markov: int):
    """System Markov parameters Y_0 .. Y_{n_markov-1}, shape (n_markov, l, r)."""
    coef = theta.T                                       # (l, width)
    d = coef[:, :r]
    y1 = np.zeros((p + 1, l_, r))
    y2 = np.zeros((p + 1, l_, l_))
    for j in range(1, p + 1):
        blk = coef[:, r + (j - 1) * (r + l_): r + j * (r + l_)]
        y1[j], y2[j] = blk[:, :r], blk[:, r:]
    out = np.zeros((n_markov, l_, r))
    out[0] = d
    for k in range(1, n_markov):
        acc = y1[k].copy() if k <= p else np.zeros((l_, r))
        for i in range(1, min(k, p) + 1):
            acc += y2[i] @ out[k - i]
        out[k] = acc
    return out


def _solve(g, h):
    # ridge of 1e-10 x the mean diagonal keeps a rank-deficient regression solvable
    lam = 1e-10 * np.trace(g) / g.shape[0]
    try:
        return np.linalg.solve(g + lam * np.eye(g.shape[0]), h)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(g, h, rcond=None)[0]


def okid_markov(record: Record, inputs, *, n_observer: int | None = None,
                n_markov: int = 200) -> Correlation:
    """Markov parameters (impulse response) of a record with measured inputs, by OKID.

    Parameters
    ----------
    record : Record
        Inputs and outputs sampled together (e.g. ground acceleration and the
        structure's absolute accelerations).
    inputs : sequence of str
        Channels of the measured input(s); the others are the outputs.
    n_observer : int, optional
        Observer order p (lags of the regression); default 40.
    n_markov : int
        Number of Markov parameters returned (Y_0 .. Y_{n_markov-1}).

    Returns
    -------
    Correlation
        ``values[k] = Y_k`` (output unit per input unit), channels the
        outputs, ``ref_channels`` the inputs: the form :func:`oma.identify.era`
        takes (it starts from lag 1, so ``D = Y_0`` stays out of the Hankel matrix).
    """
    check_record(record, min_channels=2)
    ins, outs = _split(record, inputs)
    p = 40 if n_observer is None else check_positive_int(n_observer, "n_observer")
    n_markov = check_positive_int(n_markov, "n_markov", minimum=2)
    u = np.asarray(record.select(ins).data, dtype=float)
    y = np.asarray(record.select(outs).data, dtype=float)
    width = len(ins) + p * (len(ins) + len(outs))
    if record.n_samples - p < 5 * width:
        raise ValueError(f"the record has {record.n_samples} samples; OKID with "
                         f"n_observer={p} on {len(ins)} input(s) and {len(outs)} output(s) "
                         f"needs at least {5 * width + p}; use a longer record or a smaller "
                         "n_observer")
    (g, h), = _normal_equations(u, y, p, [0, record.n_samples])
    theta = _solve(g, h)
    mk = _markov_from_observer(theta, len(ins), len(outs), p, n_markov)
    sel = record.select(outs)
    return Correlation(mk, record.fs, tuple(outs), tuple(ins), record.n_samples, sel.positions,
                       sel.directions, {"kind": "okid markov parameters", "n_observer": p})


@single_blas_thread()
def okid_era(record: Record, inputs, *, orders=range(2, 121, 2), n_observer: int | None = None,
             n_block_rows: int | None = None, progress=None) -> PoleSet:
    """Poles over model orders by OKID then ERA (see the module docstring).

    Parameters
    ----------
    record : Record
    inputs : sequence of str
        Measured input channels.
    orders : int or sequence of int
        Model orders of ERA; default 2, 4, ..., 120.
    n_observer : int, optional
        Observer order p; default ``max(40, 2 * ceil(max(orders) / n_outputs))``.
    n_block_rows : int, optional
        ERA block rows; default as :func:`oma.identify.era`.
    progress : callable(done, total), optional

    Returns
    -------
    PoleSet
        Method 'okid-era', shapes at the output channels, ERA's indicators.
    """
    from .era import era

    orders = check_orders(orders)
    ins, outs = _split(record, inputs)
    n_max = int(orders[-1])
    p = (max(40, 2 * int(np.ceil(n_max / len(outs)))) if n_observer is None
         else check_positive_int(n_observer, "n_observer"))
    rows = (default_block_rows(n_max, len(outs), len(outs)) if n_block_rows is None
            else check_positive_int(n_block_rows, "n_block_rows", minimum=2))
    cols = max(int(np.ceil((n_max + 2) / len(ins))), rows)
    mk = okid_markov(record, ins, n_observer=p, n_markov=rows + cols + 2)
    poles = era(mk, orders=orders, n_block_rows=rows, n_block_cols=cols, progress=progress)
    meta = dict(poles.meta)
    meta.update(n_observer=p, inputs=list(ins), outputs=list(outs), n_samples=record.n_samples)
    return PoleSet(poles.poles, poles.shapes, poles.orders, poles.channels, "okid-era",
                   poles.indicators, meta)


def _jackknife(record, ins, outs, modes, p, rows, cols, k=8):
    """Delete-one-segment jackknife of the OKID-ERA modes (frequency, damping std)."""
    from .era import era

    n = record.n_samples
    width = len(ins) + p * (len(ins) + len(outs))
    k = min(k, (n - p) // (5 * width))
    if k < 4 or modes.n_modes == 0:
        return None
    u = np.asarray(record.select(ins).data, dtype=float)
    y = np.asarray(record.select(outs).data, dtype=float)
    edges = np.linspace(0, n, k + 1).astype(int)
    parts = _normal_equations(u, y, p, edges)
    g_tot = sum(g for g, _ in parts)
    h_tot = sum(h for _, h in parts)
    rng = modes.meta.get("order_range") or [[0, 2 * modes.n_modes + 2, 0]] * modes.n_modes
    mode_orders = sorted({max(2, int(o[1]) - int(o[1]) % 2) for o in rng})
    f_rep = np.full((k, modes.n_modes), np.nan)
    z_rep = np.full((k, modes.n_modes), np.nan)
    sel = record.select(outs)
    for j, (g, h) in enumerate(parts):
        theta = _solve(g_tot - g, h_tot - h)
        mk = _markov_from_observer(theta, len(ins), len(outs), p, rows + cols + 2)
        corr = Correlation(mk, record.fs, tuple(outs), tuple(ins), n, sel.positions,
                           sel.directions)
        ps = era(corr, orders=mode_orders, n_block_rows=rows, n_block_cols=cols)
        for m in range(modes.n_modes):
            o = max(2, int(rng[m][1]) - int(rng[m][1]) % 2)
            at = np.flatnonzero(ps.orders == o)
            if at.size == 0:
                continue
            phi = ps.shapes[:, at]
            s = modes.shapes[:, m]
            num = np.abs(phi.conj().T @ s) ** 2
            den = np.sum(np.abs(phi) ** 2, axis=0) * np.vdot(s, s).real
            mac = np.where(den > 0, num / np.where(den > 0, den, 1), 0.0)
            df = np.abs(ps.frequency_hz[at] / modes.frequency_hz[m] - 1)
            b = int(np.argmin(df + 1 - mac))
            if df[b] <= 0.05 and mac[b] >= 0.8:
                f_rep[j, m] = ps.frequency_hz[at][b]
                z_rep[j, m] = ps.damping_ratio[at][b]

    from .uncertainty import jackknife_std

    return {"frequency_std": jackknife_std(f_rep), "damping_std": jackknife_std(z_rep),
            "found": np.mean(np.isfinite(f_rep), axis=0), "n_segments": k}


def run_okid(record: Record, *, inputs=None, orders=range(2, 121, 2), freq_range=None,
             frequencies=None, n_block_rows=None, n_observer=None, stabilization_options=None,
             selection_options=None, progress=None, decimation="auto", **unused):
    """``identify(record, method='okid-era', inputs=[...])``: ``(ModalSet, stabilised PoleSet)``."""
    from .auto import _clean, _quality_from_jackknife, decimation_factor
    from .clustering import select_modes
    from .stabilization import stabilization

    if unused:
        raise TypeError(f"okid-era does not take {sorted(unused)}; its options are inputs, "
                        "orders, n_observer, n_block_rows, freq_range, frequencies, decimation")
    check_record(record, min_channels=2)
    ins, outs = _split(record, inputs)
    rec, cleaning = _clean(record, 2)
    lost = [c for c in ins if c not in rec.channels]
    if lost:
        raise ValueError(f"input channel(s) {lost} are unusable ("
                         + "; ".join(cleaning["excluded_channels"][c] for c in lost)
                         + "); OKID needs the measured input")
    outs = [c for c in outs if c in rec.channels]
    if freq_range is not None:
        from .._validation import check_range

        freq_range = check_range(freq_range, "freq_range", low=0.0)
    q = decimation_factor(rec.fs, freq_range, decimation)
    if q > 1:
        from ..signal.decimation import decimate_fft

        rec = decimate_fft(rec, q)
    orders_arr = check_orders(orders)
    poles = okid_era(rec, ins, orders=orders_arr, n_observer=n_observer,
                     n_block_rows=n_block_rows, progress=progress)
    stab = stabilization(poles, freq_range=freq_range, **(stabilization_options or {}))
    modes = select_modes(stab, frequencies=frequencies, **(selection_options or {}))
    if modes.n_modes == 0:
        raise ValueError(f"okid-era: no stable physical mode found in {record.duration:g} s of "
                         f"{len(outs)} output(s); use a longer record, higher orders, another "
                         "freq_range, or frequencies=[...]")
    jk = _jackknife(rec, ins, outs, modes, int(poles.meta["n_observer"]),
                    int(poles.meta["n_block_rows"]), int(poles.meta["n_block_cols"]))
    modes = _quality_from_jackknife(modes, jk, "OKID-ERA replicates at each mode's median order")
    meta = dict(modes.meta)
    meta.update(record=dict(record.meta).get("name", ""), inputs=list(ins), outputs=list(outs),
                n_observer=int(poles.meta["n_observer"]),
                method_options={"orders": orders_arr.tolist(),
                                "freq_range": None if freq_range is None else list(freq_range),
                                "decimation": int(q), "inputs": list(ins)},
                excluded_channels=dict(cleaning["excluded_channels"]),
                spikes={k: list(v) for k, v in cleaning["spikes"].items()},
                detrended=list(cleaning["detrended"]))
    sel = rec.select(outs)
    return modes.with_(meta=meta, positions=sel.positions, directions=sel.directions), stab
