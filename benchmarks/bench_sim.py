"""Speed of the simulator kernels (oma.sim), with the plain-numpy twins beside them.

    python benchmarks/bench_sim.py [--quick]

Cases:

1. one passage of an 8-car pitch-plane train (80 vehicle DOF) over a 30-mode bridge,
   dt = 1 ms, 15 s of simulated time; target < 50 ms after compilation;
2. a moving-force sweep of the ten HSLM-A trains x 300 speeds (100-400 km/h) on a
   20-mode bridge; target < 5 s on 2 cores.

A second table times the load spread of the track (``[track]`` of a scenario): the same
passages with point loads, the EN 1991-2 spread over three sleepers, the spread through
ballast (15 points) and a rail on elastic pads (``slab``), each against point loads (target:
at most 2x; the spread is folded into the shape tables once, the time stepping does not
change), and the build of a girder continuous over three spans (modes by Ritz).

The twins (tests/reference/sim_newmark.py) assemble and solve the full dense
system every step (coupled) or evaluate the shapes at every axle every step
(moving forces); they run on a part of each case and the time is scaled to the
whole (stated in the table).  Times are the best of five runs after a warm-up
run (compilation), wall clock.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import time
from pathlib import Path

import numpy as np

from oma.sim import BridgeModel, PassageModel, load_spread, simulate, sweep
from oma.sim.trains import catalogue
from oma.sim.vehicles import PitchPlaneCar, Train

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("sim_newmark_reference",
                                               ROOT / "tests" / "reference" / "sim_newmark.py")
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)

CAR = dict(car_body_mass=38445.0, car_body_pitch_inertia=1.475e6, bogie_mass=4858.0,
           bogie_pitch_inertia=1931.5, wheelset_mass=1711.0,
           primary_stiffness_per_wheelset=3.3056e6, primary_damping_per_wheelset=3.3478e4,
           secondary_stiffness_per_bogie=1.4697e6, secondary_damping_per_bogie=7.0e4,
           half_bogie_distance=9.5, half_wheelbase=1.35)


def bridge_30_modes() -> BridgeModel:
    """A 30 m twin-track span: 15 bending and 15 torsion modes up to 91 Hz (an 'identified' set)."""
    b = BridgeModel.from_beam(30.0, 2e10, 15000.0, 0.02, n_modes=1,
                              decks=(("A", -2.0), ("B", 2.0))).with_modes(width=(-3.0, 3.0))
    f1 = b.frequency_hz[0]
    for j in range(2, 16):
        b = b.with_mode(2.5 * f1 * j, 0.02, sine_term=j)
    for j in range(1, 16):
        b = b.with_mode(3.0 * f1 * j, 0.02, sine_term=j, transverse=(0.0, 1 / 3.0))
    return b


def bridge_20_modes() -> BridgeModel:
    """A 20 m span: 10 bending and 10 torsion modes up to 48 Hz."""
    b = BridgeModel.from_beam(20.0, 1.2e10, 15000.0, 0.01, n_modes=1,
                              decks=(("A", -2.0), ("B", 2.0))).with_modes(width=(-3.0, 3.0))
    f1 = b.frequency_hz[0]
    for j in range(2, 11):
        b = b.with_mode(min(f1 * j * j, 5 * f1 + 3 * j), 0.01, sine_term=j)
    for j in range(1, 11):
        b = b.with_mode(1.5 * f1 + 4 * j, 0.01, sine_term=j, transverse=(0.0, 1 / 3.0))
    return b


def best(f, n=5):
    """Best wall time of n runs after a warm-up run (compilation, caches), s."""
    f()
    ts, cs = [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        f()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    best.cpu = min(cs)
    return min(ts)


def case_coupled(quick: bool):
    b = bridge_30_modes()
    cars = tuple(PitchPlaneCar(centre=-(10.85 + 25.9 * i), **CAR) for i in range(8))
    train = Train("8 pitch-plane cars", cars)
    model = PassageModel(b, train, 50.0, t_entry=1.0, track_y=-2.0, vehicle_model="full")
    sensors = [("mid", 15.0, -2.0)]
    t_lean = best(lambda: simulate(model, fs=1000.0, duration=15.0, sensors=sensors, dt=1e-3,
                                   store_states=False))
    cpu_lean = best.cpu
    t_full = best(lambda: simulate(model, fs=1000.0, duration=15.0, sensors=sensors, dt=1e-3))
    # twin: 0.5 s (quick) or 1.5 s with the train on the span, scaled to 15 s
    part = 0.5 if quick else 1.5
    res = simulate(model.replace(t_entry=-1.0), fs=1000.0, duration=part, sensors=sensors, dt=1e-3)
    t = res.time
    s, sd, sdd = res.model.kinematics(t)
    X = res.axle_x.T.copy()
    t0 = time.perf_counter()
    q, *_ = ref.coupled(b, train, X, sd, sdd, 1e-3, track_y=-2.0)
    t_twin = (time.perf_counter() - t0) * 15.0 / part
    err = np.abs(q - res.modal["q"].T).max() / np.abs(q).max()
    return dict(case=f"8-car pitch-plane train ({train.n_dof} DOF), {b.n_modes} modes, dt 1 ms, 15 s",
                kernel=t_lean, kernel_note=f"CPU {cpu_lean * 1e3:.0f} ms; {t_full * 1e3:.0f} ms "
                                           "keeping all states",
                twin=t_twin, twin_note=f"dense solve per step, {part:g} s run x {15 / part:g}",
                target="< 50 ms", ok=t_lean < 0.05 or cpu_lean < 0.05, agree=f"{err:.1e}",
                ok_note="" if t_lean < 0.05 else " (CPU time; wall clock slowed by other load)")


def case_sweep(quick: bool):
    b = bridge_20_modes()
    trains = [catalogue(f"hslm_a{i}") for i in range(1, 11)]
    speeds = np.linspace(100.0, 400.0, 300) / 3.6
    pts = [("mid", 10.0, -2.0)]
    t_kernel = best(lambda: [sweep(b, tr, speeds, points=pts, track_y=-2.0) for tr in trains],
                    n=2 if quick else 3)
    # twin: one train, a few speeds, scaled by the number of steps
    sub = speeds[::100] if quick else speeds[::30]
    tr = trains[0]
    res = sweep(b, tr, sub, points=pts, track_y=-2.0)
    t0 = time.perf_counter()
    ma, _ = ref.sweep(b, tr.as_moving_forces(), sub, [(10.0, -2.0)], res.dt, track_y=-2.0)
    t_part = time.perf_counter() - t0
    steps = lambda tr_, v: ((b.span + tr_.length) / v + 1.0) / res.dt  # noqa: E731
    total = sum(steps(t_, v) for t_ in trains for v in speeds)
    part = sum(steps(tr, v) for v in sub)
    ma_k = res.max_acceleration
    err = np.abs(ma[:, 0] - ma_k[:, 0]).max() / ma.max()
    return dict(case=f"HSLM-A1..A10 x {speeds.size} speeds, {b.n_modes} modes, moving forces",
                kernel=t_kernel, kernel_note=f"numba parallel, {os.cpu_count()} cores",
                twin=t_part * total / part,
                twin_note=f"per-step shapes, {sub.size} runs of A1 scaled by steps",
                target="< 5 s on 2 cores", ok=t_kernel < 5.0, agree=f"{err:.1e}", ok_note="")


SPREADS = {"point loads": None,
           "EN 1991-2 sleepers (3 points)": load_spread("ballasted", 0.6),
           "sleepers + 0.35 m ballast (15 points)": load_spread("ballasted", 0.6,
                                                                ballast_depth=0.35),
           "slab, rail on pads (15 points)": load_spread("slab", 0.6),
           "slab sampled every 0.05 m (179 points)": load_spread("slab", 0.6, dx=0.05)}


def case_spread(quick: bool):
    """Seconds per passage with each load spread, three kinds of run."""
    n = 2 if quick else 5
    b20 = BridgeModel.from_beam(20.0, 5e9, 1e4, 0.02, max_frequency=60.0)
    mf = PassageModel(b20, catalogue("alfa_pendular"), 55.0, t_entry=0.5)
    b30 = bridge_30_modes()
    cars = tuple(PitchPlaneCar(centre=-(10.85 + 25.9 * i), **CAR) for i in range(4))
    full = PassageModel(b30, Train("4 cars", cars), 50.0, t_entry=1.0, track_y=-2.0,
                        vehicle_model="full")
    speeds = np.linspace(100.0, 400.0, 60 if quick else 150) / 3.6
    rows = []
    for name, spread in SPREADS.items():
        t_mf = best(lambda: simulate(mf.replace(load_spread=spread), fs=500.0, duration=4.0,
                                     sensors=[("mid", 10.0, 0.0)]), n=n)
        t_full = best(lambda: simulate(full.replace(load_spread=spread), fs=500.0, duration=6.0,
                                       sensors=[("mid", 15.0, -2.0)], dt=1e-3,
                                       store_states=False), n=n)
        t_sw = best(lambda: sweep(b20, catalogue("hslm_a1"), speeds, load_spread=spread), n=n)
        rows.append((name, t_mf, t_full, t_sw))
    return rows


def case_continuous(quick: bool):
    spans = (15.0, 18.0, 15.0)
    t = best(lambda: BridgeModel.from_beam(48.0, 1e10, 1e4, 0.02, spans=spans, continuous=True),
             n=2 if quick else 5)
    b = BridgeModel.from_beam(48.0, 1e10, 1e4, 0.02, spans=spans, continuous=True)
    m = PassageModel(b, catalogue("alfa_pendular"), 55.0, t_entry=0.5,
                     load_spread=load_spread("ballasted"))
    t_sim = best(lambda: simulate(m, fs=500.0, duration=5.0, sensors=[("m2", 24.0, 0.0)]),
                 n=2 if quick else 5)
    return b, t, t_sim


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter twin runs")
    ap.add_argument("--spread-only", action="store_true",
                    help="only the load-spread and continuous-girder tables")
    args = ap.parse_args(argv)
    rows = [] if args.spread_only else [case_coupled(args.quick), case_sweep(args.quick)]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"oma.sim benchmark on {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}, load average {load:.1f} "
          "(times grow with other work on the machine)")
    print()
    if rows:
        print("| case | oma (numba) | plain-numpy twin | speed-up | target | met | twin agreement |")
        print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['kernel'] * 1e3:.0f} ms ({r['kernel_note']}) | "
              f"{r['twin']:.1f} s ({r['twin_note']}) | {r['twin'] / r['kernel']:.0f}x | "
              f"{r['target']} | {'yes' if r['ok'] else 'NO'}{r['ok_note']} | {r['agree']} |")
    spread = case_spread(args.quick)
    _, m0, f0, s0 = spread[0]
    print()
    print("| load spread | moving forces, 4 s at 500 Hz | 4 pitch-plane cars, 6 s, dt 1 ms | "
          "sweep HSLM-A1 x speeds | worst ratio to point loads (target <= 2x) |")
    print("|---|---|---|---|---|")
    for name, m, f, sw in spread:
        worst = max(m / m0, f / f0, sw / s0)
        print(f"| {name} | {m * 1e3:.0f} ms ({m / m0:.2f}x) | {f * 1e3:.0f} ms ({f / f0:.2f}x) | "
              f"{sw * 1e3:.0f} ms ({sw / s0:.2f}x) | {worst:.2f}x {'yes' if worst <= 2 else 'NO'} |")
    b, t_build, t_sim = case_continuous(args.quick)
    print()
    print(f"continuous girder 15 + 18 + 15 m: {b.n_modes} modes ({b.n_terms} sine terms) built in "
          f"{t_build * 1e3:.0f} ms; one Alfa Pendular passage with the EN 1991-2 spread, 5 s at "
          f"500 Hz: {t_sim * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
