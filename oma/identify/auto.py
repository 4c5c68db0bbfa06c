"""One call from a Record to a ModalSet: method, stabilisation, automatic selection."""

from __future__ import annotations

import numpy as np

from .._stats import unique
from .._validation import check_option, check_positive_int, check_range
from ..core import ModalSet, PoleSet, Record
from ._blas import single_blas_thread
from ._common import (DEFAULT_ORDERS, QUIET_ORDERS_ABOVE, check_orders, check_record,
                      default_block_rows, warn_user)
from .clustering import select_modes
from .era import era
from .fdd import efdd, fdd
from .ssi import ssi_cov, ssi_data
from .stabilization import stabilization

__all__ = ["identify", "identify_poles", "run_identification", "decimation_factor", "METHODS"]

METHODS = ("ssi-cov", "ssi-data", "era", "fdd", "efdd", "okid-era")
_POLE_METHODS = {"ssi-cov": ssi_cov, "ssi-data": ssi_data, "era": era}


def _check_band_energy(record: Record, freq_range) -> None:
    from ._common import welch_psd

    lo, hi = freq_range
    nyq = record.fs / 2
    if lo >= nyq:
        raise ValueError(f"freq_range=({lo:g}, {hi:g}) Hz starts above the Nyquist frequency "
                         f"{nyq:g} Hz; choose a band below {nyq:g} Hz")
    f, p = welch_psd(np.asarray(record.data, dtype=float), record.fs,
                     min(record.n_samples, 1024), detrend="constant")
    band = (f >= lo) & (f <= hi)
    tot = p.sum()
    if not band.any() or p[:, band].sum() <= 1e-8 * tot:
        raise ValueError(f"the band {lo:g} .. {hi:g} Hz holds no energy (less than 1e-8 of the "
                         "record's power); choose a band where the record vibrates")


def identify_poles(record, method: str = "ssi-cov", *, orders=range(2, 121, 2),
                   progress=None, **options) -> PoleSet:
    """Poles over model orders by a state-space method ('ssi-cov', 'ssi-data', 'era').

    ``options`` go to the method (``n_block_rows``, ``ref_channels``, ...).
    """
    check_option(method, tuple(_POLE_METHODS), "method")
    return _POLE_METHODS[method](record, orders=orders, progress=progress, **options)


