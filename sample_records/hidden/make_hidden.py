"""Generate the measurement campaigns with hidden effects of ``sample_records/hidden/``.

Every record is made by the direct finite-element train-track-bridge model of
``fe_model.py`` beside this file (deck beams, rails on pads, sleepers and ballast, the
approach embankments, vehicles on wheel contact springs, Newmark on the whole coupled
system), which shares no code with the toolkit's simulator, followed by a sensor
chain (noise, AC-coupling high-pass, anti-alias low-pass, decimation, DC offset).

Each campaign folder holds ``scenario.toml`` (only what an engineer knows), up to three
passage records ``passage_N.csv.gz`` and ``truth.json`` (what is hidden; the diagnosis
never reads it).  The ambient records of the distinct bridges are ``ambient_*.csv.gz``
in this folder.

``python sample_records/hidden/make_hidden.py`` rewrites everything (seeded: the same
bytes every time); ``--out DIR`` writes elsewhere, ``--case NAME`` only some campaigns.
Importing this module has no side effects.
"""

from __future__ import annotations

import argparse
import gzip
import importlib.util
import io as _stdio
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _load_fe():
    name = "oma_hidden_fe_model"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, HERE / "fe_model.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


fe = _load_fe()

__all__ = ["SEED", "FS", "AMBIENT_FS", "FREE_DECAY", "BRIDGES", "CASES", "CASE_NAMES",
           "bridge", "sensors", "train_vehicles", "case_passages", "passage_model",
           "baseline_passage", "clean_response", "static_axles",
           "true_exit_time", "generate_case", "generate_ambient", "scenario_toml", "truth",
           "write_case", "write_all", "readme_text", "main"]

#: master seed
SEED = 20261215
#: recorded rate of the passages, Hz
FS = 256.0
#: rate of the ambient records, Hz
AMBIENT_FS = 128.0
AMBIENT_DURATION = 600.0
#: seconds recorded after the last axle leaves the girder
FREE_DECAY = 8.5
#: integration step, s
DT = 1.0 / 512.0
QUANTUM = 1.0e-5
G = fe.G
HALF = 1.4

# ============================================================================ bridges
#: section properties tuned so that the ambient-level modes of the standard bridge are
#: 6.0 / 8.6 / 17.6 Hz (bending 1, torsion 1, torsion 2); bending 2 follows at 23.8 Hz
_STANDARD = dict(EI_s=8.75557073e9, EI_a=8.89846205e7, GJ=5.06092327e8)
BRIDGES = {
    "standard": dict(spans=(15.0,), **_STANDARD, tracks=(-HALF, HALF),
                     description="15 m simply supported, two deck lines A / B at y = -1.4 / "
                                 "+1.4 m, two ballasted tracks above them"),
    "eccentric": dict(spans=(15.0,), EI_s=8.80971428e9, EI_a=9.48310144e7, GJ=5.13181459e8,
                      tracks=(0.5,),
                      description="the standard bridge with one ballasted track laid 0.5 m "
                                  "left of the centreline"),
    "twin_deck": dict(spans=(15.0,), EI_s=2.26041974e10, EI_a=9.82360295e9, GJ=1.0e8,
                      tracks=(-HALF, HALF), damping=(0.015, 0.015, 0.012, 0.012),
                      description="double-deck: two stiff girders A and B side by side, "
                                  "joined by the slab and the ballast; first in-phase and "
                                  "anti-phase modes close together (9.6 / 11.6 Hz)"),
    "two_span": dict(spans=(12.0, 15.0), **_STANDARD, tracks=(-HALF, HALF),
                     damping=(0.015, 0.02, 0.018, 0.015, 0.012, 0.012),
                     description="girder continuous over two spans 12 m + 15 m (pier at "
                                 "x = 12 m), the standard section"),
}


def bridge(name: str, **changes):
    """The FE bridge ``name`` of :data:`BRIDGES` with ``changes`` (fe_model.Bridge fields)."""
    d = {k: v for k, v in BRIDGES[name].items() if k != "description"}
    d.update(changes)
    return fe.Bridge(**d)


def sensors(bridge_name: str) -> list[dict]:
    """Six vertical accelerometers, three on each deck line."""
    if bridge_name == "two_span":
        xs = (6.0, 9.0, 19.5)
    else:
        xs = (3.75, 7.5, 11.25)
    return [{"name": f"{deck}{i + 1}", "deck": deck, "x": x, "y": y, "z": 0.0,
             "direction": "z", "units": "m/s^2"}
            for deck, y in (("A", -HALF), ("B", HALF)) for i, x in enumerate(xs)]


# ============================================================================ trains
SAMPLE_VEHICLES = (
    {"name": "locomotive", "axle_positions": (0.0, -2.5, -12.0, -14.5), "axle_load": 135e3},
    {"name": "coach_1", "axle_positions": (-20.5, -23.0, -37.5, -40.0), "axle_load": 115e3},
    {"name": "coach_2", "axle_positions": (-46.0, -48.5, -63.0, -65.5), "axle_load": 110e3},
    {"name": "coach_3", "axle_positions": (-71.5, -74.0, -88.5, -91.0), "axle_load": 120e3},
)
#: running gear of the suspended sample train (kg, N/m, N s/m, body length m)
RUNNING_GEAR = {
    "locomotive": {"wheelset_mass": 2200.0, "bogie_mass": 3600.0,
                   "primary_stiffness_per_wheelset": 2.4e6, "primary_damping_per_wheelset": 3.0e4,
                   "secondary_stiffness_per_bogie": 1.0e6, "secondary_damping_per_bogie": 5.0e4,
                   "body_length": 17.0},
    "coach": {"wheelset_mass": 1700.0, "bogie_mass": 2800.0,
              "primary_stiffness_per_wheelset": 1.5e6, "primary_damping_per_wheelset": 2.0e4,
              "secondary_stiffness_per_bogie": 4.5e5, "secondary_damping_per_bogie": 3.0e4,
              "body_length": 24.0},
}
#: EN57 per wheel (R control car, S motor car): sprung, unsprung kg, k N/m, c N s/m
EN57_PER_WHEEL = {"R": (3590.0, 660.0, 690.737e3, 5.3854e3),
                  "S": (6265.0, 860.0, 1158.001e3, 9.0288e3)}
