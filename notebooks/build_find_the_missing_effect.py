"""Write notebooks/find_the_missing_effect.ipynb (without outputs):
python notebooks/build_find_the_missing_effect.py"""

from pathlib import Path

import nbformat
from _cells import notebook

CELLS = [
    ("md", """# Find the missing effect

A model built from the identified modes predicts what the sensors read when a train
crosses. When it does not, the question is *why*: which physical effect does the
model lack? This notebook walks the loop of `oma` step by step on a campaign from
`sample_records/hidden/` (a 15 m span, six vertical accelerometers, an ambient record
and two passages) in which one effect is hidden:

1. identify the modes from the ambient record,
2. build the baseline model (identified modes + the train's static axle loads as
   moving forces) and compare it with both passages,
3. look at *where* it fails (phase x frequency band x sensor),
4. let the diagnosis rank the candidate effects: each is fitted on passage 1 and
   judged on passage 2, which it has not seen,
5. add the winner by hand and watch the error fall,
6. check that a campaign with no hidden effect gets the verdict `none`."""),
    ("code", """import os
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import matplotlib
matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt

from oma import campaign
from oma.compare import diagnose_scenario
from oma.scenario import load_scenario
from oma.sim.effects import EFFECT_NAMES, with_effect
from oma.plot.comparison import plot_time_overlay, plot_residual_map, plot_spectrum_overlay
from oma.plot.diagnosis import plot_diagnosis, plot_error_history

warnings.simplefilter("ignore", UserWarning)   # sensor-count notes of the sine-series fit
t_start = time.perf_counter()
HIDDEN = Path("..").resolve() / "sample_records" / "hidden"
CASE = "traffic_stiffness"
sc = load_scenario(HIDDEN / CASE / "scenario.toml")
print(sc.span, "m span;", len(sc.sensors), "sensors;", sc.n_passages, "passages")
for p in sc.passages:
    print(f"passage {p.index}: {p.speed} m/s {p.direction}, t_entry {p.t_entry} s, "
          f"train {p.train_name!r}")"""),
    ("md", """## 1. Modes from the ambient record

SSI-cov over model orders 2-120, stabilisation (1 % frequency, 5 % damping, MAC 0.98
between orders), then clustering of the stable poles."""),
    ("code", """modes = campaign.identify_modes(sc)
print(modes)"""),
    ("md", """## 2. The baseline and how far it is from the measurement

nMAE = ||N - E||_1 / ||E||_1 of the low-passed (30 Hz Chebyshev II) signals; the DTW
variant warps time first, so that a small speed error does not dominate."""),
    ("code", """bridge = campaign.bridge_model(sc, modes)
models = campaign.baseline_models(sc, bridge)
comparisons = {i: campaign.compare_passage(sc, campaign.simulate_passage(sc, m, i), i,
                                           modes_hz=bridge.frequency_hz)
               for i, m in models.items()}
for i, c in comparisons.items():
    print(f"passage {i}: nMAE {c.nmae:.3f}, after DTW {c.nmae_dtw:.3f}, "
          f"noise floor {c.noise_floor:.3f}")
fig, ax = plot_time_overlay(comparisons[2], "A2")"""),
    ("md", """## 3. Where it fails

The residual map splits the residual energy by phase (approach, train on the bridge,
free decay), frequency band (quasi-static, one band per mode, above the modes) and
sensor. Energy in the modal bands *after* the train has left, with the spectra
showing the measured peaks below the simulated ones, points at the frequencies."""),
    ("code", """c = comparisons[2]
rm = c.residual_map
print(pd.Series(rm.by_phase()).round(3).to_string())
print(pd.Series(rm.by_band()).round(3).to_string())
fig, ax = plot_residual_map(rm)
fig, ax = plot_spectrum_overlay(c, "A2", phase="free")"""),
    ("md", """## 4. The diagnosis

Every effect of `oma.sim.effects` declares its parameters (bounds, start), how it
changes the passage model, and the signature its absence leaves in the residual. The
diagnosis scores each signature on the residual, fits the parameters on passage 1, and
judges the fit on the other passages; the best effect that lowers their error beyond the
noise is added to the model, and the others are scored again on the new residual, until
nothing validates. `added` lists the effects in turn; the verdict is the first of them,
`none` when the calibrated baseline already matches within the noise, `unexplained`
when it misfits and nothing explains it. The damping step's free-decay frequencies are
the start values of the per-mode stiffness factors."""),
    ("code", """print(EFFECT_NAMES)
damping = campaign.estimate_damping(sc)
diagnosis = diagnose_scenario(sc, models, fit_passage=1, damping=damping, modes=modes)
import json
table = pd.DataFrame([{"effect": r["effect"], "score": r["score"],
                       "validation before": r["error_before"]["validation"],
                       "validation after": r["error_after"]["validation"],
                       "parameters": r["parameters"]}
                      for r in json.loads(diagnosis.to_json())["ranking"]])
print("verdict:", diagnosis.verdict, diagnosis.reason)
print("added:", [(s.effect, dict(s.candidate.parameters)) for s in diagnosis.steps])
for w in diagnosis.warnings:
    print("warning:", w)
table"""),
    ("code", """fig, ax = plot_diagnosis(diagnosis)
fig, ax = plot_error_history(diagnosis.history)"""),
    ("md", """## 5. By hand: add the effect and watch the error fall

`with_effect(model, name, parameters)` returns a new passage model; nothing else
changes. Passage 2 was not used to fit the parameter."""),
    ("code", """best = (json.loads(diagnosis.to_json())["added"] or
        json.loads(diagnosis.to_json())["ranking"])[0]
print(best["effect"], best["parameters"])
improved = with_effect(models[2], best["effect"], best["parameters"])
c2 = campaign.compare_passage(sc, campaign.simulate_passage(sc, improved, 2), 2,
                              modes_hz=bridge.frequency_hz)
print(f"passage 2: nMAE {comparisons[2].nmae:.3f} -> {c2.nmae:.3f}")
fig, ax = plot_time_overlay(c2, "A2")"""),
    ("md", """## 6. No false alarms

The `control` campaign has no hidden effect: the same loop must not name one (here with
a few candidates, to keep the notebook short). It says `none` when the baseline matches
within the noise, `unexplained` when it does not and nothing explains the misfit."""),
    ("code", """ctrl = load_scenario(HIDDEN / "control" / "scenario.toml")
ctrl_bridge = campaign.bridge_model(ctrl, campaign.identify_modes(ctrl))
ctrl_models = campaign.baseline_models(ctrl, ctrl_bridge)
d0 = diagnose_scenario(ctrl, ctrl_models, fit_passage=1,
                       candidates=["traffic_stiffness", "damping", "axle_load_scale",
                                   "vehicle_dynamics"])
print("control verdict:", d0.verdict, d0.reason)
print(f"notebook ran in {time.perf_counter() - t_start:.0f} s")"""),
]


def build() -> nbformat.NotebookNode:
    return notebook(CELLS)


if __name__ == "__main__":
    out = Path(__file__).with_name("find_the_missing_effect.ipynb")
    nbformat.write(build(), out)
    print(f"wrote {out}")
