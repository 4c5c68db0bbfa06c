"""The verdict of a diagnosis from its values: what was added and how well the baseline fits.

- the first effect added, when one validated;
- ``'none'`` only when the calibrated baseline matches the validation passages within
  the noise;
- ``'unexplained'`` when it misfits and nothing explains it (the reason says where the
  residual sits: phase, band, sensor);
- ``'not_diagnosed'`` when the diagnosis could not run.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence



__all__ = ["residual_location", "matches_within_noise", "decide_verdict", "not_diagnosed"]


def residual_location(comparison) -> str:
    """Where the residual energy of a comparison lies, in words (phase, band, sensor)."""
    rmap = comparison.residual_map
    if not rmap.total > 0:
        return "the residual is zero"
    cells = rmap.dominant(3)
    top = cells[0]
    s = rmap.share
    ph = {p: float(s[i].sum()) for i, p in enumerate(rmap.phases)}
    main_phase = max(ph, key=ph.get)
    return (f"the residual lies mostly in the {top['phase']} phase, band {top['band']}, "
            f"sensor {top['sensor']} ({100 * top['share']:.0f} % of its energy; "
            f"{100 * ph[main_phase]:.0f} % in the {main_phase} phase)")


def matches_within_noise(error: float, noise_floor: float, *, factor: float = 1.5,
                         margin: float = 0.2) -> bool:
    """True when an nMAE is what a perfect model would keep because of the noise:
    ``error <= factor * noise_floor + margin`` (the margin covers the identification
    uncertainty of the modes and the model-form error of a modal model, nMAE 0.10-0.16
    against a finite-element simulation with nothing hidden; a missing noise floor
    counts as 0)."""
    fl = noise_floor if math.isfinite(noise_floor) else 0.0
    return bool(math.isfinite(error) and error <= factor * fl + margin)


def decide_verdict(added: Sequence[str], baseline_errors: Mapping, noise_floors: Mapping,
                   baseline_comparisons: Mapping, *, factor: float = 1.5,
                   margin: float = 0.2) -> tuple[str, str]:
    """``(verdict, reason)`` from the effects added and the calibrated baseline.

    Parameters
    ----------
    added : sequence of str
        Effects added in order.
    baseline_errors : mapping
        Validation passage -> nMAE of the calibrated baseline.
    noise_floors : mapping
        Validation passage -> nMAE noise floor.
    baseline_comparisons : mapping
        Validation passage -> Comparison (to say where the residual sits).
    """
    if added:
        return str(added[0]), ""
    ok = {n: matches_within_noise(e, noise_floors.get(n, float("nan")), factor=factor,
                                  margin=margin) for n, e in baseline_errors.items()}
    if all(ok.values()):
        return "none", ""
    worst = max((n for n in ok if not ok[n]), key=lambda n: baseline_errors[n])
    e = baseline_errors[worst]
    fl = noise_floors.get(worst, float("nan"))
    where = residual_location(baseline_comparisons[worst])
    return "unexplained", (f"the calibrated baseline misses passage {worst} by nMAE {e:.3f} "
                           f"(noise floor {fl:.3f}) and no effect of the library lowered the "
                           f"validation error beyond the noise; {where}")


def not_diagnosed(reason: str) -> dict:
    """The JSON fields of a diagnosis that could not run."""
    return {"ranking": [], "added": [], "verdict": "not_diagnosed", "reason": reason}


