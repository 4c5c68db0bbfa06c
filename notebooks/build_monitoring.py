"""Write notebooks/monitoring.ipynb (without outputs): python notebooks/build_monitoring.py"""

from pathlib import Path

import nbformat
from _cells import notebook

CELLS = [
    ("md", """# Continuous monitoring: is it the weather or the structure?

A permanent monitoring system records the same bridge every hour for months.  The
frequencies of its modes move with the temperature (a few tenths of a percent per
degree, and much faster once the deck freezes: the Z24 bridge's rose by up to 14 %),
so a frequency drop alone says little.  `oma.monitor` turns a folder of hourly records
into an answer:

1. each record is read and identified **in a Dask worker** (only the modes come back),
   and the results stream to Parquet;
2. the **training records** (the normal state) define the **mode tracks** (frequency and
   shape); every record's modes are assigned to them (frequency band and MAC, one-to-one);
3. an **environmental model** per track: frequency on temperature with the freezing kink
   (or principal components when there is no temperature);
4. a **novelty** statistic (Hotelling T² of the residuals of all tracks with the training
   covariance) against a threshold from the training records, and an **alarm** only when
   it persists (3 of the last 4 records).

We run it on a generated campaign with a known truth: four days of hourly records of a
30 m span (6 accelerometers), a freezing kink at 0 °C, bad records (dead channel, spike,
truncated file, missing channel) and a stiffness loss from record 72 on."""),
    ("code", """import os
import importlib.util
import time
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import Image, display

from oma.monitor import run, analyse
from oma.monitor.store import read_parts
from oma.plot.monitor import (plot_frequency_time, plot_frequency_temperature, plot_novelty,
                              figure_png)

t_start = time.perf_counter()
OUT = Path(os.environ.get("OMA_NOTEBOOK_OUT", "."))
pd.set_option("display.width", 160)


def show(fig, name):
    png = figure_png(fig)
    (OUT / name).write_bytes(png)
    display(Image(data=png))"""),
    ("md", """## The campaign

`sample_records/monitoring/make_monitoring.py` writes it (seeded, nothing stored): one
`YYYY-MM-DDTHH-MM.csv.gz` per hour, `temperature.csv` (every 30 min) and the truth."""),
    ("code", """spec = importlib.util.spec_from_file_location(
    "make_monitoring", Path("..") / "sample_records" / "monitoring" / "make_monitoring.py")
gen = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gen)
info = gen.make_campaign(OUT / "campaign", n_records=96, duration=90.0, fs=50.0, damage_at=72)
truth = info["truth"]
print(len(info["records"]), "records, e.g.", info["records"][0].name)
print("damage from", info["damage_at"]["start"])
truth[truth.anomaly.fillna("") != ""][["record", "anomaly"]]"""),
    ("md", """## One call

`run` starts a local Dask cluster (here 2 worker processes; one per core by default, or
`scheduler="tcp://host:8786"` for an existing cluster), identifies every record in the
workers (SSI-cov with the automatic selection; modest orders for four modes), writes
`modes.parquet`, `records.parquet`, `report.html` and the figures into `out`.  The first
quarter of the records is the training period unless `train_records` / `train_until`
say otherwise."""),
    ("code", """res = run(info["records"], out=OUT / "monitoring", temperature=info["temperature"],
          workers=2, identify_options={"orders": range(2, 41, 2)}, train_records=24)
print(res)
res.tracks"""),
    ("md", """The environmental model found the kink: one slope above the breakpoint and a steeper
one below (the frozen deck is stiffer)."""),
    ("code", """m = res.model
print(f"breakpoint {m['breakpoint_degC']:.2f} degC, threshold {m['threshold']:.2f}, "
      f"persistence {m['persistence']}")
pd.DataFrame(m["tracks"], index=res.tracks.track)"""),
    ("md", """## The tables

`records` has one row per record (novelty, threshold, alarm, error, notes); `modes` one
row per record and tracked mode."""),
    ("code", """res.records[["record", "n_modes", "n_tracked", "temperature_degC", "novelty", "alarm",
             "error", "notes"]].iloc[60:80]"""),
    ("code", """res.modes.head(8)"""),
    ("md", """Failed records keep their row and the reason; the run went on."""),
    ("code", """res.records.loc[res.records.error != "", ["record", "error"]]"""),
    ("md", """## Figures

Frequencies over time (training period shaded, the model in black, alarms as red ticks),
against the temperature (the kink), and the novelty with its threshold."""),
    ("code", """show(plot_frequency_time(res.modes, res.records), "monitoring_time.png")"""),
    ("code", """show(plot_frequency_temperature(res.modes), "monitoring_temperature.png")"""),
    ("code", """show(plot_novelty(res.records), "monitoring_novelty.png")"""),
    ("md", """## Against the truth

The tracked frequencies against the generator's, and how soon the alarm came."""),
    ("code", """merged = res.modes.merge(truth, on="record")
for k in range(1, 5):
    s = merged[merged.track == k]
    err = np.abs(s.frequency_hz / s[f"f{k}_hz"] - 1)
    print(f"track {k}: {len(s)} records, median error {100 * err.median():.3f} %, "
          f"within 0.5 %: {100 * np.mean(err < 0.005):.0f} %")
r = res.records.merge(truth[["record", "damaged"]], on="record")
print("alarms while healthy:", int((r.alarm & ~r.damaged).sum()))
first = np.flatnonzero(r[r.damaged].alarm.to_numpy())
print("first alarm", first[0] if first.size else None, "records after the damage")"""),
    ("md", """## Without a temperature

The same identified records, analysed again with the output-only model: the principal
components of the tracked frequencies that carry most of the training variation are taken
as the environment; the novelty lives in the others.  `analyse` works on the stored parts
(no identification)."""),
    ("code", """modes2, records2, tracks2, model2 = analyse(read_parts(OUT / "monitoring"),
                                            train_records=24)
print(model2["kind"], "environmental components:", model2["n_environment"],
      "explained:", np.round(model2["explained_variance_ratio"], 3))
r2 = records2.merge(truth[["record", "damaged"]], on="record")
print("alarms while healthy:", int((r2.alarm & ~r2.damaged).sum()),
      "| alarms after the damage:", int((r2.alarm & r2.damaged).sum()))"""),
    ("md", """## Resume

A run that stopped (or new records that arrived) continues with `resume=True`: records
already in the output folder are not identified again."""),
    ("code", """again = run(info["records"], out=OUT / "monitoring", temperature=info["temperature"],
            resume=True, train_records=24, report=False)
print("identified now:", again.n_identified, "| taken from the folder:", again.n_resumed)"""),
    ("md", """The same from the command line:

```
oma monitor campaign/*.csv.gz --out monitoring --temperature campaign/temperature.csv
oma monitor campaign/*.csv.gz --out monitoring --scheduler tcp://host:8786 --resume
```"""),
    ("code", """print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")"""),
]


def build() -> nbformat.NotebookNode:
    return notebook(CELLS)


if __name__ == "__main__":
    path = Path(__file__).with_name("monitoring.ipynb")
    nbformat.write(build(), path)
    print(f"wrote {path}")
