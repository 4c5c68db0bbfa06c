"""Forward selection of effects: score every candidate on the residual, fit it on the fit
passages, validate it on the others, add the best one that validates, repeat.

Everything here is a plain function over values: a :class:`Setting` (what stays fixed
for the whole diagnosis), the stack of effects added so far, and the comparisons of the
current model.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np

from .fitting import (at_bound, calibrated, effect_error, fit_effect, joint_refine,
                      pooled_spectral_log, realisations, refine)
from .result import CandidateResult, Step

__all__ = ["Setting", "judged_error", "errors_of", "thresholds_for", "seed_from_evidence",
           "score_candidate", "pick", "forward_selection", "build_model"]


@dataclass(frozen=True)
class Setting:
    """What stays fixed while candidates are scored.

    Attributes
    ----------
    setups : mapping
        Passage -> PassageSetup.
    evaluate : Evaluator
    fit, validation : tuple of str
        Passages the parameters are fitted on / judged on.
    floors : mapping
        Passage -> {metric: noise floor}.
    calibration : mapping
        The baseline calibration ('frequency_scale', 'damping_scale').
    evidence : mapping
        What other steps measured: 'free_decay' -> {passage: [(f_hz, zeta), ...]}.
    penalty, min_improvement, min_improvement_later, noise_factor : float
    max_evaluations, realisations : int
    calibrate, refine : bool
    f_tol, z_tol : float
    """

    setups: Mapping
    evaluate: Callable
    fit: tuple
    validation: tuple
    floors: Mapping
    calibration: Mapping
    evidence: Mapping = field(default_factory=dict)
    penalty: float = 0.03
    min_improvement: float = 0.25
    min_improvement_later: float = 0.15
    noise_factor: float = 1.0
    max_evaluations: int = 14
    realisations: int = 3
    calibrate: bool = True
    refine: bool = True
    f_tol: float = 0.005
    z_tol: float = 0.3

    @property
    def passages(self) -> tuple:
        return tuple(self.fit) + tuple(n for n in self.validation if n not in self.fit)


def judged_error(c, metric: str) -> float:
    """A metric as the diagnosis judges it: spectral_log while the train is on the bridge,
    the others over the whole response."""
    if metric == "spectral_log":
        return pooled_spectral_log([c])
    return c.error(metric, "response")


def errors_of(c) -> dict:
    """The four metrics of one comparison."""
    return {m: judged_error(c, m) for m in ("nmae", "nmae_dtw", "nmae_spectral", "spectral_log")}


def _mean(vals) -> float:
    v = [x for x in vals if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else float("nan")


def thresholds_for(current: Mapping, setting: Setting, metric: str, step: int = 1) -> dict:
    """Validation passage -> the error fall required on ``metric``: the larger of
    ``min_improvement`` (``min_improvement_later`` from the second step on) times the
    current error and ``noise_factor`` times the noise floor."""
    share = setting.min_improvement if step <= 1 else setting.min_improvement_later
    out = {}
    for n in setting.validation:
        e0 = judged_error(current[n], metric)
        fl = setting.floors.get(n, {}).get(metric, 0.0)
        fl = fl if fl is not None and math.isfinite(fl) else 0.0
        out[n] = max(share * e0, setting.noise_factor * fl)
    return out


def build_model(setting: Setting, name: str, stack: Sequence, calibration: Mapping,
                candidate=None, values=None, skip: Sequence[str] = ()):
    """The model of passage ``name``: the baseline calibrated (except what the effects in
    the stack or ``candidate`` set themselves), then every effect of ``stack`` (pairs of
    effect and values), then ``candidate`` with ``values``."""
    skip = set(skip)
    for eff, _ in stack:
        skip |= set(getattr(eff, "overrides", ()))
    if candidate is not None:
        skip |= set(getattr(candidate, "overrides", ()))
    m = calibrated(setting.setups[name].model, calibration, tuple(skip))
    for eff, vals in stack:
        m = eff.apply(m, vals)
    if candidate is not None:
        m = candidate.apply(m, values)
    return m


def _free_decay_frequencies(evidence: Mapping, names: Sequence[str]) -> list:
    fd = (evidence or {}).get("free_decay") or {}
    out = []
    for n in names:
        for row in fd.get(str(n), ()):
            f = float(row[0]) if not isinstance(row, Mapping) else float(row.get("frequency_hz",
                                                                               np.nan))
            if math.isfinite(f) and f > 0:
                out.append(f)
    return out


def seed_from_evidence(effect, params: Sequence, model, evidence: Mapping,
                       names: Sequence[str]) -> tuple:
    """Start values from what the damping step measured in the free decays.

    A parameter ``frequency_scale`` (mode 1) or ``frequency_scale_<k>`` (mode k) starts at
    the ratio of the free-decay frequency nearest mode k (within 15 %) to the model's;
    the others keep their start.
    """
    freqs = _free_decay_frequencies(evidence, names)
    if not freqs:
        return tuple(params)
    f_model = np.asarray(model.bridge.frequency_hz, float)
    out = []
    for p in params:
        k = None
        if p.name == "frequency_scale":
            k = 1
        elif p.name.startswith("frequency_scale_") and p.name.rsplit("_", 1)[1].isdigit():
            k = int(p.name.rsplit("_", 1)[1])
        if k is None or k > f_model.size:
            out.append(p)
            continue
        f0 = f_model[k - 1]
        near = [f for f in freqs if abs(f / f0 - 1) < 0.15]
        if not near:
            out.append(p)
            continue
        ratio = float(np.median(near) / f0)
        out.append(replace(p, start=float(np.clip(ratio, p.low, p.high))))
    return tuple(out)


def _sentence(eff, values: Mapping) -> str:
    describe = getattr(eff, "describe", None)
    if callable(describe):
        try:
            return str(describe(dict(values)))
        except Exception:  # noqa: BLE001 - words only
            return ""
    return ""


def score_candidate(eff, setting: Setting, *, step: int, stack: Sequence, current: Mapping,
                    say: Callable = lambda m: None, stack_params: Sequence = ()):
    """Configure, fit and validate one candidate on top of the current model.

    Parameters
    ----------
    eff : Effect
    setting : Setting
    step : int
        1 on the baseline residual, 2 after one added effect, ...
    stack : sequence of (Effect, values)
        Effects added so far.
    current : mapping
        Passage -> Comparison of the current model (baseline + stack).
    stack_params : sequence of sequence of Parameter, optional
        The Parameters each effect of ``stack`` was fitted with: from the second step on,
        a promising candidate is then fitted together with them (their refitted values
        in ``stack_parameters`` of the result).

    Returns
    -------
    CandidateResult, or None when the simulator refused the fitted model.
    """
    t0 = time.perf_counter()
    ev = setting.evaluate
    n0 = ev.n
    fit, val = setting.fit, setting.validation
    cal = dict(setting.calibration)
    model0 = build_model(setting, fit[0], stack, cal)
    ctx = {"model": model0, "baseline": current, "passage": fit[0], "step": step,
           "added": [e.name for e, _ in stack], **dict(setting.evidence)}
    sig = float(np.clip(eff.signature(current[fit[0]], ctx), 0.0, 1.0))
    eff_c = eff.configure(model0, current[fit[0]], ctx)
    params = tuple(eff_c.parameters_for(model0, current[fit[0]], ctx))
    params = seed_from_evidence(eff_c, params, model0, setting.evidence, fit)
    metric = eff_c.judged_on[0]

    def build(n, e, vals, calibration=None):
        return build_model(setting, n, stack, cal if calibration is None else calibration,
                           e, vals)

    values, e_fit, _ = fit_effect(eff_c, params, lambda n, e, v: build(n, e, v), ev, fit,
                                  max_evaluations=setting.max_evaluations,
                                  n_realisations=setting.realisations)
    e0_fit = _mean([effect_error(eff_c, [current[n]]) for n in fit])
    if (step == 1 and setting.calibrate and setting.refine and params and not eff_c.stochastic
            and e_fit is not None and e_fit < 0.98 * e0_fit):
        # promising: fit it together with the calibration it leaves free
        values, cal = refine(eff_c, params, values,
                             lambda n, c, v: build_model(setting, n, stack, c, eff_c, v),
                             cal, tuple(eff_c.overrides), ev, fit, setting.f_tol,
                             setting.z_tol, setting.max_evaluations)
    stack_values = ()
    if (step > 1 and setting.refine and params and not eff_c.stochastic and stack_params
            and len(stack_params) == len(stack) and any(stack_params)
            and not any(getattr(e, "stochastic", False) for e, _ in stack)
            and e_fit is not None and e_fit < 0.98 * e0_fit):
        # promising on top of the earlier effects: fit it together with them
        def build_joint(n, sv, vals):
            return build_model(setting, n, [(e, v) for (e, _), v in zip(stack, sv)], cal,
                               eff_c, vals)

        v2, sv2, e2 = joint_refine(params, values, stack_params, [v for _, v in stack],
                                   build_joint, eff_c.error, ev, fit,
                                   max_evaluations=setting.max_evaluations)
        if e2 < e_fit:
            values, e_fit = v2, e2
            stack_values = tuple(MappingProxyType(v) for v in sv2)
            stack = [(e, dict(v)) for (e, _), v in zip(stack, sv2)]
    try:
        reals = realisations(eff_c, setting.realisations)
        mods = {n: build(n, eff_c, values) for n in setting.passages}
        all_comps = {n: [ev(build(n, e, values), n) for e in reals] for n in setting.passages}
    except ValueError as exc:
        say(f"    {eff_c.name}: the simulator refused the fitted model ({exc})")
        return None
    comps = {n: v[0] for n, v in all_comps.items()}
    per_val = {n: (effect_error(eff_c, [current[n]]), effect_error(eff_c, all_comps[n]))
               for n in val}
    before = {"fit": e0_fit, "validation": _mean([b for b, _ in per_val.values()])}
    after = {"fit": _mean([effect_error(eff_c, all_comps[n]) for n in fit]),
             "validation": _mean([a for _, a in per_val.values()])}
    thr = _mean(thresholds_for(current, setting, metric, step).values())
    drop = before["validation"] - after["validation"]
    rel = drop / before["validation"] if before["validation"] > 0 else 0.0
    departs = eff_c.departs(values, params)
    bound = tuple(at_bound(params, values)) if params else ()
    # a fit ending on a bound found no minimum inside the range: it never counts alone
    consistent = step <= 1 or all(a < b for b, a in per_val.values())
    significant = bool(drop > thr and after["fit"] < before["fit"] and departs and not bound
                       and consistent)
    gain = float(np.clip(rel - setting.penalty * len(params), 0.0, 1.0))
    score = 0.85 * gain + 0.15 * sig
    pdict = dict(zip((p.name for p in params), values))
    try:
        evidence = eff_c.evidence(current[fit[0]], ctx)
    except Exception as exc:  # noqa: BLE001 - evidence is words only
        evidence = f"{eff_c.description} ({exc})"
    words = _sentence(eff_c, pdict)
    if words:
        evidence += f". Fitted: {words}"
    fits = ", ".join(fit)
    vals = ", ".join(val)
    evidence += (f". Fitted on passage {fits}, it changes the {metric} of passage {vals} "
                 f"from {before['validation']:.3f} to {after['validation']:.3f}"
                 + (f" but {', '.join(bound)} ended on a bound of the search range (no "
                    "minimum inside it)." if bound else
                    " (beyond the noise)." if significant else
                    " (within the identification uncertainty of the baseline)."
                    if not departs else " (not beyond the noise and the required fall)."))
    res = CandidateResult(
        effect=eff_c.name, score=score, signature=sig, parameters=MappingProxyType(pdict),
        units=MappingProxyType({p.name: p.units for p in params}), metric=metric,
        error_before=MappingProxyType(before), error_after=MappingProxyType(after),
        errors_after=MappingProxyType({n: errors_of(c) for n, c in comps.items()}),
        improvement=rel, significant=significant, n_evaluations=ev.n - n0,
        evidence=evidence, comparisons=MappingProxyType(comps), models=MappingProxyType(mods),
        requires=tuple(eff_c.requires), seconds=time.perf_counter() - t0,
        calibration=MappingProxyType(cal), at_bound=bound,
        validation_errors=MappingProxyType(per_val), step=step, effect_object=eff_c,
        fitted_parameters=tuple(params), stack_parameters=stack_values)
    say(f"    {eff_c.name}: validation {metric} {before['validation']:.3f} -> "
        f"{after['validation']:.3f}{' *' if significant else ''}"
        f"{' (at a bound: ' + ', '.join(bound) + ')' if bound else ''} "
        f"({res.n_evaluations} simulations, {res.seconds:.1f} s)")
    return res


def rank(results: Sequence) -> list:
    """Significant first, then by score; fits at a bound after all the others."""
    return sorted(results, key=lambda r: (bool(r.at_bound), not r.significant, -r.score,
                                          r.effect))


def pick(results: Sequence, setting: Setting, current: Mapping):
    """The candidate to add: the best significant one, or a significant candidate that
    needs it underneath and does clearly better (the most specific effect); None."""
    sig = [r for r in rank(results) if r.significant]
    if not sig:
        return None
    top = sig[0]
    for r in sig[1:]:
        if top.effect in r.requires:
            thr = _mean(thresholds_for(current, setting, r.metric).values())
            own_top = _mean([top.errors_after[n][r.metric] for n in setting.validation])
            if r.error_after["validation"] < own_top - thr:
                return r
    return top


def _step(setting, winner, current, stack_comps, metric="nmae") -> Step:
    before = {"fit": _mean([judged_error(current[n], metric) for n in setting.fit]),
              "validation": _mean([judged_error(current[n], metric)
                                   for n in setting.validation])}
    after = {"fit": _mean([judged_error(stack_comps[n], metric) for n in setting.fit]),
             "validation": _mean([judged_error(stack_comps[n], metric)
                                  for n in setting.validation])}
    return Step(winner, MappingProxyType(before), MappingProxyType(after), metric,
                MappingProxyType(dict(stack_comps)))


def forward_selection(candidates: Sequence, setting: Setting, baseline: Mapping, *,
                      max_steps: int = 3, max_parameters: int | None = None,
                      refit: int = 4, say: Callable = lambda m: None):
    """Add effects one after another while one validates.

    Parameters
    ----------
    candidates : sequence of Effect
        Applicable effects.
    setting : Setting
    baseline : mapping
        Passage -> Comparison of the calibrated baseline.
    max_steps : int
        Most effects added.
    max_parameters : int, optional
        Most parameters fitted in all the added effects together: what the fit passages
        can validate (default 4 per fit passage).
    refit : int
        From the second step on, how many candidates are refitted on the new residual
        (the most promising: the earlier fall of their fit error and their signature on
        the new residual).

    Returns
    -------
    steps : list of Step
    rounds : list of list of CandidateResult
        Every step's candidates, ranked.
    timings : dict
        Seconds per step.
    """
    max_parameters = 4 * len(setting.fit) if max_parameters is None else int(max_parameters)
    stack: list = []
    steps: list = []
    rounds: list = []
    timings: dict = {}
    current = dict(baseline)
    remaining = list(candidates)
    n_params = 0
    prior: dict = {}
    stack_params: list = []
    for step in range(1, max_steps + 1):
        t0 = time.perf_counter()
        pool = [e for e in remaining if len(e.parameters) + n_params <= max_parameters
                or not e.parameters]
        if not pool:
            say(f"step {step}: the fit passages cannot validate more parameters "
                f"({n_params} fitted); stop")
            break
        if step > 1:
            model0 = build_model(setting, setting.fit[0], stack, setting.calibration)
            ctx = {"model": model0, "baseline": current, "passage": setting.fit[0],
                   **dict(setting.evidence)}

            def promise(e):
                try:
                    s = float(np.clip(e.signature(current[setting.fit[0]], ctx), 0, 1))
                except Exception:  # noqa: BLE001
                    s = 0.0
                return prior.get(e.name, 0.0) + 0.5 * s

            pool = sorted(pool, key=promise, reverse=True)[:max(1, int(refit))]
        say(f"step {step}: {len(pool)} candidate(s) on the "
            + ("baseline residual" if step == 1 else
               f"residual with {', '.join(e.name for e, _ in stack)}"))
        results = []
        for k, eff in enumerate(pool):
            say(f"[{step}.{k + 1}/{len(pool)}] {eff.name}")
            r = score_candidate(eff, setting, step=step, stack=stack, current=current, say=say,
                                stack_params=stack_params)
            if r is not None:
                results.append(r)
                if step == 1:
                    b = r.error_before["fit"]
                    prior[r.effect] = (1 - r.error_after["fit"] / b) if b > 0 else 0.0
        results = rank(results)
        rounds.append(results)
        winner = pick(results, setting, current)
        timings[f"step {step}"] = time.perf_counter() - t0
        if winner is None:
            say(f"step {step}: nothing lowers the validation error beyond the noise; stop")
            break
        if winner.stack_parameters:
            # the winner was fitted together with the earlier effects: their new values
            stack = [(e, dict(v)) for (e, _), v in zip(stack, winner.stack_parameters)]
            steps = [replace(s_, parameters=MappingProxyType(dict(v)))
                     for s_, v in zip(steps, winner.stack_parameters)]
            say(f"step {step}: refitted with it: " + "; ".join(
                f"{e.name} " + ", ".join(f"{k} = {x:.4g}" for k, x in v.items())
                for (e, _), v in zip(stack, winner.stack_parameters)))
        stack.append((winner.effect_object, dict(winner.parameters)))
        stack_params.append(tuple(winner.fitted_parameters))
        setting = replace(setting, calibration=dict(winner.calibration))
        n_params += len(winner.parameters)
        steps.append(_step(setting, winner, current, winner.comparisons))
        say(f"step {step}: + {winner.effect}")
        current = dict(winner.comparisons)
        remaining = [e for e in remaining if e.name != winner.effect]
        if winner.effect_object is not None and winner.effect_object.stochastic:
            say("a stochastic effect was added: the residual is random from here; stop")
            break
    return steps, rounds, timings
