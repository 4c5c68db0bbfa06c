"""Environmental models of the tracked frequencies: on temperature, or output-only (PCA)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["TemperatureModel", "PCAModel", "fit_temperature_model", "fit_pca_model"]


def _hinge(t: np.ndarray, breakpoint: float | None) -> np.ndarray:
    t = np.asarray(t, float)
    if breakpoint is None:
        return t[:, None]
    return np.column_stack([t, np.maximum(0.0, breakpoint - t)])


@dataclass
class TemperatureModel:
    """Per track: frequency (and damping) = piecewise-linear function of temperature.

    ``f_k(T) = a_k + b_k T + c_k max(0, T_b - T)``: one slope above the common
    breakpoint ``T_b`` (the deck's freezing kink) and a second one below it, or a
    straight line when the kink does not pay for itself (BIC).

    Attributes
    ----------
    breakpoint_degC : float or None
        The kink, degC (None: linear).
    frequency : list of sklearn LinearRegression
        One per track (None for a track with too few training values).
    damping : list of sklearn LinearRegression or None
    n_train : ndarray of int
        Training values per track.
    """

    breakpoint_degC: float | None
    frequency: list
    damping: list
    n_train: np.ndarray
    kind: str = "temperature"
    description: dict = field(default_factory=dict)

    def predict(self, temperature) -> np.ndarray:
        """Model frequencies, Hz, shape (n, k); NaN where the temperature is NaN."""
        return self._predict(self.frequency, temperature)

    def predict_damping(self, temperature) -> np.ndarray:
        return self._predict(self.damping, temperature)

    def _predict(self, models, temperature):
        t = np.asarray(temperature, float)
        out = np.full((t.size, len(models)), np.nan)
        ok = np.isfinite(t)
        if ok.any():
            x = _hinge(t[ok], self.breakpoint_degC)
            for k, m in enumerate(models):
                if m is not None:
                    out[ok, k] = m.predict(x)
        return out


def _fit_tracks(t, y, breakpoint):
    """LinearRegression per track on the hinge features; (models, summed BIC terms, n)."""
    from sklearn.linear_model import LinearRegression

    models, sse_terms, n_par, n_tot = [], 0.0, 0, 0
    for k in range(y.shape[1]):
        ok = np.isfinite(y[:, k]) & np.isfinite(t)
        if ok.sum() < 4:
            models.append(None)
            continue
        x = _hinge(t[ok], breakpoint)
        m = LinearRegression().fit(x, y[ok, k])
        r = y[ok, k] - m.predict(x)
        scale = np.median(y[ok, k])
        sse = max(float(np.sum((r / scale) ** 2)), 1e-300)
        n = int(ok.sum())
        sse_terms += n * np.log(sse / n)
        n_par += x.shape[1] + 1
        n_tot += n
        models.append(m)
    return models, sse_terms, n_par, n_tot


def fit_temperature_model(temperature, frequency, damping=None, *,
                          min_side: int = 5) -> TemperatureModel:
    """Fit frequency (and damping) on temperature for every track, with a freezing kink.

    The common breakpoint is found by :func:`scipy.optimize.minimize_scalar`
    (bounded, after a coarse grid) minimising the summed log residual sum of
    squares of the per-track regressions (scikit-learn ``LinearRegression`` on
    the hinge features ``[T, max(0, T_b - T)]``); the kink is kept when it
    lowers the Bayesian information criterion against straight lines.

    Parameters
    ----------
    temperature : ndarray, shape (n,)
        Training temperatures, degC (NaN rows are left out).
    frequency : ndarray, shape (n, k)
        Tracked training frequencies, Hz (NaN where a track was missed).
    damping : ndarray, shape (n, k), optional
        Tracked damping ratios, fitted with the same features.
    min_side : int
        Least training records on each side of a breakpoint.

    Returns
    -------
    TemperatureModel

    Raises
    ------
    ValueError
        Fewer than 4 training records with a temperature.
    """
    from scipy.optimize import minimize_scalar

    t = np.asarray(temperature, float)
    y = np.asarray(frequency, float)
    good = np.isfinite(t)
    if good.sum() < 4:
        raise ValueError(f"only {int(good.sum())} training record(s) have a temperature; the "
                         "temperature model needs 4 or more (check the temperature file covers "
                         "the training period, or run without --temperature)")
    lin, bic_lin_terms, p_lin, n_tot = _fit_tracks(t, y, None)
    bic_lin = bic_lin_terms + p_lin * np.log(max(n_tot, 1))
    ts = np.sort(t[good])
    best_bp, bic_bp = None, np.inf
    if ts.size >= 2 * min_side + 2 and ts[min_side] < ts[-min_side - 1]:
        lo, hi = float(ts[min_side]), float(ts[-min_side - 1])

        def obj(bp):
            return _fit_tracks(t, y, float(bp))[1]

        grid = np.linspace(lo, hi, 25)
        vals = [obj(g) for g in grid]
        i = int(np.argmin(vals))
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(obj, bounds=(a, b), method="bounded",
                              options={"xatol": 0.01})
        bp = float(res.x) if res.fun <= vals[i] else float(grid[i])
        _, terms, p_bp, n_bp = _fit_tracks(t, y, bp)
        bic_bp = terms + (p_bp + 1) * np.log(max(n_bp, 1))
        best_bp = bp
    if best_bp is not None and bic_bp < bic_lin:
        models = _fit_tracks(t, y, best_bp)[0]
        bp = best_bp
    else:
        models, bp = lin, None
    damp_models = [None] * y.shape[1]
    if damping is not None:
        damp_models = _fit_tracks(t, np.asarray(damping, float), bp)[0]
    n_train = np.array([int((np.isfinite(y[:, k]) & good).sum()) for k in range(y.shape[1])])
    desc = {"kind": "temperature", "breakpoint_degC": bp, "bic_linear": float(bic_lin),
            "bic_bilinear": None if not np.isfinite(bic_bp) else float(bic_bp),
            "tracks": []}
    for k, m in enumerate(models):
        if m is None:
            desc["tracks"].append(None)
            continue
        coef = [float(c) for c in m.coef_]
        desc["tracks"].append({"intercept_hz": float(m.intercept_),
                               "slope_hz_per_degC": coef[0],
                               "extra_slope_below_hz_per_degC": -coef[1] if len(coef) > 1 else 0.0})
    return TemperatureModel(bp, models, damp_models, n_train, description=desc)


@dataclass
class PCAModel:
    """Output-only model: the first principal components of the tracked frequencies.

    The environment moves all frequencies together along a few directions (the
    principal components that explain ``variance`` of the training variation);
    what is left in the other components is the novelty.

    Attributes
    ----------
    pca : sklearn.decomposition.PCA
        Fitted on the standardised training frequencies (all components kept).
    scaler : sklearn.preprocessing.StandardScaler
    n_environment : int
        Components taken as environmental.
    """

    pca: object
    scaler: object
    n_environment: int
    kind: str = "pca"
    description: dict = field(default_factory=dict)

    def reconstruct(self, frequency) -> np.ndarray:
        """Frequencies explained by the environmental components, Hz (NaN rows stay NaN)."""
        y = np.asarray(frequency, float)
        out = np.full(y.shape, np.nan)
        ok = np.all(np.isfinite(y), axis=1)
        if ok.any():
            z = self.pca.transform(self.scaler.transform(y[ok]))
            z[:, self.n_environment:] = 0.0
            out[ok] = self.scaler.inverse_transform(self.pca.inverse_transform(z))
        return out

    def minor_scores(self, frequency) -> np.ndarray:
        """Scores on the non-environmental components over their std, shape (n, k - q)."""
        y = np.asarray(frequency, float)
        out = np.full((y.shape[0], y.shape[1] - self.n_environment), np.nan)
        ok = np.all(np.isfinite(y), axis=1)
        if ok.any():
            z = self.pca.transform(self.scaler.transform(y[ok]))[:, self.n_environment:]
            out[ok] = z / np.sqrt(self.pca.explained_variance_[self.n_environment:])
        return out


def fit_pca_model(frequency, *, variance: float = 0.9) -> PCAModel:
    """Fit the output-only model on the tracked training frequencies (complete rows).

    Parameters
    ----------
    frequency : ndarray, shape (n, k)
        Tracked training frequencies, Hz (rows with a NaN are left out).
    variance : float
        Fraction of the training variance the environmental components explain
        (at least one component, and at least one left for the novelty).

    Raises
    ------
    ValueError
        Fewer than 2 tracks, or too few complete training rows.
    """
    from sklearn.decomposition import PCA
    from sklearn.preprocessing import StandardScaler

    y = np.asarray(frequency, float)
    ok = np.all(np.isfinite(y), axis=1)
    k = y.shape[1]
    if k < 2:
        raise ValueError(f"the output-only model needs 2 or more tracks, got {k}; give a "
                         "temperature file (--temperature)")
    if ok.sum() < k + 3:
        raise ValueError(f"only {int(ok.sum())} training records have every track; the "
                         f"output-only model needs {k + 3} or more (give more training records)")
    scaler = StandardScaler().fit(y[ok])
    pca = PCA(n_components=k).fit(scaler.transform(y[ok]))
    cum = np.cumsum(pca.explained_variance_ratio_)
    q = int(min(max(1, np.searchsorted(cum, variance) + 1), k - 1))
    desc = {"kind": "pca", "n_environment": q,
            "explained_variance_ratio": [float(v) for v in pca.explained_variance_ratio_]}
    return PCAModel(pca, scaler, q, description=desc)