def identify(record: Record, method: str = "ssi-cov", *, orders=range(2, 121, 2),
             freq_range=None, frequencies=None, n_block_rows: int | None = None,
             ref_channels=None, stabilization_options=None, selection_options=None,
             progress=None, decimation="auto", half_rate: bool = True,
             reference_orders="default", **method_options) -> ModalSet:
    """Identify the physical modes of a record in one call.

    For 'ssi-cov' (default), 'ssi-data', 'era' and 'okid-era': poles over
    ``orders``, :func:`stabilization` (df 1 %, dzeta 5 %, MAC 0.98, damping
    between 0.05 % and 20 %), then :func:`select_modes` (clusters of stable
    poles present at a quarter of the orders or more: quality 'certain';
    present at fewer, but consistently, or stable in frequency and shape over
    half the orders while the damping jumps: 'uncertain').  For 'fdd' and 'efdd':
    peak picking on the first singular value.

    The settings come from the record, so that the result does not hang on
    them: channels that are dead, flat or clipped are left out and isolated
    spikes replaced (a warning names them, with the sample index; see
    :func:`oma.identify.settings.clean_record`), a linear drift is removed;
    the block rows span two periods of the lowest frequency of interest
    (``freq_range[0]``, or 0.8 x the record's lowest spectral peak); orders
    beyond what the data allow are cut to the feasible range with a warning
    (``meta['orders_used']``, ``meta['orders_note']``).

    Reference orders (state-space methods, no ``frequencies``): the modes are
    decided on the stable poles of the reference orders (default 2, 4, ...,
    120, cut to what the data allow, with block rows for them), whatever
    ``orders`` is, so that they do not hang on it; a mode that only the
    orders asked find is added as 'uncertain', its reason naming those orders
    (``meta['settings']['reference']``).  ``orders`` sets the stabilisation
    diagram and can add modes, never remove one.  When the orders asked
    contain the reference orders (and need no other block rows) one
    decomposition serves both.  Heritage Court Tower, every setup at orders
    2:60, 2:120 and 2:200: the same 'certain' modes.
    ``reference_orders=None`` decides on ``orders`` alone.

    Half-rate pass (state-space methods, no ``freq_range``, ``frequencies``
    or ``n_block_rows`` given): the record is identified once more decimated
    by 2, with the same orders spent on the lower half band; a mode it finds
    'certain' that the full-rate pass lacks (a faint mode next to a strong
    one that the orders do not resolve at the full rate) is added as
    'uncertain', with the reason, rather than left out
    (``meta['settings']['zoom']``).  With ``reference_orders=None``, Heritage
    Court Tower setup 4 gets its 1.29 Hz mode at orders 2:60 from this pass.
    It is skipped when the orders leave
    room: 10 or more orders per mode found (``ZOOM_SPARE_ORDERS``; the reason
    is in ``meta['settings']['zoom']['skipped']``).  It costs about a third
    more time; ``half_rate=False`` never runs it.

    Uncertainty: ``frequency_std`` and ``damping_std`` combine a
    delete-one-segment jackknife over 8 segments of the record
    (:mod:`oma.identify.uncertainty`) with the spread of the mode's poles
    over the model orders; FDD / EFDD use the spread over 4 record quarters
    divided by 2.  ``quality`` is 'certain', 'uncertain' (few orders, found
    in fewer than 75 % of the jackknife segments, or a frequency std above
    1 %) or 'suspect' (complex shape, MPC < 0.5); ``meta['quality_reasons']``
    says why.  The damping has its own class, ``meta['damping_quality']``
    (the mode's, 'uncertain' when its std is half the damping or more; FDD's
    half-power damping is always 'suspect', see ``meta['damping_note']``).

    Parameters
    ----------
    record : Record
        Ambient acceleration record (channels x samples); for 'okid-era' the
        input channel(s) and the outputs.
    method : {'ssi-cov', 'ssi-data', 'era', 'fdd', 'efdd', 'okid-era'}
    orders : int or sequence of int
        Model orders of the state-space methods; default 2, 4, ..., 120.
    freq_range : (float, float), optional
        Band of interest, Hz: poles / peaks outside are dropped.  A band with
        no energy raises ValueError.
    frequencies : sequence of float, optional
        Manual override: one mode near each of these frequencies, Hz (each
        pole and mode used once at most).
    n_block_rows, ref_channels
        State-space method options (see :func:`ssi_cov`); default block rows
        from the lowest frequency of interest (see above), raised when the
        orders need more.  ``ref_channels='auto'`` (the default above 16
        channels for SSI-cov and SSI-data) takes the 8 channels of highest
        response (:func:`oma.identify.settings.select_ref_channels`), so that
        the cost grows linearly with the channels (measured on simulated decks
        of 24 channels: half the time, the same modes, frequencies within 0.1 %).
    stabilization_options, selection_options : dict, optional
        Passed to :func:`stabilization` / :func:`select_modes`.
    progress : callable(done, total), optional
        Progress over model orders.
    half_rate : bool
        Run the half-rate pass described above (default True; state-space
        methods without ``freq_range``, ``frequencies`` or ``n_block_rows``).
    reference_orders : 'default', sequence of int or None
        The orders whose stable poles decide the modes (see above): 'default'
        is 2, 4, ..., 120; None uses ``orders``.
    decimation : 'auto' or int
        State-space methods only: decimate the record by this factor first
        (spectral anti-alias filter, zero phase, flat to 0.8 x the new Nyquist
        frequency; :func:`oma.signal.decimation.decimate_fft`).  'auto'
        (default) decimates by ``q = floor(fs / (2.5 f_top))`` when q >= 2,
        with ``f_top`` the band's upper edge when a ``freq_range`` is given,
        else the frequency below which the record holds 99.9 % of its power
        above the noise floor (:func:`oma.identify.settings.record_band`):
        the model orders and block rows then go to the band that vibrates
        (a 200 Hz record with nothing above 40 Hz: q = 2).  1 never decimates.
    **method_options
        Other options of the method (e.g. ``nperseg`` for FDD; ``inputs``
        (channel names of the measured input) and ``n_observer`` for
        'okid-era').

    Returns
    -------
    ModalSet
        Sorted by frequency, with ``frequency_std``, ``damping_std``,
        ``n_poles``, ``mpc``, ``mpd``, ``quality``; ``meta['method_options']``
        records the call, ``meta['settings']`` the settings chosen (block rows
        and why, decimation and why, the record's band),
        ``meta['excluded_channels']``, ``meta['spikes']``, ``meta['detrended']``.

    Raises
    ------
    ValueError
        Bad input (see the methods), or no mode found.
    """
    return run_identification(record, method, orders=orders, freq_range=freq_range,
                              frequencies=frequencies, n_block_rows=n_block_rows,
                              ref_channels=ref_channels,
                              stabilization_options=stabilization_options,
                              selection_options=selection_options, progress=progress,
                              decimation=decimation, half_rate=half_rate,
                              reference_orders=reference_orders, **method_options)[0]


def _band_block_rows(record, method, orders, freq_range, ref_channels):
    """Default block rows for a band: the method's default, raised so that the 2i - 1
    correlation lags span a period of the band's lower edge (at most 4 x the default)."""
    from ..signal.correlation import resolve_ref_channels

    n_refs = (record.n_channels if ref_channels is None
              else resolve_ref_channels(record.channels, ref_channels).size)
    n_max = int(check_orders(orders)[-1])
    base = default_block_rows(n_max, n_refs if method != "era" else record.n_channels,
                              record.n_channels)
    want = int(np.ceil(record.fs / (2 * float(freq_range[0]))))
    return int(min(max(base, want), 4 * base))


def decimation_factor(fs: float, freq_range, decimation="auto") -> int:
    """Decimation factor for a band of interest (see :func:`identify`)."""
    if isinstance(decimation, str):
        check_option(decimation, ("auto",), "decimation")
        if freq_range is None:
            return 1
        return max(1, int(np.floor(fs / (2.5 * float(freq_range[1])) + 1e-9)))
    q = check_positive_int(decimation, "decimation")
    if freq_range is not None and fs / q / 2 <= float(freq_range[1]):
        raise ValueError(f"decimation={q} puts the Nyquist frequency at {fs / q / 2:g} Hz, not above "
                         f"the band's upper edge {float(freq_range[1]):g} Hz; use decimation <= "
                         f"{max(1, int(fs / (2.5 * float(freq_range[1]))))} or 'auto'")
    return q


