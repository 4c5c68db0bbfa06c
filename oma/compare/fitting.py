"""Fitting an effect's parameters and the baseline calibration on the fit passages.

Bounded one-dimensional searches (a coarse grid, then Brent), coordinate by coordinate:
the errors of timing effects have narrow, multimodal minima where a simplex stalls.
Every function takes plain values: an effect, its parameters, a model builder and an
evaluator (:class:`oma.compare.passages.Evaluator`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable, Sequence

import numpy as np
from scipy import optimize

from .comparison import Comparison

__all__ = ["BAD", "pooled_spectral_log", "realisations", "effect_error", "fit_effect",
           "grid_then_brent", "coordinate_descent", "calibrated", "shape_error", "calibrate",
           "refine", "at_bound"]

#: error of a parameter set the simulator refuses
BAD = 1e3


def pooled_spectral_log(comparisons, phase: str = "forced") -> float:
    """The spectral_log error of the expected spectrum of several realisations.

    Band mean squares of the simulations are averaged over the realisations and
    the sensors (the expected band power of a random excitation), the measured
    noise level is added, and the mean over the bands below the cutoff of
    ``|ln(R_N / R_E)|`` is returned.  One comparison gives the pooled error of a
    deterministic model.
    """
    c0 = comparisons[0]
    if phase not in c0.phases:
        phase = "response"
    p = c0.phase_names.index(phase)
    part = [i for i, b in enumerate(c0.bands) if b.kind != "passing"
            and (c0.lowpass is None or b.low < c0.lowpass.cutoff)]
    sim = np.mean([np.mean(c.band_rms_simulated[:, p][:, part] ** 2, axis=0)
                   for c in comparisons], axis=0)
    meas = np.mean(c0.band_rms_measured[:, p][:, part] ** 2, axis=0)
    if "approach" in c0.phases:
        pa = c0.phase_names.index("approach")
        sim = sim + np.mean(c0.band_rms_measured[:, pa][:, part] ** 2, axis=0)
    tiny = 1e-24 * max(float(meas.max()), 1e-300)
    return float(np.mean(np.abs(0.5 * np.log(np.maximum(sim, tiny) / np.maximum(meas, tiny)))))


def realisations(effect, k: int) -> list:
    """``k`` seeded copies of a stochastic effect (the effect itself otherwise)."""
    if not effect.stochastic or not hasattr(effect, "seed") or k <= 1:
        return [effect]
    return [replace(effect, seed=int(effect.seed) + i) for i in range(k)]


def effect_error(effect, comparisons) -> float:
    """The error ``effect`` is judged on, of one comparison (or pooled realisations)."""
    if effect.stochastic:
        return pooled_spectral_log(comparisons, effect.judged_on[1])
    return effect.error(comparisons[0])


def _to_search(p, v):
    return math.log(v) if p.log else float(v)


def _from_search(p, z):
    return float(math.exp(z)) if p.log else float(z)


def at_bound(params, values, *, rel: float = 0.01) -> list[str]:
    """Names of the parameters whose fitted value lies within ``rel`` of the search
    range from one of its bounds."""
    out = []
    for p, v in zip(params, values):
        lo, hi, z = _to_search(p, p.low), _to_search(p, p.high), _to_search(p, max(v, 1e-300)
                                                                              if p.log else v)
        if min(z - lo, hi - z) <= rel * (hi - lo):
            out.append(p.name)
    return out


def _memoised(error_of: Callable):
    """``(objective, cache)``: ``objective(z)`` is ``error_of(z)`` computed once per point of
    the search space, :data:`BAD` where the simulator refuses the model (ValueError) or the
    error is not finite."""
    cache = {}

    def objective(z):
        key = tuple(np.round(z, 10))
        if key not in cache:
            try:
                e = float(error_of(z))
                cache[key] = e if math.isfinite(e) else BAD
            except ValueError:
                cache[key] = BAD
        return cache[key]

    return objective, cache


def fit_effect(effect, params: Sequence, build: Callable, evaluate, names: Sequence[str], *,
               max_evaluations: int = 14, n_realisations: int = 1):
    """Minimise the effect's error, averaged over the passages ``names``.

    Parameters
    ----------
    effect : Effect
    params : sequence of Parameter
        The parameters to fit (their ``start`` is the first guess).
    build : callable
        ``build(name, effect_copy, values) -> PassageModel`` with the effect applied.
    evaluate : Evaluator
    names : sequence of str
        Fit passages.
    max_evaluations : int
        Brent iterations per coordinate.
    n_realisations : int
        Realisations pooled for a stochastic effect.

    Returns
    -------
    values : list of float
    error : float or None
        The mean error at ``values`` (None without parameters).
    n : int
        Distinct parameter sets evaluated.
    """
    if not params:
        return [], None, 0
    lo = np.array([_to_search(p, p.low) for p in params])
    hi = np.array([_to_search(p, p.high) for p in params])
    x0 = np.clip([_to_search(p, p.start) for p in params], lo, hi)
    def values(z):
        return [_from_search(p, v) for p, v in zip(params, z)]

    def error_of(z):
        return np.mean([effect_error(effect, [evaluate(build(n, e, values(z)), n, dtw=False)
                                              for e in realisations(effect, n_realisations)])
                        for n in names])

    objective, cache = _memoised(error_of)

    if len(params) == 1:
        best = [grid_then_brent(lambda z: objective([z]), x0[0], lo[0], hi[0],
                                max_evaluations, n_grid=max(3, int(params[0].grid)))]
    else:
        best, _ = coordinate_descent(objective, x0, lo, hi, rounds=2,
                                     evaluations=max_evaluations,
                                     grids=[max(3, int(p.grid)) for p in params])
        best = list(best)
    return values(best), objective(best), len(cache)


def grid_then_brent(line: Callable, start: float, lo: float, hi: float, evaluations: int,
                    n_grid: int = 9) -> float:
    """1-D bounded minimum: a coarse grid over the whole range (timing errors are
    multimodal: a speed or a frequency off by a little locks onto the next oscillation),
    then a bounded Brent search in the cell around the best grid point; the best of the
    Brent result, the grid point and ``start``."""
    grid = np.linspace(lo, hi, n_grid)
    vals = [line(g) for g in grid]
    e_start = line(start)
    k = int(np.argmin(vals))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    res = optimize.minimize_scalar(line, bounds=(a, b), method="bounded",
                                   options={"xatol": 2e-3 * (hi - lo), "maxiter": evaluations})
    cands = [(res.fun, res.x), (vals[k], grid[k]), (e_start, start)]
    return float(min(cands, key=lambda c: c[0])[1])


def coordinate_descent(objective: Callable, x0, lo, hi, *, rounds: int = 2,
                       evaluations: int = 12, grids: Sequence[int] | None = None):
    """Bounded minimisation by cycling 1-D bounded searches over the coordinates.

    With ``grids`` the first round scans each coordinate on its grid before the Brent
    search (:func:`grid_then_brent`); later rounds search locally.  Returns ``(x, f)``.
    """
    x = np.clip(np.array(x0, float), lo, hi)
    fx = objective(x)
    for r in range(rounds):
        before = fx
        for i in range(x.size):
            def line(v, i=i):
                z = x.copy()
                z[i] = v
                return objective(z)

            if r == 0 and grids is not None and grids[i] > 3:
                v = grid_then_brent(line, x[i], lo[i], hi[i], evaluations, n_grid=grids[i])
                fv = line(v)
            else:
                res = optimize.minimize_scalar(line, bounds=(lo[i], hi[i]), method="bounded",
                                               options={"xatol": 1e-3 * (hi[i] - lo[i]),
                                                        "maxiter": evaluations})
                v, fv = res.x, res.fun
            if fv < fx:
                x[i], fx = v, fv
        if before - fx <= 1e-4 * max(before, 1e-12):
            break
    return x, fx


def calibrated(model, calibration, skip=()):
    """``model`` with the baseline calibration applied (except the quantities in ``skip``)."""
    b = model.bridge
    sf, sd = calibration.get("frequency_scale", 1.0), calibration.get("damping_scale", 1.0)
    if "frequency" not in skip and sf != 1.0:
        b = b.with_frequencies(sf)
    if "damping" not in skip and sd != 1.0:
        b = b.with_damping(np.minimum(b.damping_ratio * sd, 0.5))
    return model if b is model.bridge else model.replace(bridge=b)


def shape_error(c: Comparison) -> float:
    """nMAE of the free decay after the best amplitude scale: what frequency and damping
    decide, and a load or a payload does not."""
    phase = "free" if "free" in c.phases else "response"
    sl = c.phase_slice(phase)
    n, e = c.simulated.data[:, sl], c.measured.data[:, sl]
    nn = float(np.sum(n * n))
    k = float(np.sum(n * e) / nn) if nn > 0 else 1.0
    den = float(np.sum(np.abs(e)))
    return float(np.sum(np.abs(k * n - e)) / den) if den > 0 else BAD


def calibrate(model, evaluate, name: str, f_tol: float, z_tol: float,
              max_evaluations: int = 14) -> dict:
    """Frequency and damping scales within the identification uncertainty that best fit
    passage ``name``.

    First the free decay up to an amplitude factor (what frequency and damping alone
    decide; coordinate descent on log scales within ``+-f_tol`` and ``+-z_tol``), then
    the frequency on the whole response; never worse than no calibration on the whole
    response of that passage.

    Returns
    -------
    dict
        'frequency_scale', 'damping_scale'.
    """
    lo = np.array([-math.log1p(f_tol), -math.log1p(z_tol)])
    hi = -lo
    comps = {}

    def comparison(z):
        key = tuple(np.round(z, 10))
        if key not in comps:
            cal = {"frequency_scale": math.exp(z[0]), "damping_scale": math.exp(z[1])}
            try:
                comps[key] = evaluate(calibrated(model, cal), name, dtw=False)
            except ValueError:
                comps[key] = None
        return comps[key]

    def shape(z):
        c = comparison(z)
        return BAD if c is None else shape_error(c)

    def whole(z):
        c = comparison(z)
        return BAD if c is None else c.error("nmae")

    z, _ = coordinate_descent(shape, np.zeros(2), lo, hi, rounds=2, evaluations=max_evaluations)
    # then the whole response, frequency only: an amplitude error (a load) must not be
    # taken up by the damping
    z = np.array([grid_then_brent(lambda v: whole([v, z[1]]), z[0], lo[0], hi[0],
                                  max_evaluations, n_grid=5), z[1]])
    if whole(z) > whole(np.zeros(2)):
        # the free decay misled the damping (e.g. it is mistimed by a speed change): keep
        # the damping as given
        z = np.array([grid_then_brent(lambda v: whole([v, 0.0]), 0.0, lo[0], hi[0],
                                      max_evaluations, n_grid=5), 0.0])
        if whole(z) > whole(np.zeros(2)):
            z = np.zeros(2)
    return {"frequency_scale": float(math.exp(z[0])), "damping_scale": float(math.exp(z[1]))}


def refine(effect, params, values, build: Callable, calibration: dict, skip, evaluate,
           names: Sequence[str], f_tol: float, z_tol: float, max_evaluations: int = 14):
    """Fit the effect's parameters together with the calibration dimensions it leaves
    free, from ``values`` and ``calibration``.

    ``build(name, calibration, values) -> PassageModel``.  Returns ``(values, calibration)``.
    """
    dims = [d for d in ("frequency", "damping") if d not in skip]
    tol = {"frequency": f_tol, "damping": z_tol}
    lo = [_to_search(p, p.low) for p in params] + [-math.log1p(tol[d]) for d in dims]
    hi = [_to_search(p, p.high) for p in params] + [math.log1p(tol[d]) for d in dims]
    x0 = [_to_search(p, v) for p, v in zip(params, values)] + \
        [math.log(calibration[f"{d}_scale"]) for d in dims]
    x0 = np.clip(np.array(x0, float), lo, hi)
    n_p = len(params)

    def unpack(z):
        vals = [_from_search(p, v) for p, v in zip(params, z[:n_p])]
        cal = dict(calibration)
        for d, v in zip(dims, z[n_p:]):
            cal[f"{d}_scale"] = float(math.exp(v))
        return vals, cal

    def error_of(z):
        vals, cal = unpack(z)
        return np.mean([effect.error(evaluate(build(n, cal, vals), n, dtw=False))
                        for n in names])

    objective, _ = _memoised(error_of)

    z, _ = coordinate_descent(objective, x0, np.array(lo), np.array(hi), rounds=2,
                              evaluations=max_evaluations)
    return unpack(z)


def joint_refine(params: Sequence, values: Sequence, stack_params: Sequence,
                 stack_values: Sequence, build: Callable, error: Callable, evaluate,
                 names: Sequence[str], max_evaluations: int = 10):
    """Fit a candidate's parameters together with those of the effects added before it.

    Forward selection fits each new effect on the residual the earlier ones leave; an
    earlier effect may have taken up part of what the new one explains (a frequency
    factor that detunes a resonance to match an amplitude that heavier axles explain).
    Coordinate descent over both, from the values found one at a time.

    Parameters
    ----------
    params, values : sequence
        The candidate's Parameters and fitted values.
    stack_params : sequence of sequence of Parameter
        Per earlier effect, the Parameters it was fitted with.
    stack_values : sequence of mapping
        Per earlier effect, its values (name -> value).
    build : callable
        ``build(name, stack_values, values) -> PassageModel``.
    error : callable
        ``error(comparison) -> float`` (the candidate's judged error).
    evaluate : Evaluator
    names : sequence of str
        Fit passages.

    Returns
    -------
    values : list of float
    stack_values : list of dict
    error : float
    """
    flat = [(i, p) for i, ps in enumerate(stack_params) for p in ps
            if p.name in stack_values[i]]
    allp = [p for _, p in flat] + list(params)
    lo = np.array([_to_search(p, p.low) for p in allp])
    hi = np.array([_to_search(p, p.high) for p in allp])
    x0 = np.clip([_to_search(p, stack_values[i][p.name]) for i, p in flat]
                 + [_to_search(p, v) for p, v in zip(params, values)], lo, hi)
    n_s = len(flat)

    def unpack(z):
        sv = [dict(v) for v in stack_values]
        for (i, p), v in zip(flat, z[:n_s]):
            sv[i][p.name] = _from_search(p, v)
        return [_from_search(p, v) for p, v in zip(params, z[n_s:])], sv

    def error_of(z):
        vals, sv = unpack(z)
        return np.mean([error(evaluate(build(n, sv, vals), n, dtw=False)) for n in names])

    objective, _ = _memoised(error_of)

    z, _ = coordinate_descent(objective, x0, lo, hi, rounds=2, evaluations=max_evaluations)
    vals, sv = unpack(z)
    return vals, sv, objective(z)
