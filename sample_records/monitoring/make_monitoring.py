"""Generate a monitoring campaign: hourly ambient records of one span over a few weeks.

    python sample_records/monitoring/make_monitoring.py --out DIR                # 3 weeks
    python sample_records/monitoring/make_monitoring.py --out DIR --records 200 --duration 150

Seeded: the same arguments always write the same files.  Nothing is stored in the
repository; the tests and the benchmark call :func:`make_campaign` into a
temporary folder.  The module is importable without side effects.

The span (30 m, two lines of three vertical accelerometers at quarter, mid and
three-quarter span on both edges, 6 channels) has four modes (first bending,
first torsion, second bending, second torsion).  Each record is a modal
superposition: every modal coordinate is white noise through the exact
discrete-time second-order filter of its mode (poles ``exp(lambda dt)``), so
the record's true frequencies are known exactly.  The frequencies follow the
air temperature (daily and weekly cycles plus a random walk) with a kink at
0 degC where the deck stiffens (asphalt freezing), the damping ratios scatter
from record to record, sensors add white noise, a few records have a dead
channel or a spike, one file is truncated, one record lacks a channel, and from
``damage_at`` on a stiffness loss lowers the frequencies (a few % on the first
mode, less on the others).
"""

from __future__ import annotations

import argparse
import datetime as dt
import gzip
import json
from pathlib import Path

import numpy as np
from scipy.signal import lfilter

__all__ = ["BASE_FREQUENCIES", "make_campaign", "air_temperature", "true_frequencies",
           "record_name"]

CHANNELS = ("A1", "A2", "A3", "B1", "B2", "B3")
#: sensor positions, m: x along the span, y across (A at +3 m, B at -3 m)
POSITIONS = np.array([[7.5, 3.0, 0.0], [15.0, 3.0, 0.0], [22.5, 3.0, 0.0],
                      [7.5, -3.0, 0.0], [15.0, -3.0, 0.0], [22.5, -3.0, 0.0]])
#: natural frequencies at 10 degC, Hz
BASE_FREQUENCIES = np.array([2.20, 3.10, 5.90, 8.30])
#: mean damping ratios
BASE_DAMPING = np.array([0.005, 0.005, 0.006, 0.007])
#: relative frequency change per degC above 0 degC (warmer: softer)
SLOPE_WARM = np.array([-0.0015, -0.0012, -0.0010, -0.0008])
#: additional relative frequency change per degC below 0 degC (frozen deck: stiffer)
SLOPE_FROZEN = np.array([-0.012, -0.008, -0.006, -0.005])
#: relative frequency loss after the damage, per mode
DAMAGE_LOSS = np.array([0.020, 0.010, 0.006, 0.003])
#: modal response amplitudes (relative)
AMPLITUDES = np.array([1.0, 0.7, 0.5, 0.4])
T_REF = 10.0  # degC


def mode_shapes(positions=None) -> np.ndarray:
    """Mode shapes at the sensors, shape (n, 4): bending 1, torsion 1, bending 2, torsion 2.

    ``positions`` (n, 3), m, default the six sensors of the campaign.
    """
    pos = POSITIONS if positions is None else np.asarray(positions, float)
    x, y = pos[:, 0], pos[:, 1]
    s1, s2, side = np.sin(np.pi * x / 30.0), np.sin(2 * np.pi * x / 30.0), np.sign(y)
    return np.column_stack([s1, s1 * side, s2, s2 * side])


def record_name(start: dt.datetime) -> str:
    """File name of the record starting at ``start``: ``2026-01-10T04-00.csv.gz``."""
    return start.strftime("%Y-%m-%dT%H-%M") + ".csv.gz"


