"""The values a diagnosis returns: one candidate's fit, one added step, the diagnosis."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Mapping

from .history import ErrorHistory

__all__ = ["CandidateResult", "Step", "Diagnosis", "num", "strict_json"]


def num(v):
    """A JSON number: rounded float, None for NaN/inf or a non-number."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return None if not math.isfinite(v) else round(v, 6)


def _clean(obj):
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return obj
    try:
        return num(obj)
    except Exception:  # noqa: BLE001 - anything else is written as text
        return str(obj)


def strict_json(obj, *, indent: int = 2) -> str:
    """``json.dumps`` that writes NaN and infinities as null (strict JSON, allow_nan=False)."""
    return json.dumps(_clean(obj), indent=indent, allow_nan=False)


@dataclass(frozen=True, eq=False)
class CandidateResult:
    """One candidate effect at one step: signature, fitted parameters, errors.

    Attributes
    ----------
    effect : str
    score : float
        In [0, 1]: 0.85 x the relative fall of the validation error (less a penalty
        per parameter) + 0.15 x the signature.
    signature : float
        How strongly the residual looks like this effect's absence, [0, 1].
    parameters, units : mapping
        Fitted values and their units (name -> value / units).
    metric : str
        'nmae' of the whole response (deterministic effects) or 'spectral_log'
        while the train is on the bridge (stochastic ones).
    error_before, error_after : mapping
        ``{'fit': e, 'validation': e}`` on ``metric`` (means over the passages of each role).
    errors_after : mapping
        Passage -> {'nmae', 'nmae_dtw', 'nmae_spectral', 'spectral_log'} with the effect.
    validation_errors : mapping
        Validation passage -> (before, after) on ``metric``.
    improvement : float
        Relative validation improvement ``1 - after / before``.
    significant : bool
        The improvement exceeds the noise and the required fall, the fit error fell, the
        parameters depart from "no effect", and no parameter ended on a bound.
    at_bound : tuple of str
        Parameters whose fit ended on a bound of their search range.
    n_evaluations : int
    evidence : str
    comparisons, models : mapping
        Passage -> Comparison / PassageModel with the effect.
    requires : tuple of str
    calibration : mapping
    seconds : float
    step : int
        1 for the candidates scored on the baseline, 2 on the residual after one added
        effect, ...
    effect_object : Effect
        The configured effect that was fitted (to add it to a model).
    fitted_parameters : tuple of Parameter
        The parameters that were fitted (bounds and starts).
    stack_parameters : tuple of mapping
        From the second step on, when the candidate was fitted together with the effects
        added before it: their refitted values, one mapping per earlier step (empty: they
        kept their values).
    """

    effect: str
    score: float
    signature: float
    parameters: Mapping
    units: Mapping
    metric: str
    error_before: Mapping
    error_after: Mapping
    errors_after: Mapping
    improvement: float
    significant: bool
    n_evaluations: int
    evidence: str
    comparisons: Mapping = field(repr=False, default_factory=dict)
    models: Mapping = field(repr=False, default_factory=dict)
    requires: tuple = ()
    seconds: float = 0.0
    calibration: Mapping = field(default_factory=dict)
    at_bound: tuple = ()
    validation_errors: Mapping = field(default_factory=dict)
    step: int = 1
    effect_object: object = field(default=None, repr=False)
    fitted_parameters: tuple = field(default=(), repr=False)
    stack_parameters: tuple = ()

    @property
    def spread(self) -> float:
        """Max - min of the relative validation fall over the validation passages."""
        rel = [1 - a / b for b, a in self.validation_errors.values() if b and b > 0]
        return float(max(rel) - min(rel)) if len(rel) > 1 else 0.0

    def to_dict(self) -> dict:
        """The ranking entry of SCENARIO.md (plus a few extra keys)."""
        return {"effect": self.effect, "score": num(self.score),
                "parameters": {k: num(v) for k, v in self.parameters.items()},
                "error_before": {k: num(v) for k, v in self.error_before.items()},
                "error_after": {k: num(v) for k, v in self.error_after.items()},
                "evidence": self.evidence,
                "metric": self.metric, "signature": num(self.signature),
                "improvement": num(self.improvement), "significant": bool(self.significant),
                "at_bound": list(self.at_bound), "step": self.step,
                "validation_errors": {k: {"before": num(b), "after": num(a)}
                                      for k, (b, a) in self.validation_errors.items()},
                "spread": num(self.spread),
                "units": dict(self.units), "n_evaluations": self.n_evaluations,
                "calibration": {k: num(v) for k, v in self.calibration.items()}}