def _state_space(record, method, orders, freq_range, frequencies, n_block_rows, ref_channels,
                 stabilization_options, selection_options, progress, decimation, band,
                 method_options, record_channels=(), half_rate=True,
                 reference_orders="default"):
    """The state-space path of :func:`run_identification` on a cleaned record."""
    from .settings import AUTO_REFS_ABOVE, block_rows_for, select_ref_channels

    orders_arr = check_orders(orders)
    if decimation == "auto" and freq_range is None:
        q = max(1, int(np.floor(record.fs / (2.5 * band["f_high"]) + 1e-9)))
        q_rule = (f"the record's energy lies below {band['f_high']:.3g} Hz"
                  if q > 1 else "energy up to near the Nyquist frequency")
    else:
        q = decimation_factor(record.fs, freq_range, decimation)
        q_rule = "the band of interest" if q > 1 else "not decimated"
    if q > 1:
        from ..signal.decimation import decimate_fft

        rec = decimate_fft(record, q)
    else:
        rec = record
    opts = dict(method_options)
    refs_rule = "given" if ref_channels is not None else "all channels"
    if ref_channels is not None and not isinstance(ref_channels, str):
        names = [c for c in ref_channels if isinstance(c, str)]
        lost = [c for c in names if c not in rec.channels and c in record_channels]
        if lost:
            ref_channels = [c for c in ref_channels if c not in lost]
            if not ref_channels:
                raise ValueError(f"ref_channels={names}: every reference channel was left out "
                                 "as unusable (see the warning); give other reference "
                                 "channels or ref_channels=None")
            warn_user(f"identify: reference channel(s) {lost} left out (unusable); "
                          f"references used: {list(ref_channels)}")
            refs_rule = "given, without the unusable ones"
    if isinstance(ref_channels, str) and ref_channels == "auto" or (
            ref_channels is None and method != "era" and rec.n_channels > AUTO_REFS_ABOVE):
        ref_channels = select_ref_channels(rec)
        refs_rule = (f"the {len(ref_channels)} channels of highest response "
                     f"({rec.n_channels} channels)")
    ref_arr = _reference_orders(reference_orders, orders_arr, frequencies)
    user_top = int(orders_arr[-1])
    ref_top = user_top if ref_arr is None else int(ref_arr[-1])
    rows_rule = "given"
    rows_user = rows_ref = n_block_rows
    if n_block_rows is None:
        # as settings.lowest_frequency_of_interest, from the band computed once
        if freq_range is not None and freq_range[0] > 0:
            f_low = float(freq_range[0])
        elif band["f_low_peak"] is not None:
            f_low = 0.8 * band["f_low_peak"]
        else:
            f_low = None
        from ..signal.correlation import resolve_ref_channels

        n_refs = resolve_ref_channels(rec.channels, ref_channels).size
        n_refs_rows = n_refs if method != "era" else rec.n_channels

        def rows_for(top):
            return block_rows_for(rec.fs, f_low, top, n_refs_rows, rec.n_channels,
                                  rec.n_samples)

        rows_ref, rows_rule = rows_for(max(ref_top, 2))
        rows_user = rows_ref if user_top <= ref_top else rows_for(user_top)[0]
        if rows_user != rows_ref:
            rows_rule += f"; {rows_user} for the orders asked (up to {user_top})"
    n_block_rows = rows_ref
    if ref_channels is not None:
        opts["ref_channels"] = ref_channels
    if rec.n_channels < 3 and frequencies is None:
        warn_user(f"{rec.n_channels} channel(s): the MAC criteria of the "
                      "stabilisation and the clustering cannot tell noise poles from modes "
                      "with so few shape components, and the automatic selection may keep "
                      "spurious modes; use 3 or more channels or give frequencies=[...]")

    shared = _shared_correlation(rec, method, max(rows_ref, rows_user), rows_ref,
                                 ref_channels)

    def poles_over(orders_, rows_, quiet_above=None):
        token = QUIET_ORDERS_ABOVE.set(quiet_above)
        try:
            return identify_poles(rec if shared is None else shared[0], method,
                                  orders=orders_, progress=progress,
                                  **{**opts, "n_block_rows": rows_})
        finally:
            QUIET_ORDERS_ABOVE.reset(token)

    if ref_arr is None:
        poles = poles_over(orders_arr, rows_ref)
        ref_poles = poles
    elif rows_user == rows_ref:      # one decomposition: both sets of orders from it
        both = poles_over(unique(np.concatenate((orders_arr, ref_arr))), rows_ref,
                          quiet_above=user_top)
        poles, ref_poles = _poles_at(both, orders_arr), _poles_at(both, ref_arr)
    else:
        poles = poles_over(orders_arr, rows_user)
        ref_poles = poles_over(ref_arr, rows_ref, quiet_above=0)
    ref_used = ref_poles.meta.get("orders_used", ref_arr.tolist() if ref_arr is not None
                                  else orders_arr.tolist())
    stab = stabilization(poles, freq_range=freq_range, **(stabilization_options or {}))
    ref_stab = stab if ref_poles is poles else stabilization(
        ref_poles, freq_range=freq_range, **(stabilization_options or {}))
    modes = select_modes(ref_stab, frequencies=frequencies, **(selection_options or {}))
    if modes.n_modes:
        modes = _with_uncertainty(rec, modes, rows_ref, ref_channels, ref_used,
                                  None if shared is None else shared[1])
    reference = None
    if ref_poles is not poles:
        modes, reference = _asked_orders_modes(rec, modes, stab, selection_options, rows_user,
                                               ref_channels, ref_used, orders_arr)
        # the orders asked, as the user sees them in the diagram; the reference's in settings
        reference["orders_note"] = ref_poles.meta.get("orders_note", "")
        modes = modes.with_(meta={**modes.meta, **{
            k: poles.meta[k] for k in ("orders_requested", "orders_used", "orders_note")
            if k in poles.meta}})
    zoom = None
    if (half_rate and isinstance(decimation, str) and freq_range is None
            and frequencies is None and rows_rule != "given"):
        top = int(max(poles.meta.get("orders_used") or orders_arr.tolist()))
        if modes.n_modes and top >= ZOOM_SPARE_ORDERS * modes.n_modes:
            zoom = {"skipped": f"orders up to {top} for {modes.n_modes} mode(s): at least "
                               f"{ZOOM_SPARE_ORDERS} orders per mode, enough to resolve a "
                               "faint mode at the full rate"}
        else:
            modes, zoom = _zoom_pass(rec, method, orders_arr, modes, f_low, ref_channels,
                                     opts, stabilization_options, selection_options)
    extra = {"decimation": int(q), "decimation_rule": q_rule, "fs_used": rec.fs,
             "n_block_rows": int(n_block_rows), "block_rows_rule": rows_rule,
             "ref_channels": None if ref_channels is None else list(ref_channels),
             "ref_channels_rule": refs_rule, "zoom": zoom, "reference": reference}
    return modes, stab, q, extra