EN57_LENGTH, EN57_BOGIE, EN57_WB = 64.97, 15.0, 2.70
ACELA = dict(car_body_pitch_inertia=1.2e6, bogie_mass=1200.0, bogie_pitch_inertia=760.0,
             wheelset_mass=1200.0, primary_stiffness_per_wheelset=2.10e6,
             primary_damping_per_wheelset=49e3, secondary_stiffness_per_bogie=5.30e6,
             secondary_damping_per_bogie=70e3, half_bogie_distance=5.37, half_wheelbase=1.42)
ACELA_WEIGHTS = (880.8e3,) + (618.3e3,) * 6 + (880.8e3,)
ACELA_LENGTHS = (21.21,) + ((202.30 - 2 * 21.21) / 6,) * 6 + (21.21,)


def sample_car(v: dict) -> dict:
    """Pitch-plane-car parameters of a sample vehicle (its axle positions and load)."""
    pos = v["axle_positions"]
    gear = RUNNING_GEAR["locomotive" if v["name"] == "locomotive" else "coach"]
    centre = 0.5 * (pos[0] + pos[3])
    half_bogie = 0.5 * (pos[0] + pos[1]) - centre
    half_wb = 0.5 * (pos[0] - pos[1])
    wm, bm = gear["wheelset_mass"], gear["bogie_mass"]
    body = round(4.0 * (v["axle_load"] / G - wm - bm / 2.0), 3)
    return {"centre": centre, "car_body_mass": body,
            "car_body_pitch_inertia": round(body * gear["body_length"] ** 2 / 12.0, 1),
            "bogie_mass": bm, "bogie_pitch_inertia": round(bm * (2 * half_wb) ** 2 / 6.0, 1),
            "wheelset_mass": wm,
            "primary_stiffness_per_wheelset": gear["primary_stiffness_per_wheelset"],
            "primary_damping_per_wheelset": gear["primary_damping_per_wheelset"],
            "secondary_stiffness_per_bogie": gear["secondary_stiffness_per_bogie"],
            "secondary_damping_per_bogie": gear["secondary_damping_per_bogie"],
            "half_bogie_distance": half_bogie, "half_wheelbase": half_wb}


def en57_axles() -> list[tuple]:
    """(offset m, sprung kg, unsprung kg, k N/m, c N s/m) per axle of the EN57 (R-S-R)."""
    car = EN57_LENGTH / 3
    overhang = (car - EN57_BOGIE) / 2
    hw = EN57_WB / 2
    first = overhang - hw
    out = []
    for i, kind in enumerate("RSR"):
        ms, mu, k, c = (2 * x for x in EN57_PER_WHEEL[kind])
        front = -i * car + first
        for bc in (front - overhang, front - overhang - EN57_BOGIE):
            for x in (bc + hw, bc - hw):
                out.append((round(x, 9), ms, mu, k, c))
    return out


def acela_cars() -> list[dict]:
    a, b = ACELA["half_bogie_distance"], ACELA["half_wheelbase"]
    gear = 2 * ACELA["bogie_mass"] + 4 * ACELA["wheelset_mass"]
    coach_body = 618.3e3 / G - gear
    centres, front = [], 0.0
    for L in ACELA_LENGTHS:
        centres.append(front + L / 2)
        front += L
    first = centres[0] - a - b
    out = []
    for c, w in zip(centres, ACELA_WEIGHTS):
        body = w / G - gear
        p = dict(ACELA)
        p["car_body_pitch_inertia"] = ACELA["car_body_pitch_inertia"] * body / coach_body
        out.append({"centre": round(-(c - first), 9), "car_body_mass": body, **p})
    return out


def train_vehicles(train: str) -> tuple:
    """The FE vehicles of ``train``: 'sample' (moving forces), 'sample_cars', 'en57',
    'acela'."""
    if train == "sample":
        return tuple(fe.moving_forces(v["axle_positions"], [v["axle_load"]] * 4)
                     for v in SAMPLE_VEHICLES)
    if train == "sample_cars":
        return tuple(fe.pitch_plane_car(**sample_car(v)) for v in SAMPLE_VEHICLES)
    if train == "en57":
        return tuple(fe.double_oscillator(*a) for a in en57_axles())
    if train == "acela":
        return tuple(fe.pitch_plane_car(**c) for c in acela_cars())
    raise ValueError(f"train={train!r}: choose 'sample', 'sample_cars', 'en57' or 'acela'")


def static_axles(train: str) -> tuple[np.ndarray, np.ndarray]:
    """Axle offsets (m, <= 0) and static loads (N) of ``train``."""
    pos, load = [], []
    for v in train_vehicles(train):
        for o, P in v.forces:
            pos.append(o)
            load.append(P)
        for _, o, P in v.contacts:
            pos.append(o)
            load.append(P)
    order = np.argsort(-np.asarray(pos))
    return np.asarray(pos)[order], np.asarray(load)[order]


