"""Regenerate the synthetic sample records of ``sample_records/``.

A simply supported single-span railway bridge (span 15 m, 12 t/m) with four
known modes (two bending, two torsion) is "measured" by six vertical
accelerometers on two lines y = -1.4 m (deck "A") and y = +1.4 m (deck "B"):

* ``ambient.*``: 10 minutes at 256 Hz of the response to broadband random
  loads (exact zero-order-hold discrete-time modal filters) plus sensor noise;
* ``passage_1.*``, ``passage_2.*``: 512 Hz records of an explicit train of
  moving axle forces crossing the span at two speeds (exact closed-form
  integration of each mode for each axle), with the approach, the train on the
  span and a long free decay, plus sensor noise;
* ``sensors.csv``, ``sensors.toml``: the sensor layout;
* ``scenario.toml``: the campaign in the format of ``shared/SCENARIO.md``;
* ``truth.json``: the true parameters (what :func:`true_modes` returns).

Run ``python sample_records/make_samples.py`` (optionally ``--out DIR``) to
regenerate every file.  Importing this module has no side effects: the work is
done by :func:`generate` / :func:`write_samples` and only under ``__main__``.

Conventions: x along the span from the entry abutment of a train running x+,
y transverse (left positive looking along x+), z up.  Axle forces act
downwards (-z), so a static axle load gives negative displacement.
Accelerations are in m/s^2.
"""

from __future__ import annotations

import argparse
import gzip
import io as _stdio
import json
import math
from pathlib import Path

import numpy as np

__all__ = [
    "SEED", "SPAN", "MASS_PER_LENGTH", "HALF_WIDTH", "MODES", "SENSORS", "TRAIN_VEHICLES",
    "PASSAGES", "AMBIENT_FS", "AMBIENT_DURATION", "PASSAGE_FS",
    "true_modes", "mode_shape", "shape_matrix", "train_axles", "ambient_data",
    "moving_force_modal_acceleration", "passage_data", "generate", "write_samples", "main",
]

HERE = Path(__file__).resolve().parent

#: master seed of every random number in the samples
SEED = 20261213

# ----------------------------------------------------------------------------- bridge
#: span, m (one simply supported span)
SPAN = 15.0
#: mass per unit length, kg/m
MASS_PER_LENGTH = 12000.0
#: |y| of the two sensor lines and of the two tracks, m
HALF_WIDTH = 1.4
#: decks (sensor lines): name -> y, m
DECKS = {"A": -HALF_WIDTH, "B": HALF_WIDTH}

#: true modes: name, kind ('bending' uniform across the width, 'torsion' linear in y),
#: half-wave number j along the span (shape sin(j pi x / L)), natural frequency Hz,
#: damping ratio
MODES = (
    {"name": "bending_1", "kind": "bending", "j": 1, "frequency_hz": 6.00, "damping_ratio": 0.015},
    {"name": "torsion_1", "kind": "torsion", "j": 1, "frequency_hz": 8.60, "damping_ratio": 0.020},
    {"name": "torsion_2", "kind": "torsion", "j": 2, "frequency_hz": 17.60, "damping_ratio": 0.018},
    {"name": "bending_2", "kind": "bending", "j": 2, "frequency_hz": 23.40, "damping_ratio": 0.012},
)


def modal_mass(mode: dict) -> float:
    """Modal mass of ``mode``, kg, for its shape of maximum 1 (at the sensor lines).

    The mass m per length is spread uniformly across the deck between the two
    lines, -1.4 m <= y <= +1.4 m (the width spanned by the decks), so
    ``M = m L / 2 * mean over y of (shape across the width)^2``: m L / 2 =
    90 000 kg for bending (shape 1 across), m L / 6 = 30 000 kg for torsion
    (shape y / 1.4 m, mean square 1/3).  This is the rule ``oma.sim`` applies to
    ``[bridge] mass_per_length`` with the scenario's decks.
    """
    across = 1.0 if mode["kind"] == "bending" else 1.0 / 3.0
    return MASS_PER_LENGTH * SPAN / 2.0 * across