def _reference_orders(reference_orders, orders_arr, frequencies):
    """The orders whose stable poles decide the modes (see :func:`identify`), or None when
    they are the orders asked (or the modes are picked by hand)."""
    if reference_orders is None or frequencies is not None:
        return None
    if isinstance(reference_orders, str):
        check_option(reference_orders, ("default",), "reference_orders")
        ref = check_orders(DEFAULT_ORDERS)
    else:
        ref = check_orders(reference_orders)
    return None if np.array_equal(ref, orders_arr) else ref


def _poles_at(poles: PoleSet, orders) -> PoleSet:
    """The poles of some of the orders of a PoleSet, with its meta for those orders."""
    orders = np.asarray(orders)
    keep = np.isin(poles.orders, orders)
    sub = poles.select(keep)
    meta = dict(poles.meta)
    used = [int(o) for o in meta.get("orders_used", orders.tolist()) if o in set(orders.tolist())]
    meta["orders_requested"] = [int(o) for o in orders]
    meta["orders_used"] = used
    if len(used) == orders.size:
        meta["orders_note"] = ""
    return PoleSet(sub.poles, sub.shapes, sub.orders, sub.channels, sub.method,
                   sub.indicators, meta)


def _asked_orders_modes(rec, modes, stab, selection_options, rows, ref_channels, ref_used,
                        orders_arr):
    """The modes of the reference orders, and as 'uncertain' those that only the orders
    asked find (same frequency within 2 %, or within 5 % with a MAC of 0.95 or more, is the
    same mode).  Returns ``(modes, summary)``."""
    asked = select_modes(stab, **(selection_options or {}))
    summary = {"orders": [int(ref_used[0]), int(ref_used[-1])] if ref_used else [],
               "rule": ("the modes come from the stable poles of the reference orders, so "
                        "that they do not hang on the orders asked; modes that only the "
                        "orders asked find are added as 'uncertain'"),
               "added_hz": []}
    new = [m for m in range(asked.n_modes) if not _same_mode(modes, asked, m)]
    if not new:
        return modes, summary
    added = asked.select(np.array(new))
    used = stab.meta.get("orders_used", orders_arr.tolist())
    added = _with_uncertainty(rec, added, rows, ref_channels, used)
    lo, hi = (int(ref_used[0]), int(ref_used[-1])) if ref_used else (0, 0)
    why = [f"found by the orders asked ({r[0]}..{r[2]}), not by the reference orders "
           f"{lo}..{hi}: it hangs on the model orders" for r in added.meta.get(
               "order_range", [[0, 0, 0]] * added.n_modes)]
    return _added_as_uncertain(modes, added, why, summary)


def _added_as_uncertain(modes, added, why, summary):
    """``modes`` with ``added`` ('uncertain' unless 'suspect', each reason led by ``why``),
    and ``summary`` with the frequencies added."""
    reasons = ["; ".join(v for v in (w, r) if v)
               for w, r in zip(why, added.meta.get("quality_reasons", [""] * added.n_modes))]
    quality = tuple("suspect" if q == "suspect" else "uncertain" for q in added.quality)
    added = added.with_(quality=quality, meta={**added.meta, "quality_reasons": reasons})
    summary["added_hz"] = [float(v) for v in added.frequency_hz]
    return _concat_modes(modes, added), summary