# ============================================================================ campaigns
P3 = ({"speed": 21.0, "t_entry": 2.0, "direction": "x+", "deck": "A"},
      {"speed": 45.0, "t_entry": 1.5, "direction": "x-", "deck": "B"},
      {"speed": 33.0, "t_entry": 1.5, "direction": "x+", "deck": "B"})
P3_EN57 = ({"speed": 18.0, "t_entry": 2.0, "direction": "x+", "deck": "A"},
           {"speed": 30.0, "t_entry": 1.5, "direction": "x-", "deck": "B"},
           {"speed": 24.0, "t_entry": 1.5, "direction": "x+", "deck": "B"})

TS = {"frequency_scale_1": 0.94, "frequency_scale_2": 0.87}
ADD = {"coefficient": 0.03, "zeta0_scale": 1.0}
DIP = {"depth": 0.012, "offset": 2.25, "length": 4.0}

#: campaign -> bridge, train, hidden effects (name, parameters), passages, expected verdict
CASES = {
    "control": dict(bridge="standard", train="sample", effects=()),
    "vehicle_dynamics": dict(bridge="standard", train="sample_cars",
                             effects=(("vehicle_dynamics", {}),)),
    "amplitude_dependent_damping": dict(bridge="standard", train="sample",
                                        effects=(("amplitude_dependent_damping", ADD),)),
    "track_irregularity": dict(bridge="standard", train="sample_cars",
                               effects=(("track_irregularity", {"scale": 5.85}),),
                               requires=("vehicle_dynamics",)),
    "traffic_stiffness": dict(bridge="standard", train="sample",
                              effects=(("traffic_stiffness", TS),)),
    "approach_transition": dict(bridge="standard", train="sample_cars",
                                effects=(("approach_transition", DIP),),
                                requires=("vehicle_dynamics",)),
    "speed_variation": dict(bridge="standard", train="sample",
                            effects=(("speed_variation", {"acceleration": -0.9}),)),
    "speed_variation_accelerating": dict(bridge="standard", train="sample",
                                         effects=(("speed_variation", {"acceleration": 0.8}),)),
    "load_eccentricity": dict(bridge="eccentric", train="sample",
                              effects=(("load_eccentricity", {"eccentricity": 0.5}),)),
    "missing_mode": dict(bridge="standard", train="sample",
                         effects=(("missing_mode", {"frequency_hz": 10.0,
                                                    "damping_ratio": 0.015}),)),
    "axle_load_scale": dict(bridge="standard", train="sample",
                            effects=(("axle_load_scale", {"scale": 1.3}),)),
    "approach_and_damping_en57": dict(
        bridge="standard", train="en57", passages=P3_EN57,
        effects=(("approach_transition", DIP), ("amplitude_dependent_damping", ADD)),
        requires=("vehicle_dynamics",)),
    "traffic_stiffness_and_axle_load": dict(
        bridge="standard", train="sample",
        effects=(("traffic_stiffness", TS), ("axle_load_scale", {"scale": 1.25}))),
    "braking_and_eccentricity": dict(
        bridge="eccentric", train="sample",
        effects=(("speed_variation", {"acceleration": -0.7}),
                 ("load_eccentricity", {"eccentricity": 0.5}))),
    "en57_vehicle_dynamics": dict(bridge="standard", train="en57", passages=P3_EN57,
                                  effects=(("vehicle_dynamics", {}),)),
    "acela_vehicle_dynamics": dict(bridge="standard", train="acela",
                                   effects=(("vehicle_dynamics", {}),)),
    "twin_deck_traffic_stiffness": dict(bridge="twin_deck", train="sample",
                                        effects=(("traffic_stiffness", TS),)),
    "two_span_control": dict(bridge="two_span", train="sample", effects=()),
    "single_passage": dict(bridge="standard", train="sample", passages=P3[:1],
                           effects=(("axle_load_scale", {"scale": 1.15}),),
                           expected="not_diagnosed"),
    "inverted_sensor": dict(bridge="standard", train="sample", effects=(), invert=("B2",)),
}
CASE_NAMES = tuple(CASES)

SUMMARIES = {
    "vehicle_dynamics": "the vehicles' inertia and suspensions on Hertz wheel contacts, on a "
                        "perfect track (sample train: four pitch-plane cars; EN57: axle double "
                        "oscillators; ACELA: eight pitch-plane cars); the scenario gives every "
                        "vehicle parameter (or the catalogue name)",
    "amplitude_dependent_damping": "zeta_j = zeta0_j + 0.03 a_j with a_j = omega_j^2 "
                                   "sqrt(q_j^2 + (qdot_j/omega_j)^2) the running modal "
                                   "acceleration amplitude (shape max 1 on the deck), zeta0 "
                                   "the ambient-level damping: the law of the toolkit's "
                                   "amplitude damping with zeta0_scale 1",
    "track_irregularity": "a random rail profile of a poor track, FRA class 4 (wavelengths "
                          "0.5-80 m) on each track (seeds 501 / 502), under the suspended "
                          "train; nearest equivalent scale = its RMS / 2.074 mm (German "
                          "low-interference RMS)",
    "traffic_stiffness": "per-mode stiffness change while the train is on and during the "
                         "free decay: K' = K - M Phi diag(Delta) Phi^T M lowers mode 1 by 6 % "
                         "and mode 2 by 13 % (frequency_scale_k = loaded / ambient frequency "
                         "of mode k by frequency); the other modes unchanged",
    "approach_transition": "a cosine dip of the rail 12 mm deep, 4.0 m long, centred 2.25 m "
                           "before the entry abutment of each crossing, plus three hanging "
                           "sleepers (ballast stiffness x 0.2) just before the abutment; "
                           "nearest equivalent: depth = the dip's 0.012 m",
    "speed_variation": "constant acceleration from the entry (negative: braking); the "
                       "scenario gives the entry speed only",
    "load_eccentricity": "the scenario puts the track on the centreline (y = 0); the rails "
                         "really lie 0.5 m to the left (y = +0.5 m)",
    "missing_mode": "a mode at 10.0 Hz (zeta 1.5 %, the third bending shape sin(3 pi x/L) "
                    "brought down by a modal stiffness change) that the ambient record of "
                    "the bridge does not show",
    "axle_load_scale": "every axle load times the scale (payload)",
}