@dataclass(frozen=True, eq=False)
class Step:
    """One effect added to the model: its fit and the errors before and after, in one
    metric (``metric``), on the fit and the validation passages.

    Attributes
    ----------
    candidate : CandidateResult
    error_before, error_after : mapping
        ``{'fit': e, 'validation': e}`` on ``metric`` (mean over the passages of a role).
    metric : str
    comparisons : mapping
        Passage -> Comparison of the model with every effect added so far.
    parameters : mapping
        The effect's values in the final model: its own fit, or the values a later
        step refitted it to together with the effect that step added.
    """

    candidate: CandidateResult
    error_before: Mapping
    error_after: Mapping
    metric: str
    comparisons: Mapping = field(repr=False, default_factory=dict)
    parameters: Mapping | None = None

    @property
    def effect(self) -> str:
        return self.candidate.effect

    @property
    def values(self) -> Mapping:
        """The effect's parameters in the final model."""
        return self.candidate.parameters if self.parameters is None else self.parameters

    def to_dict(self) -> dict:
        return {"effect": self.effect,
                "parameters": {k: num(v) for k, v in self.values.items()},
                "error_before": {k: num(v) for k, v in self.error_before.items()},
                "error_after": {k: num(v) for k, v in self.error_after.items()},
                "metric": self.metric,
                "judged_on": {"metric": self.candidate.metric,
                              "before": {k: num(v) for k, v in
                                         self.candidate.error_before.items()},
                              "after": {k: num(v) for k, v in
                                        self.candidate.error_after.items()}}}