def _same_mode(modes, other, m) -> bool:
    """Whether mode ``m`` of ``other`` is one of ``modes`` (within 2 % in frequency, or 5 %
    with a MAC of 0.95 or more)."""
    if modes.n_modes == 0:
        return False
    fz = other.frequency_hz[m]
    df = np.abs(modes.frequency_hz / fz - 1)
    mac = modes.mac(other.shapes[:, [m]])[:, 0]
    return bool(np.any(df <= _ZOOM_SAME_DF) or np.any((df <= _ZOOM_NEAR_DF)
                                                      & (mac >= _ZOOM_SAME_MAC)))


#: the half-rate pass is skipped when the largest order used gives at least this many orders
#: per mode found (each mode takes 2; the rest model the noise): a faint mode of the lower
#: half band then has room to emerge at the full rate
ZOOM_SPARE_ORDERS = 10

#: a mode of the half-rate pass is the same as one of the full-rate pass when within 2 %
#: in frequency, or within 5 % with a MAC of 0.95 or more
_ZOOM_SAME_DF, _ZOOM_NEAR_DF, _ZOOM_SAME_MAC = 0.02, 0.05, 0.95


def _zoom_pass(rec, method, orders_arr, modes, f_low, ref_channels, opts,
               stabilization_options, selection_options):
    """Modes of the lower half band that the orders cannot resolve at the full rate.

    With the same model orders, a record decimated by 2 spends them on half the
    band: a faint mode next to a strong one, which at the full rate emerges only
    at the highest orders (or above them), forms a stable cluster there.  The
    record is decimated by 2, identified over ``(0, fs_half / 2.5)`` with the
    same orders, method (SSI-cov for SSI-data) and criteria (block rows from the same lowest
    frequency), and each 'certain' mode of that pass that no mode of the
    full-rate pass matches (frequency within 2 %, or 5 % with MAC >= 0.95) is
    added as 'uncertain' (only some settings find it), with its jackknife
    uncertainty.  Returns ``(modes, summary dict or None)``.
    """
    from ..signal.correlation import resolve_ref_channels
    from ..signal.decimation import decimate_fft
    from .settings import block_rows_for

    if rec.n_samples < 400 or rec.n_channels < 2:
        return modes, None
    try:
        rz = decimate_fft(rec, 2)
        n_refs = resolve_ref_channels(rz.channels, ref_channels).size
        rows, _ = block_rows_for(rz.fs, f_low, int(orders_arr[-1]),
                                 n_refs if method != "era" else rz.n_channels,
                                 rz.n_channels, rz.n_samples)
        edge = rz.fs / 2.5
        # SSI-data's projection costs several times SSI-cov's decomposition of the same
        # data; the half-rate pass of SSI-data is SSI-cov (as its jackknife replicates)
        zmethod = "ssi-cov" if method == "ssi-data" else method
        zopts = {k: v for k, v in opts.items() if zmethod == method or k in (
            "ref_channels",)}
        poles = identify_poles(rz, zmethod, orders=orders_arr,
                               **{**zopts, "n_block_rows": rows})
        stab = stabilization(poles, **{**(stabilization_options or {}),
                                       "freq_range": (0.0, edge)})
        # only its 'certain' modes are used: no frequency-stable fallback there
        found = select_modes(stab, **{**(selection_options or {}), "frequency_stable": False})
    except ValueError:      # too short or infeasible at the half rate: nothing to add
        return modes, None
    summary = {"fs": float(rz.fs), "band_hz": [0.0, float(edge)], "n_block_rows": int(rows),
               "method": zmethod, "added_hz": []}
    new = []
    for m in range(found.n_modes):
        fz = found.frequency_hz[m]
        if found.quality[m] != "certain" or fz >= edge:
            continue
        if _same_mode(modes, found, m):
            continue
        new.append(m)
    if not new:
        return modes, summary
    added = found.select(np.array(new))
    added = _with_uncertainty(rz, added, rows, ref_channels,
                              poles.meta.get("orders_used", orders_arr.tolist()))
    rng = added.meta.get("order_range", [])
    why = [f"found only with the record decimated to {rz.fs:g} Hz (the same orders over "
           f"0..{edge:.3g} Hz, orders {r[0]}..{r[2]}); the orders at {rec.fs:g} Hz do not "
           "resolve it: raise the orders to confirm" for r in rng]
    return _added_as_uncertain(modes, added, why, summary)


def _concat_modes(a: ModalSet, b: ModalSet) -> ModalSet:
    """The modes of ``a`` and ``b`` (same channels) sorted by frequency; ``a``'s meta, with
    the per-mode lists of both."""
    from ..core.modal_set import PER_MODE_META

    if a.n_modes == 0:
        meta = dict(b.meta)
    else:
        meta = dict(a.meta)
        for k in PER_MODE_META:
            va, vb = a.meta.get(k), b.meta.get(k)
            if va is None and vb is None:
                continue
            va = list(va) if isinstance(va, (list, tuple)) and len(va) == a.n_modes \
                else [None] * a.n_modes
            vb = list(vb) if isinstance(vb, (list, tuple)) and len(vb) == b.n_modes \
                else [None] * b.n_modes
            meta[k] = va + vb
    both = ModalSet(np.concatenate([a.frequency_hz, b.frequency_hz]),
                    np.concatenate([a.damping_ratio, b.damping_ratio]),
                    np.concatenate([a.shapes, b.shapes], axis=1), a.channels, a.positions,
                    a.directions, np.concatenate([a.frequency_std, b.frequency_std]),
                    np.concatenate([a.damping_std, b.damping_std]),
                    np.concatenate([a.n_poles, b.n_poles]), method=a.method, meta=meta,
                    mpc=np.concatenate([a.mpc, b.mpc]), mpd=np.concatenate([a.mpd, b.mpd]),
                    quality=tuple(a.quality) + tuple(b.quality))
    return both.select(np.argsort(both.frequency_hz, kind="stable"))