def case_passages(case: str) -> list[dict]:
    """The passages of ``case`` as the scenario states them (speed, t_entry, direction,
    deck, track index, scenario track y)."""
    c = _check(case)
    out = []
    for p in c.get("passages", P3):
        if c["bridge"] == "eccentric":
            out.append({**p, "track": 0, "track_y": 0.0})
        else:
            out.append({**p, "track": 0 if p["deck"] == "A" else 1,
                        "track_y": -HALF if p["deck"] == "A" else HALF})
    return out


def _check(case: str) -> dict:
    if case not in CASES:
        raise ValueError(f"case={case!r} is not a hidden-effect case; choose one of "
                         f"{', '.join(CASE_NAMES)}")
    return CASES[case]


def _effects(case: str) -> dict:
    return dict(_check(case)["effects"])


def _true_bridge(case: str):
    c = _check(case)
    eff = _effects(case)
    changes = {}
    if "traffic_stiffness" in eff:
        p = eff["traffic_stiffness"]
        changes["frequency_scale"] = tuple((k - 1, p[f"frequency_scale_{k}"])
                                           for k in (1, 2))
    if "missing_mode" in eff:
        changes["extra_mode"] = ((_third_bending(c["bridge"]), eff["missing_mode"]["frequency_hz"],
                                  eff["missing_mode"]["damping_ratio"]),)
    if "approach_transition" in eff:
        o = eff["approach_transition"]
        L = bridge(c["bridge"]).length
        hang = ((-1.8, -0.01, 0.2), (L + 0.01, L + 1.8, 0.2))
        changes["track"] = fe.Track(hanging=hang)
    return bridge(c["bridge"], **changes)


_CACHE: dict = {}


def _structure(br, track: int):
    key = (repr(br), track)
    if key not in _CACHE:
        st = fe.build_structure(br, track)
        _CACHE[key] = (st, fe._modal_terms(st))
    return _CACHE[key]


def _third_bending(bridge_name: str) -> int:
    st, md = _structure(bridge(bridge_name), 0)
    kinds = _kinds(st, md["phi"])
    return [i for i, k in enumerate(kinds) if k == "bending"][2]


def _kinds(st, phi) -> list[str]:
    a = st.deck_dof[:, 0, 0]
    b = st.deck_dof[:, 1, 0]
    ok = (a >= 0) & (b >= 0)
    out = []
    for j in range(phi.shape[1]):
        c = np.sum(phi[a[ok], j] * phi[b[ok], j])
        out.append("bending" if c > 0 else "torsion")
    return out


def true_exit_time(case: str, index: int) -> float:
    """When the last axle leaves the girder (true kinematics), s."""
    p = case_passages(case)[index]
    c = _check(case)
    L = bridge(c["bridge"]).length
    pos, _ = static_axles(c["train"])
    sp_ = _speed(case, index)
    t = np.arange(0.0, 120.0, 1e-4)
    d = sp_.distance(t)
    return float(p["t_entry"] + t[np.searchsorted(d, L - pos.min())])


def stated_exit_time(case: str, index: int) -> float:
    p = case_passages(case)[index]
    c = _check(case)
    pos, _ = static_axles(c["train"])
    return p["t_entry"] + (bridge(c["bridge"]).length - pos.min()) / p["speed"]


def _speed(case: str, index: int):
    p = case_passages(case)[index]
    acc = _effects(case).get("speed_variation", {}).get("acceleration", 0.0)
    return fe.SpeedProfile(p["speed"], acc, v_min=0.3 * p["speed"])


def record_duration(case: str, index: int) -> float:
    n = int(np.ceil((true_exit_time(case, index) + FREE_DECAY) * FS))
    return n / FS


def passage_model(case: str, index: int):
    """(FE bridge, fe_model.Passage) of passage ``index`` (0-based) of ``case``: the truth."""
    c = _check(case)
    eff = _effects(case)
    p = case_passages(case)[index]
    br = _true_bridge(case)
    L = br.length
    profile = None
    if "track_irregularity" in eff:
        seed = 501 + p["track"]
        profile = lambda x, s=seed: fe.fra_profile(x, s, 4)
    if "approach_transition" in eff:
        o = eff["approach_transition"]
        x0 = -o["offset"] if p["direction"] == "x+" else L + o["offset"]
        dip = fe.cosine_dip(x0, o["depth"], o["length"])
        profile = dip if profile is None else (lambda x, a=profile, b=dip: a(x) + b(x))
    coef = eff.get("amplitude_dependent_damping", {}).get("coefficient", 0.0)
    scale = eff.get("axle_load_scale", {}).get("scale", 1.0)
    ps = fe.Passage(train_vehicles(c["train"]), _speed(case, index), p["t_entry"],
                    p["direction"], p["track"], profile=profile, amplitude_coefficient=coef,
                    load_scale=scale)
    return br, ps


