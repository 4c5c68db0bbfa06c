"""Automatic selection of physical modes from a stabilised PoleSet.

1. Keep the stable, admissible poles (``stabilization``).
2. Cluster them hierarchically (complete linkage) on the distance
   ``d = max(|f_a - f_b| / max(f_a, f_b) / freq_tol, (1 - MAC_ab) / (1 - min_mac))``,
   cut at 1: inside a cluster every pair is within ``freq_tol`` in frequency
   and above ``min_mac`` in MAC.
3. Keep one pole per model order in each cluster (the closest to the
   cluster's median frequency), merge clusters whose medians are within
   ``freq_tol`` with MAC above ``min_mac``.  A cluster with at least
   ``min_poles`` poles (default: a quarter of the orders evaluated, at least
   3) is a mode of quality ``'certain'``; one with fewer, but at least
   ``min_poles_uncertain`` (default half of ``min_poles``, at least 5), in at
   least 60 % of the orders between its lowest and highest, and with a shape of
   MPC 0.5 or more, is reported as ``'uncertain'`` (only some orders find it)
   instead of being dropped silently; other clusters are dropped.  A cluster of
   poles stable in frequency and shape whose damping jumps from order to order (a
   lightly damped mode of a short record), with ``min_poles`` poles or more, is an
   'uncertain' mode too.
4. Per mode: median frequency and damping, their robust standard deviations
   over the poles (1.4826 x MAD: the spread over model orders), the number of
   poles, the range of orders that found it, and the shape of the cluster's
   medoid (the pole with the highest mean MAC to the others, normalised to a
   largest component of +1), with its MPC and MPD.  A shape of MPC below 0.5 makes the mode
   ``'suspect'``.

A manual override (``frequencies=[...]``) picks, for each requested frequency,
the cluster (or stable pole) nearest to it within ``search_tol``; each cluster
and pole is used once at most (two requested frequencies never return the
same pole).
"""

from __future__ import annotations


import numpy as np

from .._stats import median, nanmedian, unique
from .._validation import check_fraction, check_positive
from ..core import ModalSet, PoleSet
from ..modal.criteria import mpc as _mpc
from ..modal.criteria import mpd as _mpd
from ._common import normalise_shapes, warn_user
from .stabilization import STABLE, stabilization

__all__ = ["select_modes", "cluster_poles", "complete_linkage_labels"]


def _median(x) -> float:
    """``np.median`` of a small 1-d array (the same value), without its overhead (the
    selection takes hundreds of medians of a few dozen poles)."""
    x = np.sort(np.asarray(x, dtype=float).ravel())
    n = x.size
    if n == 0:
        return float("nan")
    m = n // 2
    return float(x[m]) if n % 2 else float((x[m - 1] + x[m]) / 2)


def _mac_pairs(shapes: np.ndarray) -> np.ndarray:
    n = np.sum(np.abs(shapes) ** 2, axis=0)
    num = np.abs(shapes.conj().T @ shapes) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.outer(n, n) > 0, num / np.outer(n, n), 0.0)


