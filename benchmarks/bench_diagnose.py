"""Time the whole diagnosis of the hidden-effect campaigns, stage by stage.

Run by hand:  python benchmarks/bench_diagnose.py [--out DIR] [CASE ...]

For each campaign of ``sample_records/hidden/`` (or the named ones) runs
``oma.campaign.run_campaign`` (identify -> damping -> baseline -> diagnose) and prints

- a table of seconds per stage (identify, damping, baseline, calibration, each step of
  the forward selection, total);
- a table of the verdict against the expected one, the effects added with their fitted
  parameters against the true values of ``truth.json``, and the validation error before
  the first and after the last added effect.

``--out DIR`` keeps each campaign's diagnosis JSON as ``DIR/CASE.json``.
Target: the whole diagnosis of one campaign under 60 s on 2 cores.  On a shared machine
the wall time grows with the load; the CPU column is the process time (all threads).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HIDDEN = ROOT / "sample_records" / "hidden"


def truth_effects(truth: dict) -> list:
    """[(effect, parameters)] of a truth.json (both layouts)."""
    if "effects" in truth:
        return [(e["effect"], dict(e.get("parameters") or {})) for e in truth["effects"]]
    if truth.get("effect") and truth["effect"] != "none":
        return [(truth["effect"], dict(truth.get("parameters") or {}))]
    return []


def expected_verdict(truth: dict) -> str:
    if "expected_verdict" in truth:
        return truth["expected_verdict"]
    eff = truth_effects(truth)
    return eff[0][0] if eff else "none"


def _params(p: dict) -> str:
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, (int, float)) else f"{k}={v}"
                     for k, v in p.items())


def run_one(case: str, out: Path | None = None) -> tuple[dict, dict, float]:
    from oma.campaign import run_campaign

    t, c = time.perf_counter(), time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_campaign(HIDDEN / case / "scenario.toml")
    total = time.perf_counter() - t
    result.timings["cpu"] = time.process_time() - c
    j = result.to_json()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{case}.json").write_text(result.json_text())
    return j, dict(result.timings), total


def main(argv):
    out = None
    if argv[:1] == ["--out"]:
        out, argv = Path(argv[1]), argv[2:]
    cases = argv or sorted(p.parent.name for p in HIDDEN.glob("*/scenario.toml"))
    print(f"oma diagnosis benchmark on {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, load average {os.getloadavg()[0]:.1f}\n")
    rows = []
    print("| case | identify | damping | baseline | calibration | steps | total (s) | CPU (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for case in cases:
        j, s, total = run_one(case, out)
        d = j.get("diagnosis_timings_s") or {}
        steps = " + ".join(f"{v:.1f}" for k, v in d.items() if k.startswith("step") and v)
        print(f"| {case} | {s.get('identify', 0):.1f} | {s.get('damping', 0):.1f} | "
              f"{s.get('baseline', 0) + (d.get('baseline') or 0):.1f} | "
              f"{d.get('calibration') or 0:.1f} | {steps} | {total:.1f} | "
              f"{s.get('cpu', 0):.1f} |", flush=True)
        rows.append((case, j, total))
    print("\n| case | verdict (expected) | added: fitted (true) | validation before -> after "
          "| s |")
    print("|---|---|---|---|---|")
    for case, j, total in rows:
        truth = json.loads((HIDDEN / case / "truth.json").read_text())
        true = dict(truth_effects(truth))
        added = j.get("added") or []
        words = "; ".join(f"{a['effect']}: {_params(a['parameters'])}"
                          + (f" ({_params(true[a['effect']])})" if a["effect"] in true else "")
                          for a in added) or "-"
        err = (f"{added[0]['error_before']['validation']:.3f} -> "
               f"{added[-1]['error_after']['validation']:.3f}" if added else "")
        print(f"| {case} | {j['verdict']} ({expected_verdict(truth)}) | {words} | {err} | "
              f"{total:.0f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