def _clean(case: str, index: int) -> np.ndarray:
    br, ps = passage_model(case, index)
    st, md = _structure(br, ps.track)
    c = _check(case)
    sens = [(s["x"], s["y"]) for s in sensors(c["bridge"])]
    run_in = 3.0 if "track_irregularity" in _effects(case) else 1.0
    t, Y, _ = fe.simulate(br, ps, duration=record_duration(case, index) - 1.0 / FS,
                          dt=DT, sensors=sens, run_in=run_in, structure=st, modal=md)
    return Y


def baseline_passage(case: str, index: int):
    """(FE bridge, fe_model.Passage) of what the scenario says for passage ``index``: the
    bridge at ambient level with its track where the scenario puts it, the train's
    static axle loads as moving forces on the rail at the stated entry speed, nothing
    hidden.  The FE counterpart of the diagnosis's baseline."""
    c = _check(case)
    p = case_passages(case)[index]
    br = bridge(c["bridge"])
    track = p["track"]
    if c["bridge"] == "eccentric":
        br = bridge(c["bridge"], tracks=(p["track_y"],))
        track = 0
    pos, load = static_axles(c["train"])
    ps = fe.Passage((fe.moving_forces(pos, load),), fe.SpeedProfile(p["speed"]), p["t_entry"],
                    p["direction"], track)
    return br, ps


def clean_response(case: str, index: int, *, baseline: bool = False) -> np.ndarray:
    """The noise-free deck accelerations (6, n) at 512 Hz of passage ``index``: the truth,
    or (``baseline=True``) the FE baseline of :func:`baseline_passage`."""
    if not baseline:
        return _clean(case, index)
    br, ps = baseline_passage(case, index)
    st, md = _structure(br, ps.track)
    sens = [(s["x"], s["y"]) for s in sensors(_check(case)["bridge"])]
    _, Y, _ = fe.simulate(br, ps, duration=record_duration(case, index) - 1.0 / FS, dt=DT,
                          sensors=sens, run_in=1.0, structure=st, modal=md)
    return Y


def generate_case(case: str) -> list[np.ndarray]:
    """The recorded data (6, n) of every passage of ``case`` (seeded)."""
    c = _check(case)
    names = [s["name"] for s in sensors(c["bridge"])]
    inv = [names.index(n) for n in c.get("invert", ())]
    out = []
    for i in range(len(case_passages(case))):
        clean = _clean(case, i)
        rng = np.random.default_rng([SEED, CASE_NAMES.index(case), i])
        data, _ = fe.sensor_chain(clean, 1.0 / DT, FS, rng, invert=inv)
        out.append(np.round(data / QUANTUM) * QUANTUM)
    return out


def generate_ambient(bridge_name: str) -> np.ndarray:
    """10 minutes of ambient vibration of ``bridge_name`` (6, n) at AMBIENT_FS."""
    br = bridge(bridge_name)
    st, _ = _structure(br, 0)
    sens = [(s["x"], s["y"]) for s in sensors(bridge_name)]
    fs_in = 4 * AMBIENT_FS
    clean = fe.ambient(br, sens, duration=AMBIENT_DURATION, fs=fs_in, rms=2.0e-3,
                       seed=SEED + list(BRIDGES).index(bridge_name), structure=st)
    rng = np.random.default_rng([SEED, 999, list(BRIDGES).index(bridge_name)])
    data, _ = fe.sensor_chain(clean, fs_in, AMBIENT_FS, rng, noise_fraction=0.05,
                              noise_floor=1e-5, offset_std=2e-5)
    return np.round(data / QUANTUM) * QUANTUM


def ambient_bridge(case: str) -> str:
    """The bridge whose ambient record the scenario points at (the missing mode is the
    mode that this record does not show)."""
    return _check(case)["bridge"]


# ============================================================================ files
def _csv(data, fs, names, comments) -> bytes:
    t = np.arange(data.shape[1]) / fs
    buf = _stdio.StringIO()
    buf.write("".join(f"# {c}\n" for c in comments))
    buf.write(",".join(("time",) + tuple(names)) + "\n")
    np.savetxt(buf, np.column_stack([t, np.asarray(data).T + 0.0]), delimiter=",",
               fmt=["%.12g"] + ["%.5f"] * data.shape[0])
    raw = buf.getvalue().encode("ascii")
    out = _stdio.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=out, mtime=0, compresslevel=9) as gz:
        gz.write(raw)
    return out.getvalue()


def _comments(title: str, sens, fs, n) -> list[str]:
    return [f"oma sample record {title}: synthetic, see sample_records/hidden/README.md",
            f"generated by sample_records/hidden/make_hidden.py with seed {SEED}; {n} samples",
            f"fs: {fs:g}",
            "units: " + json.dumps([s["units"] for s in sens]),
            "directions: " + json.dumps([s["direction"] for s in sens]),
            "positions: " + json.dumps([[s["x"], s["y"], s["z"]] for s in sens])]


def _toml_value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v))