def _shared_correlation(rec, method, rows_top, rows_jack, ref_channels):
    """One pass over the samples for SSI-cov and its jackknife: ``(Correlation, (sums,
    counts))`` from the sums of the jackknife's segments (the record's correlations to
    rounding, :func:`~oma.signal.correlation.sums_from_segments`), or None when the
    method is not SSI-cov or the record is too short for a jackknife."""
    from .uncertainty import jackknife_segments

    if method != "ssi-cov":
        return None
    k = jackknife_segments(rec.n_samples, rows_jack)
    max_lag = 2 * int(rows_top) - 1
    if k < 4 or rec.n_samples // k <= max_lag:
        return None
    from ..signal.correlation import correlation_with_segments

    corr, sums, counts = correlation_with_segments(rec, max_lag=max_lag, k=k,
                                                   ref_channels=ref_channels)
    return corr, (sums, counts)


def _with_uncertainty(rec, modes, n_block_rows, ref_channels, orders_used, segments=None):
    """Jackknife standard deviations and quality classes (see :mod:`.uncertainty`)."""
    from .uncertainty import jackknife_modes

    jk = jackknife_modes(rec, modes, n_block_rows=n_block_rows, ref_channels=ref_channels,
                         orders=orders_used, segments=segments)
    return _quality_from_jackknife(modes, jk, "SSI-cov replicates at each mode's median order")


def _quality_from_jackknife(modes, jk, replicates: str):
    """Combine the jackknife std with the spread over orders; classes from both."""
    f_ord = np.nan_to_num(modes.frequency_std)
    z_ord = np.nan_to_num(modes.damping_std)
    quality = list(modes.quality)
    reasons = list(modes.meta.get("quality_reasons", [""] * modes.n_modes))
    meta = dict(modes.meta)
    if jk is None:
        fstd, zstd = modes.frequency_std, modes.damping_std
        meta["uncertainty"] = ("spread of the poles over model orders only (record too short "
                               "for 4 jackknife segments)")
        found = np.ones(modes.n_modes)
    else:
        fj, zj, found = jk["frequency_std"], jk["damping_std"], jk["found"]
        fstd = np.where(np.isfinite(fj), np.sqrt(np.nan_to_num(fj) ** 2 + f_ord ** 2),
                        modes.frequency_std)
        zstd = np.where(np.isfinite(zj), np.sqrt(np.nan_to_num(zj) ** 2 + z_ord ** 2),
                        modes.damping_std)
        meta["uncertainty"] = (f"delete-one-segment jackknife over {jk['n_segments']} segments "
                               f"({replicates}) and the spread over model orders, in "
                               "quadrature")
        meta["jackknife_found"] = [float(v) for v in found]
        meta["frequency_std_jackknife"] = [None if not np.isfinite(v) else float(v) for v in fj]
        meta["damping_std_jackknife"] = [None if not np.isfinite(v) else float(v) for v in zj]
    for m in range(modes.n_modes):
        why = []
        if found[m] < 0.75:
            why.append(f"found in {100 * found[m]:.0f} % of the record's jackknife segments")
        if np.isfinite(fstd[m]) and fstd[m] > 0.01 * modes.frequency_hz[m]:
            why.append(f"frequency std {100 * fstd[m] / modes.frequency_hz[m]:.1f} % > 1 %")
        if why and quality[m] == "certain":
            quality[m] = "uncertain"
        if why:
            reasons[m] = "; ".join(v for v in [reasons[m]] + why if v)
    meta["quality_reasons"] = reasons
    # the damping's own class: as the mode's, 'uncertain' when its std reaches half of it
    meta["damping_quality"] = [
        q if q == "suspect" or (np.isfinite(zs) and zs < 0.5 * z) else "uncertain"
        for q, zs, z in zip(quality, zstd, modes.damping_ratio)]
    return modes.with_(frequency_std=fstd, damping_std=zstd, quality=tuple(quality), meta=meta)


def _scale_mixed_units(rec):
    """A record whose channels have different units (an accelerometer, a strain gauge, a
    load cell ...) with every channel divided by its standard deviation: the SVDs of
    the methods then weigh the channels alike instead of by the size of their numbers.
    The poles do not change (a diagonal output scaling leaves the system's
    eigenvalues); the shapes are scaled back by :func:`_unscale_shapes`.  Returns
    ``(record, scales or None, note)``."""
    units = [str(u) for u in rec.units]
    if len(set(units)) < 2:
        return rec, None, ""
    data = np.asarray(rec.data, dtype=float)
    std = data.std(axis=1)
    std = np.where(np.isfinite(std) & (std > 0), std, 1.0)
    note = ("channels of different units (" + ", ".join(dict.fromkeys(units))
            + ") each divided by its standard deviation for the identification; shapes in "
            "the channels' own units")
    warn_user(f"identify: {note}")
    return (rec.with_data(data / std[:, None], step={"step": "identify: unit scaling",
                                                     "scales": std.tolist()}),
            std, note)


