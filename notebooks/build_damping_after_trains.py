"""Write notebooks/damping_after_trains.ipynb (without outputs):
python notebooks/build_damping_after_trains.py"""

from pathlib import Path

import nbformat
from _cells import notebook

CELLS = [
    ("md", """# Damping after train passages

A train leaves a short-span railway bridge ringing: the free vibration after the last
axle is where engineers read the damping that governs the resonant response.  Two
things make it harder than the textbook logarithmic decrement:

* close modes (bending and torsion a few Hz apart) beat, so the envelope of their sum
  is not an exponential, and
* the damping under traffic (large amplitude) need not be the ambient damping.

This notebook runs the `oma.damping` chain: **segment** the passage into approach,
forced vibration and free decay; **filter** around each mode (Chebyshev type II,
zero phase, recorded in the Record's provenance); **fit** damped sinusoids by Prony /
matrix pencil (joint over the channels); tabulate passages and modes; look at the
amplitude dependence; and check the method on laboratory impact decays."""),
    ("code", """import os
# one BLAS thread: small LAPACK calls on a busy shared machine are much faster this way
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import importlib.util
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import matplotlib
matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt

import oma.io
from oma.core import Record
from oma.signal import chebyshev, bandpass_7_16hz, segment_passage, decay_after_peak
from oma.damping import (prony, matrix_pencil, log_decrement, passage_damping, damping_table)
from oma.damping.amplitude import (amplitude_dependence, fit_amplitude_law,
                                   AmplitudeDampingLaw)
from oma.plot.damping import (plot_decay_fit, plot_passage_damping, plot_segments,
                              plot_amplitude_law)

t_start = time.perf_counter()
OUT = Path(os.environ.get("OMA_NOTEBOOK_OUT", "."))
ROOT = Path("..").resolve()
SAMPLES = ROOT / "sample_records"
REAL = ROOT.parent / "shared" / "realdata" / "ufjf_lab_frame_impact"
pd.set_option("display.width", 160)"""),
    ("md", """## 1. Two close modes: why Prony and not the log decrement

The Cascalheira bridge (field study) showed two close modes, 9.55 Hz with 6.0 % and
11.56 Hz with 4.8 % damping, isolated by a Chebyshev II band-pass (order 6, 40 dB,
7-16 Hz).  A synthetic version: both modes (acceleration response of two modal
oscillators) are driven by a 10.5 Hz force that stops at `t_exit = 2 s`; 2 % noise
(of the decay's initial amplitude) is added.  The whole record is filtered, then the
free decay is cut, so that the zero-phase filter's edge effects stay out of it:"""),
    ("code", """from scipy import signal as sps

fs = 200.0
t = np.arange(int(6 * fs)) / fs
t_exit = 2.0
force = (np.sin(2 * np.pi * 10.5 * t) * np.sin(np.pi * np.clip(t / 0.3, 0, 0.5)) ** 2
         * np.clip((t_exit - t) / 0.15, 0, 1))
x = np.zeros_like(t)
for f, z, a in [(9.55, 0.060, 1.0), (11.56, 0.048, 0.8)]:
    w = 2 * np.pi * f
    x += sps.lsim(sps.lti([a * w * w, 0, 0], [1, 2 * z * w, w * w]), force, t)[1]
x /= np.abs(x[int(t_exit * fs):int((t_exit + 0.2) * fs)]).max()
x += 0.02 * np.random.default_rng(2).standard_normal(t.size)
rec = Record(x, fs, channels=["midspan"])
filtered = bandpass_7_16hz(rec)
print(filtered.provenance[-1])
decay = filtered.select(time=(t_exit, t_exit + 3.0))

rows = []
for name, est in [("Prony", prony(decay, n_modes=2, band=(7, 16))),
                  ("matrix pencil", matrix_pencil(decay, n_modes=2, band=(7, 16))),
                  ("log decrement (peaks)", log_decrement(decay))]:
    for f, z in zip(est.frequency_hz, est.damping_ratio):
        rows.append({"method": name, "frequency_hz": round(f, 3), "damping_%": round(100 * z, 2)})
print(pd.DataFrame(rows).to_string(index=False))
print("true: 9.55 Hz / 6.00 %, 11.56 Hz / 4.80 %")"""),
    ("code", """est = prony(decay, n_modes=2, band=(7, 16))
fig, ax = plot_decay_fit(decay, est)
fig.savefig(OUT / "two_close_modes.png", dpi=90)"""),
    ("md", """The decrement sees the beating sum and returns one frequency and one damping
between the two modes (here near the second mode's frequency, with a damping that
belongs to neither); Prony separates the two within a few per cent.

## 2. The sample passages: segmentation

`sample_records/` holds two passages of a 15 m span with four modes (6.0, 8.6, 17.6,
23.4 Hz).  The scenario file gives each passage's speed and entry time; with the span
and the train length (first to last axle) they give the exit time.  Without them, the
free decay is found from the energy envelope, conservatively (it starts a little
after the true exit)."""),
    ("code", """have_samples = (SAMPLES / "scenario.toml").exists()
if have_samples:
    scenario = tomllib.loads((SAMPLES / "scenario.toml").read_text())
    span = scenario["bridge"]["span"]
    passages = []
    for p in scenario["passages"]:
        train = scenario["trains"][p["train"]]
        axles = [a for v in train["vehicles"] for a in v.get("axle_positions", [v.get("axle_position", 0.0)])]
        length = -min(axles)
        rec = oma.io.read(SAMPLES / p["file"])
        by_speed = segment_passage(rec, t_entry=p["t_entry"], speed=p["speed"], span=span,
                                   train_length=length)
        by_envelope = segment_passage(rec)
        passages.append((p, rec, by_speed, by_envelope))
        print(f"{p['file']}: {p['speed']} m/s, train {length:g} m; exit {by_speed.t_exit:.3f} s "
              f"from the speed, free decay from {by_envelope.t_free:.3f} s by the envelope")
    fig, axes = plt.subplots(len(passages), 1, figsize=(8, 2.6 * len(passages)))
    for ax, (p, rec, seg, _) in zip(np.atleast_1d(axes), passages):
        plot_segments(seg, ax=ax)
    fig.tight_layout()
    fig.savefig(OUT / "passage_segments.png", dpi=90)
else:
    print("sample_records/ not generated: run python sample_records/make_samples.py")"""),
    ("md", """## 3. Filtering, Prony per mode, and the table

Without a band, a band is placed around each spectral peak of the free decay; the
whole record is band-filtered (Chebyshev II, order 6, 40 dB, zero phase) and the free
decay of each band is fitted jointly over the six channels."""),
    ("code", """if have_samples:
    results = [passage_damping(seg, name=p["file"]) for p, rec, seg, _ in passages]
    print([st for st in results[0].decays[1].provenance if st["step"] == "chebyshev"][-1])
    table = damping_table(results, speeds=[p["speed"] for p, *_ in passages])
    spec = importlib.util.spec_from_file_location("make_samples", SAMPLES / "make_samples.py")
    ms = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ms)
    truth = ms.true_modes()["modes"]
    true_f = np.array([m["frequency_hz"] for m in truth])
    true_z = np.array([m["damping_ratio"] for m in truth])
    k = np.abs(table["frequency_hz"].to_numpy()[:, None] - true_f).argmin(axis=1)
    table["true_damping"] = true_z[k]
    table["error_%"] = 100 * (table["damping_ratio"] / table["true_damping"] - 1)
    print(table[["file", "passage", "speed", "mode", "frequency_hz", "damping_ratio",
                 "true_damping", "error_%"]].to_string(index=False, float_format=lambda v: f"{v:.4g}"))"""),
    ("code", """if have_samples:
    fig, axes = plot_passage_damping(results)
    fig.savefig(OUT / "passage_decays.png", dpi=80)"""),
    ("md", """The free decay found from the envelope alone gives the same damping (the fit only
loses a little signal at the start):"""),
    ("code", """if have_samples:
    auto = damping_table([env for *_, env in passages], with_mean=False)
    print(auto[["passage", "mode", "frequency_hz", "damping_ratio", "t_free"]].to_string(index=False))"""),
    ("md", """## 3b. How much to trust each value

Every fit carries a standard deviation (over fits from later start times and on single
channels) and a quality flag `good` / `uncertain` / `bad` with its reasons: the relative
residual of the fit, a damping ratio below 0.05 % (an electrical line, not a mode), the
frequency against identified modes (`modes=`), and the decay start checked against the
signal (an envelope that grows after the start, a drifting instantaneous frequency, a
damping ratio that changes when the fit starts later).  `method="all"` fits every band
with Prony, matrix pencil, ERA and the log decrement and flags a spread above 30 %."""),
    ("code", """if have_samples:
    p, rec, seg, _ = passages[0]
    res = passage_damping(seg, name=p["file"], method="all")
    print(res.to_dataframe()[["frequency_hz", "damping_ratio", "damping_std", "quality",
                              "method", "method_spread"]].to_string(index=False,
                              float_format=lambda v: f"{v:.4g}"))"""),
    ("md", """The same passage with the exit stated 1.5 s too early (the train still on the
span): the forced vibration in the "free decay" is seen, and the fits are not `good`."""),
    ("code", """if have_samples:
    early = passage_damping(rec, t_entry=seg.t_entry, t_exit=seg.t_exit - 1.5, name=p["file"])
    df = early.to_dataframe()
    for _, row in df.iterrows():
        print(f"{row['frequency_hz']:7.3f} Hz  {100 * row['damping_ratio']:5.2f} %  "
              f"{row['quality']:9s} {row['reasons'][:110]}")"""),
    ("md", """## 4. Amplitude dependence

Windows of five periods slide along a single-mode decay; each gives the damping and
frequency at the amplitude of its centre (Hilbert envelope), and
`zeta(a) = zeta0 + c a^p` is fitted to them (the law the simulator uses, with `a` the
mode's acceleration amplitude in m/s^2).  A synthetic 6 Hz decay with
`zeta = 0.8 % + 2 % * a`:"""),
    ("code", """true_law = AmplitudeDampingLaw(0.008, 0.02, 1.0, 0.0, 1.0, 6.0)
fs = 200.0
t = np.arange(int(20 * fs)) / fs
w = 2 * np.pi * 6.0
u = (1.0 + true_law.c / true_law.zeta0) * np.exp(w * true_law.zeta0 * t) - true_law.c / true_law.zeta0
x = np.cos(w * t) / u + 0.003 * np.random.default_rng(1).standard_normal(t.size)
dep = amplitude_dependence(Record(x, fs, channels=["A2"]), band=(4, 8))
law = fit_amplitude_law(dep)
a = np.linspace(law.a_min, law.a_max, 50)
print(law)
print(f"largest error over {law.a_min:.3f}-{law.a_max:.3f} m/s^2: "
      f"{100 * np.max(np.abs(law(a) / true_law(a) - 1)):.1f} %")
fig, ax = plot_amplitude_law(dep, law, true_law=true_law)
fig.savefig(OUT / "amplitude_law.png", dpi=90)"""),
    ("md", """When the hidden-effect scenario `sample_records/hidden/amplitude_dependent_damping`
exists (its damping is `zeta0 + 0.03 a`), the same windows on the torsion mode's
free decay after passage 1 (p fixed to 1; the free-decay amplitudes there stay below
0.3 m/s^2, a short lever on the law):"""),
    ("code", """hidden = SAMPLES / "hidden" / "amplitude_dependent_damping"
if (hidden / "passage_1.csv.gz").exists():
    rec = oma.io.read(hidden / "passage_1.csv.gz")
    res = passage_damping(rec, t_entry=2.0, speed=21.0, span=15.0, train_length=91.0)
    dec = res.decays[1]
    dep = amplitude_dependence(dec)
    law = fit_amplitude_law(dep, p=1.0)
    print(f"{dep.channel}: zeta0 = {100 * law.zeta0:.2f} % (ambient 2.0 %), c = {law.c:.3f} (true 0.03)")
    fig, ax = plot_amplitude_law(dep, law, true_law=lambda a: 0.02 + 0.03 * np.asarray(a))
    fig.savefig(OUT / "amplitude_law_hidden.png", dpi=90)
else:
    print("hidden scenarios not generated")"""),
    ("md", """## 5. Laboratory frame: impact decays, intact and two damage states

The UFJF two-storey frame (`shared/realdata/ufjf_lab_frame_impact`) was hit five times
in each state; 4 accelerometers at 500 Hz.  No damping is published: the checks are
that the repeats agree and that damage lowers the frequencies.  Each record is
band-filtered around the four modes, and the 3 s after the impact peak are fitted by
the matrix pencil, one mode per band."""),
    ("code", """BANDS = [(3.0, 6.0), (12.0, 17.0), (30.0, 46.0), (50.0, 66.0)]
if REAL.is_dir():
    rows = []
    for f in sorted(REAL.glob("M[0-2]_*.mat")):
        rec = oma.io.read(f, fs=500.0)
        for m, band in enumerate(BANDS, start=1):
            filt = chebyshev(rec, btype="bandpass", cutoff=band, order=6, kind=2, rs=40.0)
            dec = decay_after_peak(filt, delay=0.05, duration=3.0)
            est = matrix_pencil(dec, band=band, n_modes=1)
            rows.append({"state": f.stem[:2], "repeat": f.stem[3:], "mode": m,
                         "frequency_hz": est.frequency_hz[0], "damping_ratio": est.damping_ratio[0]})
            if f.stem == "M0_001" and m == 2:
                lab_example = (dec, est)
    lab = pd.DataFrame(rows)
    summary = lab.groupby(["state", "mode"]).agg(
        f_mean=("frequency_hz", "mean"), f_std=("frequency_hz", "std"),
        zeta_mean=("damping_ratio", "mean"), zeta_std=("damping_ratio", "std"))
    print(summary.to_string(float_format=lambda v: f"{v:.4g}"))
else:
    lab = None
    print(f"real data not found at {REAL}: skipping the laboratory frame")"""),
    ("code", """if lab is not None:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.2))
    plot_decay_fit(*lab_example, ax=ax1)
    for m in range(1, 5):
        s = summary.xs(m, level="mode")
        ax2.errorbar(range(3), s["f_mean"] / s["f_mean"].iloc[0], yerr=s["f_std"] / s["f_mean"].iloc[0],
                     marker="o", label=f"mode {m}")
    ax2.set_xticks(range(3), ["intact", "damage 1", "damage 2"])
    ax2.set_ylabel("frequency / intact")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "lab_frame.png", dpi=90)"""),
    ("md", """The same impacts with the defaults of `passage_damping` as a pure free decay
(`free_decay=True`: from the blow, automatic bands, every method), with the flags:"""),
    ("code", """if lab is not None:
    f = REAL / "M0_001.mat"
    res = passage_damping(oma.io.read(f, fs=500.0), free_decay=True, method="all", name=f.name)
    print(res.to_dataframe()[["frequency_hz", "damping_ratio", "damping_std", "quality",
                              "method", "residual"]].to_string(index=False,
                              float_format=lambda v: f"{v:.4g}"))"""),
    ("code", """print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")"""),
]


def build() -> nbformat.NotebookNode:
    return notebook(CELLS)


if __name__ == "__main__":
    path = Path(__file__).with_name("damping_after_trains.ipynb")
    nbformat.write(build(), path)
    print(f"wrote {path}")
