"""traffic_stiffness: frequencies under traffic differ from those identified at ambient level.

One factor per mode that responds (``frequency_scale_1``, ``frequency_scale_2``, ...:
mode k counted by frequency in the model), so that softening which lowers two
modes by different amounts (bearings, joints, ballast) is one effect.  The
damping step's free-decay frequencies are the best start (and evidence): pass
them as ``evidence={"free_decay_frequencies_hz": [...]}``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .base import Effect, Parameter, clip01, evidence_from, replace_model

__all__ = ["TrafficStiffness", "frequency_shift", "evidence_shifts", "N_FITTED_MODES"]

#: bounds of each factor
LOW, HIGH = 0.8, 1.1
#: at least this many modes get their own factor (when the model has them), at most MAX_FIT
N_FITTED_MODES = 2
MAX_FIT = 4
#: an evidence frequency belongs to a model mode when within this relative distance
MATCH = 0.2


def _param(k: int) -> Parameter:
    return Parameter(f"frequency_scale_{k}", LOW, HIGH, 1.0, "-",
                     f"factor on the frequency of mode {k} (by frequency) under traffic",
                     null=1.0, tolerance=0.01)


def frequency_shift(comparison, phase="free") -> tuple[float, float]:
    """Relative shift ``(f_measured - f_simulated) / f_simulated`` of the strongest
    mode in a phase (energy-weighted over sensors), and that mode's frequency (Hz)."""
    shifts = mode_shifts(comparison, phase)
    if not shifts:
        return 0.0, float("nan")
    k = max(shifts, key=lambda j: shifts[j][2])
    return shifts[k][0], shifts[k][1]


def mode_shifts(comparison, phase="free") -> dict:
    """Per mode of the comparison: ``{index: (relative shift, frequency Hz, energy)}`` for the
    modes whose peak is seen in the phase (energy-weighted over sensors)."""
    if phase not in comparison.phases or comparison.modes_hz.size == 0:
        return {}
    p = comparison.phase_names.index(phase)
    pm, fm, fsim = (comparison.peak_measured[:, p], comparison.peak_frequency_measured[:, p],
                    comparison.peak_frequency_simulated[:, p])
    energy = np.nansum(pm ** 2, axis=0)
    out = {}
    for k in range(energy.size):
        w = pm[:, k] ** 2
        ok = np.isfinite(fm[:, k]) & np.isfinite(fsim[:, k]) & (w > 0)
        if not ok.any() or not energy[k] > 0:
            continue
        rel = (fm[ok, k] - fsim[ok, k]) / fsim[ok, k]
        out[k] = (float(np.sum(w[ok] * rel) / np.sum(w[ok])), float(comparison.modes_hz[k]),
                  float(energy[k]))
    return out


def _clusters(f: np.ndarray, tol: float = 0.03) -> list:
    """Sorted frequencies grouped where neighbours lie within ``tol`` (relative): their means."""
    f = np.sort(f)
    groups = [[f[0]]]
    for v in f[1:]:
        if v <= groups[-1][-1] * (1 + tol):
            groups[-1].append(v)
        else:
            groups.append([v])
    return [float(np.mean(g)) for g in groups]


def evidence_shifts(model_hz, evidence) -> dict:
    """Mode index (by frequency order, 0-based) -> measured free-decay frequency / model
    frequency.

    The free-decay frequencies (of one or several passages) are grouped where they lie
    within 3 % of each other, and the groups are matched to the model's modes in
    frequency order (softening keeps the order of the modes: a mode lowered by 13 % is
    not taken for the one below it), each within 20 % of its mode; the order-keeping
    match of the most groups with the smallest sum of ``|ln(f_measured / f_model)|`` wins.
    """
    ev = evidence_from(evidence=evidence) if evidence is not None else {}
    f_ev = np.asarray(ev.get("free_decay_frequencies_hz", []), float)
    f_ev = f_ev[np.isfinite(f_ev) & (f_ev > 0)]
    f = np.sort(np.asarray(model_hz, float))
    if f_ev.size == 0 or f.size == 0:
        return {}
    c = _clusters(f_ev)
    p, n = len(c), f.size
    skip = 1.0  # more than any match costs: every group that can be matched is
    # dp[i][j]: best cost of the first i groups on the first j modes (order kept)
    INF = float("inf")
    dp = [[INF] * (n + 1) for _ in range(p + 1)]
    how = [[None] * (n + 1) for _ in range(p + 1)]
    for j in range(n + 1):
        dp[0][j] = 0.0
    for i in range(1, p + 1):
        for j in range(n + 1):
            best, arg = dp[i - 1][j] + skip, ("skip_group", j)   # group i left out
            if j > 0 and dp[i][j - 1] < best:
                best, arg = dp[i][j - 1], ("skip_mode", j - 1)    # mode j unmatched
            if j > 0:
                r = c[i - 1] / f[j - 1]
                if abs(r - 1.0) <= MATCH:
                    cost = dp[i - 1][j - 1] + abs(math.log(r))
                    if cost < best:
                        best, arg = cost, ("match", j - 1)
            dp[i][j], how[i][j] = best, arg
    out = {}
    i, j = p, n
    while i > 0:
        kind, jj = how[i][j]
        if kind == "match":
            out[jj] = c[i - 1] / f[jj]
            i, j = i - 1, jj
        elif kind == "skip_mode":
            j = jj
        else:
            i -= 1
    return dict(sorted(out.items()))