def _unscale_shapes(modes, scales):
    """Shapes of a unit-scaled record back in the channels' units (largest component +1;
    MPC and MPD stay those of the unit-free shapes)."""
    from ._common import normalise_shapes

    if modes.n_modes == 0:
        return modes
    return modes.with_(shapes=normalise_shapes(modes.shapes * np.asarray(scales)[:, None]))


def _clean(record, min_channels):
    from .settings import clean_record

    rec, info = clean_record(record, min_channels=min_channels)
    if info["excluded_channels"]:
        warn_user("identify: left out channel(s) " + "; ".join(
            f"{k} ({v})" for k, v in info["excluded_channels"].items()))
    if info["spikes"]:
        warn_user("identify: replaced spike sample(s) by the line between their "
                  "neighbours: " + "; ".join(
                      f"{k} at sample {', '.join(map(str, v[:5]))}"
                      + (" ..." if len(v) > 5 else "") for k, v in info["spikes"].items()))
    return rec, info


@single_blas_thread()
def run_identification(record: Record, method: str = "ssi-cov", *, orders=range(2, 121, 2),
                       freq_range=None, frequencies=None, n_block_rows=None, ref_channels=None,
                       stabilization_options=None, selection_options=None, progress=None,
                       decimation="auto", half_rate: bool = True,
                       reference_orders="default", **method_options):
    """:func:`identify`, returning ``(modes, stabilised PoleSet or None)`` (for the CLI figure).

    The whole identification runs with one BLAS thread (:func:`single_blas_thread`: its
    matrices are small, and the limit is set once rather than by every step)."""
    from .settings import record_band

    check_option(method, METHODS, "method")
    if method == "okid-era":
        from .okid import run_okid

        if ref_channels is not None:
            raise ValueError("okid-era takes no ref_channels: the references are the input "
                             "channels (inputs=[...])")
        return run_okid(record, orders=orders, freq_range=freq_range, frequencies=frequencies,
                        n_block_rows=n_block_rows, stabilization_options=stabilization_options,
                        selection_options=selection_options, progress=progress,
                        decimation=decimation, **method_options)
    check_record(record, min_channels=2 if method in ("fdd", "efdd") else 1)
    rec, cleaning = _clean(record, 2 if method in ("fdd", "efdd") else 1)
    stab = None
    q = 1
    extra = {}
    if freq_range is not None:
        freq_range = check_range(freq_range, "freq_range", low=0.0)
        _check_band_energy(rec, freq_range)
    rec, scales, scaling_note = _scale_mixed_units(rec)
    if method in ("fdd", "efdd"):
        fn = fdd if method == "fdd" else efdd
        modes = fn(rec, frequencies=frequencies, freq_range=freq_range, **method_options)
        modes = _fdd_quality(modes, method)
        if modes.n_modes:
            modes = _fdd_segments(rec, modes, fn, method_options)
    else:
        band = record_band(rec)
        modes, stab, q, extra = _state_space(rec, method, orders, freq_range, frequencies,
                                             n_block_rows, ref_channels, stabilization_options,
                                             selection_options, progress, decimation, band,
                                             method_options, record.channels,
                                             half_rate=bool(half_rate),
                                             reference_orders=reference_orders)
        extra["band"] = band
    if scales is not None:
        modes = _unscale_shapes(modes, scales)
        extra["channel_scaling"] = scaling_note
    if modes.n_modes == 0:
        raise ValueError(f"{method}: no stable physical mode found in {record.duration:g} s of "
                         f"{rec.n_channels} channel(s); use a longer record, higher orders, "
                         "another freq_range, or frequencies=[...]")
    meta = dict(modes.meta)
    meta["record"] = dict(record.meta).get("name", "")
    meta["method_options"] = {"orders": check_orders(orders).tolist()
                              if method not in ("fdd", "efdd") else None,
                              "freq_range": None if freq_range is None else list(freq_range),
                              "decimation": None if method in ("fdd", "efdd") else int(q),
                              **{k: v for k, v in method_options.items()
                                 if isinstance(v, (int, float, str))}}
    meta["settings"] = extra
    meta["excluded_channels"] = dict(cleaning["excluded_channels"])
    meta["spikes"] = {k: list(v) for k, v in cleaning["spikes"].items()}
    meta["detrended"] = list(cleaning["detrended"])
    return modes.with_(meta=meta, positions=rec.positions, directions=rec.directions), stab


_FDD_NOTE = ("FDD damping comes from the half-power bandwidth of the first singular value: "
             "biased by the Welch window and the line spacing (often by a factor 2 or more); "
             "use efdd or a state-space method for damping")
_EFDD_NOTE = ("EFDD damping comes from the decay of one SDOF bell's correlation function; its "
              "spread is that over 4 record quarters (no spread over model orders)")