def air_temperature(hours: np.ndarray, seed: int = 0) -> np.ndarray:
    """Air temperature, degC, at ``hours`` from the campaign start.

    A mean of 2.5 degC, a daily cycle of +-5 degC (coldest at 05:00), a weekly
    cycle of +-3 degC and a slow random walk.
    """
    hours = np.asarray(hours, dtype=float)
    rng = np.random.default_rng(seed + 7)
    walk = np.cumsum(rng.normal(0.0, 0.08, hours.size))
    walk -= np.linspace(0, walk[-1], hours.size) if hours.size > 1 else 0.0  # no drift overall
    return (2.5 + 5.0 * np.sin(2 * np.pi * (hours - 11.0) / 24.0)
            + 3.0 * np.sin(2 * np.pi * hours / (24.0 * 7.0)) + walk)


def true_frequencies(temperature, damaged=False) -> np.ndarray:
    """True natural frequencies, Hz, shape (n, 4), at air temperatures ``temperature`` degC."""
    t = np.atleast_1d(np.asarray(temperature, dtype=float))[:, None]
    rel = 1.0 + SLOPE_WARM * (t - T_REF) + SLOPE_FROZEN * np.minimum(t, 0.0)
    f = BASE_FREQUENCIES * rel
    dmg = np.atleast_1d(np.asarray(damaged, dtype=bool))[:, None]
    return np.where(dmg, f * (1.0 - DAMAGE_LOSS), f)


def simulate(freqs, damping, duration, fs, rng, noise=0.10, positions=None) -> np.ndarray:
    """Ambient response at the sensors, m/s^2, shape (n_sensors, n): modal superposition.

    Each modal coordinate is white noise through the discrete-time resonator whose
    poles are ``exp(lambda dt)``, ``lambda = -zeta w +- i w sqrt(1 - zeta^2)``; it is
    scaled to its amplitude, the shapes sum them, and white sensor noise of
    ``noise`` times each channel's RMS is added.
    """
    n = int(round(duration * fs))
    burn = int(20 * fs)
    phi = mode_shapes(positions)
    q = np.empty((freqs.size, n))
    for k, (f, z) in enumerate(zip(freqs, damping)):
        w = 2 * np.pi * f
        pole = np.exp((-z * w + 1j * w * np.sqrt(1 - z * z)) / fs)
        a = [1.0, -2 * pole.real, abs(pole) ** 2]
        y = lfilter([1.0], a, rng.standard_normal(n + burn))[burn:]
        q[k] = AMPLITUDES[k] * y / y.std()
    data = 1e-3 * (phi @ q)
    data += noise * data.std(axis=1, keepdims=True) * rng.standard_normal(data.shape)
    return data


def _csv_gz(record, path: Path) -> None:
    from oma.io.text import write_csv

    tmp = path.with_suffix("")  # name.csv
    write_csv(record, tmp)
    raw = tmp.read_bytes()
    tmp.unlink()
    path.write_bytes(gzip.compress(raw, compresslevel=1, mtime=0))