# ----------------------------------------------------------------------------- sensors
#: sensors: name, deck, x (m); y is the deck's; all vertical (z), m/s^2
SENSORS = tuple(
    {"name": f"{deck}{i + 1}", "deck": deck, "x": x, "y": DECKS[deck], "z": 0.0,
     "direction": "z", "units": "m/s^2"}
    for deck in ("A", "B") for i, x in enumerate((SPAN / 4, SPAN / 2, 3 * SPAN / 4))
)
CHANNELS = tuple(s["name"] for s in SENSORS)

# ----------------------------------------------------------------------------- records
AMBIENT_FS = 256.0          # Hz
AMBIENT_DURATION = 600.0    # s
AMBIENT_WARMUP = 60.0       # s simulated and dropped (stationary record)
AMBIENT_SNR = 15.0          # RMS of the clean signal / RMS of the noise, averaged over channels
AMBIENT_RMS = 1.0e-3        # m/s^2, mean RMS of the clean ambient response over channels
AMBIENT_N_LOADS = 12        # independent white-noise point loads per line
AMBIENT_QUANTUM = 1.0e-5    # m/s^2, resolution of the stored ambient values

PASSAGE_FS = 512.0          # Hz
PASSAGE_NOISE = 2.0e-3      # m/s^2, std of the sensor noise of the passages
PASSAGE_QUANTUM = 1.0e-5    # m/s^2, resolution of the stored passage values
FREE_DECAY = 10.0           # s recorded after the last axle leaves the span

# ----------------------------------------------------------------------------- train
#: the explicit train "sample_train": one locomotive and three coaches, moving axle
#: forces; positions in m behind the front axle (<= 0), loads in N
TRAIN_VEHICLES = (
    {"name": "locomotive", "axle_positions": (0.0, -2.5, -12.0, -14.5),
     "axle_loads": (135e3, 135e3, 135e3, 135e3)},
    {"name": "coach_1", "axle_positions": (-20.5, -23.0, -37.5, -40.0),
     "axle_loads": (115e3, 115e3, 115e3, 115e3)},
    {"name": "coach_2", "axle_positions": (-46.0, -48.5, -63.0, -65.5),
     "axle_loads": (110e3, 110e3, 110e3, 110e3)},
    {"name": "coach_3", "axle_positions": (-71.5, -74.0, -88.5, -91.0),
     "axle_loads": (120e3, 120e3, 120e3, 120e3)},
)

#: passages: speed m/s, t_entry s (first axle at the entry abutment, after the
#: record's first sample), direction, track (deck, y)
PASSAGES = (
    {"file": "passage_1", "speed": 21.0, "t_entry": 2.0, "direction": "x+",
     "track": {"deck": "A", "y": -HALF_WIDTH}},
    {"file": "passage_2", "speed": 45.0, "t_entry": 1.5, "direction": "x-",
     "track": {"deck": "B", "y": HALF_WIDTH}},
)