def _fdd_segments(rec, modes, fn, method_options, k: int = 4):
    """FDD / EFDD standard deviations from k non-overlapping segments (batch means).

    Each segment is analysed at the modes' frequencies; the standard deviation
    of the k estimates divided by sqrt(k) estimates that of the full record
    (each segment has 1 / k of the data).  Kept as the std when every segment
    finds the mode (within 5 %); a mode that some segment misses, or whose
    frequency std exceeds 1 %, becomes 'uncertain'.  The damping of EFDD is
    'certain' (``meta['damping_quality']``) when its std is below half the
    damping; FDD's half-power damping stays 'suspect'.
    """
    n = rec.n_samples
    edges = np.linspace(0, n, k + 1).astype(int)
    f_seg = np.full((k, modes.n_modes), np.nan)
    z_seg = np.full((k, modes.n_modes), np.nan)
    opts = {key: v for key, v in method_options.items() if key not in ("nperseg", "noverlap")}
    import warnings

    def analyse(seg, freqs):
        try:      # a quarter's own warnings (a bell too narrow) are not the record's
            with warnings.catch_warnings(record=True):
                return fn(seg, frequencies=freqs, **opts)
        except ValueError:
            return None

    for j, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        seg = rec.select(time=(a / rec.fs, b / rec.fs))
        got = analyse(seg, list(modes.frequency_hz))
        # one mode the quarter cannot analyse (no peak, no decay) must not take the
        # others with it: then each mode on its own
        parts = ([got] * modes.n_modes if got is not None
                 else [analyse(seg, [fm]) for fm in modes.frequency_hz])
        for m, fm in enumerate(modes.frequency_hz):
            g = parts[m]
            if g is None or g.n_modes == 0:
                continue
            i = int(np.argmin(np.abs(g.frequency_hz - fm)))
            if abs(g.frequency_hz[i] / fm - 1) < 0.05:
                f_seg[j, m], z_seg[j, m] = g.frequency_hz[i], g.damping_ratio[i]
    ok = np.all(np.isfinite(f_seg), axis=0)
    fstd = np.full(modes.n_modes, np.nan)
    zstd = np.full(modes.n_modes, np.nan)
    if ok.any():
        fstd[ok] = np.std(f_seg[:, ok], axis=0, ddof=1) / np.sqrt(k)
        zstd[ok] = np.std(z_seg[:, ok], axis=0, ddof=1) / np.sqrt(k)
    quality = list(modes.quality)
    meta = dict(modes.meta)
    reasons = list(meta.get("quality_reasons", [""] * modes.n_modes))
    dq = list(meta.get("damping_quality", [""] * modes.n_modes))
    for m in range(modes.n_modes):
        why = []
        if not ok[m]:
            why.append(f"found in {int(np.isfinite(f_seg[:, m]).sum())} of {k} record quarters")
        elif fstd[m] > 0.01 * modes.frequency_hz[m]:
            why.append(f"frequency std {100 * fstd[m] / modes.frequency_hz[m]:.1f} % > 1 %")
        if why and quality[m] == "certain":
            quality[m] = "uncertain"
        reasons[m] = "; ".join(v for v in [reasons[m]] + why if v)
        if dq[m] == "uncertain" and ok[m] and zstd[m] < 0.5 * modes.damping_ratio[m]:
            dq[m] = "certain"
    meta["quality_reasons"] = reasons
    meta["damping_quality"] = dq
    meta["uncertainty"] = (f"standard deviation over {k} record segments / sqrt({k}) "
                           "(batch means)")
    return modes.with_(frequency_std=fstd, damping_std=zstd, quality=tuple(quality), meta=meta)


def _fdd_quality(modes, method):
    """Quality classes of FDD / EFDD modes: the class speaks of the frequency and the
    shape ('certain'; 'suspect' for a complex shape, MPC < 0.5, or a peak as wide as a
    damping ratio of 20 % or more; the record quarters may lower it, see
    :func:`_fdd_segments`); the damping has its own class in
    ``meta['damping_quality']`` (FDD: 'suspect', the half-power bandwidth; EFDD:
    'uncertain' until the quarters agree) and its caveat in ``meta['damping_note']``."""
    from ..modal.criteria import mpc, mpd

    from .fdd import FDD_MAX_DAMPING

    meta = dict(modes.meta)
    mp = mpc(modes.shapes)
    quality, reasons = [], []
    for v, z in zip(mp, modes.damping_ratio):
        why = [f"complex shape (MPC {v:.2f})"] if v < 0.5 else []
        if z >= FDD_MAX_DAMPING:
            # drift or a slow quasi-static response, or a mode the lines do not resolve
            why.append(f"peak as wide as a damping ratio of {100 * z:.0f} % (>= "
                       f"{100 * FDD_MAX_DAMPING:g} %): no resolved lightly damped mode")
        quality.append("suspect" if why else "certain")
        reasons.append("; ".join(why))
    quality = tuple(quality)
    if method == "fdd":
        meta["damping_quality"] = ["suspect"] * modes.n_modes
        meta["damping_note"] = _FDD_NOTE
    else:
        meta["damping_quality"] = ["uncertain"] * modes.n_modes
        meta["damping_note"] = _EFDD_NOTE
    meta["quality_reasons"] = reasons
    return modes.with_(quality=quality, meta=meta, mpc=mp, mpd=mpd(modes.shapes))