def scenario_toml(case: str) -> str:
    """The scenario file of ``case`` (no word about what is hidden)."""
    c = _check(case)
    br = bridge(c["bridge"])
    out = ["# An oma sample campaign of sample_records/hidden (generated by make_hidden.py;",
           "# paths are relative to this file).", "",
           "[bridge]",
           f"span = {br.length!r}",
           "mass_per_length = 12000.0   # kg/m, uniform across the width between the decks",
           f'decks = [ {{ name = "A", y = {-HALF!r} }}, {{ name = "B", y = {HALF!r} }} ]', ""]
    if len(br.spans) > 1:
        out += ["[bridge.continuous]", f"spans = {_toml_value(br.spans)}   # m, from the entry "
                "abutment", ""]
    out += ["[track]", 'kind = "ballasted"', "sleeper_spacing = 0.6", ""]
    for s in sensors(c["bridge"]):
        out += ["[[sensors]]", f"name = \"{s['name']}\"", f"x = {s['x']!r}", f"y = {s['y']!r}",
                f"z = {s['z']!r}", f"deck = \"{s['deck']}\"", f"direction = \"{s['direction']}\"",
                f"units = \"{s['units']}\"", ""]
    out += ["[ambient]", f"file = \"../ambient_{ambient_bridge(case)}.csv.gz\"", ""]
    tname = {"sample": "sample_train", "sample_cars": "sample_train_cars", "en57": "en57",
             "acela": "acela"}[c["train"]]
    for i, p in enumerate(case_passages(case)):
        if c["bridge"] == "eccentric":
            track = "{ y = 0.0 }   # the deck centreline"
        else:
            track = f"{{ deck = \"{p['deck']}\", y = {p['track_y']!r} }}"
        out += [f"[[passages]]   # passage {i + 1}", f"file = \"passage_{i + 1}.csv.gz\"",
                f"speed = {p['speed']!r}   # m/s at entry (axle detectors)",
                f"t_entry = {p['t_entry']!r}", f"direction = \"{p['direction']}\"",
                f"track = {track}", f"train = \"{tname}\"", ""]
    if c["train"] == "sample":
        out += ["[trains.sample_train]   # one locomotive and three coaches: moving axle forces", ""]
        for v in SAMPLE_VEHICLES:
            out += [f"[[trains.sample_train.vehicles]]   # {v['name']}", "model = \"moving_force\"",
                    "axle_positions = " + _toml_value(v["axle_positions"]),
                    "axle_loads = " + _toml_value([v["axle_load"]] * 4) + "   # N", ""]
    elif c["train"] == "sample_cars":
        out += ["[trains.sample_train_cars]   # one locomotive and three coaches: pitch-plane cars",
                "description = \"locomotive + 3 coaches, 16 axles, 1920 kN; car body, bogies "
                "and wheelsets with primary and secondary suspensions\"", ""]
        for v in SAMPLE_VEHICLES:
            prm = sample_car(v)
            out += [f"[[trains.sample_train_cars.vehicles]]   # {v['name']}",
                    "model = \"pitch_plane_car\""]
            out += [f"{k} = {_toml_value(val)}" for k, val in prm.items()]
            out += ["axle_positions = " + _toml_value(v["axle_positions"]), ""]
    return "\n".join(out)


def _modes_json(bridge_name: str) -> list[dict]:
    st, md = _structure(bridge(bridge_name), 0)
    kinds = _kinds(st, md["phi"])
    count = {"bending": 0, "torsion": 0}
    out = []
    for j in range(len(md["f"])):
        if md["f"][j] > 35.0:
            break
        count[kinds[j]] += 1
        out.append({"name": f"{kinds[j]}_{count[kinds[j]]}", "frequency_hz": round(md["f"][j], 4),
                    "damping_ratio": round(float(md["zeta"][j]), 5),
                    "modal_mass_kg": round(float(md["mm"][j]), 1)})
    return out


def truth(case: str) -> dict:
    """What is hidden in ``case`` (the content of its ``truth.json``)."""
    c = _check(case)
    eff = _effects(case)
    effects = []
    for name, prm in c["effects"]:
        prm = dict(prm)
        summary = SUMMARIES.get(name, "")
        if name == "speed_variation":
            summary += f" ({prm['acceleration']:+g} m/s^2)"
        if name == "axle_load_scale":
            summary += f" ({prm['scale']:g})"
        if name == "track_irregularity":
            x = np.linspace(-100, 300, 40001)
            rms = float(np.sqrt(np.mean(fe.fra_profile(x, 501, 4) ** 2)))
            prm = {"scale": round(rms * 1e3 / 2.074, 3)}
            summary += f"; profile RMS {rms * 1e3:.2f} mm"
        if name == "approach_transition":
            prm = {"depth": prm["depth"]}
        effects.append({"effect": name, "parameters": prm, "summary": summary})
    expected = c.get("expected", effects[0]["effect"] if effects else "none")
    st, md = _structure(_true_bridge(case), 0)
    modes = _modes_json(c["bridge"])
    if "traffic_stiffness" in eff or "missing_mode" in eff:
        loaded = md["f_loaded"]
        for j, m in enumerate(modes):
            m["frequency_under_traffic_hz"] = round(float(loaded[j]), 4)
    passages = []
    for i, p in enumerate(case_passages(case)):
        passages.append({"passage": i + 1, "file": f"passage_{i + 1}.csv.gz",
                         "speed_at_entry": p["speed"], "t_entry": p["t_entry"],
                         "direction": p["direction"], "scenario_track_y": p["track_y"],
                         "true_track_y": bridge(c["bridge"]).tracks[p["track"]],
                         "t_exit_true": round(true_exit_time(case, i), 4),
                         "t_exit_stated": round(stated_exit_time(case, i), 4),
                         "speed_at_exit_true": round(float(_speed(case, i).speed(
                             true_exit_time(case, i) - p["t_entry"])), 3),
                         "duration": record_duration(case, i)})
    pos, load = static_axles(c["train"])
    return {"case": case, "effects": effects, "expected_verdict": expected,
            "warnings_expected": list(c.get("invert", ())),
            "requires": list(c.get("requires", ())),
            "generator": "fe_model",
            "bridge": {"name": c["bridge"], "description": BRIDGES[c["bridge"]]["description"],
                       "spans": list(bridge(c["bridge"]).spans),
                       "ambient": f"../ambient_{ambient_bridge(case)}.csv.gz"},
            "modes": modes,
            "train": {"name": c["train"], "model": {"sample": "moving_force",
                                                    "sample_cars": "pitch_plane_car",
                                                    "en57": "axle_double_oscillator",
                                                    "acela": "pitch_plane_car"}[c["train"]],
                      "n_axles": int(pos.size), "total_static_load_kN": round(load.sum() / 1e3, 2)},
            "passages": passages,
            "sensor_chain": {"noise": "3 % of each channel's RMS (at least 5e-4 m/s^2)",
                             "highpass_hz": 0.15, "antialias": "Butterworth 6, 0.4 fs",
                             "fs": FS, "offset_std": 5e-4, "inverted": list(c.get("invert", ()))},
            "simulation": {"dt": DT, "free_decay": FREE_DECAY, "seed": SEED}}