# ============================================================================ physics
def mode_shape(mode: dict, x, y) -> np.ndarray:
    """Shape of ``mode`` at positions ``(x, y)`` (m): ``sin(j pi x / L)`` times 1
    (bending) or ``y / 1.4 m`` (torsion); zero outside ``0 <= x <= L``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    along = np.where((x >= 0) & (x <= SPAN), np.sin(mode["j"] * np.pi * x / SPAN), 0.0)
    across = np.ones_like(y) if mode["kind"] == "bending" else y / HALF_WIDTH
    return along * across


def shape_matrix() -> np.ndarray:
    """Mode shapes at the sensors, shape (n_sensors, n_modes)."""
    xs = np.array([s["x"] for s in SENSORS])
    ys = np.array([s["y"] for s in SENSORS])
    return np.column_stack([mode_shape(m, xs, ys) for m in MODES])


def train_axles() -> tuple[np.ndarray, np.ndarray]:
    """Axle positions (m behind the front axle, <= 0) and loads (N) of the sample train."""
    pos = np.concatenate([v["axle_positions"] for v in TRAIN_VEHICLES])
    loads = np.concatenate([v["axle_loads"] for v in TRAIN_VEHICLES])
    return pos.astype(np.float64), loads.astype(np.float64)


def _omega(mode: dict) -> float:
    return 2.0 * np.pi * mode["frequency_hz"]


def ambient_data(rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Clean-plus-noise ambient accelerations, shape (n_sensors, n_samples), m/s^2.

    ``2 * AMBIENT_N_LOADS`` independent white-noise point loads (held constant
    over each sample: zero-order hold) at fixed positions on the two lines drive
    every mode; each mode is an exact ZOH discretisation of
    ``q'' + 2 zeta w q' + w^2 q = f(t) / M`` with the acceleration as output.
    Returns the data and the noise standard deviation used.
    """
    from scipy import signal

    dt = 1.0 / AMBIENT_FS
    n_keep = int(round(AMBIENT_DURATION * AMBIENT_FS))
    n_warm = int(round(AMBIENT_WARMUP * AMBIENT_FS))
    n = n_keep + n_warm
    # loads at the middle of equal strips on both lines
    xl = (np.arange(AMBIENT_N_LOADS) + 0.5) * SPAN / AMBIENT_N_LOADS
    xl = np.concatenate([xl, xl])
    yl = np.concatenate([np.full(AMBIENT_N_LOADS, -HALF_WIDTH), np.full(AMBIENT_N_LOADS, HALF_WIDTH)])
    forces = rng.standard_normal((xl.size, n))          # N, unit std (scaled below)
    qdd = np.empty((len(MODES), n))
    for i, mode in enumerate(MODES):
        w, z = _omega(mode), mode["damping_ratio"]
        fj = mode_shape(mode, xl, yl) @ forces / modal_mass(mode)
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        b = np.array([[0.0], [1.0]])
        c = np.array([[-w * w, -2.0 * z * w]])
        d = np.array([[1.0]])
        ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), dt, method="zoh")
        num, den = signal.ss2tf(ad, bd, cd, dd)
        qdd[i] = signal.lfilter(num[0], den, fj)
    clean = (shape_matrix() @ qdd)[:, n_warm:]
    clean *= AMBIENT_RMS / np.mean(np.sqrt(np.mean(clean ** 2, axis=1)))
    noise_std = AMBIENT_RMS / AMBIENT_SNR
    data = clean + noise_std * rng.standard_normal(clean.shape)
    return _quantise(data, AMBIENT_QUANTUM), noise_std


def _free(tau, q0, v0, w, z):
    """Free vibration from (q0, v0) after a time tau >= 0: (q, q')."""
    s = z * w
    wd = w * math.sqrt(1.0 - z * z)
    e = np.exp(-s * tau)
    c, sn = np.cos(wd * tau), np.sin(wd * tau)
    q = e * (q0 * c + (v0 + s * q0) / wd * sn)
    v = e * (v0 * c - (w * w * q0 + s * v0) / wd * sn)
    return q, v


