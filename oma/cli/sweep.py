"""``oma sweep SCENARIO --train NAME --speeds 100:400:1 --plot sweep.png``: deck acceleration vs speed.

Moving forces (the train's static axle loads, spread as the scenario's
``[track]`` says) over the scenario's bridge (``[bridge.beam]``, ``--modes``,
or the modes identified from ``[ambient]``), the maximum acceleration at every sensor and
at midspan of every deck, for speeds in km/h given as ``start:stop:step``
(inclusive) or a comma list.  The figure marks the resonance speeds ``f d / i``
of the first mode for the train's regular spacing ``d`` and draws the 3.5 m/s^2
ballasted-deck limit.
"""

from __future__ import annotations

import time

from ._common import (add_json, add_out, add_plot, add_quiet_verbose, check_outputs,
                      human_stream, save_figure, say, scenario_inputs, write_json_output)

__all__ = ["add_parser", "run", "parse_speeds", "MAX_SPEEDS"]

#: most speeds one sweep runs (each is a full time integration)
MAX_SPEEDS = 50_000


def add_parser(subparsers):
    p = subparsers.add_parser(
        "sweep", help="maximum deck acceleration of a train against speed (moving forces)",
        description="Run a train over the scenario's bridge at many speeds (moving forces) and "
                    "plot the maximum deck acceleration against speed, with the resonance speeds "
                    "f d / i and the 3.5 m/s^2 ballasted-deck limit.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML file")
    p.add_argument("--train", required=True, metavar="NAME",
                   help="a catalogue name (hslm_a1, alfa_pendular, ...) or a [trains.NAME] table")
    p.add_argument("--speeds", default="100:400:1", metavar="KMH",
                   help="start:stop:step (inclusive) or a comma list, km/h")
    p.add_argument("-o", "--out", "--csv", dest="out", default=None, metavar="FILE",
                   help="table of speed (km/h) and max acceleration per point (m/s^2), CSV "
                        "(default: none)")
    add_json(p, help="the sweep as JSON: speeds, points, max acceleration and displacement "
                     "('-' for standard output)")
    add_plot(p, metavar="PNG", help="figure file (default: none)")
    p.add_argument("--modes", default=None, metavar="FILE",
                   help="ModalSet file (JSON/HDF5) instead of [bridge.beam]")
    p.add_argument("--deck", default=None, help="deck the train runs on (default: the first)")
    p.add_argument("--limit", type=float, default=3.5, metavar="M/S2",
                   help="deck acceleration limit drawn (3.5 ballasted, 5.0 direct fastening)")
    add_quiet_verbose(p)
    return p


def parse_speeds(text: str):
    """Speeds in km/h from ``'start:stop:step'`` (inclusive) or ``'v1,v2,...'``.

    At most :data:`MAX_SPEEDS` speeds (each one is a full time integration).
    """
    import numpy as np

    t = str(text).strip()
    try:
        if ":" in t:
            parts = [float(v) for v in t.split(":")]
            if len(parts) == 2:
                parts.append(1.0)
            if len(parts) != 3:
                raise ValueError
            a, b, s = parts
            if not (s > 0 and b >= a) or not all(np.isfinite(parts)):
                raise ValueError
            n = int((b - a) / s + 1.5)
            if n > MAX_SPEEDS:
                raise OverflowError(n)
            out = np.arange(a, b + 0.5 * s, s)
        else:
            out = np.array([float(v) for v in t.split(",") if v.strip()])
    except OverflowError as exc:
        raise ValueError(f"--speeds={text!r} gives {exc.args[0]} speeds, more than the limit of "
                         f"{MAX_SPEEDS}; use a coarser step (e.g. 1 km/h) or a narrower range "
                         "around the resonance") from None
    except ValueError:
        raise ValueError(f"--speeds={text!r} must be start:stop:step with step > 0 and stop >= "
                         "start (km/h), e.g. 100:400:1, or a comma list") from None
    if out.size == 0 or np.any(~np.isfinite(out)) or np.any(out <= 0):
        raise ValueError(f"--speeds={text!r}: speeds must be finite and > 0 km/h")
    if out.size > MAX_SPEEDS:
        raise ValueError(f"--speeds: {out.size} speeds, more than the limit of {MAX_SPEEDS}")
    return out