def write_case(case: str, out_dir=HERE) -> list[Path]:
    c = _check(case)
    folder = Path(out_dir) / case
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("passage_*.csv.gz"):
        old.unlink()
    sens = sensors(c["bridge"])
    written = []
    for i, data in enumerate(generate_case(case)):
        path = folder / f"passage_{i + 1}.csv.gz"
        path.write_bytes(_csv(data, FS, [s["name"] for s in sens],
                              _comments(f"passage {i + 1}", sens, FS, data.shape[1])))
        written.append(path)
    for name, text in (("scenario.toml", scenario_toml(case)),
                       ("truth.json", json.dumps(truth(case), indent=1) + "\n")):
        (folder / name).write_text(text, encoding="ascii")
        written.append(folder / name)
    return written


def write_ambient(bridge_name: str, out_dir=HERE) -> Path:
    sens = sensors(bridge_name)
    data = generate_ambient(bridge_name)
    path = Path(out_dir) / f"ambient_{bridge_name}.csv.gz"
    path.write_bytes(_csv(data, AMBIENT_FS, [s["name"] for s in sens],
                          _comments(f"ambient ({bridge_name} bridge)", sens, AMBIENT_FS,
                                    data.shape[1])))
    return path


def write_all(out_dir=HERE, cases=None, progress=None) -> list[Path]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = CASE_NAMES if cases is None else tuple(cases)
    written = []
    for b in sorted({ambient_bridge(c) for c in cases}):
        t0 = time.perf_counter()
        written.append(write_ambient(b, out_dir))
        if progress:
            progress(f"ambient {b}: {time.perf_counter() - t0:.1f} s")
    for case in cases:
        t0 = time.perf_counter()
        written += write_case(case, out_dir)
        if progress:
            progress(f"{case}: {time.perf_counter() - t0:.1f} s")
    path = out_dir / "README.md"
    path.write_text(readme_text(), encoding="utf-8")
    written.append(path)
    return written


def readme_text() -> str:
    rows = []
    for k, c in CASES.items():
        t = truth(k)
        eff = "; ".join(f"`{e['effect']}` " + ", ".join(f"{n} = {v:g}" for n, v in
                                                        e["parameters"].items())
                        for e in t["effects"]) or "none"
        rows.append(f"| `{k}` | {c['bridge']} | {c['train']} | {len(case_passages(k))} | {eff} "
                    f"| `{t['expected_verdict']}`"
                    + (f" (warning: {', '.join(t['warnings_expected'])})"
                       if t["warnings_expected"] else "") + " |")
    return _README.format(rows="\n".join(rows))