def moving_force_modal_acceleration(t, mode: dict, *, speed: float, t_entry: float,
                                    direction: str, track_y: float) -> np.ndarray:
    """Modal acceleration q''(t) of ``mode`` under the sample train, exact.

    Each axle k (load P_k, at d_k <= 0 behind the front axle) is on the span
    for ``t_k <= t <= t_k + L/v`` with ``t_k = t_entry - d_k / v``; there it
    applies the modal force ``-P_k phi(x_k(t), y_track) / M``, which is
    ``A_k sin(Omega (t - t_k))`` with ``Omega = j pi v / L``.  The response of
    ``q'' + 2 zeta w q' + w^2 q`` to that sine pulse from rest is the steady
    harmonic solution plus the free vibration that cancels its initial state,
    and after the axle leaves, the free vibration from the exit state; the
    responses of the axles add.

    Parameters
    ----------
    t : array_like
        Times, s, from the record's first sample.
    mode : dict
        One entry of :data:`MODES`.
    speed : float
        m/s (> 0).
    t_entry : float
        s, the front axle at the entry abutment (x = 0 for 'x+', x = L for 'x-').
    direction : {'x+', 'x-'}
    track_y : float
        Transverse position of the wheels, m.
    """
    if direction not in ("x+", "x-"):
        raise ValueError(f"direction={direction!r} must be 'x+' or 'x-'")
    if not speed > 0:
        raise ValueError(f"speed={speed!r} must be > 0 m/s")
    t = np.asarray(t, dtype=np.float64)
    w, z = _omega(mode), mode["damping_ratio"]
    j = mode["j"]
    big_omega = j * np.pi * speed / SPAN
    t_on = SPAN / speed
    across = 1.0 if mode["kind"] == "bending" else track_y / HALF_WIDTH
    # x- : x = L - v tau, sin(j pi - a) = (-1)^(j+1) sin(a)
    sign = 1.0 if direction == "x+" else (-1.0) ** (j + 1)
    h = 1.0 / (w * w - big_omega ** 2 + 2j * z * w * big_omega)
    pos, loads = train_axles()
    mm = modal_mass(mode)
    acc = np.zeros_like(t)
    for d_k, p_k in zip(pos, loads):
        amp = -p_k * across * sign / mm
        tk = t_entry - d_k / speed
        tau = t - tk
        on = (tau >= 0) & (tau <= t_on)
        after = tau > t_on
        # steady harmonic part amp * Im(h e^{i Omega tau}) and its initial state
        qp0, vp0 = amp * np.imag(h), amp * np.imag(1j * big_omega * h)
        ta = tau[on]
        eph = np.exp(1j * big_omega * ta)
        qh, vh = _free(ta, -qp0, -vp0, w, z)
        q = amp * np.imag(h * eph) + qh
        v = amp * np.imag(1j * big_omega * h * eph) + vh
        acc[on] += amp * np.sin(big_omega * ta) - 2 * z * w * v - w * w * q
        # exit state
        ephT = np.exp(1j * big_omega * t_on)
        qhT, vhT = _free(t_on, -qp0, -vp0, w, z)
        qT = amp * np.imag(h * ephT) + qhT
        vT = amp * np.imag(1j * big_omega * h * ephT) + vhT
        q, v = _free(tau[after] - t_on, qT, vT, w, z)
        acc[after] += -2 * z * w * v - w * w * q
    return acc


def passage_times(passage: dict) -> dict:
    """t_entry, t_exit (last axle leaves the span), duration of the record, s."""
    pos, _ = train_axles()
    t_exit = passage["t_entry"] + (SPAN - pos.min()) / passage["speed"]
    n = int(math.ceil((t_exit + FREE_DECAY) * PASSAGE_FS)) + 1
    return {"t_entry": passage["t_entry"], "t_exit": t_exit, "n_samples": n,
            "duration": n / PASSAGE_FS}


def passage_data(passage: dict, rng: np.random.Generator, *, noise: bool = True) -> np.ndarray:
    """Accelerations at the sensors during ``passage``, shape (n_sensors, n_samples), m/s^2."""
    times = passage_times(passage)
    t = np.arange(times["n_samples"]) / PASSAGE_FS
    qdd = np.array([moving_force_modal_acceleration(
        t, m, speed=passage["speed"], t_entry=passage["t_entry"],
        direction=passage["direction"], track_y=passage["track"]["y"]) for m in MODES])
    data = shape_matrix() @ qdd
    if noise:
        data = data + PASSAGE_NOISE * rng.standard_normal(data.shape)
        data = _quantise(data, PASSAGE_QUANTUM)
    return data


def _quantise(data: np.ndarray, step: float) -> np.ndarray:
    digits = int(round(-math.log10(step)))
    return np.round(data, digits)