def cluster_poles(poles: PoleSet, *, freq_tol: float = 0.01, min_mac: float = 0.9,
                  min_class: int = STABLE) -> np.ndarray:
    """Cluster labels (0, 1, ...) of the poles; -1 for poles not stable.

    Parameters
    ----------
    poles : PoleSet
        With the ``'stability'`` indicator of :func:`stabilization`.
    freq_tol : float
        Largest relative frequency spread inside a cluster.
    min_mac : float
        Smallest MAC between any two poles of a cluster.
    min_class : int
        Poles of this stability class or above are clustered (default
        ``STABLE``; ``STABLE_FREQUENCY`` adds the poles stable in frequency only).

    Returns
    -------
    ndarray of int, shape (n_poles,)
    """
    if "stability" not in poles.indicators:
        raise ValueError("poles have no 'stability' indicator; call stabilization(poles) first")
    stable = np.flatnonzero((poles.indicators["stability"] >= min_class)
                            & np.asarray(poles.indicators.get("admissible", True), dtype=bool))
    labels = np.full(len(poles), -1, dtype=np.int64)
    if stable.size == 0:
        return labels
    if stable.size == 1:
        labels[stable] = 0
        return labels
    f = poles.frequency_hz[stable]
    # complete linkage never joins poles more than freq_tol apart: cluster each run of
    # poles whose neighbours in frequency lie within freq_tol on its own (the same labels,
    # a fraction of the pairs)
    by_f = np.argsort(f, kind="stable")
    fs_ = f[by_f]
    gap = np.abs(np.diff(fs_)) / np.maximum(np.maximum(fs_[1:], fs_[:-1]), 1e-300) > freq_tol
    cuts = np.flatnonzero(gap) + 1
    sub = np.full(stable.size, -1, dtype=np.int64)
    base = 0
    for run in np.split(by_f, cuts):
        run = np.sort(run)                      # record order inside a run (tie breaks)
        if run.size == 1:
            sub[run] = base
            base += 1
            continue
        fr = f[run]
        df = np.abs(fr[:, None] - fr[None, :]) / np.maximum(fr[:, None], fr[None, :])
        mac = _mac_pairs(poles.shapes[:, stable[run]])
        d = np.maximum(df / freq_tol, (1 - mac) / max(1 - min_mac, 1e-9))
        np.fill_diagonal(d, 0.0)
        d = 0.5 * (d + d.T)
        lab = complete_linkage_labels(d, 1.0)
        sub[run] = lab + base
        base += int(lab.max()) + 1
    # numbered by each cluster's first member, as one complete linkage of all the poles
    _, first = np.unique(sub, return_index=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(sub[np.sort(first)])] = np.arange(first.size)
    labels[stable] = rank[sub]
    return labels


def complete_linkage_labels(d: np.ndarray, t: float) -> np.ndarray:
    """Flat clusters of complete-linkage agglomeration cut at distance ``t``.

    The labels (0, 1, ...; numbered by each cluster's first member) of
    ``scipy.cluster.hierarchy.fcluster(linkage(squareform(d), 'complete'), t,
    'distance')``, without importing :mod:`scipy.cluster` (a third of a second
    of start-up): the two closest clusters are merged while their distance, the
    largest distance between their members, is at most ``t``.  Each row keeps
    its nearest cluster; after a merge only the rows whose nearest cluster was
    one of the two are searched again (a merged cluster is never nearer than
    its parts), so the cost is O(n^2) in the usual case.

    Parameters
    ----------
    d : ndarray, shape (n, n)
        Symmetric distances (NaN counts as infinitely far).
    t : float

    Returns
    -------
    ndarray of int, shape (n,)
    """
    d = np.array(d, dtype=float)
    n = d.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    d[~np.isfinite(d)] = np.inf
    np.fill_diagonal(d, np.inf)
    owner = np.arange(n)
    nn = np.argmin(d, axis=1)
    nd = d[np.arange(n), nn]
    while n > 1:
        i = int(np.argmin(nd))
        if not nd[i] <= t:
            break
        j = int(nn[i])
        if j < i:
            i, j = j, i
        row = np.maximum(d[i], d[j])
        row[i] = row[j] = np.inf
        d[i], d[:, i] = row, row
        d[j], d[:, j] = np.inf, np.inf
        nd[j] = np.inf
        owner[owner == j] = i
        stale = np.isfinite(nd) & ((nn == i) | (nn == j))
        stale[i] = True
        stale = np.flatnonzero(stale)
        nn[stale] = np.argmin(d[stale], axis=1)
        nd[stale] = d[stale, nn[stale]]
    _, labels = np.unique(owner, return_inverse=True)
    return labels.astype(np.int64)