def _sweep_with_progress(sweep, bridge, train, speeds_ms, *, points, track_y, quiet):
    """:func:`oma.sim.sweep` in chunks of speeds, with a progress line per chunk."""
    import dataclasses

    import numpy as np

    n = speeds_ms.size
    n_chunks = 1 if n < 40 else min(20, n // 20)
    if n_chunks == 1:
        return sweep(bridge, train, speeds_ms, points=points, track_y=track_y)
    # the slow speeds take the most time steps: chunks of equal work, not equal count
    work = np.cumsum(1.0 / speeds_ms)
    edges = np.searchsorted(work, np.linspace(0, work[-1], n_chunks + 1)[1:-1])
    parts, start, t0, last = [], 0, time.perf_counter(), 0.0
    for k, stop in enumerate([*edges.tolist(), n]):
        if stop <= start:
            continue
        parts.append(sweep(bridge, train, speeds_ms[start:stop], points=points, track_y=track_y))
        el = time.perf_counter() - t0
        if not quiet and el - last >= 2.0 and stop < n:  # long sweeps only, every 2 s or more
            last = el
            done = work[stop - 1] / work[-1]
            say(f"{stop}/{n} speeds ({100 * done:.0f} %), {el:.1f} s, about "
                f"{el / done - el:.0f} s left")
        start = stop
    first = parts[0]
    return dataclasses.replace(
        first, speeds=np.concatenate([p.speeds for p in parts]),
        max_acceleration=np.concatenate([p.max_acceleration for p in parts], axis=0),
        max_displacement=np.concatenate([p.max_displacement for p in parts], axis=0))


def _load_spread(scenario):
    """The scenario's ``[track]`` load spread (None when the scenario cannot say)."""
    track = getattr(scenario, "track", None)
    try:
        return None if track is None else track.load_spread()
    except Exception:  # pragma: no cover - an older scenario model
        return None


def run(args) -> int:
    from ..scenario import load_scenario

    speeds = parse_speeds(args.speeds)
    scenario = load_scenario(args.scenario)
    # outputs before any work: never the scenario, its records or the modes file
    check_outputs(args, inputs=[*scenario_inputs(scenario), args.modes])

    import numpy as np

    from .._output import atomic_path
    from ..sim import sweep
    from .simulate import bridge_from_scenario

    bridge = bridge_from_scenario(scenario, args.modes)
    train = scenario.train(args.train)
    deck = scenario.bridge.deck(args.deck)
    points = [(f"{d.name} midspan", bridge.span / 2, d.y) for d in scenario.bridge.decks]
    for s in scenario.sensors:
        if s.direction in (None, "z") and np.isfinite(s.position[0]):
            y = s.position[1] if np.isfinite(s.position[1]) else scenario.bridge.deck(s.deck).y
            points.append((s.name, float(s.position[0]), float(y)))
    spread = _load_spread(scenario)
    try:  # the simulator reports the progress of long sweeps itself
        res = sweep(bridge, train, speeds / 3.6, points=points, track_y=deck.y,
                    progress=None if args.quiet else say,
                    **({} if spread is None else {"load_spread": spread}))
    except TypeError as exc:
        if "progress" not in str(exc) and "load_spread" not in str(exc):
            raise
        res = _sweep_with_progress(sweep, bridge, train, speeds / 3.6, points=points,
                                   track_y=deck.y, quiet=args.quiet)
    peak = res.peak_acceleration
    i = int(np.argmax(peak))
    out = human_stream(args)
    over = speeds[peak > args.limit]
    loads = getattr(scenario, "load_distribution", None)
    print(f"train {train.name!r} on deck {deck.name}: {speeds.size} speeds "
          f"{speeds[0]:g}-{speeds[-1]:g} km/h, {bridge.n_modes} modes"
          + (f", {loads}" if loads else "")
          + f"; max deck acceleration {peak[i]:.3g} m/s^2 at {speeds[i]:g} km/h", file=out)
    if over.size:
        print(f"above the {args.limit:g} m/s^2 limit at {over.size} speed(s), "
              f"{over.min():g}-{over.max():g} km/h", file=out)
    if args.out:
        header = "speed_kmh," + ",".join(f'"{p}"' for p in res.points)
        with atomic_path(args.out) as tmp:
            np.savetxt(tmp, np.column_stack([speeds, res.max_acceleration]), delimiter=",",
                       header=header, comments="", fmt="%.6g")
        print(f"wrote {args.out}", file=out)
    if args.json:
        write_json_output(args.json, {
            "train": train.name, "deck": deck.name, "speeds_kmh": speeds,
            "points": list(res.points), "positions": res.positions,
            "max_acceleration": res.max_acceleration, "max_displacement": res.max_displacement,
            "peak_acceleration": peak, "limit": args.limit, "dt": res.dt})
    if args.plot:
        from ..plot.sweep import plot_sweep

        fig, _ = plot_sweep(res, limit=args.limit)
        save_figure(fig, args.plot, dpi=120)
        print(f"wrote {args.plot}", file=out)
    return 0
