"""The bridge as modes along the track: :class:`BridgeModel`.

Each mode ``j`` of a simply supported span of length ``L`` is a sine series along
the track times a linear function across the width::

    phi_j(x, y) = sum_k a_jk sin(k pi x / L) * (b0_j + b1_j y)

normalised so that ``max |phi_j| = 1`` over the deck (``0 <= x <= L``, ``y`` over
the deck width), with the largest value positive (a tie, as in torsion, goes to
the smallest x, then to ``y_min``).  The modal mass ``M_j`` belongs to that normalisation.  A model
comes from an analytical beam (:meth:`BridgeModel.from_beam`) or from a
:class:`~oma.core.ModalSet` identified from measurements
(:meth:`BridgeModel.from_modal_set`); effects of the diagnosis change it with
:meth:`~BridgeModel.with_frequencies`, :meth:`~BridgeModel.with_damping`,
:meth:`~BridgeModel.with_mode` and :meth:`~BridgeModel.with_modes`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from .._validation import check_nonnegative, check_positive
from .limits import MAX_FREQUENCY, MAX_MODES

__all__ = ["BridgeModel", "en1991_cutoff", "continuous_beam_modes", "fit_tension"]

#: x points per unit length of the grid used to find the shape maxima
_GRID = 2001


def en1991_cutoff(frequency_hz) -> float:
    """The EN 1991-2 mode cut-off ``max(30 Hz, 1.5 f1, f3)``, Hz.

    Parameters
    ----------
    frequency_hz : array_like
        Natural frequencies, Hz, in any order.
    """
    f = np.sort(np.asarray(frequency_hz, dtype=float))
    f1 = f[0] if f.size else 0.0
    f3 = f[2] if f.size > 2 else 0.0
    return float(max(30.0, 1.5 * f1, f3))


def _check_max_frequency(value) -> float:
    f = check_positive(value, "max_frequency", fix="give the highest mode to keep in Hz")
    if f > MAX_FREQUENCY:
        raise ValueError(f"max_frequency={f:g} Hz is above the limit of {MAX_FREQUENCY:g} Hz: a "
                         "train-bridge model needs the modes up to max(30 Hz, 1.5 f1, f3) "
                         "(EN 1991-2); give a lower max_frequency")
    return f


def continuous_beam_modes(spans, n_modes: int, *, tension: float = 0.0, n_ritz: int | None = None,
                          tol: float = 1e-4):
    """Modes of a uniform Euler-Bernoulli girder continuous over intermediate supports.

    The girder of total length ``L = sum(spans)`` is simply supported at both ends
    and on rigid point supports between the spans.  With ``tension = r > 0`` it is a
    beam under tension, ``EI w'''' - r EI w'' = omega^2 m w``: the torsion of a girder
    carried by two deck lines, ``EI_a a'''' - (GJ / b^2) a'' = omega^2 m_a a`` for the
    anti-phase part ``a`` of the lines at ``y = +-b``, is such a beam with
    ``r = GJ / (b^2 EI_a)``; the larger ``r``, the more each span vibrates on its own
    (a string held at every support).  Its modes are found by the
    Rayleigh-Ritz method in the sine basis ``sin(k pi x / L)`` (the modes of the
    simply supported girder of length L) with the intermediate supports as
    constraints ``w(x_s) = 0`` (the null space of the constraint matrix), which
    converges from above as ``n_ritz^-3``: with the default ``n_ritz`` the
    frequencies are within 1e-5 of the exact transcendental solution (two equal
    spans, 100 terms: 2e-6 on the second mode, 5e-6 on the fourth).

    Parameters
    ----------
    spans : sequence of float
        Span lengths, m, from the entry abutment.
    n_modes : int
        Number of modes (the lowest).
    tension : float, optional
        ``r`` (1/m^2), the tension over the bending stiffness; default 0 (pure bending).
    n_ritz : int, optional
        Sine terms of the Ritz basis (default ``max(100, 8 n_modes + 20)``, and at
        least ``8 sqrt(r) L / pi`` so that the boundary layer of width ``1/sqrt(r)``
        at each intermediate support is resolved; at most 1500).
    tol : float, optional
        The returned series is cut where every mode's remaining coefficients sum to
        less than ``tol`` times its maximum (a bound on the error of the shape; the
        default 1e-4 leaves the shapes within 1e-4 of zero at the supports).

    Returns
    -------
    lam : ndarray, shape (n_modes,)
        ``omega_j^2 m / EI`` (1/m^4): ``f_j = sqrt(lam_j EI / m) / (2 pi)``.  One span
        has ``lam = k^4 + r k^2`` with ``k = j pi / L``.
    coefficients : ndarray, shape (n_modes, n_terms)
        Sine coefficients over the whole girder, each shape normalised to
        ``max |phi| = 1`` with its largest value positive; the modal mass of a
        unit-max shape is ``m L / 2 sum_k a_k^2``.

    Notes
    -----
    Two equal spans: the first mode is the simply supported span's (antisymmetric,
    ``f1``), the second the clamped-pinned span's, ``(3.9266 / pi)^2 f1 = 1.5622 f1``.
    Two spans ``l1, l2`` under tension ``r``: with ``p^2 - q^2 = r`` and
    ``p^2 q^2 = lam``, the modes that bend over the pier satisfy
    ``p coth(p l1) - q cot(q l1) + p coth(p l2) - q cot(q l2) = 0`` (equal slopes and
    moments at the pier).
    """
    spans = tuple(check_positive(v, f"spans[{i}]") for i, v in enumerate(spans))
    n = int(n_modes)
    if not 1 <= n <= MAX_MODES:
        raise ValueError(f"n_modes={n_modes!r} must be 1..{MAX_MODES}")
    r = float(tension)
    if not math.isfinite(r) or r < 0:
        raise ValueError(f"tension={tension!r} must be finite and >= 0 (1/m^2: tension over EI)")
    L = float(sum(spans))
    xs = np.cumsum(spans)[:-1]
    K = int(n_ritz) if n_ritz is not None else _ritz_terms(L, n, r)
    if K < n + xs.size:
        raise ValueError(f"n_ritz={n_ritz!r} must exceed n_modes + the intermediate supports")
    lam, A = _ritz_modes(L, xs, n, r, K)
    # cut the series where the tail is negligible for every mode
    absA = np.abs(A)
    tail = np.cumsum(absA[:, ::-1], axis=1)[:, ::-1]  # tail[:, i] = sum_{k >= i} |a_k|
    ok = np.all(tail <= tol * absA.max(axis=1, keepdims=True), axis=0)
    K_keep = int(np.argmax(ok)) if ok.any() else K
    A = A[:, :max(K_keep, n + xs.size, 1)]
    # unit max, largest value positive
    x = np.linspace(0.0, L, 8 * _GRID + 1)
    phi = _mm(np.sin(np.multiply.outer(x, np.arange(1, A.shape[1] + 1) * np.pi / L)), A.T)
    # the largest value positive; a tie (antisymmetric modes of a symmetric girder) goes to
    # the smallest x
    mag = np.abs(phi)
    i = np.argmax(mag >= (1 - 1e-6) * mag.max(axis=0), axis=0)
    top = phi[i, np.arange(n)]
    return lam, A / top[:, None]


def _ritz_modes(L: float, xs: np.ndarray, n: int, r: float, K: int, vectors: bool = True):
    """The lowest ``n`` eigenvalues ``lam`` (1/m^4) and sine coefficients (n x K) of
    ``w'''' - r w'' = lam w`` on ``[0, L]``, simply supported at both ends and held at
    ``xs``: the sine basis of ``K`` terms restricted to ``w(xs) = 0`` (its null space)."""
    k = np.arange(1, K + 1) * np.pi / L
    d = k ** 4 + r * k ** 2
    if xs.size == 0:
        return d[:n].copy(), (np.eye(K)[:n] if vectors else None)
    from scipy.linalg import eigh

    C = np.sin(np.multiply.outer(xs, k))
    N = np.linalg.svd(C, full_matrices=True)[2][xs.size:].T
    H = (N.T * d) @ N
    if not vectors:
        return eigh(H, eigvals_only=True, subset_by_index=[0, n - 1], driver="evr"), None
    w, B = eigh(H, subset_by_index=[0, n - 1], driver="evr")
    return w, (N @ B).T


def _ritz_eigenvalues(L: float, xs: np.ndarray, n: int, r: float, K: int) -> np.ndarray:
    """The ``n`` lowest eigenvalues of :func:`_ritz_modes` by bisection on the inertia count,
    without dense algebra (no BLAS threads: fast on a busy machine, exact in the basis).

    With ``D = diag(d_k)`` and the constraint rows ``C`` (m x K), the number of
    eigenvalues of the constrained problem below ``lam`` is
    ``#{d_k < lam} + #{negative eigenvalues of -C (D - lam)^-1 C^T} - m`` (Haynsworth
    inertia of the bordered matrix); eigenvalue ``j`` lies in ``[d_j, d_{j+m}]``.
    """
    k = np.arange(1, K + 1) * np.pi / L
    d = k ** 4 + r * k ** 2
    m = xs.size
    if m == 0:
        return d[:n].copy()
    C = np.sin(np.multiply.outer(xs, k))
    lo, hi = d[:n].copy(), d[m:m + n].copy()
    j = np.arange(1, n + 1)

    def count(lam):
        inv = 1.0 / (d[None, :] - lam[:, None])
        S = np.einsum("ik,nk,jk->nij", C, inv, C)
        neg = np.sum(np.linalg.eigvalsh(-S) < 0, axis=1) if m > 1 else (-S[:, 0, 0] < 0)
        return np.sum(d[None, :] < lam[:, None], axis=1) + neg - m

    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = count(mid) >= j
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
        if np.all(hi - lo <= 1e-13 * hi):
            break
    return 0.5 * (lo + hi)


#: largest tension of the fit, as ``r (l_max / pi)^2`` (l_max the longest span): far into
#: the string-like range where every span vibrates on its own
_MAX_TENSION = 1.0e3
#: a family whose frequencies no uniform girder under tension matches within this RMS
#: (relative) keeps the pure-bending basis
_TENSION_FIT_TOL = 0.03
#: the price of a mode of the girder that the family lacks (not identified), as a relative
#: frequency misfit: a skip must buy more than this
_SKIP_COST = 0.03


def _match(logf: np.ndarray, half_log_lam: np.ndarray, gamma: float, n_skip: int):
    """Monotone assignment of the frequencies (sorted logs) to girder modes, skipping at most
    ``n_skip`` modes below the highest one used: ``(cost, indices)`` with cost the sum of
    squared log misfits at scale ``gamma`` plus ``_SKIP_COST^2`` per skipped mode."""
    n, N = logf.size, half_log_lam.size
    res2 = (logf[:, None] - gamma - half_log_lam[None, :]) ** 2       # n x N
    pen = _SKIP_COST ** 2
    D = np.full((n, N), np.inf)
    back = np.zeros((n, N), dtype=np.int64)
    D[0, :n_skip + 1] = res2[0, :n_skip + 1] + pen * np.arange(n_skip + 1)
    for j in range(1, n):
        for k in range(j, min(N, j + n_skip + 1)):
            prev = D[j - 1, :k] + pen * (k - 1 - np.arange(k))
            i = int(np.argmin(prev))
            D[j, k], back[j, k] = prev[i] + res2[j, k], i
    k = int(np.argmin(D[n - 1]))
    cost = float(D[n - 1, k])
    idx = [k]
    for j in range(n - 1, 0, -1):
        k = int(back[j, k])
        idx.append(k)
    return cost, np.array(idx[::-1])


def fit_tension(spans, frequency_hz) -> tuple[float, float]:
    """The tension ``r`` (1/m^2) of the continuous girder whose frequency ratios match a
    family of modes (:func:`continuous_beam_modes`).

    The frequencies of one family (bending, or the torsion of a girder on two deck lines)
    fix ``r`` through their ratios: on two spans 12 + 15 m the first two frequencies are
    1.81 apart with pure bending (``r = 0``) and 1.25 (the span ratio) for a string.
    ``r`` and the scale ``c`` minimise the squared misfits ``log f_j - log(c sqrt(lam_k(r)))``
    with each frequency taken as one of the girder's modes in order; a girder mode that
    the family lacks (a mode not identified) may be skipped at the price of a 3 %
    misfit.

    Parameters
    ----------
    spans : sequence of float
        Span lengths, m (at least two).
    frequency_hz : array_like
        Natural frequencies of the family, Hz (two or more; any order).

    Returns
    -------
    tension : float
        ``r``, 1/m^2 (0 for one frequency, one span, or a family that no tension
        matches within 3 % RMS).
    rms : float
        The RMS relative misfit of the frequencies at that ``r`` (NaN when not fitted).
    """
    spans = tuple(check_positive(v, f"spans[{i}]") for i, v in enumerate(spans))
    f = np.sort(np.asarray(frequency_hz, float).ravel())
    if f.size < 2 or len(spans) < 2 or not np.all(np.isfinite(f) & (f > 0)):
        return 0.0, float("nan")
    L = float(sum(spans))
    xs = np.cumsum(spans)[:-1]
    unit = (math.pi / max(spans)) ** 2          # r in units of k^2 of the longest span
    n_skip = min(f.size, 4)
    N = f.size + n_skip
    K = int(max(400, 8 * N + 20))
    logf = np.log(f)

    def fit(rho):
        """(cost, rms misfit) at tension ``rho`` with the scale and the skips that fit best."""
        hl = 0.5 * np.log(_ritz_eigenvalues(L, xs, N, rho * unit, K))
        best = (np.inf, np.inf)
        for k0 in range(min(2, n_skip + 1)):       # the lowest frequency: girder mode 1 or 2
            idx = k0 + np.arange(f.size)
            for _ in range(6):
                gamma = float(np.mean(logf - hl[idx]))
                cost, new = _match(logf, hl, gamma, n_skip)
                if np.array_equal(new, idx):
                    break
                idx = new
            gamma = float(np.mean(logf - hl[idx]))
            res = logf - gamma - hl[idx]
            n_skipped = int(idx[-1] + 1 - f.size)
            cost = float(np.sum(res ** 2) + _SKIP_COST ** 2 * n_skipped)
            if cost < best[0]:
                best = (cost, float(np.sqrt(np.mean(res ** 2))))
        return best

    grid = np.concatenate([[0.0], np.logspace(-3, math.log10(_MAX_TENSION), 25)])
    fits = [fit(g) for g in grid]
    i = int(np.argmin([c for c, _ in fits]))
    rho, (best, rms) = grid[i], fits[i]
    if 0 < i:
        from scipy.optimize import minimize_scalar

        lo = math.log(grid[i - 1]) if i > 1 else math.log(grid[1]) - 2.0
        hi = math.log(grid[min(i + 1, grid.size - 1)])
        opt = minimize_scalar(lambda u: fit(math.exp(u))[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-3})
        if opt.fun < best:
            rho = math.exp(opt.x)
            best, rms = fit(rho)
    if rms > _TENSION_FIT_TOL:
        return 0.0, rms
    return float(rho * unit), rms


def _ritz_terms(L: float, n: int, r: float) -> int:
    """Default number of sine terms of the continuous girder's Ritz basis."""
    return int(min(1500, max(100, 8 * n + 20, math.ceil(8 * math.sqrt(r) * L / math.pi))))


def _aliased_modes(coeffs, trans, span_index, spans, width, limit: float = 0.9) -> dict:
    """Modes whose interpolated deck shape repeats that of a lower mode on the same span
    (MAC above ``limit`` on a grid over the deck): {index: index of the lower mode}.

    Two modes of one structure are orthogonal through its mass; when the sensors cannot
    tell a higher mode's shape from a lower one's (too few positions along the span), the
    interpolation gives the same shape twice and the higher one is not resolved."""
    out = {}
    grids = [_grid_values(coeffs[j], trans[j], spans[span_index[j]], width).ravel()
             for j in range(coeffs.shape[0])]
    for j in range(1, len(grids)):
        for i in range(j):
            if i in out or span_index[i] != span_index[j]:
                continue
            a, b = grids[i], grids[j]
            den = float(a @ a) * float(b @ b)
            if den > 0 and float(a @ b) ** 2 / den > limit:
                out[j] = i
                break
    return out


def _as_modes(value, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} has shape {arr.shape}; give one value per mode ({n}) or a scalar")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={arr.tolist()} must be finite")
    return arr


@dataclass(frozen=True, eq=False)
class BridgeModel:
    """Modes of a simply supported span as functions of the position on the deck.

    Parameters
    ----------
    span : float
        Span length L, m (x from the entry abutment, 0 <= x <= L).
    frequency_hz, damping_ratio, modal_mass : array_like, shape (n_modes,)
        Natural frequencies (Hz), damping ratios (-) and modal masses (kg, for
        the unit-max normalisation of the shapes).
    coefficients : array_like, shape (n_modes, n_terms)
        Sine coefficients ``a_jk`` of each mode along x (term k = 1, 2, ...).
    transverse : array_like, shape (n_modes, 2)
        ``(b0_j, b1_j)``: the shape across the width is ``b0 + b1 y`` (y in m).
    decks : sequence of (name, y), optional
        Named track/deck lines and their transverse position, m.  Default one deck
        ``"A"`` at ``y = 0``.
    width : (float, float), optional
        Transverse extent of the deck ``(y_min, y_max)``, m, used for the unit-max
        normalisation and the modal-mass rule; default the span of the decks' y.
    mass_per_length : float, optional
        kg/m; when known, :meth:`with_mode` derives the modal mass of a new mode.
    meta : dict, optional
        Provenance (carried, not interpreted).
    spans : sequence of float, optional
        A chain of simply supported spans (lengths, m, summing to ``span``); default
        one span.  Each mode lives on one span, its sine series in the span's local
        x (from the span's entry support).
    span_index : array_like of int, shape (n_modes,), optional
        The span of each mode (required with several spans).
    continuous : bool, optional
        The girder is continuous over the intermediate supports between ``spans``:
        every mode lives on the whole girder, its sine series in x over the total
        length ``span`` (``span_index`` is 0 for every mode).  Default False (a chain
        of simply supported spans).

    Attributes
    ----------
    n_modes : int
    omega : ndarray
        Angular frequencies ``2 pi f``, rad/s.
    shape_max : ndarray
        ``max |phi_j|`` over the deck (1 after normalisation).
    """

    span: float
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    modal_mass: np.ndarray
    coefficients: np.ndarray
    transverse: np.ndarray
    decks: tuple = (("A", 0.0),)
    width: tuple | None = None
    mass_per_length: float | None = None
    meta: dict = field(default_factory=dict)
    spans: tuple | None = None
    span_index: np.ndarray | None = None
    continuous: bool = False

    def __post_init__(self):
        span = check_positive(self.span, "span", fix="give the span length in m")
        f = np.atleast_1d(np.asarray(self.frequency_hz, dtype=float)).copy()
        n = f.size
        if n == 0:
            raise ValueError("BridgeModel needs at least one mode; frequency_hz is empty")
        if not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise ValueError(f"frequency_hz={f.tolist()} must be finite and > 0 Hz")
        z = _as_modes(self.damping_ratio, n, "damping_ratio").copy()
        if np.any(z < 0) or np.any(z >= 1):
            raise ValueError(f"damping_ratio={z.tolist()} must be in [0, 1) (a ratio, not percent)")
        mm = _as_modes(self.modal_mass, n, "modal_mass").copy()
        if np.any(mm <= 0):
            raise ValueError(f"modal_mass={mm.tolist()} must be > 0 kg; give mass_per_length or "
                             "the modal masses")
        a = np.atleast_2d(np.asarray(self.coefficients, dtype=float)).copy()
        if a.shape[0] != n:
            raise ValueError(f"coefficients has shape {a.shape}; it needs one row per mode ({n})")
        b = np.asarray(self.transverse, dtype=float).reshape(n, 2).copy() if np.size(
            self.transverse) == 2 * n else None
        if b is None:
            raise ValueError(f"transverse must have shape ({n}, 2): (b0, b1) per mode")
        decks = tuple((str(d[0]), float(d[1])) for d in self.decks)
        if not decks:
            raise ValueError("decks is empty; give at least one (name, y) pair")
        names = [d[0] for d in decks]
        if len(set(names)) != len(names):
            raise ValueError(f"deck names {names} must be unique")
        if self.width is None:
            ys = [d[1] for d in decks]
            width = (min(ys), max(ys))
        else:
            width = (float(self.width[0]), float(self.width[1]))
            if not width[0] <= width[1]:
                raise ValueError(f"width={self.width!r} must be (y_min, y_max) with y_min <= y_max (m)")
        if self.spans is None:
            spans = (span,)
        else:
            spans = tuple(check_positive(v, f"spans[{i}]") for i, v in enumerate(self.spans))
            if not spans or abs(sum(spans) - span) > 1e-9 * span:
                raise ValueError(f"spans={list(spans)} must sum to span={span:g} m")
        continuous = bool(self.continuous)
        if continuous:
            if self.span_index is not None and np.any(np.asarray(self.span_index) != 0):
                raise ValueError("a continuous girder's modes live on the whole girder: span_index "
                                 "must be 0 for every mode (or None)")
            si = np.zeros(n, dtype=np.int64)
        elif self.span_index is None:
            if len(spans) > 1:
                raise ValueError(f"{len(spans)} spans: give span_index, the span of each mode")
            si = np.zeros(n, dtype=np.int64)
        else:
            si = np.asarray(self.span_index).astype(np.int64).reshape(-1).copy()
            if si.shape != (n,) or np.any(si < 0) or np.any(si >= len(spans)):
                raise ValueError(f"span_index={si.tolist()} must give one span (0..{len(spans) - 1}) "
                                 f"per mode ({n})")
        for arr in (f, z, mm, a, b, si):
            arr.flags.writeable = False
        s = object.__setattr__
        s(self, "span", span)
        s(self, "frequency_hz", f)
        s(self, "damping_ratio", z)
        s(self, "modal_mass", mm)
        s(self, "coefficients", a)
        s(self, "transverse", b)
        s(self, "decks", decks)
        s(self, "width", width)
        if self.mass_per_length is not None:
            s(self, "mass_per_length", check_positive(self.mass_per_length, "mass_per_length"))
        s(self, "meta", dict(self.meta or {}))
        s(self, "spans", spans)
        s(self, "span_index", si)
        s(self, "continuous", continuous)
        if n > MAX_MODES:
            raise ValueError(f"{n} modes is above the limit of {MAX_MODES} modes of one bridge "
                             "model; keep fewer modes (max_frequency or n_modes)")

    # ----------------------------------------------------------------- basics
    @property
    def span_starts(self) -> np.ndarray:
        """x of the entry support of each span, m."""
        return np.concatenate([[0.0], np.cumsum(self.spans)[:-1]])

    @property
    def support_x(self) -> np.ndarray:
        """x of every support (the abutments and the intermediate supports), m."""
        return np.concatenate([[0.0], np.cumsum(self.spans)])

    def _groups(self):
        """(span index, x0, length, modes) for every span that carries modes (one group over
        the whole girder when it is continuous)."""
        if self.continuous:
            yield 0, 0.0, float(self.span), np.arange(self.n_modes)
            return
        x0s = self.span_starts
        for i, Ls in enumerate(self.spans):
            modes = np.flatnonzero(self.span_index == i)
            if modes.size:
                yield i, float(x0s[i]), float(Ls), modes

    @property
    def n_modes(self) -> int:
        return self.frequency_hz.size

    @property
    def n_terms(self) -> int:
        return self.coefficients.shape[1]

    @property
    def omega(self) -> np.ndarray:
        return 2 * np.pi * self.frequency_hz

    @property
    def max_frequency(self) -> float:
        return float(self.frequency_hz.max())

    def deck_y(self, deck: str | None) -> float:
        """Transverse position (m) of a named deck; the first deck when ``deck`` is None."""
        if deck is None:
            return self.decks[0][1]
        for name, y in self.decks:
            if name == deck:
                return y
        raise ValueError(f"deck={deck!r} is not a deck of this bridge; decks are "
                         f"{[d[0] for d in self.decks]}")

    def check_x(self, x, name: str = "x") -> np.ndarray:
        """Raise ValueError when a position lies outside the span ``[0, L]``."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        bad = (x < -1e-9) | (x > self.span + 1e-9) | ~np.isfinite(x)
        if bad.any():
            raise ValueError(f"{name}={x[bad][0]!r} m lies outside the span 0 <= x <= "
                             f"{self.span:g} m; give a position on the deck")
        return x

    # ----------------------------------------------------------------- shapes
    def along(self, x, derivative: int = 0) -> np.ndarray:
        """The x-part ``sum_k a_jk sin(k pi x / L)`` (or its derivative), shape (n_points, n_modes).

        Zero outside ``[0, L]`` (the wheel is off the span); with several spans each
        mode lives on its own span (local x from the span's entry support).
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if derivative not in (0, 1, 2):
            raise ValueError(f"derivative={derivative!r} must be 0, 1 or 2")
        out = np.zeros((x.size, self.n_modes))
        for _, x0, Ls, modes in self._groups():
            u = x - x0
            k = np.arange(1, self.n_terms + 1) * np.pi / Ls
            arg = np.multiply.outer(u, k)
            if derivative == 0:
                basis = np.sin(arg)
            elif derivative == 1:
                basis = k * np.cos(arg)
            else:
                basis = -(k ** 2) * np.sin(arg)
            part = _mm(basis, self.coefficients[modes].T)
            part[(u < 0) | (u > Ls)] = 0.0
            out[:, modes] = part
        return out

    def along_spread(self, x, offsets, weights, derivative: int = 0) -> np.ndarray:
        """``sum_i w_i along(x + o_i)``: the x-part seen by a load spread over points ``x + o_i``,
        shape (n_points, n_modes).

        Exact and cheap whatever the number of points: with
        ``sin k(x+o) = sin kx cos ko + cos kx sin ko`` the sum over the points that lie on
        a span is ``sin kx C_k + cos kx S_k``, where ``C_k, S_k`` are sums of
        ``w_i cos k o_i``, ``w_i sin k o_i`` over that (contiguous) range of the sorted
        offsets, read from prefix sums; points off the span carry nothing.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        off = np.atleast_1d(np.asarray(offsets, dtype=float))
        w = np.atleast_1d(np.asarray(weights, dtype=float))
        if derivative not in (0, 1, 2):
            raise ValueError(f"derivative={derivative!r} must be 0, 1 or 2")
        if off.size <= 1:
            return w.sum() * self.along(x + (off[0] if off.size else 0.0), derivative)
        order = np.argsort(off, kind="stable")
        off, w = off[order], w[order]
        out = np.zeros((x.size, self.n_modes))
        for _, x0, Ls, modes in self._groups():
            u = x - x0
            # the offsets with 0 <= u + o <= Ls: a contiguous range i0 .. i1 - 1
            i0 = np.searchsorted(off, -u, side="left")
            i1 = np.searchsorted(off, Ls - u, side="right")
            on = np.flatnonzero(i1 > i0)
            if not on.size:
                continue
            k = np.arange(1, self.n_terms + 1) * np.pi / Ls
            ko = np.multiply.outer(off, k)
            Cp = np.vstack([np.zeros(k.size), np.cumsum(w[:, None] * np.cos(ko), axis=0)])
            Sp = np.vstack([np.zeros(k.size), np.cumsum(w[:, None] * np.sin(ko), axis=0)])
            C = Cp[i1[on]] - Cp[i0[on]]
            S = Sp[i1[on]] - Sp[i0[on]]
            arg = np.multiply.outer(u[on], k)
            sn, cs = np.sin(arg), np.cos(arg)
            if derivative == 0:
                basis = sn * C + cs * S
            elif derivative == 1:
                basis = k * (cs * C - sn * S)
            else:
                basis = -(k ** 2) * (sn * C + cs * S)
            out[np.ix_(on, modes)] = _mm(basis, self.coefficients[modes].T)
        return out

    def across(self, y) -> np.ndarray:
        """The y-part ``b0_j + b1_j y``, shape (n_points, n_modes)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        return self.transverse[:, 0] + np.multiply.outer(y, self.transverse[:, 1])

    def shape(self, x, y=0.0, *, derivative: int = 0) -> np.ndarray:
        """Mode shapes at points ``(x, y)`` (m), shape (n_points, n_modes).

        Parameters
        ----------
        x, y : array_like
            Positions, m (broadcast together).  ``derivative`` 1 or 2 gives the
            x-derivatives (1/m, 1/m^2) used by the moving-mass convective terms.
        """
        x, y = np.broadcast_arrays(np.atleast_1d(np.asarray(x, float)),
                                   np.atleast_1d(np.asarray(y, float)))
        return self.along(x, derivative) * self.across(y)

    def output_matrix(self, positions) -> np.ndarray:
        """The matrix from modal coordinates to deck response at sensors, shape (n_sensors, n_modes).

        Parameters
        ----------
        positions : array_like, shape (n_sensors, 2) or (n_sensors, 3)
            Sensor ``x, y`` (m); NaN y means the first deck's y.

        Raises
        ------
        ValueError
            A sensor outside the span.
        """
        pos = np.atleast_2d(np.asarray(positions, dtype=float))
        x = self.check_x(pos[:, 0], "sensor x")
        y = pos[:, 1].copy() if pos.shape[1] > 1 else np.zeros(len(x))
        y[~np.isfinite(y)] = self.decks[0][1]
        return self.shape(x, y)

    @property
    def shape_max(self) -> np.ndarray:
        """``max |phi_j|`` over the deck (x in [0, L], y over :attr:`width`)."""
        out = np.zeros(self.n_modes)
        for _, _, Ls, modes in self._groups():
            out[modes] = _shape_max(self.coefficients[modes], self.transverse[modes], Ls, self.width)
        return out

    # ------------------------------------------------------------ construction
    @classmethod
    def from_beam(cls, span: float, EI: float, m: float, zeta: float | Sequence[float] = 0.0, *,
                  max_frequency: float | None = None, n_modes: int | None = None,
                  decks=(("A", 0.0),), spans=None, continuous: bool = False) -> "BridgeModel":
        """Analytical simply supported Euler-Bernoulli beam (or a chain of them, or a girder
        continuous over intermediate supports).

        Parameters
        ----------
        span : float
            L, m.
        EI : float
            Bending stiffness, N m^2.
        m : float
            Mass per length, kg/m.
        zeta : float or sequence
            Damping ratio of every mode (or per mode).
        max_frequency : float, optional
            Keep modes with ``f_j <= max_frequency`` (Hz); default the EN 1991-2
            cut-off ``max(30 Hz, 1.5 f1, f3)``.
        n_modes : int, optional
            Keep exactly this many modes (overrides ``max_frequency``): the lowest ones.
        spans : sequence of float, optional
            A chain of simply supported spans (lengths in m, summing to ``span``) of the
            same section; the modes of every span are kept by the same rule.
        continuous : bool, optional
            With ``spans``: one girder of that section continuous over the intermediate
            supports (see :func:`continuous_beam_modes`); the modes are kept by the same
            rule over the whole girder.

        Notes
        -----
        ``f_j = (j^2 pi / (2 L^2)) sqrt(EI / m)``, shapes ``sin(j pi x / L)``,
        modal masses ``m L / 2``.
        """
        L = check_positive(span, "span")
        EI = check_positive(EI, "EI", fix="give the bending stiffness in N m^2")
        m = check_positive(m, "m", fix="give the mass per length in kg/m")
        if continuous and spans is not None and len(spans) > 1:
            return cls._beam_continuous(L, EI, m, zeta, max_frequency, n_modes, decks,
                                        tuple(spans))
        if spans is not None and len(spans) > 1:
            return cls._beam_chain(L, EI, m, zeta, max_frequency, n_modes, decks, tuple(spans))
        f1 = math.pi / (2 * L * L) * math.sqrt(EI / m)
        if n_modes is not None:
            n = int(n_modes)
            if n < 1:
                raise ValueError(f"n_modes={n_modes!r} must be >= 1")
        else:
            fmax = (en1991_cutoff([f1, 4 * f1, 9 * f1]) if max_frequency is None
                    else _check_max_frequency(max_frequency))
            n = max(1, int(math.floor(math.sqrt(fmax / f1) + 1e-9)))
            if n > MAX_MODES:
                raise ValueError(f"max_frequency={fmax:g} Hz keeps {n} modes of this beam "
                                 f"(f1 = {f1:.3g} Hz), above the limit of {MAX_MODES}; give a "
                                 "lower max_frequency")
        j = np.arange(1, n + 1)
        zeta_arr = np.asarray(zeta, float)
        if zeta_arr.ndim and zeta_arr.size != n:
            raise ValueError(f"zeta has {zeta_arr.size} values for {n} modes kept")
        return cls(L, f1 * j ** 2, np.broadcast_to(zeta_arr, (n,)), np.full(n, m * L / 2),
                   np.eye(n), np.tile([1.0, 0.0], (n, 1)), decks=decks, mass_per_length=m,
                   meta={"source": "beam", "EI": EI, "m": m})

    @classmethod
    def _beam_chain(cls, L, EI, m, zeta, max_frequency, n_modes, decks, spans):
        spans = tuple(check_positive(v, f"spans[{i}]") for i, v in enumerate(spans))
        if abs(sum(spans) - L) > 1e-9 * L:
            raise ValueError(f"spans={list(spans)} must sum to span={L:g} m")
        f, si, jj = [], [], []
        for i, Ls in enumerate(spans):
            fs = math.pi / (2 * Ls * Ls) * math.sqrt(EI / m)
            for j in range(1, 61):
                f.append(fs * j * j)
                si.append(i)
                jj.append(j)
        f, si, jj = np.array(f), np.array(si), np.array(jj)
        order = np.argsort(f, kind="stable")
        f, si, jj = f[order], si[order], jj[order]
        if n_modes is not None:
            keep = np.arange(int(n_modes))
        else:
            fmax = en1991_cutoff(f) if max_frequency is None else _check_max_frequency(max_frequency)
            keep = np.flatnonzero(f <= fmax * (1 + 1e-12))
            if keep.size == 0:
                keep = np.arange(1)
        f, si, jj = f[keep], si[keep], jj[keep]
        n = f.size
        K = int(jj.max())
        A = np.zeros((n, K))
        A[np.arange(n), jj - 1] = 1.0
        zeta_arr = np.asarray(zeta, float)
        if zeta_arr.ndim and zeta_arr.size != n:
            raise ValueError(f"zeta has {zeta_arr.size} values for {n} modes kept")
        mm = m * np.asarray(spans)[si] / 2
        return cls(L, f, np.broadcast_to(zeta_arr, (n,)), mm, A, np.tile([1.0, 0.0], (n, 1)),
                   decks=decks, mass_per_length=m, spans=spans, span_index=si,
                   meta={"source": "beam", "EI": EI, "m": m})

    @classmethod
    def _beam_continuous(cls, L, EI, m, zeta, max_frequency, n_modes, decks, spans):
        spans = tuple(check_positive(v, f"spans[{i}]") for i, v in enumerate(spans))
        if abs(sum(spans) - L) > 1e-9 * L:
            raise ValueError(f"spans={list(spans)} must sum to span={L:g} m")
        c = math.sqrt(EI / m) / (2 * math.pi)
        if n_modes is not None:
            n = int(n_modes)
            if not 1 <= n <= MAX_MODES:
                raise ValueError(f"n_modes={n_modes!r} must be 1..{MAX_MODES}")
            lam, A = continuous_beam_modes(spans, n)
            f = c * np.sqrt(lam)
        else:
            # enough modes to reach the cut-off: each group of len(spans) modes lies below
            # the next simply supported frequency of the shortest span
            f_short = c * (math.pi / min(spans)) ** 2
            fmax = None if max_frequency is None else _check_max_frequency(max_frequency)
            top = fmax if fmax is not None else max(30.0, 9 * f_short)
            groups = int(math.floor(math.sqrt(top / f_short))) + 1
            n_try = len(spans) * (groups + 1)
            if n_try > MAX_MODES:
                raise ValueError(f"max_frequency={top:g} Hz keeps about {n_try} modes of this girder, "
                                 f"above the limit of {MAX_MODES}; give a lower max_frequency")
            lam, A = continuous_beam_modes(spans, n_try)
            f = c * np.sqrt(lam)
            if fmax is None:
                fmax = en1991_cutoff(f)
            keep = np.flatnonzero(f <= fmax * (1 + 1e-12))
            if keep.size == 0:
                keep = np.arange(1)
            lam, A = continuous_beam_modes(spans, keep.size)  # the series the kept modes need
            f = c * np.sqrt(lam)
        n = f.size
        zeta_arr = np.asarray(zeta, float)
        if zeta_arr.ndim and zeta_arr.size != n:
            raise ValueError(f"zeta has {zeta_arr.size} values for {n} modes kept")
        mm = m * L / 2 * np.sum(A ** 2, axis=1)
        return cls(L, f, np.broadcast_to(zeta_arr, (n,)), mm, A, np.tile([1.0, 0.0], (n, 1)),
                   decks=decks, mass_per_length=m, spans=spans, continuous=True,
                   meta={"source": "beam", "EI": EI, "m": m, "continuous": True})

    @classmethod
    def from_modal_set(cls, modal_set, span: float, *, mass_per_length: float | None = None,
                       modal_mass=None, max_frequency: float | None = None, decks=None,
                       width=None, n_terms: int | None = None, spans=None,
                       continuous: bool = False, tension=None) -> "BridgeModel":
        """Modes identified from measurements, interpolated along the track by a sine series.

        Parameters
        ----------
        modal_set : oma.ModalSet
            Frequencies, damping ratios and shapes at channels with positions
            (x along the span, y across; vertical channels are used).
        span : float
            L, m; sensors must lie in ``0 <= x <= L``.
        mass_per_length : float, optional
            kg/m.  Modal masses follow the rule ``M_j = m * L/W * integral over the
            deck of phi_j^2`` with shapes normalised to unit max, the mass spread
            uniformly across the width ``W`` (for one deck line: ``m * integral of
            phi_j^2 dx``).  For a sine series: ``M_j = m L/2 sum_k a_jk^2 * mean_y
            (b0_j + b1_j y)^2``.
        modal_mass : float or array_like, optional
            Modal masses (kg) for the unit-max shapes instead of ``mass_per_length``.
            Without either, the ModalSet's own ``modal_mass`` is rescaled to the new
            normalisation; when it has none, ValueError.
        max_frequency : float, optional
            Keep modes with ``f <= max_frequency`` Hz (default: every mode of the set).
        decks : sequence of (name, y), optional
            Default one deck ``"A"`` at ``y = 0``.
        width : (float, float), optional
            Deck extent across, m; default the span of the decks' and sensors' y.
        n_terms : int, optional
            Sine terms per mode; default ``max(distinct sensor x, n_modes)`` (at most
            30).  With fewer sensors than terms the fit is the minimum-curvature
            interpolant (penalty on ``k^2 a_k``).
        spans : sequence of float, optional
            A chain of simply supported spans (lengths, m, summing to ``span``): each
            mode is put on the span whose sensors carry most of its shape and fitted
            there (warning when more than 10 % of it lies on other spans: a
            continuous bridge: give ``continuous=True``).
        continuous : bool, optional
            With ``spans``: the girder is continuous over the intermediate supports.
            Each identified shape is interpolated along the whole girder in the basis of
            the modes of a uniform continuous girder on these supports
            (:func:`continuous_beam_modes`): the basis mode the identified mode is taken to
            be (bending or torsion family, in frequency order, by MAC at the sensors) plus
            the minimum-curvature correction that fits the sensor values, so that few
            sensors still give the girder's own shape between them; sensors may sit on
            any span; ``n_terms`` is then the number of basis modes.  Each family has
            its own basis: the girder under the tension (:func:`continuous_beam_modes`)
            that matches the family's frequency ratios (:func:`fit_tension`), so that the
            torsion modes of a girder on two deck lines, whose St Venant stiffness makes
            each span twist nearly on its own, keep that shape along the girder.
        tension : float or (float, float), optional
            With ``continuous``: the tension ``r`` (1/m^2) of the basis, one value or
            one per family (bending, torsion); default fitted to the frequencies of
            each family; 0 gives the pure-bending basis for every mode.

        Warns
        -----
        UserWarning
            When there are fewer distinct sensor positions along x than modes kept.

        Raises
        ------
        ValueError
            No vertical channel with a position on the span, a sensor outside the
            span, a shape that the sensors cannot represent (all at the supports),
            or no way to get modal masses.
        """
        L = check_positive(span, "span")
        ms = modal_set
        keep = np.arange(ms.n_modes)
        if max_frequency is not None:
            keep = keep[ms.frequency_hz <= check_positive(max_frequency, "max_frequency")]
        if keep.size == 0:
            raise ValueError(f"no mode of the modal set lies below max_frequency={max_frequency!r} Hz; "
                             f"frequencies are {np.round(ms.frequency_hz, 3).tolist()}")
        pos = np.asarray(ms.positions, float).reshape(-1, 3)
        dirs = list(ms.directions)
        use = np.array([(d in ("z", "")) and np.isfinite(p[0]) for d, p in zip(dirs, pos)])
        if not use.any():
            raise ValueError("the modal set has no vertical ('z') channel with a known x position; "
                             "give the sensor positions (e.g. through the scenario's [[sensors]])")
        x = pos[use, 0]
        bad = (x < -1e-9) | (x > L + 1e-9)
        if bad.any():
            ch = [c for c, u in zip(ms.channels, use) if u][int(np.argmax(bad))]
            raise ValueError(f"sensor {ch!r} at x={x[bad][0]:g} m lies outside the span 0 <= x <= "
                             f"{L:g} m; check span or the sensor position")
        y = pos[use, 1].copy()
        decks = (("A", 0.0),) if decks is None else tuple((str(d[0]), float(d[1])) for d in decks)
        y[~np.isfinite(y)] = decks[0][1]
        n_modes = keep.size
        n_x = np.unique(np.round(x, 6)).size
        if n_x < n_modes:
            warnings.warn(f"only {n_x} distinct sensor position(s) along x for {n_modes} modes: the "
                          "sine series of the higher modes is underdetermined (minimum-curvature "
                          "fit); add sensors along the span or keep fewer modes "
                          "(max_frequency)", UserWarning, stacklevel=2)
        K = int(n_terms) if n_terms is not None else int(min(30, max(n_x, n_modes)))
        if K < 1:
            raise ValueError(f"n_terms={n_terms!r} must be >= 1")
        ys_all = [d[1] for d in decks] + list(y)
        if width is None:
            width = (min(ys_all), max(ys_all))
        twod = (np.ptp(y) > 1e-6)
        if spans is None or len(spans) == 1:
            spans = (L,)
        spans = tuple(check_positive(v, f"spans[{i}]") for i, v in enumerate(spans))
        if abs(sum(spans) - L) > 1e-9 * L:
            raise ValueError(f"spans={list(spans)} must sum to span={L:g} m")
        starts = np.concatenate([[0.0], np.cumsum(spans)[:-1]])
        continuous = bool(continuous) and len(spans) > 1
        chans = [c for c, u in zip(ms.channels, use) if u]
        shapes = np.asarray(ms.shapes)[use][:, keep]
        n_fam = 2 if (continuous and twod) else 1
        tensions = None
        if continuous:
            # basis: the modes of the uniform continuous girder (sine coefficients T), one
            # basis per family (bending; the torsion of a girder on two deck lines), each
            # under the tension that matches the family's frequency ratios
            sensor_span = np.zeros(x.size, dtype=np.int64)
            fit_spans = (L,)
            f_keep = ms.frequency_hz[keep]

            def girder_basis(r):
                lam_b, T_b = continuous_beam_modes(spans, K, tension=r)
                return T_b, _mm(np.sin(np.multiply.outer(x, np.arange(1, T_b.shape[1] + 1) * np.pi
                                                         / L)), T_b.T), lam_b / lam_b[0]

            def families(Gs):
                stack = np.hstack([Gs[0], Gs[-1] * y[:, None]]) if twod else Gs[0]
                cols = np.asarray(_prior_columns(stack, shapes, f_keep, n_fam), dtype=np.int64)
                return cols, cols // K

            fixed = None
            if tension is not None:
                t_in = np.atleast_1d(np.asarray(tension, float))
                if t_in.size not in (1, n_fam) or not np.all(np.isfinite(t_in) & (t_in >= 0)):
                    raise ValueError(f"tension={tension!r} must be one value >= 0 (1/m^2) or one per "
                                     f"family of modes ({n_fam}: bending, torsion)")
                fixed = tuple(float(v) for v in np.broadcast_to(t_in, (n_fam,)))
            # families with the pure-bending basis, the tension of each, the families again
            # with those bases (and once more when a mode changed family)
            tensions, fam_prev = fixed or (0.0,) * n_fam, None
            for attempt in range(3):
                cache = {r: girder_basis(r) for r in set(tensions)}
                fam_basis = [cache[r] for r in tensions]
                prior, fam = families([b[1] for b in fam_basis])
                if fixed is not None or attempt == 2 or (fam_prev is not None
                                                         and np.array_equal(fam, fam_prev)):
                    break
                fam_prev = fam
                tensions = tuple(fit_tension(spans, f_keep[fam == F])[0] for F in range(n_fam))
            n_sine = max(b[0].shape[1] for b in fam_basis)
            fam_T = [np.pad(b[0], ((0, 0), (0, n_sine - b[0].shape[1]))) for b in fam_basis]
            fam_G = [b[1] for b in fam_basis]
            fam_pen = [b[2] for b in fam_basis]
            G = np.hstack(fam_G)
        else:
            n_sine, prior, fam = K, None, np.zeros(n_modes, dtype=np.int64)
            fam_T, fam_pen = [None], [np.arange(1, K + 1, dtype=float) ** 4]
            fit_spans = spans
            sensor_span = np.clip(np.searchsorted(starts, x, side="right") - 1, 0, len(spans) - 1)
            G = np.zeros((x.size, K))
            for i, (x0, Ls) in enumerate(zip(starts, spans)):
                on = sensor_span == i
                G[on] = np.sin(np.multiply.outer(x[on] - x0, np.arange(1, K + 1) * np.pi / Ls))
            fam_G = [G]
        if not np.any(np.abs(G) > 1e-9):
            raise ValueError("every vertical sensor sits on a support (x = 0 or x = span) where all "
                             "shapes vanish: the mode shapes cannot be interpolated; add sensors "
                             "on the span")
        coeffs = np.zeros((n_modes, n_sine))
        trans = np.zeros((n_modes, 2))
        scale_old = np.ones(n_modes)
        mode_span = np.zeros(n_modes, dtype=np.int64)
        for jj in range(n_modes):
            G, T, pen_b = fam_G[fam[jj]], fam_T[fam[jj]], fam_pen[fam[jj]]
            v_all = _real_shape(shapes[:, jj])
            if len(fit_spans) > 1:
                energy = np.array([np.sum(v_all[sensor_span == i] ** 2) for i in range(len(spans))])
                si = int(np.argmax(energy))
                if energy.sum() > 0 and 1 - energy[si] / energy.sum() > 0.1:
                    warnings.warn(f"mode {int(keep[jj]) + 1} ({ms.frequency_hz[keep[jj]]:.3f} Hz) has "
                                  f"{100 * (1 - energy[si] / energy.sum()):.0f} % of its shape off span "
                                  f"{si + 1}: the spans do not vibrate independently (a continuous "
                                  "bridge?); the model keeps it on that span only", UserWarning,
                                  stacklevel=2)
            else:
                si = 0
            mode_span[jj] = si
            on = sensor_span == si
            v, Gs, ys = v_all[on], G[on], y[on]
            if twod:
                basis = np.hstack([Gs, Gs * ys[:, None]])
                pen = np.concatenate([np.sqrt(pen_b)] * 2)
            else:
                basis, pen = Gs, np.sqrt(pen_b)
            if not np.any(np.abs(basis) > 1e-9):
                raise ValueError(f"mode {int(keep[jj]) + 1}: no sensor inside span {si + 1}; add "
                                 "sensors on every span")
            if prior is not None:
                sol = _prior_fit(basis, v, pen, int(prior[jj]))
            else:
                sol = _ridge(basis, v, pen)
            L_fit = fit_spans[si]
            if twod:
                c, d = sol[:K], sol[K:]
                # best rank-one (separable) approximation [c; d] = u s w^T
                U, S, Vt = np.linalg.svd(np.vstack([c, d]), full_matrices=False)
                a_j, b_j = S[0] * Vt[0], U[:, 0]
            else:
                a_j, b_j = sol, np.array([1.0, 0.0])
            if T is not None:
                a_j = a_j @ T
            mx = _shape_max(a_j[None, :], b_j[None, :], L_fit, width)[0]
            if not np.isfinite(mx) or mx < 1e-12 * max(1.0, float(np.max(np.abs(v)))):
                raise ValueError(f"mode {int(keep[jj]) + 1} ({ms.frequency_hz[keep[jj]]:.3f} Hz) cannot "
                                 f"be interpolated along the span from channels {chans}: the fitted "
                                 "shape vanishes; add sensors away from the supports or drop the mode")
            # sign: the largest value on the deck is positive
            phi = _grid_values(a_j, b_j, L_fit, width)
            sgn = 1.0 if phi.flat[np.argmax(np.abs(phi))] >= 0 else -1.0
            coeffs[jj] = sgn * a_j / mx
            trans[jj] = b_j
            scale_old[jj] = mx
        if not continuous and n_modes > 1:
            alias = _aliased_modes(coeffs, trans, mode_span, fit_spans, width)
            for jj, lower in alias.items():
                warnings.warn(f"mode {int(keep[jj]) + 1} ({ms.frequency_hz[keep[jj]]:.3f} Hz): at the "
                              f"sensors its shape is that of mode {int(keep[lower]) + 1} "
                              f"({ms.frequency_hz[keep[lower]]:.3f} Hz), which two modes cannot "
                              "share: the sensors do not resolve it along the span (aliasing); it "
                              "is left out of the model (add sensors along the span to keep it)",
                              UserWarning, stacklevel=2)
            if alias:
                ok = np.array([j not in alias for j in range(n_modes)])
                keep, coeffs, trans = keep[ok], coeffs[ok], trans[ok]
                mode_span, scale_old = mode_span[ok], scale_old[ok]
                n_modes = keep.size
        f = ms.frequency_hz[keep]
        zeta = ms.damping_ratio[keep]
        if modal_mass is not None:
            mm = _as_modes(modal_mass, n_modes, "modal_mass")
        elif mass_per_length is not None:
            mpl = check_positive(mass_per_length, "mass_per_length")
            mm = _mass_rule(coeffs, trans, 1.0, width, mpl) * np.asarray(fit_spans)[mode_span]
        elif getattr(ms, "modal_mass", None) is not None:
            mm = np.asarray(ms.modal_mass, float)[keep] / scale_old ** 2
        else:
            raise ValueError("no modal masses: give mass_per_length (kg/m, [bridge] mass_per_length "
                             "in the scenario) or modal_mass (kg per mode, for unit-max shapes)")
        return cls(L, f, zeta, mm, coeffs, trans, decks=decks, width=width,
                   mass_per_length=mass_per_length, spans=spans, span_index=mode_span,
                   continuous=continuous,
                   meta={"source": "modal_set", "method": getattr(ms, "method", ""),
                         "channels": chans, "n_terms": K, "continuous": continuous,
                         **({"tension": tensions} if tensions is not None else {})})

    # ---------------------------------------------------------------- changes
    def with_frequencies(self, scale_or_values) -> "BridgeModel":
        """A copy with frequencies scaled (scalar: every mode) or replaced (one per mode), Hz.

        A scalar is a factor (``0.97`` lowers every frequency by 3 %); an array of
        ``n_modes`` values replaces them.  Modal masses are kept, so the stiffness
        changes.
        """
        v = np.asarray(scale_or_values, float)
        if v.ndim == 0:
            check_positive(float(v), "scale")
            f = self.frequency_hz * float(v)
        else:
            f = _as_modes(v, self.n_modes, "frequency_hz")
        return replace(self, frequency_hz=f)

    def with_damping(self, damping_ratio) -> "BridgeModel":
        """A copy with new damping ratios (scalar for every mode, or one per mode)."""
        return replace(self, damping_ratio=_as_modes(damping_ratio, self.n_modes, "damping_ratio"))

    def with_modes(self, **changes) -> "BridgeModel":
        """A copy with some per-mode arrays replaced (``frequency_hz``, ``damping_ratio``,
        ``modal_mass``, ``coefficients``, ``transverse``, ``decks``, ``width``, ``meta``)."""
        allowed = {"frequency_hz", "damping_ratio", "modal_mass", "coefficients", "transverse",
                   "decks", "width", "meta", "mass_per_length", "spans", "span_index",
                   "continuous"}
        for k in changes:
            if k not in allowed:
                raise ValueError(f"with_modes: unknown field {k!r}; allowed are {sorted(allowed)}")
        return replace(self, **changes)

    def select(self, modes) -> "BridgeModel":
        """A copy with only some modes (indices or a boolean mask)."""
        idx = np.arange(self.n_modes)[np.asarray(modes)]
        return replace(self, frequency_hz=self.frequency_hz[idx], damping_ratio=self.damping_ratio[idx],
                       modal_mass=self.modal_mass[idx], coefficients=self.coefficients[idx],
                       transverse=self.transverse[idx], span_index=self.span_index[idx])

    def with_mode(self, frequency_hz: float, damping_ratio: float, *, sine_term: int = 1,
                  coefficients=None, transverse=(1.0, 0.0), modal_mass: float | None = None,
                  index: int | None = None, span: int = 0) -> "BridgeModel":
        """A copy with one mode added (``index=None``) or replaced (``index``).

        Parameters
        ----------
        frequency_hz, damping_ratio : float
        sine_term : int
            The shape along x is ``sin(sine_term pi x / L)`` (ignored with ``coefficients``).
        coefficients : array_like, optional
            Sine coefficients of the new shape.
        transverse : (float, float)
            ``(b0, b1)`` across the width: ``(1, 0)`` bending, ``(0, 1/half_width)`` torsion.
        modal_mass : float, optional
            kg for the unit-max shape; default from :attr:`mass_per_length` by the rule
            of :meth:`from_modal_set`; ValueError when neither is known.
        index : int, optional
            Replace this mode instead of adding one.
        span : int
            Index of the span the mode lives on (several spans), default 0.
        """
        check_positive(frequency_hz, "frequency_hz")
        check_nonnegative(damping_ratio, "damping_ratio")
        if coefficients is None:
            k = int(sine_term)
            if k < 1:
                raise ValueError(f"sine_term={sine_term!r} must be >= 1")
            coefficients = np.zeros(max(k, self.n_terms))
            coefficients[k - 1] = 1.0
        a = np.asarray(coefficients, float).ravel()
        b = np.asarray(transverse, float).ravel()
        if b.size != 2:
            raise ValueError(f"transverse={transverse!r} must be (b0, b1)")
        si = int(span)
        if not 0 <= si < len(self.spans):
            raise ValueError(f"span={span!r} must be a span index 0..{len(self.spans) - 1}")
        if self.continuous:  # the mode lives on the whole girder
            si, Ls = 0, self.span
        else:
            Ls = self.spans[si]
        mx = _shape_max(a[None], b[None], Ls, self.width)[0]
        if mx <= 0:
            raise ValueError("the new mode's shape vanishes on the deck; check coefficients/transverse")
        a = a / mx
        if modal_mass is None:
            if self.mass_per_length is None:
                raise ValueError("with_mode: give modal_mass (kg): this bridge has no mass_per_length")
            modal_mass = float(_mass_rule(a[None], b[None], Ls, self.width,
                                          self.mass_per_length)[0])
        K = max(a.size, self.n_terms)
        A = np.zeros((self.n_modes, K))
        A[:, :self.n_terms] = self.coefficients
        a_new = np.zeros(K)
        a_new[:a.size] = a
        f, z, mm, B = (self.frequency_hz.copy(), self.damping_ratio.copy(), self.modal_mass.copy(),
                       self.transverse.copy())
        S = self.span_index.copy()
        if index is None:
            f, z, mm = np.append(f, frequency_hz), np.append(z, damping_ratio), np.append(mm, modal_mass)
            A, B, S = np.vstack([A, a_new]), np.vstack([B, b]), np.append(S, si)
            order = np.argsort(f, kind="stable")
            f, z, mm, A, B, S = f[order], z[order], mm[order], A[order], B[order], S[order]
        else:
            i = int(index)
            f[i], z[i], mm[i], A[i], B[i], S[i] = frequency_hz, damping_ratio, modal_mass, a_new, b, si
        return replace(self, frequency_hz=f, damping_ratio=z, modal_mass=mm, coefficients=A,
                       transverse=B, span_index=S)

    @property
    def description(self) -> str:
        """The bridge model in plain words (support system, modes, their source)."""
        L = " + ".join(f"{v:g}" for v in self.spans)
        if len(self.spans) == 1:
            kind = f"one simply supported span of {self.span:g} m"
        elif self.continuous:
            kind = f"a girder continuous over {len(self.spans)} spans ({L} m)"
        else:
            kind = f"{len(self.spans)} simply supported spans ({L} m)"
        f = np.sort(self.frequency_hz)
        fr = f"{f[0]:.2f} Hz" if f.size == 1 else f"{f[0]:.2f} .. {f[-1]:.2f} Hz"
        src = {"beam": " of an analytical beam", "modal_set": " identified"}.get(
            self.meta.get("source", ""), "")
        return f"{kind}; {self.n_modes} modes{src}, {fr}"

    def __repr__(self) -> str:
        sp = ("" if len(self.spans) == 1 else
              f" (continuous over {len(self.spans)} spans)" if self.continuous else
              f" ({len(self.spans)} spans)")
        rows = [f"<oma.sim.BridgeModel: span {self.span:g} m{sp}, {self.n_modes} modes, "
                f"{self.n_terms} sine terms, decks {[d[0] for d in self.decks]}>"]
        for j in range(self.n_modes):
            b0, b1 = self.transverse[j]
            rows.append(f"  {j + 1:2d}: {self.frequency_hz[j]:9.4f} Hz  zeta={100 * self.damping_ratio[j]:6.3f} %"
                        f"  M={self.modal_mass[j]:.5g} kg  b=({b0:.3g}, {b1:.3g})")
        return "\n".join(rows)


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Matrix product without BLAS: a threaded BLAS call leaves its threads spinning for a
    while, which on a small machine slows the numba time-stepping kernels that follow."""
    return np.einsum("ij,jk->ik", a, b)


def _real_shape(v: np.ndarray) -> np.ndarray:
    """A complex shape rotated so that its largest component is real, then its real part."""
    v = np.asarray(v)
    if np.iscomplexobj(v):
        i = int(np.argmax(np.abs(v)))
        v = v * np.exp(-1j * np.angle(v[i]))
        return np.real(v).astype(float)
    return v.astype(float)


def _ridge(G: np.ndarray, v: np.ndarray, pen: np.ndarray) -> np.ndarray:
    """Least squares ``G a = v`` with a tiny curvature penalty (minimum-curvature when underdetermined)."""
    scale = max(float(np.max(np.sum(G * G, axis=0))), 1e-300)
    lam = 1e-8 * scale / float(pen.max() ** 2)
    A = np.vstack([G, np.sqrt(lam) * np.diag(pen)])
    b = np.concatenate([v, np.zeros(pen.size)])
    return np.linalg.lstsq(A, b, rcond=None)[0]


def _prior_columns(G: np.ndarray, shapes: np.ndarray, frequency_hz, n_families: int) -> list:
    """For each mode, the basis column (a continuous girder's mode, bending or torsion) it is
    taken to be.

    Modes are taken in frequency order.  A mode belongs to the family (bending: the first
    block of columns, torsion: the second) whose best column matches it best at the
    sensors (MAC); within the family it takes the lowest column not yet taken by a lower
    mode whose MAC is at least 0.8 x the best of the free ones.  So a few sensors, which
    alias a low basis mode onto high ones, do not turn the first torsion mode into the
    eighth.
    """
    n_modes = shapes.shape[1]
    K = G.shape[1] // n_families
    gg = np.sum(G * G, axis=0)
    used: set = set()
    out = [0] * n_modes
    for jj in np.argsort(np.asarray(frequency_hz, float), kind="stable"):
        v = _real_shape(shapes[:, jj])
        vv = float(v @ v)
        with np.errstate(invalid="ignore", divide="ignore"):
            mac = np.where((gg > 0) & (vv > 0), (G.T @ v) ** 2 / (gg * max(vv, 1e-300)), 0.0)
        fam = int(np.argmax([mac[f * K:(f + 1) * K].max() for f in range(n_families)]))
        cols = [c for c in range(fam * K, (fam + 1) * K) if c not in used] or \
            list(range(fam * K, (fam + 1) * K))
        best = max(mac[c] for c in cols)
        k = next(c for c in cols if mac[c] >= 0.8 * best)
        used.add(k)
        out[int(jj)] = k
    return out


def _prior_fit(G: np.ndarray, v: np.ndarray, pen: np.ndarray, k: int) -> np.ndarray:
    """Least squares ``G c = v`` about the basis column ``k`` (see :func:`_prior_columns`):
    that column scaled to the sensor values, plus the minimum-curvature correction that
    fits them (:func:`_ridge` on the remainder).  With few sensors this keeps a higher mode
    the girder's own shape between the sensors instead of the smoothest interpolant."""
    gk = float(G[:, k] @ G[:, k])
    if gk <= 0:
        return _ridge(G, v, pen)
    alpha = float(G[:, k] @ v) / gk
    c = _ridge(G, v - alpha * G[:, k], pen)
    c[k] += alpha
    return c


def _grid_values(a: np.ndarray, b: np.ndarray, L: float, width) -> np.ndarray:
    x = np.linspace(0.0, L, _GRID)
    along = _mm(np.sin(np.multiply.outer(x, np.arange(1, a.size + 1) * np.pi / L)), a[:, None])[:, 0]
    ys = np.array([width[0], width[1]])
    return np.outer(along, b[0] + b[1] * ys)


def _shape_max(A: np.ndarray, B: np.ndarray, L: float, width) -> np.ndarray:
    x = np.linspace(0.0, L, _GRID)
    along = _mm(np.sin(np.multiply.outer(x, np.arange(1, A.shape[1] + 1) * np.pi / L)), A.T)
    amax = np.max(np.abs(along), axis=0)
    # linear in y: the maximum is at an edge of the width
    bmax = np.maximum(np.abs(B[:, 0] + B[:, 1] * width[0]), np.abs(B[:, 0] + B[:, 1] * width[1]))
    return amax * bmax


def _mass_rule(A: np.ndarray, B: np.ndarray, L: float, width, m: float) -> np.ndarray:
    """``M_j = m L/2 sum_k a_jk^2 * mean over the width of (b0 + b1 y)^2``."""
    y0, y1 = width
    yc, W = 0.5 * (y0 + y1), (y1 - y0)
    mean_b2 = (B[:, 0] + B[:, 1] * yc) ** 2 + B[:, 1] ** 2 * W ** 2 / 12.0
    return m * L / 2 * np.sum(A ** 2, axis=1) * mean_b2
