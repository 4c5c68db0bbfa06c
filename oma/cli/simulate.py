"""``oma simulate SCENARIO --passage N -o sim.csv``: simulate one passage of a scenario.

The bridge comes from a ModalSet file given with ``--modes`` (JSON or HDF5
written by ``ModalSet.save``), else from ``[bridge.beam]`` of the scenario, else
from the modes identified from the ``[ambient]`` record (``oma.campaign``); the
modes are interpolated along the span with ``[bridge] mass_per_length``.  The record is written in the
record exchange format (docs/records.md: a ``time`` column, one column per sensor) with
:func:`oma.io.write`, sampled like the passage's measured record when it can be
read (else ``--fs`` and ``--duration``).  The output is checked before any
work (never the scenario, one of its records or the modes file) and written
atomically.
"""

from __future__ import annotations

import math
from pathlib import Path

from ._common import add_out, add_quiet_verbose, check_outputs, say, scenario_inputs

__all__ = ["add_parser", "run", "bridge_from_scenario", "passage_model"]


def add_parser(subparsers):
    p = subparsers.add_parser(
        "simulate", help="simulate one passage of a scenario and write the record",
        description="Simulate passage N of a scenario file (docs/scenario.md) with the Newmark moving-load / vehicle-bridge simulator and "
                    "write the deck response at the sensors as a record file (time column + one "
                    "column per sensor).")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML file")
    p.add_argument("--passage", type=int, default=1, metavar="N", help="passage number (from 1)")
    add_out(p, required=True,
            help="output record (.csv, .h5, .tdms, .mat, .uff); never one of the scenario's "
                 "records")
    p.add_argument("--quantity", choices=("acceleration", "displacement"), default="acceleration",
                   help="simulated quantity at the sensors")
    p.add_argument("--modes", default=None, metavar="FILE",
                   help="ModalSet file (JSON/HDF5) parameterising the bridge (default: "
                        "[bridge.beam] of the scenario, else modes identified from [ambient])")
    p.add_argument("--fs", type=float, default=None, metavar="HZ",
                   help="output sampling rate (default: that of the passage's record)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="record length (default: that of the passage's record)")
    p.add_argument("--vehicle-model", choices=("moving_force", "full"), default="moving_force",
                   help="moving_force: static axle loads; full: each vehicle's dynamics")
    add_quiet_verbose(p)
    return p


def bridge_from_scenario(scenario, modes=None):
    """The BridgeModel of a scenario: from a ModalSet (object or file) or ``[bridge.beam]``.

    Several ``[[bridge.spans]]`` make a chain of simply supported spans (each mode on
    one span).  Without a modal set or ``[bridge.beam]`` the modes are identified
    from the ambient record (``oma.campaign``).
    """
    from .. import campaign
    from ..core import ModalSet

    if modes is not None:
        ms = modes if isinstance(modes, ModalSet) else _load_modes(modes)
        return campaign.bridge_model(scenario, _with_scenario_positions(ms, scenario))
    if scenario.bridge.beam is not None:
        return campaign.bridge_model(scenario)
    if scenario.ambient is None:
        raise ValueError(f"{scenario.path}: bridge: no bridge model: the scenario has no "
                         "[bridge.beam] table, no [ambient] record to identify modes from, and no "
                         "--modes file was given; pass --modes modes.json (oma identify ...) or "
                         "add [bridge.beam]")
    say("identifying the modes from the ambient record (give --modes to skip)")
    modes = _with_scenario_positions(campaign.identify_modes(scenario), scenario)
    return campaign.bridge_model(scenario, modes)


def _load_modes(path):
    from ..core import ModalSet
    from ..io import ReadError

    p = Path(path)
    if not p.exists():
        raise ReadError(f"{p}: modes file not found; give the ModalSet file written by oma identify")
    try:
        return ModalSet.load(p)
    except (KeyError, ValueError, OSError) as exc:
        raise ReadError(f"{p}: not a ModalSet file written by oma ({exc})") from None


def _with_scenario_positions(ms, scenario):
    """Fill unknown channel positions/directions of a ModalSet from the scenario's sensors."""
    import numpy as np

    pos = np.array(ms.positions, dtype=float).reshape(-1, 3)
    dirs = list(ms.directions)
    changed = False
    for i, c in enumerate(ms.channels):
        s = scenario.sensors.get(c)
        if s is None:
            continue
        if not np.all(np.isfinite(pos[i, :2])):
            pos[i] = s.position
            changed = True
        if not dirs[i] and s.direction:
            dirs[i] = s.direction
            changed = True
    return ms.with_(positions=pos, directions=dirs) if changed else ms


def passage_model(scenario, index: int, bridge, *, vehicle_model: str = "moving_force"):
    """The PassageModel of passage ``index`` (1-based) of a scenario (see oma.campaign)."""
    from .. import campaign

    return campaign.passage_model(scenario, index, bridge, vehicle_model=vehicle_model)


def run(args) -> int:
    from ..scenario import load_scenario

    scenario = load_scenario(args.scenario)
    p = scenario.passage(args.passage)
    # outputs before any work: never the scenario, its records or the modes file
    check_outputs(args, inputs=[*scenario_inputs(scenario), args.modes])

    import numpy as np

    from .._output import atomic_path
    from ..io import ReadError, write
    from ..sim import simulate

    bridge = bridge_from_scenario(scenario, args.modes)
    fs, duration = args.fs, args.duration
    if fs is None or duration is None:
        try:
            rec = scenario.read_passage(args.passage)
        except (ReadError, FileNotFoundError, ValueError) as exc:
            raise ValueError(f"passage {args.passage}: cannot read its record to take fs and duration "
                             f"from it ({exc}); give --fs and --duration") from None
        fs = rec.fs if fs is None else fs
        duration = rec.duration if duration is None else duration
    model = passage_model(scenario, args.passage, bridge, vehicle_model=args.vehicle_model)
    res = simulate(model, fs=fs, duration=duration, sensors=scenario.sensors,
                   quantity=args.quantity)
    missing = [n for n in scenario.sensor_names if n not in res.record.channels]
    if missing:
        say(f"note: sensors {missing} are not vertical and were not simulated")
    with atomic_path(args.out) as tmp:
        write(res.record, tmp)
    peak = float(np.max(np.abs(res.record.data)))
    unit = res.record.units[0]
    print(f"passage {p.index}: train {p.train_name!r} at {model.entry_speed:g} m/s ({p.direction}), "
          f"{bridge.n_modes} modes up to {bridge.max_frequency:.2f} Hz, dt = {res.dt:.3g} s; "
          f"max |{args.quantity}| = {peak:.4g} {unit}; wrote {args.out}")
    if not math.isfinite(peak):  # pragma: no cover - simulate refuses this already
        return 1
    return 0