@dataclass(frozen=True, eq=False)
class Diagnosis:
    """The effects added in turn, every candidate's fit, and the verdict.

    Attributes
    ----------
    ranking : tuple of CandidateResult
        The candidates of the first step (scored on the baseline residual):
        significant first, then by score; fits that ended on a bound after the others.
    steps : tuple of Step
        The effects added, in order.
    verdict : str
        The first effect added, 'none', 'unexplained' or 'not_diagnosed'.
    reason : str
        Why 'unexplained' / 'not_diagnosed' (where the residual sits, ...).
    warnings : tuple of str
        What the user must check (inverted sensors, fits at a bound, ...).
    baseline : mapping
        Passage -> Comparison of the calibrated baseline.
    raw_baseline : mapping
        Passage -> Comparison of the baseline as given.
    fit_passages, validation_passages : tuple of str
    noise_floor, thresholds : mapping
    calibration : mapping
    skipped : mapping
        Candidate -> why it does not apply.
    rounds : tuple of tuple of CandidateResult
        Every step's candidates (``rounds[0]`` is :attr:`ranking`).
    description : str
    seconds : float
    timings : mapping
        Seconds per stage ('baseline', 'calibration', 'step 1', ...).
    """

    ranking: tuple
    verdict: str
    baseline: Mapping
    fit_passages: tuple
    validation_passages: tuple
    noise_floor: Mapping
    thresholds: Mapping
    steps: tuple = ()
    reason: str = ""
    warnings: tuple = ()
    description: str = ""
    seconds: float = 0.0
    setups: Mapping = field(default_factory=dict, repr=False)
    raw_baseline: Mapping = field(default_factory=dict, repr=False)
    calibration: Mapping = field(default_factory=dict)
    skipped: Mapping = field(default_factory=dict)
    rounds: tuple = ()
    timings: Mapping = field(default_factory=dict)
    correlations: Mapping = field(default_factory=dict)

    # -------------------------------------------------------------- access
    @property
    def fit_passage(self) -> str:
        return self.fit_passages[0] if self.fit_passages else ""

    @property
    def validation_passage(self) -> str:
        return self.validation_passages[0] if self.validation_passages else ""

    @property
    def added(self) -> tuple:
        """Names of the effects added, in order."""
        return tuple(s.effect for s in self.steps)

    def __getitem__(self, effect: str) -> CandidateResult:
        for s in self.steps:
            if s.effect == effect:
                return s.candidate
        for r in self.ranking:
            if r.effect == effect:
                return r
        raise KeyError(f"effect {effect!r} was not a candidate; candidates were "
                       f"{[r.effect for r in self.ranking]}")

    @property
    def top(self) -> CandidateResult | None:
        return self.ranking[0] if self.ranking else None

    def near_ties(self, *, within: float = 0.1) -> list:
        """Candidates of the first step whose validation error is within ``within``
        (relative) of the verdict's, excluding fits that ended on a bound."""
        if not self.steps:
            return []
        win = self.steps[0].candidate
        best = win.error_after.get("validation", float("nan"))
        out = []
        for r in self.ranking:
            if r.effect == win.effect or r.at_bound or not r.significant:
                continue
            e = r.error_after.get("validation", float("nan"))
            if math.isfinite(e) and math.isfinite(best) and e <= best * (1 + within):
                out.append(r)
        return out

    # -------------------------------------------------------------- output
    def to_dict(self, **extra) -> dict:
        """The JSON of SCENARIO.md: 'baseline', 'ranking', 'added', 'verdict', 'reason',
        'warnings' (and ``extra`` keys such as 'modes' and 'damping', placed first)."""
        out = dict(extra)
        raw = self.raw_baseline or self.baseline
        base = dict(out.get("baseline") or {})
        base.setdefault("description", self.description)
        base.update({
            "error": {name: {"nmae": num(c.error("nmae")), "nmae_dtw": num(c.error("nmae_dtw"))}
                      for name, c in raw.items()},
            "calibration": {k: num(v) for k, v in self.calibration.items()},
            "calibrated_error": {name: {"nmae": num(c.error("nmae")),
                                        "nmae_dtw": num(c.error("nmae_dtw"))}
                                 for name, c in self.baseline.items()},
            "fit_passage": self.fit_passage, "validation_passage": self.validation_passage,
            "fit_passages": list(self.fit_passages),
            "validation_passages": list(self.validation_passages),
            "noise_floor": {k: {m: num(v) for m, v in d.items()}
                            for k, d in self.noise_floor.items()},
            "excluded_channels": {name: dict(c.excluded) for name, c in self.baseline.items()},
            "sensor_correlation": {s: {p: num(r) for p, r in d.items()}
                                   for s, d in self.correlations.items()},
        })
        out["baseline"] = base
        out["ranking"] = [r.to_dict() for r in self.ranking]
        out["added"] = [s.to_dict() for s in self.steps]
        out["skipped"] = dict(self.skipped)
        out["verdict"] = self.verdict
        out["reason"] = self.reason
        out["warnings"] = list(dict.fromkeys([*out.get("warnings", []), *self.warnings]))
        out["diagnosis_timings_s"] = {k: num(v) for k, v in self.timings.items()}
        return out

    def to_json(self, *, indent: int = 2, **extra) -> str:
        """Strict JSON (NaN -> null)."""
        return strict_json(self.to_dict(**extra), indent=indent)

    def summary(self) -> str:
        """A few lines in plain words."""
        lines = []
        raw = self.raw_baseline or self.baseline
        fit, val = self.fit_passage, self.validation_passage
        if fit in raw and val in raw:
            lines.append(f"baseline ({self.description or 'model'}): nMAE {raw[fit].nmae:.3f} "
                         f"on passage {fit} (fit), {raw[val].nmae:.3f} on passage {val} "
                         "(validation)")
        cal = dict(self.calibration)
        if self.raw_baseline and any(abs(v - 1.0) > 1e-9 for v in cal.values()) \
                and fit in self.baseline:
            lines.append(f"calibrated within the identification uncertainty (frequencies x "
                         f"{cal.get('frequency_scale', 1.0):.4f}, damping x "
                         f"{cal.get('damping_scale', 1.0):.3f}): nMAE "
                         f"{self.baseline[fit].nmae:.3f} (fit), "
                         f"{self.baseline[val].nmae:.3f} (validation)")
        for k, s in enumerate(self.steps):
            r = s.candidate
            ps = ", ".join(f"{a} = {b:.4g}" for a, b in s.values.items())
            lines.append(f"step {k + 1}: + {r.effect} ({ps or 'no parameters'}): {s.metric} "
                         f"{s.error_before['fit']:.3f} -> {s.error_after['fit']:.3f} (fit), "
                         f"{s.error_before['validation']:.3f} -> "
                         f"{s.error_after['validation']:.3f} (validation)")
            lines.append(f"  evidence: {r.evidence}")
        lines.append(f"verdict: {self.verdict}" + (f" - {self.reason}" if self.reason else ""))
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)

    @property
    def history(self) -> ErrorHistory:
        """Baseline, calibrated baseline, then + each added effect: nMAE per passage."""
        return self.error_history()

    def error_history(self, *, metric: str = "nmae") -> ErrorHistory:
        """Baseline, calibrated baseline (when calibrated), then + each added effect."""
        raw = self.raw_baseline or self.baseline
        h = ErrorHistory.start(dict(raw), metric=metric, fit_passage=self.fit_passage,
                               validation_passage=self.validation_passage or None)
        cal = dict(self.calibration)
        if self.raw_baseline and any(abs(v - 1.0) > 1e-9 for v in cal.values()):
            h = h.append("calibrated", dict(self.baseline), parameters=cal)
        for s in self.steps:
            h = h.append(f"+ {s.effect}", dict(s.comparisons),
                         parameters=dict(s.values))
        return h