# ============================================================================ truth
def true_modes() -> dict:
    """The true parameters of the sample records, as plain Python values.

    Returns
    -------
    dict
        ``bridge`` (span m, mass_per_length kg/m, decks), ``modes`` (a list, by
        frequency: name, kind, j, frequency_hz, damping_ratio, modal_mass_kg,
        ``shape`` at every sensor), ``sensors``, ``train`` (axle positions m and
        loads N), ``passages`` (speed m/s, t_entry s, t_exit s, direction, track,
        fs, duration), ``ambient`` (fs, duration, noise) and the seed.
    """
    phi = shape_matrix()
    modes = []
    for i, m in enumerate(MODES):
        modes.append({
            "name": m["name"], "kind": m["kind"], "j": m["j"],
            "frequency_hz": m["frequency_hz"], "damping_ratio": m["damping_ratio"],
            "modal_mass_kg": modal_mass(m),
            "shape": {s["name"]: round(float(phi[k, i]), 12) for k, s in enumerate(SENSORS)},
            "shape_formula": ("sin(j*pi*x/L)" if m["kind"] == "bending"
                              else "sin(j*pi*x/L) * y/1.4"),
        })
    pos, loads = train_axles()
    passages = []
    for number, p in enumerate(PASSAGES, start=1):
        times = passage_times(p)
        passages.append({
            "passage": number, "file": p["file"], "speed": p["speed"],
            "t_entry": p["t_entry"], "t_exit": times["t_exit"],
            "direction": p["direction"], "track": dict(p["track"]), "train": "sample_train",
            "fs": PASSAGE_FS, "n_samples": times["n_samples"], "duration": times["duration"],
            "noise_std": PASSAGE_NOISE,
        })
    return {
        "seed": SEED,
        "bridge": {"span": SPAN, "mass_per_length": MASS_PER_LENGTH,
                   "decks": [{"name": k, "y": v} for k, v in DECKS.items()],
                   "modal_mass_rule": "M = mass_per_length * span / 2 * mean over -1.4 <= y <= "
                                      "1.4 m of the transverse shape squared (shapes of max 1): "
                                      "m L / 2 bending, m L / 6 torsion"},
        "modes": modes,
        "sensors": [dict(s) for s in SENSORS],
        "train": {"name": "sample_train", "model": "moving_force",
                  "axle_positions": pos.tolist(), "axle_loads": loads.tolist(),
                  "vehicles": [{"name": v["name"], "axle_positions": list(v["axle_positions"]),
                                "axle_loads": list(v["axle_loads"])} for v in TRAIN_VEHICLES]},
        "passages": passages,
        "ambient": {"fs": AMBIENT_FS, "duration": AMBIENT_DURATION,
                    "n_samples": int(round(AMBIENT_DURATION * AMBIENT_FS)),
                    "snr_rms": AMBIENT_SNR, "signal_rms": AMBIENT_RMS,
                    "noise_std": AMBIENT_RMS / AMBIENT_SNR},
        "units": "m/s^2",
    }


# ============================================================================ generation
def generate(seed: int = SEED) -> dict:
    """All records as ``{name: (data, fs)}`` (data shape (n_sensors, n_samples), m/s^2)."""
    root = np.random.SeedSequence(seed)
    ss_amb, *ss_pass = root.spawn(1 + len(PASSAGES))
    out = {"ambient": (ambient_data(np.random.default_rng(ss_amb))[0], AMBIENT_FS)}
    for p, ss in zip(PASSAGES, ss_pass):
        out[p["file"]] = (passage_data(p, np.random.default_rng(ss)), PASSAGE_FS)
    return out


# ============================================================================ files
def csv_text(data: np.ndarray, fs: float, *, comments: list[str], quantum: float) -> str:
    """The record format of SCENARIO.md: ``#`` comments, ``time`` + one column per sensor.

    Time stamps ``i / fs`` are written exactly (``%.12g``; fs is a power of two),
    values with the decimals of ``quantum`` (the data are already rounded to it).
    """
    digits = int(round(-math.log10(quantum)))
    t = np.arange(data.shape[1]) / fs
    buf = _stdio.StringIO()
    buf.write("".join(f"# {c}\n" for c in comments))
    buf.write(",".join(("time",) + CHANNELS) + "\n")
    # + 0.0 turns -0.0 into 0.0 (no "-0.00000" cells)
    np.savetxt(buf, np.column_stack([t, np.asarray(data).T + 0.0]), delimiter=",",
               fmt=["%.12g"] + [f"%.{digits}f"] * data.shape[0])
    return buf.getvalue()