def select_modes(poles: PoleSet, *, frequencies=None, freq_tol: float = 0.01,
                 min_mac: float = 0.9, min_poles: int | None = None,
                 min_poles_uncertain: int | None = None, search_tol: float = 0.05,
                 min_mpc: float = 0.0, frequency_stable: bool = True,
                 **stabilization_options) -> ModalSet:
    """Physical modes from the stable poles of a multi-order PoleSet.

    Parameters
    ----------
    poles : PoleSet
        Poles over orders; stabilised with the defaults (plus
        ``stabilization_options``) when it has no ``'stability'`` indicator.
    frequencies : sequence of float, optional
        Manual override: one mode per frequency (Hz), from the cluster or
        stable pole nearest to it within ``search_tol`` (relative).
    freq_tol : float
        Relative frequency tolerance of a cluster (0.01 = 1 %).
    min_mac : float
        Smallest MAC between poles of one cluster.
    min_poles : int, optional
        Fewest poles (distinct orders) a cluster needs to be a mode; default
        ``max(3, n_orders // 4)``.
    min_poles_uncertain : int, optional
        Clusters with at least this many poles but fewer than ``min_poles``
        are kept with quality ``'uncertain'`` (when present in 60 % of the
        orders of their span, MPC >= 0.5); default ``max(5, min_poles // 2)``.  Set it equal to ``min_poles`` to drop them.
    search_tol : float
        Relative search window of the manual override.
    min_mpc : float
        Drop modes whose shape has a smaller MPC (default 0: keep all).
    frequency_stable : bool
        Also report, as 'uncertain', clusters of poles stable in frequency and
        shape but not in damping (see the module docstring; default True).
    **stabilization_options
        Passed to :func:`stabilization` when it has to be run.

    Returns
    -------
    ModalSet
        Sorted by frequency, with ``frequency_std``, ``damping_std`` (spread
        over the poles of each cluster), ``n_poles``, ``mpc``, ``mpd`` and
        ``quality``; ``meta`` holds the criteria, and per mode the MPC
        (``meta['mpc']``), the model orders that found it
        (``meta['order_range']``, ``[lowest, median, highest]``) and the reason
        of its quality class (``meta['quality_reasons']``).
    """
    if not isinstance(poles, PoleSet):
        raise TypeError(f"poles must be a PoleSet, got {type(poles).__name__}")
    freq_tol = check_positive(freq_tol, "freq_tol")
    min_mac = check_fraction(min_mac, "min_mac", closed_right=True)
    search_tol = check_positive(search_tol, "search_tol")
    if "stability" not in poles.indicators or stabilization_options:
        poles = stabilization(poles, **stabilization_options)
    n_orders = unique(poles.orders).size
    if min_poles is None:
        min_poles = max(3, n_orders // 4)
    if min_poles_uncertain is None:
        min_poles_uncertain = max(5, min_poles // 2)
    min_poles_uncertain = min(int(min_poles_uncertain), int(min_poles))
    labels = cluster_poles(poles, freq_tol=freq_tol, min_mac=min_mac)
    f_all, z_all = poles.frequency_hz, poles.damping_ratio
    clusters = []
    for lab in unique(labels[labels >= 0]):
        idx = np.flatnonzero(labels == lab)
        # one pole per order: the nearest to the median frequency
        clusters.append(_one_per_order(idx, poles, _median(f_all[idx]), f_all))
    clusters = _merge(clusters, poles, freq_tol, min_mac)
    all_orders = unique(poles.orders)
    if frequencies is None:
        chosen = []
        for c in clusters:
            if c.size >= min_poles:
                chosen.append((c, ""))
                continue
            if c.size < min_poles_uncertain:
                continue
            lo, hi = poles.orders[c].min(), poles.orders[c].max()
            span = int(np.sum((all_orders >= lo) & (all_orders <= hi)))
            if c.size < 0.6 * span:
                continue        # sporadic: noise poles that happen to line up
            chosen.append((c, f"found by {c.size} model orders ({lo}..{hi}), fewer than "
                              f"{min_poles}"))
        if frequency_stable:
            chosen += _frequency_stable(poles, chosen, all_orders, freq_tol, min_mac,
                                        min_poles)
    else:
        chosen = _manual(np.atleast_1d(np.asarray(frequencies, dtype=float)), clusters, poles,
                         search_tol, min_poles, freq_tol, min_mac)
    modes = [_summarise(c, poles, why) for c, why in chosen]
    if frequencies is None:       # an uncertain cluster with a complex shape is noise
        modes = [m for m in modes if not (m[9] == "suspect" and m[10].startswith("found by"))]
    if min_mpc > 0:
        modes = [m for m in modes if m[5] >= min_mpc]
    meta = {"selection": {"freq_tol": freq_tol, "min_mac": min_mac, "min_poles": int(min_poles),
                          "frequencies": None if frequencies is None else
                          [float(v) for v in np.atleast_1d(frequencies)],
                          "min_poles_uncertain": int(min_poles_uncertain),
                          "n_orders": int(n_orders)},
            "stabilization": dict(poles.meta.get("stabilization", {}))}
    for k in ("n_block_rows", "n_block_cols", "ref_channels", "fs", "n_samples", "markov",
              "orders_requested", "orders_used", "orders_note"):
        if k in poles.meta:
            meta[k] = poles.meta[k]
    positions = poles.meta.get("positions")
    directions = poles.meta.get("directions")
    if not modes:
        return ModalSet(np.zeros(0), np.zeros(0), np.zeros((len(poles.channels), 0)),
                        poles.channels, positions, directions, method=poles.method,
                        meta={**meta, "mpc": [], "order_range": [], "quality_reasons": []})
    modes.sort(key=lambda m: m[0])
    f, z, fstd, zstd, npol, mp, shapes, md, orng, qual, why = zip(*modes)
    meta["mpc"] = [float(v) for v in mp]
    meta["order_range"] = [list(v) for v in orng]
    meta["quality_reasons"] = list(why)
    return ModalSet(np.array(f), np.array(z), np.stack(shapes, axis=1), poles.channels,
                    positions, directions, np.array(fstd), np.array(zstd), np.array(npol),
                    method=poles.method, meta=meta, mpc=np.array(mp), mpd=np.array(md),
                    quality=qual)


#: a frequency-stable cluster within this relative distance of a chosen mode, with its
#: shape, is a double of that mode
_DOUBLE_DF = 0.05


def _cross_mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC between every column of a and every column of b."""
    na = np.sum(np.abs(a) ** 2, axis=0)
    nb = np.sum(np.abs(b) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.abs(a.conj().T @ b) ** 2 / np.outer(na, nb)


def _frequency_stable(poles, chosen, all_orders, freq_tol, min_mac, min_poles):
    """Clusters of poles stable in frequency and shape but not in damping, as
    'uncertain' modes.

    A lightly damped mode in a short record (an impact test, a few dozen cycles) keeps
    its frequency and shape from order to order while its damping, poorly determined,
    jumps by more than the 5 % of the stabilisation: its poles are 'stable in
    frequency' only, and the clusters of stable poles miss it.  Such a cluster counts
    when it has at least ``min_poles`` poles (as a 'certain' mode), spans half of the
    order range or more and is present in 60 % of the orders of its span, its poles match their predecessors with the
    stabilisation's MAC (median), and it shares no pole and no frequency (within
    ``freq_tol``) with a mode already chosen, nor is it one's double (within 5 % with a
    median MAC of ``min_mac`` or more to its poles).
    """
    from .stabilization import STABLE_FREQUENCY

    f = poles.frequency_hz
    used = np.zeros(len(poles), dtype=bool)
    meds = []
    for c, _ in chosen:
        used[c] = True
        meds.append(_median(f[c]))
    chosen = list(chosen)
    # only poles away from the chosen modes are clustered (fewer pairs)
    cls = np.asarray(poles.indicators["stability"])
    free = (cls >= STABLE_FREQUENCY) & ~used
    for m in meds:
        free &= np.abs(f - m) > freq_tol * m
    if np.count_nonzero(free) < min_poles:
        return []
    labels = np.full(len(poles), -1, dtype=np.int64)
    sub = np.flatnonzero(free)
    labels[sub] = cluster_poles(poles.select(sub), freq_tol=freq_tol, min_mac=min_mac,
                                min_class=STABLE_FREQUENCY)
    mac_tol = float(poles.meta.get("stabilization", {}).get("mac_tol", 0.98))
    mac_prev = poles.indicators.get("mac_prev")
    out = []
    for lab in unique(labels[labels >= 0]):
        idx = np.flatnonzero(labels == lab)
        if used[idx].any():
            continue
        if idx.size < min_poles:     # one pole per order leaves too few
            continue
        c = _one_per_order(idx, poles, _median(f[idx]), f)
        if c.size < min_poles:
            continue
        med = _median(f[c])
        if any(abs(med - m) / max(med, m) <= freq_tol for m in meds):
            continue
        # a spurious double of a chosen mode nearby (the same shape a few % away)
        if any(abs(med - m) / max(med, m) <= _DOUBLE_DF and median(
                _cross_mac(poles.shapes[:, c], poles.shapes[:, cc])) >= min_mac
               for (cc, _), m in zip(chosen, meds)):
            continue
        lo, hi = poles.orders[c].min(), poles.orders[c].max()
        if hi - lo < 0.5 * (all_orders[-1] - all_orders[0]):
            continue        # a wide range of orders, not a noise mode of the highest ones
        span = int(np.sum((all_orders >= lo) & (all_orders <= hi)))
        if c.size < 0.6 * span:
            continue
        if mac_prev is not None and not nanmedian(mac_prev[c]) >= mac_tol:
            continue
        why = (f"found by {c.size} model orders ({lo}..{hi}) stable in frequency and shape, "
               "its damping not stable from order to order")
        out.append((c, why))
        chosen.append((c, why))
        meds.append(med)
    return out


def _one_per_order(idx, poles, med, f):
    """Of the poles ``idx``, the one nearest to ``med`` (Hz) at each order (the first on a
    tie), in increasing order; ``f``: ``poles.frequency_hz``."""
    idx = np.asarray(idx)
    o = poles.orders[idx]
    s = np.lexsort((np.abs(f[idx] - med), o))      # by order, then distance (stable)
    first = np.ones(s.size, dtype=bool)
    first[1:] = o[s[1:]] != o[s[:-1]]
    return idx[s[first]]


def _merge(clusters, poles, freq_tol, min_mac):
    """Merge neighbours in frequency (median within ``freq_tol``) whose shapes (at their
    highest orders) match with ``min_mac``, one pair at a time, until none is left."""
    if len(clusters) < 2:
        return clusters
    f = poles.frequency_hz
    ids = list(range(len(clusters)))
    by_id = dict(enumerate(clusters))
    med = {k: _median(f[c]) for k, c in by_id.items()}
    verdict: dict[tuple[int, int], bool] = {}     # pairs of unchanged clusters keep theirs

    def joins(a, b):
        key = (a, b)
        if key not in verdict:
            if abs(med[b] - med[a]) / med[b] > freq_tol:
                verdict[key] = False
            else:
                ca, cb = by_id[a], by_id[b]
                sa = poles.shapes[:, ca[np.argmax(poles.orders[ca])]]
                sb = poles.shapes[:, cb[np.argmax(poles.orders[cb])]]
                m = np.abs(np.vdot(sa, sb)) ** 2 / (np.vdot(sa, sa).real
                                                     * np.vdot(sb, sb).real)
                verdict[key] = bool(m >= min_mac)
        return verdict[key]

    changed = True
    while changed:
        changed = False
        ids.sort(key=lambda k: med[k])
        for a, b in zip(ids[:-1], ids[1:]):
            if joins(a, b):
                both = np.concatenate([by_id[a], by_id[b]])
                new = max(by_id) + 1
                by_id[new] = _one_per_order(both, poles, _median(f[both]), f)
                med[new] = _median(f[by_id[new]])
                ids = [k for k in ids if k not in (a, b)] + [new]
                changed = True
                break
    return [by_id[k] for k in ids]


def _manual(freqs, clusters, poles, search_tol, min_poles, freq_tol=0.01, min_mac=0.9):
    """One cluster (or admissible pole) per requested frequency, each used at most once.

    Requests are served nearest first: a cluster taken by a closer request is
    not offered again, nor is a cluster of the same mode (median within
    ``freq_tol`` and MAC above ``min_mac`` of a taken one), so two requested
    frequencies never return the same pole or the same mode.
    """
    f = poles.frequency_hz
    for target in freqs:
        if not np.isfinite(target) or target <= 0:
            raise ValueError(f"frequencies must be finite and > 0 Hz, got {target!r}")
    meds = np.array([median(f[c]) for c in clusters]) if clusters else np.zeros(0)
    # candidate (request, cluster) pairs, nearest first (well-populated ones break ties)
    pairs = []
    for t, target in enumerate(freqs):
        for c, med in enumerate(meds):
            d = abs(med - target) / target
            if d <= search_tol:
                pairs.append((d - 1e-4 * clusters[c].size, t, c))
    pairs.sort()
    def rep_shape(c):
        idx = clusters[c]
        return poles.shapes[:, idx[np.argmax(poles.orders[idx])]]

    def same_mode(a, b):
        if abs(meds[a] - meds[b]) / max(meds[a], meds[b]) > freq_tol:
            return False
        sa, sb = rep_shape(a), rep_shape(b)
        m = np.abs(np.vdot(sa, sb)) ** 2 / (np.vdot(sa, sa).real * np.vdot(sb, sb).real)
        return m >= min_mac

    taken_req, taken_cl = {}, set()
    for _, t, c in pairs:
        if t in taken_req or c in taken_cl or any(same_mode(c, o) for o in taken_cl):
            continue
        taken_req[t] = c
        taken_cl.add(c)
    used = np.zeros(len(poles), dtype=bool)
    taken_modes = []
    for c in taken_cl:
        used[clusters[c]] = True
        taken_modes.append((rep_shape(c), meds[c]))
    chosen = []
    for t, target in enumerate(freqs):
        if t in taken_req:
            c = clusters[taken_req[t]]
            chosen.append((c, "" if c.size >= min_poles else
                           f"found by {c.size} model orders, fewer than {min_poles}"))
            continue
        cand = np.flatnonzero(poles.indicators["admissible"] & ~used
                              & (np.abs(f - target) / target <= search_tol))
        # not a pole of a mode already returned (same frequency within freq_tol, MAC)
        for shape_t, f_t in taken_modes:
            if cand.size == 0:
                break
            sc = poles.shapes[:, cand]
            m = np.abs(sc.conj().T @ shape_t) ** 2 / (
                np.sum(np.abs(sc) ** 2, axis=0) * np.vdot(shape_t, shape_t).real)
            cand = cand[~((np.abs(f[cand] - f_t) / f_t <= freq_tol) & (m >= min_mac))]
        if cand.size == 0:
            others = [float(freqs[k]) for k, c in taken_req.items()
                      if abs(meds[c] - target) / target <= search_tol]
            extra = (f" (the cluster near it is taken by the nearer request "
                     f"{others[0]:g} Hz)" if others else "")
            warn_user(f"no stable cluster or free admissible pole within "
                          f"{100 * search_tol:g} % of {target:g} Hz{extra}; no mode is "
                          "returned for it (widen search_tol, raise the orders or check that "
                          "the mode is excited in this record)")
            continue
        warn_user(f"no stable cluster near {target:g} Hz; using the nearest admissible "
                      "pole(s), quality 'uncertain'")
        dist = np.abs(f[cand] - target)
        near = cand[dist <= dist.min() * 1.5 + 1e-12]
        # one pole per order
        keep = []
        for o in unique(poles.orders[near]):
            io = near[poles.orders[near] == o]
            keep.append(io[np.argmin(np.abs(f[io] - target))])
        near = np.array(keep)
        used[near] = True
        taken_modes.append((poles.shapes[:, near[0]], float(median(f[near]))))
        chosen.append((near, "no stable cluster: nearest admissible pole(s)"))
    if not chosen:
        raise ValueError(f"no admissible pole within {100 * search_tol:g} % of any of "
                         f"{[float(v) for v in freqs]} Hz; widen search_tol, raise the orders "
                         "or check that the modes are excited in this record")
    return chosen


def _robust_std(x: np.ndarray) -> float:
    """1.4826 x the median absolute deviation (a standard deviation robust to outliers)."""
    if x.size < 2:
        return float("nan")
    return float(1.4826 * median(np.abs(x - median(x))))


def _summarise(idx, poles, why=""):
    """(f, zeta, f_std, zeta_std, n_poles, mpc, shape, mpd, [lo, med, hi] orders, quality,
    reason) of one cluster of poles.

    The shape is that of the medoid of the upper half of the cluster's orders:
    the pole with the highest mean MAC to the others there (a pole of a noisy
    order does not speak for the mode; low orders may not yet separate close
    modes).
    """
    f = poles.frequency_hz[idx]
    z = poles.damping_ratio[idx]
    med = median(f)
    ords = poles.orders[idx]
    upper = idx[ords >= median(ords)]
    if upper.size > 2:
        mac = _mac_pairs(poles.shapes[:, upper])
        rep = upper[int(np.argmax(mac.mean(axis=1)))]
    else:
        top = idx[ords == ords.max()]
        rep = top[np.argmin(np.abs(poles.frequency_hz[top] - med))]
    shape = normalise_shapes(poles.shapes[:, [rep]])[:, 0]
    mp = float(_mpc(shape)[0])
    md = float(_mpd(shape)[0])
    quality = "uncertain" if why else "certain"
    if mp < 0.5:
        quality, why = "suspect", "; ".join(v for v in (why, f"complex shape (MPC {mp:.2f})")
                                            if v)
    return (float(med), float(median(z)), _robust_std(f), _robust_std(z), int(idx.size), mp,
            shape, md, [int(ords.min()), int(median(ords)), int(ords.max())], quality, why)
