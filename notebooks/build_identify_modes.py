"""Write notebooks/identify_modes.ipynb (without outputs): python notebooks/build_identify_modes.py"""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

CELLS = [
    ("md", """# Modal identification from ambient records

The Heritage Court Tower (Vancouver) was measured in **four setups** of 6-8
accelerometers at 40 Hz, with two reference sensors present in every setup
(the real-data folder `realdata/htc_heritage_court_tower` next to the repository).  We identify each setup with
SSI-cov (stabilisation diagram, automatic mode selection), cross-check with ERA and
EFDD, and merge the four setups into one ModalSet on the references.

Without the real data the notebook runs on the sample ambient record of
`sample_records/` split into two pseudo-setups that share two sensors."""),
    ("code", """import os
from pathlib import Path
import time

import numpy as np
import matplotlib
matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt

import oma.io
from oma.identify import (identify, ssi_cov, era, efdd, stabilization, select_modes,
                          merge_setups, fdd_svd)
from oma.modal import pair_modes, mpc, mpd
from oma.signal import anpsd
from oma.plot.stabilization import plot_stabilization
from oma.plot.modes import plot_mac, plot_mode_shapes
from oma.plot.spectra import plot_singular_values

t_start = time.perf_counter()
OUT = Path(os.environ.get("OMA_NOTEBOOK_OUT", "."))"""),
    ("md", """## The records

Each setup is a plain ASCII matrix without header; the sampling rate (40 Hz) is
not stored in the file, so we give it to `oma.io.read`.  The last two channels of
setups 2-4 and channels 4, 5 of setup 1 are the references (their spectra agree
across setups)."""),
    ("code", """HTC = Path("..").resolve().parent / "shared" / "realdata" / "htc_heritage_court_tower"
if HTC.is_dir():
    setups = []
    for k in range(1, 5):
        rec = oma.io.read(HTC / f"dherita{k}.asc", fs=40.0)
        setups.append(rec.rename({c: f"s{k}_{i}" for i, c in enumerate(rec.channels)}))
    references = [["s1_4", "s1_5"]] + [[f"s{k}_6", f"s{k}_7"] for k in (2, 3, 4)]
    freq_range = (0.5, 8.0)
    source = "Heritage Court Tower"
else:
    rec = oma.io.read(Path("..") / "sample_records" / "ambient.csv.gz")
    setups = [rec.select(["A1", "A2", "B1", "B2"]), rec.select(["A2", "B2", "A3", "B3"])]
    setups[1] = setups[1].rename({"A2": "A2'", "B2": "B2'"})
    references = [["A2", "B2"], ["A2'", "B2'"]]
    freq_range = (1.0, 40.0)
    source = "sample ambient record (two pseudo-setups)"
print(source)
for s in setups:
    print(f"  {s.n_channels} channels x {s.n_samples} samples at {s.fs:g} Hz: {list(s.channels)}")"""),
    ("md", """## SSI-cov on the first setup: stabilisation diagram

One SVD of the block Hankel matrix of correlations gives every model order
2..120.  A pole is *stable* when frequency, damping and MAC change by less than
1 %, 5 % and 0.02 from the previous order; the ANPSD is drawn behind."""),
    ("code", """rec0 = setups[0]
poles = stabilization(ssi_cov(rec0, orders=range(2, 121, 2)), freq_range=freq_range)
modes0 = select_modes(poles)
print(modes0)
fig, ax = plot_stabilization(poles, spectrum=anpsd(rec0), modes=modes0, freq_range=freq_range)
fig.savefig(OUT / "htc_stabilization.png", dpi=90)"""),
    ("md", """Each selected mode carries the spread of the poles behind it, and its shape's
complexity (MPC 1 and MPD 0 for a real, normal mode):"""),
    ("code", """for f, sf, z, n, c, d in zip(modes0.frequency_hz, modes0.frequency_std, modes0.damping_ratio,
                             modes0.n_poles, mpc(modes0.shapes), mpd(modes0.shapes)):
    print(f"{f:7.3f} Hz +- {sf:.4f}   zeta {100 * z:5.2f} %   {n:3d} poles   MPC {c:.3f}  MPD {d:4.1f} deg")"""),
    ("md", """## Results that do not hang on the settings

`identify` takes its settings from the record (block rows from the lowest
spectral peak, orders cut to what the data allow, bad channels and spikes left
out) and gives each mode a standard deviation (a jackknife over 8 record
segments plus the spread over model orders) and a quality class.  The same
setup at orders 2:60, 2:120 and 2:200:"""),
    ("code", """for top in (60, 120, 200):
    ms = identify(rec0, orders=range(2, top + 1, 2))
    print(f"orders 2:{top}  block rows {ms.meta['settings']['n_block_rows']}")
    for f, sf, z, sz, q in zip(ms.frequency_hz, ms.frequency_std, ms.damping_ratio,
                               ms.damping_std, ms.quality):
        if f < 7:
            print(f"   {f:7.4f} +- {sf:.4f} Hz   zeta {100 * z:4.2f} +- {100 * sz:4.2f} %   {q}")"""),
    ("md", """## The same setup by ERA and EFDD

ERA works from the same NExT correlations, EFDD from the singular values of the
CSD matrix; the MAC matrix pairs the modes of the methods."""),
    ("code", """modes_era = identify(rec0, method="era", orders=range(2, 121, 2), freq_range=freq_range)
modes_efdd = identify(rec0, method="efdd", freq_range=freq_range)
for name, m in (("ERA", modes_era), ("EFDD", modes_efdd)):
    p = pair_modes(modes0, m)
    print(name, [f"{modes0.frequency_hz[a]:.3f}/{m.frequency_hz[b]:.3f} (MAC {c:.2f})"
                 for a, b, c in zip(p.index_a, p.index_b, p.mac)])
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
plot_mac(modes0, modes_era, ax=axes[0])
plot_mac(modes0, modes_efdd, ax=axes[1])
fig.savefig(OUT / "htc_mac_methods.png", dpi=90)"""),
    ("code", """fig, ax = plot_singular_values(fdd_svd(rec0), modes=modes_efdd)
ax.set_xlim(*freq_range)
fig.savefig(OUT / "htc_singular_values.png", dpi=90)"""),
    ("md", """## Every setup, then one merged ModalSet

Each setup is identified on its own (SSI-cov); the modes are matched on the
reference sensors (MAC >= 0.8, frequency within 5 %) and each setup's roving
part is rescaled onto the first setup by the least-squares factor on the
references."""),
    ("code", """per_setup = [modes0] + [select_modes(stabilization(ssi_cov(s, orders=range(2, 121, 2)),
                                                  freq_range=freq_range))
                       for s in setups[1:]]
for k, m in enumerate(per_setup, 1):
    print(f"setup {k}: {np.round(m.frequency_hz, 3).tolist()}")
merged = merge_setups(per_setup, references, min_mac=0.8)
print(merged)"""),
    ("code", """fig, ax = plot_mac(merged)
ax.set_title("auto-MAC of the merged modes")
fig.savefig(OUT / "htc_merged_automac.png", dpi=90)
fig, axes = plot_mode_shapes(merged, group_by=None)
fig.savefig(OUT / "htc_merged_shapes.png", dpi=90)
merged.save(OUT / "htc_merged_modes.json")
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")"""),
]


def build(path=Path(__file__).with_name("identify_modes.ipynb")):
    nb = new_notebook()
    nb.cells = [new_markdown_cell(src) if kind == "md" else new_code_cell(src)
                for kind, src in CELLS]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, path)
    return path


if __name__ == "__main__":
    print(build())