def _write_bytes(path: Path, payload: bytes) -> None:
    if path.suffix == ".gz":
        buf = _stdio.BytesIO()
        # fixed mtime and no file name in the header: the bytes depend on the data only
        with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=9) as gz:
            gz.write(payload)
        payload = buf.getvalue()
    path.write_bytes(payload)


def _comments(name: str, fs: float, n: int) -> list[str]:
    """Comment lines: prose, then the ``# key: JSON`` metadata that oma.io.read understands."""
    pos = [[s["x"], s["y"], s["z"]] for s in SENSORS]
    return [f"oma sample record {name!r}: synthetic, see sample_records/README.md",
            f"generated by sample_records/make_samples.py with seed {SEED}; {n} samples",
            f"fs: {fs:g}",
            "units: " + json.dumps([s["units"] for s in SENSORS]),
            "directions: " + json.dumps([s["direction"] for s in SENSORS]),
            "positions: " + json.dumps(pos)]


def sensors_csv() -> str:
    lines = ["name,x,y,z,direction,units,deck"]
    for s in SENSORS:
        lines.append(f"{s['name']},{s['x']:g},{s['y']:g},{s['z']:g},{s['direction']},{s['units']},"
                     f"{s['deck']}")
    return "\n".join(lines) + "\n"


def _toml_sensor(s: dict) -> str:
    return (f"[[sensors]]\nname = \"{s['name']}\"\nx = {s['x']!r}\ny = {s['y']!r}\nz = {s['z']!r}\n"
            f"deck = \"{s['deck']}\"\ndirection = \"{s['direction']}\"\nunits = \"{s['units']}\"\n")


def sensors_toml() -> str:
    head = "# Sensor layout of the oma sample records (x along the span, y left, z up; m)\n\n"
    return head + "\n".join(_toml_sensor(s) for s in SENSORS)


def scenario_toml(files: dict) -> str:
    """The campaign of the sample records in the format of shared/SCENARIO.md."""
    out = ["# Sample campaign of oma: a synthetic simply supported railway span.",
           "# Generated by make_samples.py; the true modes are in README.md and truth.json.",
           "# Paths are relative to this file.", "",
           "[bridge]",
           f"span = {SPAN!r}",
           f"mass_per_length = {MASS_PER_LENGTH!r}   # kg/m, uniform across the width between the decks",
           "decks = [ " + ", ".join(f'{{ name = "{k}", y = {v!r} }}' for k, v in DECKS.items())
           + " ]", "",
           "[track]          # the sample passages were simulated with point loads on the deck",
           "kind = \"none\"", ""]
    out += [_toml_sensor(s) for s in SENSORS]
    out += ["[ambient]", f"file = \"{files['ambient']}\"", ""]
    for number, p in enumerate(PASSAGES, start=1):
        times = passage_times(p)
        out += [f"[[passages]]   # passage {number}: last axle leaves the span at "
                f"t_exit = {times['t_exit']:.4f} s",
                f"file = \"{files[p['file']]}\"",
                f"speed = {p['speed']!r}",
                f"t_entry = {p['t_entry']!r}",
                f"direction = \"{p['direction']}\"",
                f"track = {{ deck = \"{p['track']['deck']}\", y = {p['track']['y']!r} }}",
                "train = \"sample_train\"", ""]
    out += ["[trains.sample_train]   # one locomotive and three coaches: moving axle forces",
            ""]
    for v in TRAIN_VEHICLES:
        out += [f"[[trains.sample_train.vehicles]]   # {v['name']}",
                "model = \"moving_force\"",
                "axle_positions = [" + ", ".join(repr(float(a)) for a in v["axle_positions"]) + "]",
                "axle_loads = [" + ", ".join(repr(float(a)) for a in v["axle_loads"]) + "]   # N",
                ""]
    return "\n".join(out)


