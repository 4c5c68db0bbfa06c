"""Diagnose the missing physical effects: the public entry points.

:func:`diagnose` takes baseline models and measured records; :func:`diagnose_scenario`
takes a scenario (its records, sensors and the damping measured in its free decays).
Both run the same chain of small functions (:mod:`oma.compare.fitting`,
:mod:`oma.compare.selection`, :mod:`oma.compare.verdict`, :mod:`oma.compare.sanity`):
calibrate the baseline within the identification uncertainty, score every candidate
effect on the residual, fit it on the fit passages, validate it on the others, add the
best that validates, repeat on the new residual, then name the verdict.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields, replace
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np

from ..sim.effects import EFFECT_NAMES, get_effect
from .fitting import calibrate as _calibrate
from .fitting import calibrated, pooled_spectral_log
from .history import ErrorHistory
from .passages import (Evaluator, PassageSetup, as_named, default_simulate, make_setup,
                       resolve_passage, t_exit)
from .result import CandidateResult, Diagnosis, Step, strict_json
from .sanity import inverted_sensor_warnings, speed_spread_warning
from .selection import Setting, forward_selection, judged_error
from .verdict import decide_verdict

__all__ = ["CandidateResult", "Diagnosis", "Step", "DiagnoseOptions", "diagnose",
           "diagnose_scenario", "PassageSetup", "default_simulate", "pooled_spectral_log",
           "error_history", "free_decay_evidence", "strict_json"]

#: kept for callers of the former private name
_t_exit = t_exit


@dataclass(frozen=True)
class DiagnoseOptions:
    """How hard the diagnosis looks and what counts.

    Attributes
    ----------
    penalty : float
        Subtracted from the relative validation improvement per fitted parameter (score).
    min_improvement : float
        Smallest relative fall of the validation error that counts (default 0.25).
    min_improvement_later : float
        The same from the second step on (default 0.15), where every validation
        passage must also improve: the residual left after the first effect is mostly
        the model-form error of the baseline, which no effect removes, so a second
        effect's fall is a smaller share of it; its consistency over the validation
        passages is the stronger test.
    noise_factor : float
        The fall must also exceed this times the noise floor of the validation passages.
    max_evaluations : int
        Brent iterations per parameter of a fit.
    realisations : int
        Random realisations pooled for a stochastic effect.
    calibrate : bool
        Fit a common frequency and damping scale of the baseline within the
        identification uncertainty before any effect.
    frequency_tolerance : float or None
        Relative frequency uncertainty (default from the modes' ``frequency_std``, else
        0.005).
    damping_tolerance : float
        Relative damping uncertainty (default 0.3).
    refine : bool
        Refit a promising effect of the first step together with the calibration.
    max_steps : int
        Most effects added (default 3).
    max_parameters : int or None
        Most parameters fitted in all added effects (default 4 per fit passage).
    refit : int
        Candidates refitted at each step after the first.
    none_factor, none_margin : float
        The calibrated baseline "matches within the noise" when its validation nMAE is
        at most ``none_factor`` x noise floor + ``none_margin``.  The margin (default
        0.2) is the model-form error a modal baseline keeps against a real structure:
        with the identified modes and the rail on its sleepers, a modal model misses a
        finite-element train-track-bridge simulation without any hidden effect by nMAE
        0.10-0.16 (0.08-0.11 with the structure's exact modes).
    compare_options : mapping or None
        Extra keywords of :func:`oma.compare.compare`.
    """

    penalty: float = 0.03
    min_improvement: float = 0.25
    min_improvement_later: float = 0.15
    noise_factor: float = 1.0
    max_evaluations: int = 14
    realisations: int = 3
    calibrate: bool = True
    frequency_tolerance: float | None = None
    damping_tolerance: float = 0.3
    refine: bool = True
    max_steps: int = 3
    max_parameters: int | None = None
    refit: int = 4
    none_factor: float = 1.5
    none_margin: float = 0.2
    compare_options: Mapping | None = None

    @classmethod
    def make(cls, options: "DiagnoseOptions | None" = None, **changes) -> "DiagnoseOptions":
        """``options`` (default the defaults) with ``changes``; unknown names are refused."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise TypeError(f"unknown diagnosis option(s) {unknown}; the options are "
                            f"{sorted(names)}")
        return replace(options or cls(), **changes)