@dataclass(frozen=True)
class TrafficStiffness(Effect):
    """Natural frequencies times a factor per mode while the train is on the bridge and
    just after (bearing, joint or ballast softening): ``bridge.with_frequencies(...)``.

    Parameters are ``frequency_scale_1 .. frequency_scale_n``: mode k by frequency in
    the model; ``n`` is the number of modes that respond (at least two when the model
    has them, at most four; the free-decay evidence may ask for more); modes above
    the n-th keep the frequencies identified at ambient level (no evidence says
    otherwise: they neither respond enough to be fitted nor show in the free
    decays).  ``{"frequency_scale": s}`` alone sets every mode's factor to ``s``.

    Signature: in the free decay after the passage the measured peaks sit at
    different frequencies than the simulated ones; the residual grows with time in
    the decay as the two drift out of phase.  Free-decay frequencies measured by the
    damping step (``evidence``) that differ from the model's are evidence on their own.
    """

    name = "traffic_stiffness"
    description = ("frequencies under traffic differ from those identified at ambient level "
                   "(bearing, joint or ballast softening)")
    parameters = (_param(1), _param(2))
    overrides = ("frequency",)

    # ------------------------------------------------------------ parameters
    def n_fitted(self, model, comparison=None, evidence=None) -> int:
        """How many modes get their own factor for this model."""
        n_modes = model.bridge.n_modes
        n = N_FITTED_MODES
        if comparison is not None:
            sh = mode_shifts(comparison, "response")
            top = max((v[2] for v in sh.values()), default=0.0)
            # the modes that respond: 1 % of the strongest one's energy
            seen = [k for k, v in sh.items() if v[2] >= 0.01 * top]
            if seen:
                n = max(n, max(seen) + 1)
        sh = evidence_shifts(model.bridge.frequency_hz, evidence)
        if sh:
            n = max(n, max(sh) + 1)
        return int(max(1, min(n, n_modes, MAX_FIT)))

    def parameters_for(self, model, comparison=None, context=None, evidence=None) -> tuple:
        ev = evidence_from(context, evidence)
        params = tuple(_param(k) for k in range(1, self.n_fitted(model, comparison, ev) + 1))
        if ev:
            params = self._with_starts(params, self.start_from(model, ev))
        return params

    def start_from(self, model, evidence=None) -> dict:
        """``frequency_scale_k`` = free-decay frequency / model frequency of mode k, for the
        modes the evidence has (kept within 0.8 .. 1.1); 1 for the others."""
        n = self.n_fitted(model, None, evidence)
        sh = evidence_shifts(model.bridge.frequency_hz, evidence)
        return {f"frequency_scale_{k + 1}": float(min(HIGH, max(LOW, sh.get(k, 1.0))))
                for k in range(n)}

    def as_dict(self, params, parameters=None) -> dict:
        """``{frequency_scale_k: value}``; the number of factors follows the values given
        (a mapping's keys or a sequence's length), ``frequency_scale`` sets every one."""
        n_given = len(parameters or self.parameters)
        if isinstance(params, Mapping):
            keys = list(params)
            bad = [k for k in keys if k != "frequency_scale" and not (
                k.startswith("frequency_scale_") and k.rsplit("_", 1)[1].isdigit()
                and int(k.rsplit("_", 1)[1]) >= 1)]
            if bad:
                raise ValueError(f"effect {self.name!r}: unknown parameter(s) {bad}; its "
                                 "parameters are frequency_scale_1, frequency_scale_2, ... "
                                 "(or frequency_scale for every mode)")
            idx = [int(k.rsplit("_", 1)[1]) for k in keys if k != "frequency_scale"]
            n = max(idx + [n_given])
            if "frequency_scale" in params:
                s = params["frequency_scale"]
                params = {f"frequency_scale_{k}": params.get(f"frequency_scale_{k}", s)
                          for k in range(1, n + 1)}
        elif params is not None:
            n = np.atleast_1d(np.asarray(params, float)).size
        else:
            n = n_given
        return super().as_dict(params, tuple(_param(k) for k in range(1, max(n, 1) + 1)))

    def departs(self, values, parameters=None) -> bool:
        vals = self.as_dict(values, parameters)
        return any(_param(int(k.rsplit("_", 1)[1])).departs(v) for k, v in vals.items())

    def mode_factors(self, model, params=None) -> np.ndarray:
        """The factor on every mode of ``model`` (in the model's mode order)."""
        f = model.bridge.frequency_hz
        if isinstance(params, Mapping) and set(params) == {"frequency_scale"}:
            return np.full(f.size, float(params["frequency_scale"]))   # one factor for all
        p = self.as_dict(params)
        n = len(p)
        fac = np.array([p[f"frequency_scale_{k}"] for k in range(1, n + 1)])
        order = np.argsort(f, kind="stable")
        out = np.empty(f.size)
        rank = np.empty(f.size, dtype=int)
        rank[order] = np.arange(f.size)
        for j in range(f.size):
            out[j] = fac[rank[j]] if rank[j] < n else 1.0
        return out

    # ------------------------------------------------------------ behaviour
    def apply(self, model, params=None):
        fac = self.mode_factors(model, params)
        return replace_model(model, bridge=model.bridge.with_frequencies(
            model.bridge.frequency_hz * fac))

    def signature(self, comparison, context=None) -> float:
        d, f = frequency_shift(comparison, "free")
        if not np.isfinite(f):
            d, f = frequency_shift(comparison, "response")
        # resolution of the free phase: a shift of a tenth of a line is already telling
        t1, t2 = comparison.phases.get("free", comparison.phases["response"])
        res = 1.0 / max(t2 - t1, 1e-3)
        score = clip01(abs(d) * f / (0.25 * res)) * clip01(abs(d) / 0.005) if np.isfinite(f) else 0.0
        sh = evidence_shifts(comparison.modes_hz, evidence_from(context))
        if sh:
            # the damping step measured the free-decay frequencies: a shift of 2 % is telling
            dev = max(abs(v - 1.0) for v in sh.values())
            score = max(score, clip01((dev - 0.005) / 0.02))
        return float(score)

    def evidence(self, comparison, context=None, params=None) -> str:
        sh = evidence_shifts(comparison.modes_hz, evidence_from(context))
        fm = np.sort(np.asarray(comparison.modes_hz, float))
        if sh:
            parts = [f"{fm[j] * v:.2f} Hz against {fm[j]:.2f} Hz ({100 * (v - 1):+.1f} %)"
                     for j, v in sh.items()]
            text = ("the free decays ring at " + ", ".join(parts) + " identified at ambient "
                    "level")
        else:
            d, f = frequency_shift(comparison, "free")
            word = "below" if d < 0 else "above"
            text = (f"in the free decay the measured mode near {f:.2f} Hz rings "
                    f"{abs(d) * 100:.1f} % {word} the simulated one (identified at ambient level), "
                    "so the two drift out of phase")
        if params is None:
            return text + ": the stiffness under traffic differs"
        return text + "; fitted: " + self.describe(params)

    def describe(self, params, model=None) -> str:
        p = self.as_dict(params)
        f = None if model is None else np.sort(model.bridge.frequency_hz)
        parts = []
        n = len(p)
        for k in range(1, n + 1):
            v = p[f"frequency_scale_{k}"]
            at = "" if f is None or k > f.size else f" ({f[k - 1]:.2f} Hz -> {f[k - 1] * v:.2f} Hz)"
            if abs(v - 1.0) < 5e-4:
                parts.append(f"mode {k} unchanged{at}")
            else:
                word = "lower" if v < 1 else "higher"
                parts.append(f"mode {k} {100 * abs(v - 1):.1f} % {word} under traffic "
                             f"(x {v:.3f}){at}")
        more = ("" if f is not None and f.size <= n
                else f"; the modes above mode {n} keep their identified frequencies")
        return "; ".join(parts) + more