#: file names written for each record, by format
CSV_FILES = {"ambient": "ambient.csv.gz", "passage_1": "passage_1.csv", "passage_2": "passage_2.csv"}


def _import_oma():
    """Import oma, from this checkout when it is not installed."""
    try:
        import oma  # noqa: F401
    except ImportError:
        import sys

        sys.path.insert(0, str(HERE.parent))
        import oma  # noqa: F401


def _record(name: str, data: np.ndarray, fs: float):
    """The Record of one sample (needs the oma package)."""
    from oma.core.record import Record

    pos = np.array([[s["x"], s["y"], s["z"]] for s in SENSORS])
    return Record(data, fs, CHANNELS, units="m/s^2", positions=pos, directions="z",
                  meta={"source": f"oma sample record {name}", "seed": SEED})


def write_samples(out_dir: str | Path = HERE, *, seed: int = SEED, formats=("csv", "hdf5", "tdms"),
                  all_formats: bool = False) -> list[Path]:
    """Generate every sample record and write the folder's files into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Folder to write (created when missing); default this script's folder.
    seed : int
        Master seed (the committed files use :data:`SEED`).
    formats : sequence of {'csv', 'hdf5', 'tdms'}
        Record formats to write.  HDF5 and TDMS are written by ``oma.io.write``.
    all_formats : bool
        Also write the ambient record as HDF5 and TDMS (9 MB more; not in the
        committed folder, see :func:`_writes`).

    Returns
    -------
    list of Path
        The files written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _import_oma()
    records = generate(seed)
    written = []
    for name, (data, fs) in records.items():
        quantum = AMBIENT_QUANTUM if name == "ambient" else PASSAGE_QUANTUM
        if "csv" in formats:
            path = out_dir / CSV_FILES[name]
            text = csv_text(data, fs, comments=_comments(name, fs, data.shape[1]), quantum=quantum)
            _write_bytes(path, text.encode("ascii"))
            written.append(path)
        for fmt, suffix in (("hdf5", ".h5"), ("tdms", ".tdms")):
            if fmt in formats and _writes(name, fmt, all_formats):
                from oma.io import write

                path = out_dir / f"{name}{suffix}"
                if path.exists():
                    path.unlink()
                write(_record(name, data, fs), path)
                written.append(path)
    for fname, text in (("sensors.csv", sensors_csv()), ("sensors.toml", sensors_toml()),
                        ("scenario.toml", scenario_toml(CSV_FILES)),
                        ("truth.json", json.dumps(true_modes(), indent=1) + "\n")):
        path = out_dir / fname
        path.write_text(text, encoding="ascii")
        written.append(path)
    return written


def _writes(name: str, fmt: str, all_formats: bool) -> bool:
    """Which record goes to which binary format.

    The folder must stay under 5 MB: the ambient record (921 600 values) is
    stored once, as gzipped CSV (2.1 MB); as gzipped float64 HDF5 it would add
    2.0 MB and as TDMS 7.4 MB, so it goes to HDF5 / TDMS only with
    ``all_formats=True`` (``--all-formats``, for a folder of your own).
    """
    return all_formats or name != "ambient"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(HERE), help="folder to write (default: this one)")
    parser.add_argument("--formats", default="csv,hdf5,tdms",
                        help="comma-separated subset of csv,hdf5,tdms")
    parser.add_argument("--all-formats", action="store_true",
                        help="also write the ambient record as HDF5 and TDMS (+9 MB)")
    args = parser.parse_args(argv)
    paths = write_samples(args.out, formats=tuple(f.strip() for f in args.formats.split(",")),
                          all_formats=args.all_formats)
    total = sum(p.stat().st_size for p in paths)
    for p in paths:
        print(f"{p.stat().st_size / 1e6:8.3f} MB  {p}")
    print(f"{total / 1e6:8.3f} MB in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
