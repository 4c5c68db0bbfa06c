"""Novelty: a Hotelling T^2 over the residuals of all tracks, its threshold, persistent alarms."""

from __future__ import annotations

import numpy as np

__all__ = ["fit_covariance", "hotelling_t2", "f_limit", "persistent_alarms"]


def fit_covariance(residuals: np.ndarray, *, robust: bool = True, cut: float = 5.0):
    """Training covariance of the residuals (complete rows): location and covariance.

    With ``robust``, training records with a residual farther than ``cut``
    robust standard deviations (1.4826 x MAD) from the track's median are left
    out first, so a few bad training records do not inflate it; the covariance
    of the others is the classical one (``sklearn.covariance.EmpiricalCovariance``).
    (A minimum covariance determinant estimate, ``MinCovDet``, was tried: on
    30-50 training records its consistency correction underestimates the
    spread of new healthy records, so that a sixth of them exceeded a 1 %
    threshold.)

    Returns
    -------
    (location, covariance, n_used)
    """
    from sklearn.covariance import EmpiricalCovariance

    r = np.asarray(residuals, float)
    r = r[np.all(np.isfinite(r), axis=1)]
    p = r.shape[1]
    if robust and r.shape[0] >= p + 2:
        med = np.median(r, axis=0)
        mad = 1.4826 * np.median(np.abs(r - med), axis=0)
        keep = np.all(np.abs(r - med) <= cut * np.where(mad > 0, mad, np.inf), axis=1)
        if keep.sum() >= p + 2:
            r = r[keep]
    if r.shape[0] < p + 2:
        raise ValueError(f"only {r.shape[0]} training records have every track; the novelty "
                         f"covariance of {p} tracks needs {p + 2} or more (give more training "
                         "records)")
    est = EmpiricalCovariance().fit(r)
    cov = est.covariance_ + 1e-12 * np.trace(est.covariance_) / p * np.eye(p)
    return est.location_, cov, int(r.shape[0])


def hotelling_t2(residuals: np.ndarray, location: np.ndarray, covariance: np.ndarray,
                 *, min_tracks: int | None = None) -> np.ndarray:
    """T^2 = (r - mu)^T S^-1 (r - mu) per row; rows with missing tracks on the others.

    A row that lacks some tracks is measured with the sub-covariance of the
    tracks it has, and its distance is carried to the full dimension through
    the chi-square distribution (same tail probability), so all rows share one
    threshold.  Rows with fewer than ``min_tracks`` values (default half the
    tracks, at least 1) give NaN.
    """
    from scipy.stats import chi2

    r = np.asarray(residuals, float) - location
    n, p = r.shape
    need = max(1, (p + 1) // 2) if min_tracks is None else int(min_tracks)
    out = np.full(n, np.nan)
    inv = np.linalg.inv(covariance)
    ok = np.isfinite(r)
    full = ok.all(axis=1)
    out[full] = np.einsum("ij,jk,ik->i", r[full], inv, r[full])
    for i in np.flatnonzero(~full & (ok.sum(axis=1) >= need)):
        m = ok[i]
        d = float(r[i, m] @ np.linalg.solve(covariance[np.ix_(m, m)], r[i, m]))
        out[i] = float(chi2.isf(chi2.sf(d, m.sum()), p))
    return out


def f_limit(n: int, p: int, alpha: float = 0.01) -> float:
    """Upper control limit of T^2 for a new observation (phase II).

    ``p (n + 1)(n - 1) / (n (n - p)) F_{1 - alpha}(p, n - p)`` for a covariance
    estimated from ``n`` training records of ``p`` residuals.
    """
    from scipy.stats import f

    if n <= p:
        raise ValueError(f"the threshold needs more training records ({n}) than tracks ({p})")
    return float(p * (n + 1) * (n - 1) / (n * (n - p)) * f.ppf(1 - alpha, p, n - p))


def persistent_alarms(novelty: np.ndarray, threshold: float, *, k: int = 3,
                      m: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Alarms that need persistence: a record above the threshold with ``k`` of the
    last ``m`` valid records (itself included) above it.

    Records with a NaN novelty are skipped (they neither raise nor break a run).

    Returns
    -------
    (exceed, alarm) : boolean arrays
    """
    v = np.asarray(novelty, float)
    exceed = np.isfinite(v) & (v > threshold)
    alarm = np.zeros(v.size, dtype=bool)
    recent = []
    for i in range(v.size):
        if not np.isfinite(v[i]):
            continue
        recent.append(bool(exceed[i]))
        recent = recent[-m:]
        alarm[i] = exceed[i] and sum(recent) >= k
    return exceed, alarm