def _passage_list(key, names, what, keyed) -> tuple:
    if isinstance(key, (list, tuple)):
        out = tuple(resolve_passage(k, names, what, keyed) for k in key)
    else:
        out = (resolve_passage(key, names, what, keyed),)
    if len(set(out)) != len(out):
        raise ValueError(f"{what}={key!r} names a passage twice")
    return out


def _frequency_tolerance(opts: DiagnoseOptions, modes) -> float:
    if opts.frequency_tolerance is not None:
        return float(opts.frequency_tolerance)
    std = np.asarray(getattr(modes, "frequency_std", []), float)
    freq = np.asarray(getattr(modes, "frequency_hz", []), float)
    if std.size and std.size == freq.size and np.isfinite(std).any():
        return float(np.clip(3 * np.nanmax(std / freq), 0.002, 0.01))
    return 0.005


def _spectral_noise_floor(c) -> float:
    if "approach" not in c.phases:
        return float("nan")
    pa, pr = c.phase_names.index("approach"), c.phase_names.index("response")
    part = [i for i, b in enumerate(c.bands) if b.kind != "passing"]
    m = c.band_rms_measured[:, pr][:, part]
    nz = c.band_rms_measured[:, pa][:, part]
    infl = m - np.sqrt(np.maximum(m ** 2 - nz ** 2, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        per = infl.sum(axis=1) / m.sum(axis=1)
    return float(np.nanmean(per))


def _calibration_off_bounds(calibration: dict, f_tol: float, z_tol: float):
    """The calibration with every scale that ran to its tolerance bound reset to 1 (such a
    scale takes up a misfit the identification uncertainty does not explain); returns
    ``(calibration, names of the dimensions reset)``."""
    out, dropped = dict(calibration), []
    for d, tol in (("frequency", f_tol), ("damping", z_tol)):
        v = float(out.get(f"{d}_scale", 1.0))
        if v > 0 and abs(math.log(v)) >= 0.98 * math.log1p(tol):
            out[f"{d}_scale"] = 1.0
            dropped.append(d)
    return out, dropped


def _bound_warnings(rounds, steps) -> list:
    out = []
    for results in rounds:
        for r in results:
            if r.at_bound and r.error_after["validation"] < r.error_before["validation"]:
                ps = ", ".join(f"{k} = {r.parameters[k]:.4g}" for k in r.at_bound)
                out.append(f"{r.effect} (step {r.step}): the fit ended on a bound of its "
                           f"search range ({ps}); it was not added on its own strength")
    return out


def diagnose(baselines, measured, *, fit_passage=0, validation_passage=None,
             candidates: Sequence | None = None, simulate: Callable | None = None,
             sensors=None, modes=None, evidence: Mapping | None = None,
             options: DiagnoseOptions | None = None, description: str = "",
             progress: Callable[[str], None] | None = None, **tuning) -> Diagnosis:
    """Find the physical effects the baseline models lack, adding them in turn.

    Parameters
    ----------
    baselines : sequence or mapping of PassageModel
        The baseline model of each passage (its ``t_entry`` is the entry time in the
        measured record).
    measured : sequence or mapping of Record
        The measured passages, in the same order (or with the same keys).  Passages are
        named '1', '2', ... for sequences, ``str(key)`` for mappings.
    fit_passage : int, str or sequence, optional
        The passage(s) the parameters are fitted on (an index for a sequence, a key for
        a mapping; default the first).
    validation_passage : int, str or sequence, optional
        The passage(s) the effects are judged on (default every other passage).
    candidates : sequence of str or Effect, optional
        Default every effect of ``oma.sim.effects``.
    simulate : callable, optional
        ``simulate(model, measured_record) -> Record`` on the measured grid (default
        :func:`default_simulate` with ``sensors``).
    sensors : SensorLayout or sequence of (name, x, y), optional
    modes : ModalSet, optional
        The identified modes (their ``frequency_std`` sets the calibration tolerance).
    evidence : mapping, optional
        What other steps measured, handed to the effects: ``'free_decay'`` ->
        ``{passage: [(frequency_hz, damping_ratio), ...]}`` (the damping step).
    options : DiagnoseOptions, optional
    description : str, optional
        What the baseline model is (for the report).
    progress : callable, optional
        Called with a line of text at each step.
    **tuning
        Fields of :class:`DiagnoseOptions` (e.g. ``min_improvement=0.3``).

    Returns
    -------
    Diagnosis

    Raises
    ------
    ValueError
        Fewer than two passages, the same passage to fit and to validate, an unknown
        passage or effect.
    """
    opts = DiagnoseOptions.make(options, **tuning)
    t_start = time.perf_counter()
    timings: dict = {}
    say = progress or (lambda msg: None)
    keyed = isinstance(baselines, Mapping)
    models, records = as_named(baselines), as_named(measured)
    names = list(models)
    if list(records) != names:
        raise ValueError(f"baselines name passages {names} but measured names {list(records)}; "
                         "give one measured record per baseline model, in the same order")
    if len(names) < 2:
        raise ValueError("diagnose needs two passages: one to fit the parameters, one to "
                         f"validate them; got {len(names)}")
    fit = _passage_list(fit_passage, names, "fit_passage", keyed)
    if validation_passage is None:
        val = tuple(n for n in names if n not in fit)
    else:
        val = _passage_list(validation_passage, names, "validation_passage", keyed)
    same = [n for n in val if n in fit]
    if same:
        raise ValueError(f"fit_passage and validation_passage are both {same[0]!r}; the "
                         "improvement must be shown on a passage not used for the fit")
    if not val:
        raise ValueError("no passage is left to validate on; give validation_passage")
    cands = [get_effect(c) for c in (EFFECT_NAMES if candidates is None else candidates)]
    if simulate is None:
        def simulate(model, rec):
            return default_simulate(model, rec, sensors=sensors)

    used = list(fit) + [n for n in val if n not in fit]
    setups = {n: make_setup(n, models[n], records[n]) for n in used}
    evaluate = Evaluator(simulate, setups, dict(opts.compare_options or {}))

    t = time.perf_counter()
    say(f"baseline: simulating {len(used)} passages")
    raw = {n: evaluate(setups[n].model, n) for n in used}
    timings["baseline"] = time.perf_counter() - t
    warnings, correlations = inverted_sensor_warnings(raw)
    inverted = [w.split(":", 1)[0] for w in warnings]
    if inverted:
        # reported, never aligned away or sign-flipped: left out of the metrics so that the
        # diagnosis judges the sensors that can be trusted
        excl = tuple(dict.fromkeys([*evaluate.options.get("exclude_channels", ()), *inverted]))
        evaluate.options["exclude_channels"] = excl
        warnings.append(f"sensor(s) {', '.join(inverted)} left out of the diagnosis (probably "
                        "inverted); check the mounting and the sign convention")
        say(f"probably inverted: {', '.join(inverted)}; left out of the metrics")
        raw = {n: evaluate(setups[n].model, n) for n in used}
    w = speed_spread_warning([setups[n].model.entry_speed for n in used])
    if w:
        warnings.append(w)

    t = time.perf_counter()
    calibration = {"frequency_scale": 1.0, "damping_scale": 1.0}
    f_tol = _frequency_tolerance(opts, modes)
    if opts.calibrate:
        calibration = _calibrate(setups[fit[0]].model, evaluate, fit[0], f_tol,
                                 float(opts.damping_tolerance), opts.max_evaluations)
        calibration, dropped = _calibration_off_bounds(calibration, f_tol,
                                                       float(opts.damping_tolerance))
        for d in dropped:
            warnings.append(f"calibration: the {d} scale of the baseline ran to the end of the "
                            "identification uncertainty; the misfit is not an identification "
                            f"error, so the {d} calibration was left out")
        say(f"calibration within the identification uncertainty: frequencies x "
            f"{calibration['frequency_scale']:.4f}, damping x "
            f"{calibration['damping_scale']:.3f}")
        base = {n: evaluate(calibrated(setups[n].model, calibration), n) for n in used}
    else:
        base = dict(raw)
    timings["calibration"] = time.perf_counter() - t
    floors = {n: {"nmae": base[n].noise_floor, "nmae_spectral": _spectral_noise_floor(base[n]),
                  "spectral_log": 0.0} for n in used}
    thresholds = {}
    for n in val:
        thresholds[n] = {}
        for metric in ("nmae", "nmae_spectral", "spectral_log"):
            e0 = judged_error(base[n], metric)
            fl = floors[n][metric]
            thresholds[n][metric] = max(opts.min_improvement * e0, opts.noise_factor *
                                        (fl if math.isfinite(fl) else 0.0))
    say("baseline nMAE: " + ", ".join(f"{base[n].nmae:.3f} (passage {n}, "
                                      f"{'fit' if n in fit else 'validation'})" for n in used)
        + f"; noise floor {floors[val[0]]['nmae']:.3f}")

    skipped: dict = {}
    applicable = []
    for eff in cands:
        if not eff.applicable(setups[fit[0]].model):
            skipped[eff.name] = eff.not_applicable_reason(setups[fit[0]].model)
            say(f"{eff.name}: not applicable to this model ({skipped[eff.name]}); skipped")
        else:
            applicable.append(eff)
    setting = Setting(setups=setups, evaluate=evaluate, fit=fit, validation=val, floors=floors,
                      calibration=calibration, evidence=dict(evidence or {}),
                      penalty=opts.penalty, min_improvement=opts.min_improvement,
                      min_improvement_later=opts.min_improvement_later,
                      noise_factor=opts.noise_factor, max_evaluations=opts.max_evaluations,
                      realisations=opts.realisations, calibrate=opts.calibrate,
                      refine=opts.refine, f_tol=f_tol, z_tol=float(opts.damping_tolerance))
    steps, rounds, step_times = forward_selection(
        applicable, setting, base, max_steps=opts.max_steps,
        max_parameters=opts.max_parameters, refit=opts.refit, say=say)
    timings.update(step_times)
    warnings += _bound_warnings(rounds, steps)
    verdict, reason = decide_verdict([s.effect for s in steps],
                                     {n: judged_error(base[n], "nmae") for n in val},
                                     {n: floors[n]["nmae"] for n in val},
                                     {n: base[n] for n in val}, factor=opts.none_factor,
                                     margin=opts.none_margin)
    say(f"verdict: {verdict}" + (f" ({reason})" if reason else ""))
    return Diagnosis(ranking=tuple(rounds[0]) if rounds else (), verdict=verdict,
                     baseline=MappingProxyType(base), fit_passages=fit,
                     validation_passages=val, noise_floor=MappingProxyType(floors),
                     thresholds=MappingProxyType(thresholds), steps=tuple(steps),
                     reason=reason, warnings=tuple(dict.fromkeys(warnings)),
                     description=description, seconds=time.perf_counter() - t_start,
                     setups=MappingProxyType(setups), raw_baseline=MappingProxyType(raw),
                     calibration=MappingProxyType(calibration),
                     skipped=MappingProxyType(skipped),
                     rounds=tuple(tuple(r) for r in rounds),
                     timings=MappingProxyType(timings),
                     correlations=MappingProxyType(correlations))


def free_decay_evidence(damping) -> dict:
    """``{'free_decay': {passage: [(frequency_hz, damping_ratio), ...]}}`` from a damping
    table (one row per passage and mode; rows without a number are left out)."""
    out: dict = {}
    if damping is None or not len(damping):
        return {}
    for _, row in damping.iterrows():
        try:
            p = str(int(row["passage"]))
            f, z = float(row["frequency_hz"]), float(row["damping_ratio"])
        except (TypeError, ValueError, KeyError):
            continue
        if math.isfinite(f):
            out.setdefault(p, []).append((f, z))
    return {"free_decay": out} if out else {}


def diagnose_scenario(scenario, models: Mapping, *, fit_passage: int | Sequence = 1,
                      validation_passage: int | Sequence | None = None,
                      candidates: Sequence | None = None, damping=None, modes=None,
                      options: DiagnoseOptions | None = None, description: str = "",
                      progress: Callable[[str], None] | None = None, **tuning) -> Diagnosis:
    """:func:`diagnose` on a scenario's passages.

    Parameters
    ----------
    scenario : oma.scenario.Scenario
    models : mapping
        Passage number (1-based) -> baseline PassageModel.
    fit_passage, validation_passage : int or sequence of int
        1-based passage numbers (default: fit on 1, validate on every other).
    damping : pandas.DataFrame, optional
        The damping table of the free decays: its frequencies and damping go to the
        effects as evidence (start values of per-mode stiffness factors, ...).
    modes, options, description, progress, **tuning
        As for :func:`diagnose`.
    """
    if not isinstance(models, Mapping):
        raise TypeError("diagnose_scenario(scenario, models): models must map passage numbers "
                        "to baseline PassageModels")
    keys = [int(k) for k in models]
    measured = {k: scenario.read_passage(k) for k in keys}
    d = diagnose({k: models[k] for k in keys}, measured, fit_passage=fit_passage,
                 validation_passage=validation_passage, candidates=candidates,
                 sensors=scenario.sensors, modes=modes,
                 evidence=free_decay_evidence(damping), options=options,
                 description=description or "identified modes + moving static axle loads",
                 progress=progress, **tuning)
    name = getattr(getattr(scenario, "path", None), "name", "")
    if name:  # the warnings that name a field of the file name the file too
        d = replace(d, warnings=tuple(f"{name}: {w}" if w.startswith("passages[") else w
                                      for w in d.warnings))
    return d


def error_history(baselines, measured, effects, *, fit_passage=0, validation_passage=1,
                  simulate: Callable | None = None, sensors=None,
                  compare_options: Mapping | None = None, metric: str = "nmae"
                  ) -> ErrorHistory:
    """The error of every passage as effects are added one after the other.

    Parameters
    ----------
    baselines, measured : sequence or mapping
        As for :func:`diagnose`.
    effects : sequence
        ``(effect, params)`` pairs (a name or an Effect, and its parameter values), or
        :class:`CandidateResult` objects (their fitted effect and parameters), applied
        cumulatively: step k has effects 1..k.
    fit_passage, validation_passage : int or str, optional
        Marked in the history (and its figure).
    simulate, sensors, compare_options : optional
        As for :func:`diagnose`.
    metric : str, optional
        'nmae', 'nmae_dtw' or 'nmae_spectral'.

    Returns
    -------
    ErrorHistory
    """
    keyed = isinstance(baselines, Mapping)
    models, records = as_named(baselines), as_named(measured)
    names = list(models)
    if list(records) != names:
        raise ValueError(f"baselines name passages {names} but measured names {list(records)}")
    fit = resolve_passage(fit_passage, names, "fit_passage", keyed) if len(names) > 1 \
        else names[0]
    val = (resolve_passage(validation_passage, names, "validation_passage", keyed)
           if len(names) > 1 else None)
    if simulate is None:
        def simulate(model, rec):
            return default_simulate(model, rec, sensors=sensors)
    setups = {n: make_setup(n, m, records[n]) for n, m in models.items()}
    evaluate = Evaluator(simulate, setups, dict(compare_options or {}))
    current = dict(models)
    hist = ErrorHistory.start({n: evaluate(current[n], n) for n in names}, metric=metric,
                              fit_passage=fit, validation_passage=val)
    for item in effects:
        if isinstance(item, CandidateResult):
            eff = item.effect_object or get_effect(item.effect)
            params = dict(item.parameters)
            label_params = params
        else:
            eff, params = item
            eff = get_effect(eff)
            label_params = eff.as_dict(params, eff.parameters_for(current[names[0]]))
        current = {n: eff.apply(current[n], params) for n in names}
        hist = hist.append(f"+ {eff.name}", {n: evaluate(current[n], n) for n in names},
                           parameters=label_params)
    return hist