def make_campaign(out, *, n_records: int = 504, duration: float = 300.0, fs: float = 50.0,
                  start: str = "2026-01-05T00:00", damage_at: int | None = None,
                  seed: int = 12, anomalies: bool = True) -> dict:
    """Write an hourly campaign into ``out`` and return its truth.

    Parameters
    ----------
    out : path
        Folder (created).  Receives one ``YYYY-MM-DDTHH-MM.csv.gz`` per record,
        ``temperature.csv`` (``time``, ``temperature_degC``, every 30 min over the
        campaign) and ``truth.csv`` (per record: name, start, temperature, damaged,
        true frequencies ``f1_hz .. f4_hz``, damping ``zeta1 .. zeta4``, anomaly).
    n_records : int
        Number of hourly records (504 = three weeks).
    duration : float
        Length of each record, s.
    fs : float
        Sampling rate, Hz.
    start : str
        ISO time of the first record.
    damage_at : int, optional
        Index of the first damaged record; default 75 % of the campaign.
    seed : int
        Seed of every random draw.
    anomalies : bool
        Write the bad records (dead channel, spike, truncated file, missing channel).

    Returns
    -------
    dict
        ``records`` (list of paths, in time order), ``temperature`` (path),
        ``truth`` (pandas DataFrame of truth.csv), ``damage_at`` (index and start).
    """
    import pandas as pd

    from oma.core import Record

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    t_start = dt.datetime.fromisoformat(start)
    damage_at = int(0.75 * n_records) if damage_at is None else int(damage_at)
    hours = np.arange(n_records, dtype=float)
    temp = air_temperature(np.arange(-2, n_records + 2, 0.5), seed)  # half-hourly readings
    temp_times = [t_start + dt.timedelta(hours=h) for h in np.arange(-2, n_records + 2, 0.5)]
    t_rec = temp[4::2][:n_records]  # readings at the record starts
    damaged = hours >= damage_at
    freqs = true_frequencies(t_rec, damaged)
    # anomalies at fixed places after the first quarter (never in the first tenth)
    special = {}
    if anomalies and n_records >= 40:
        picks = rng.choice(np.arange(n_records // 10, n_records), size=8, replace=False)
        for i, kind in zip(picks, ("dead", "dead", "spike", "spike", "spike", "truncated",
                                   "missing_channel", "dead")):
            special[int(i)] = kind
    rows, paths = [], []
    shapes = mode_shapes()
    for i in range(n_records):
        t0 = t_start + dt.timedelta(hours=int(i))
        zeta = BASE_DAMPING * np.exp(rng.normal(0.0, 0.15, 4))
        data = simulate(freqs[i], zeta, duration, fs, rng)
        kind = special.get(i, "")
        channels = list(CHANNELS)
        pos = POSITIONS
        if kind == "dead":
            data[rng.integers(6)] = 0.0
        elif kind == "spike":
            j, k = rng.integers(6), rng.integers(data.shape[1])
            data[j, k] += 1000.0 * data[j].std()
        elif kind == "missing_channel":
            data, channels, pos = data[:5], channels[:5], POSITIONS[:5]
        rec = Record(np.round(data, 6), fs, channels, positions=pos, t0=t0,
                     meta={"name": record_name(t0)})
        path = out / record_name(t0)
        _csv_gz(rec, path)
        if kind == "truncated":
            raw = path.read_bytes()
            path.write_bytes(raw[: len(raw) // 2])
        paths.append(path)
        rows.append({"record": path.name, "start": t0, "temperature_degC": t_rec[i],
                     "damaged": bool(damaged[i]), "anomaly": kind,
                     **{f"f{k + 1}_hz": freqs[i, k] for k in range(4)},
                     **{f"zeta{k + 1}": zeta[k] for k in range(4)}})
    truth = pd.DataFrame(rows)
    truth.to_csv(out / "truth.csv", index=False)
    tpath = out / "temperature.csv"
    pd.DataFrame({"time": [t.isoformat() for t in temp_times],
                  "temperature_degC": np.round(temp, 3)}).to_csv(tpath, index=False)
    (out / "shapes.json").write_text(json.dumps({"channels": CHANNELS,
                                                 "shapes": shapes.round(6).tolist()}))
    return {"records": paths, "temperature": tpath, "truth": truth,
            "damage_at": {"index": damage_at,
                          "start": t_start + dt.timedelta(hours=damage_at)}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Write a seeded monitoring campaign (hourly ambient "
                                            "records of one span, temperature, truth).")
    p.add_argument("--out", required=True, help="folder to write into (created)")
    p.add_argument("--records", type=int, default=504, help="number of hourly records (default 504)")
    p.add_argument("--duration", type=float, default=300.0, help="record length, s (default 300)")
    p.add_argument("--fs", type=float, default=50.0, help="sampling rate, Hz (default 50)")
    p.add_argument("--damage-at", type=int, default=None,
                   help="index of the first damaged record (default 75 %% of the records)")
    p.add_argument("--seed", type=int, default=12, help="random seed (default 12)")
    a = p.parse_args(argv)
    info = make_campaign(a.out, n_records=a.records, duration=a.duration, fs=a.fs,
                         damage_at=a.damage_at, seed=a.seed)
    print(f"wrote {len(info['records'])} records, temperature.csv and truth.csv to {a.out}; "
          f"damage from {info['damage_at']['start'].isoformat()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