_README = """\
# Measurement campaigns with hidden effects

Each folder is a measurement campaign on a railway bridge with **physical effects that
the baseline model lacks** (or none, in the controls).  The diagnosis
(`oma diagnose SCENARIO`) is told nothing about them: `scenario.toml` holds only what an
engineer knows (bridge, sensors, entry speed, entry time, track, train), and the effects
have to be found from the records.  This README and the `truth.json` of every folder say
what is hidden; **the diagnosis code must never read them**.

    oma diagnose sample_records/hidden/traffic_stiffness/scenario.toml --report out/
    python sample_records/hidden/make_hidden.py              # regenerate (seeded: same bytes)
    python sample_records/hidden/make_hidden.py --out DIR --case control

## What hides in each campaign

| campaign | bridge | train | passages | hidden effects (true parameters) | expected verdict |
|---|---|---|---|---|---|
{rows}

Parameters use the names of the toolkit's effect library: `traffic_stiffness`
`frequency_scale_k` = loaded / ambient frequency of mode k (modes by frequency);
`speed_variation` `acceleration` m/s^2 from the entry (negative: braking);
`amplitude_dependent_damping` `coefficient` (m/s^2)^-1 in zeta = zeta0_scale zeta0 + c a;
`approach_transition` `depth` m of a cosine dip 4 m long centred 2.25 m before the entry
abutment (plus three hanging sleepers there); `load_eccentricity` `eccentricity` m;
`track_irregularity` `scale` = the profile's RMS / 2.074 mm (FRA class 4 profile, nearest
equivalent of a German low-interference profile times scale); `missing_mode`
`frequency_hz`; `axle_load_scale` `scale`.  Campaigns with several effects list them in
`truth.json` in the order a forward selection should find them; the suspended-train
campaigns with a track defect also need the vehicle dynamics (`"requires"`).

## Files

| file | holds |
|---|---|
| `ambient_standard.csv.gz`, `ambient_eccentric.csv.gz`, `ambient_twin_deck.csv.gz`, `ambient_two_span.csv.gz` | 10 min of ambient vibration of each distinct bridge, 128 Hz |
| `CAMPAIGN/scenario.toml` | the campaign (scenario format; `[track] kind = "ballasted"`, sleepers 0.6 m) |
| `CAMPAIGN/passage_N.csv.gz` | passage N, 256 Hz, m/s^2: passage 1 21 m/s `x+` on track A (y = -1.4 m), passage 2 45 m/s `x-` on track B, passage 3 33 m/s `x+` on track B (EN57: 18 / 30 / 24 m/s) |
| `CAMPAIGN/truth.json` | the hidden effects, the expected verdict and warnings, the FE modes at ambient level (and under traffic), true exit times |

Each record holds the approach (noise only), the train on the bridge and 8.5 s of free
vibration after the last axle leaves (true kinematics).

## The bridges

- `standard`: 15 m simply supported; two deck lines A and B at y = -1.4 / +1.4 m,
  section mass 12 t/m uniform across the width; modes 6.0 (bending), 8.6 and 17.5
  (torsion), 23.8 (bending), 27.2 Hz (torsion); damping 1.5 / 2.0 / 1.8 / 1.2 %.
- `eccentric`: the same bridge with one track 0.5 m left of the centreline.
- `twin_deck`: a double-deck bridge (two girders side by side joined by the slab and the
  ballast): close in-phase and anti-phase modes at 9.6 and 11.6 Hz.
- `two_span`: a girder continuous over two spans, 12 m + 15 m (pier at x = 12 m), the
  standard section; sensors at x = 6, 9 (span 1) and 19.5 m (span 2).

## How the records are made

A direct finite-element train-track-bridge model (`fe_model.py`, numpy and scipy only):
Euler-Bernoulli Hermite elements (0.3 m) for the two deck lines, coupled across the
width by the section's anti-phase bending and torsion stiffness; the track as its own
beam (two UIC60 rails) on rail pads, sleeper masses every 0.6 m and ballast springs and
dampers resting on the deck nodes, continued 12 m onto elastic approach embankments on
both sides, so that every axle load is spread over the sleepers by the rail; wheels on
linearised Hertz contact springs; vehicles as moving forces, axle double oscillators
(EN57) or pitch-plane cars (the sample train's cars, ACELA); rail profiles (FRA class 4,
the approach dip); modal damping per mode, optionally growing with the running modal
acceleration amplitude; per-mode stiffness changes K' = K - M Phi diag(Delta) Phi^T M.
Newmark average acceleration on the whole coupled system with dt = 1/512 s (the system
matrix is factorised once; the moving contacts enter as a low-rank update).  Verified
against closed forms (Fryba moving force, Yang & Yau sprung mass, beam frequencies) and
against the toolkit's simulator on the physics both share (`tests/reference/test_fe_model.py`).

Ambient records: modal superposition of the FE modes below 60 Hz under independent white
forces at every deck node, 10 min.

Every channel goes through a sensor chain: sensor noise (3 % of the channel's RMS, at
least 5e-4 m/s^2; 5 % for the ambient records), a first-order high-pass at 0.15 Hz (AC
coupling), an anti-alias low-pass (Butterworth, order 6, at 0.4 times the recorded
rate), decimation to the recorded rate and a DC offset (std 5e-4 m/s^2); values rounded
to 1e-5 m/s^2.  In `inverted_sensor` the sensor B2 is mounted upside down.

The **baseline** the diagnosis starts from is the scenario taken literally: the modes
identified from the ambient record, the train's static axle loads spread by the track as
`[track]` says, at the stated speed on the stated track.  With nothing hidden (the
controls) it differs from the records only by the noise and the model-form error of a
modal model against the finite-element one.

How large that model-form error is: a modal model with the FE bridge's own modes
(frequencies, damping, modal masses) and each axle load spread as by a rail on an elastic
foundation (UIC60 pair, foundation modulus 1.43e8 N/m^2, kernel sampled every 0.05 m)
differs from the noise-free `control` records by nMAE 0.25 / 0.13 / 0.16 (passages 1-3);
its response is 17 % (21 m/s) to 5 % (45 m/s) larger, because the real rail on discrete
sleepers, continuous over the abutment joint onto a softer embankment, smooths the entry
and exit of every axle more than the kernel does, and it lacks the FE modes above 30 Hz.
With point loads the same model is 5.8 times too large at 21 m/s; with the load shared
25 / 50 / 25 % over three points moving with the axle, 2.2 times (three points 0.6 m
apart act as a comb filter that passes the response near v / 0.6 Hz).  So a fair
baseline for a ballasted track spreads each axle load with a finely sampled kernel.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(HERE), help="folder to write (default: this one)")
    parser.add_argument("--case", action="append", choices=CASE_NAMES,
                        help="only this case (repeatable); default every case")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    paths = write_all(args.out, args.case, progress=lambda m: print(m, flush=True))
    total = sum(p.stat().st_size for p in paths)
    print(f"{total / 1e6:.3f} MB written in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
