"""``oma compare SCENARIO --passage N [--effect NAME[:p=v,...]]...``: one step of the loop.

Simulates passage N with the baseline model (identified or given modes + moving
static axle loads), optionally adds effects with given parameter values, compares
with the measured record and prints where the model fails: the error per sensor
and phase, and the residual map (phase x band share of the residual energy).
Adding effects one by one and watching the error is the loop a user drives by hand.
"""

from __future__ import annotations

from ._common import (Progress, add_json, add_plot, add_quiet_verbose, add_report,
                      check_outputs, report_folder, save_figure, scenario_inputs,
                      write_json_output)


def add_parser(sub):
    p = sub.add_parser("compare", help="simulate a passage (with effects) and compare it with "
                                       "the measured record",
                       description=__doc__.splitlines()[0])
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--passage", type=int, default=1, metavar="N",
                   help="passage number, from 1 (default: 1)")
    p.add_argument("--modes", default=None, metavar="FILE",
                   help="ModalSet file (oma identify --out) instead of identifying the ambient "
                        "record (default: identify)")
    p.add_argument("--effect", action="append", default=[], metavar="NAME[:p=v,...]",
                   help="add an effect with parameter values, e.g. vehicle_dynamics or "
                        "axle_load_scale:scale=1.1 (repeatable, applied in order; default: none)")
    add_plot(p, help="save the time overlay of the strongest sensor to this file "
                     "(default: none)")
    add_report(p, help="write time/spectrum overlays and the residual map here (created; a "
                       "rerun replaces only oma's own files; default: none)")
    add_json(p, flag_compatible=True,
             help="write the comparison summary as JSON to FILE ('-' or a bare --json: "
                  "standard output; default: none)")
    add_quiet_verbose(p)
    return p


def parse_effect(text: str):
    """``'name:p=1.0,q=2'`` -> ``('name', {'p': 1.0, 'q': 2.0})``."""
    name, _, rest = text.partition(":")
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            raise ValueError(f"--effect {text!r}: {item!r} must be name=value")
        try:
            params[key.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--effect {text!r}: {value!r} is not a number") from None
    return name.strip(), params


def _fill(effect, params: dict) -> dict:
    names = [p.name for p in effect.parameters]
    unknown = [k for k in params if k not in names]
    if unknown:
        raise ValueError(f"effect {effect.name!r} has no parameter(s) {unknown}; its parameters "
                         f"are {names or 'none'}")
    return {p.name: params.get(p.name, p.start) for p in effect.parameters}


def run(args) -> int:
    import numpy as np

    from .. import campaign
    from ..scenario import load_scenario
    from ..sim.effects import get_effect
    from .simulate import bridge_from_scenario

    progress = Progress(args.quiet)
    sc = load_scenario(args.scenario)
    check_outputs(args, inputs=[*scenario_inputs(sc), args.modes],
                  outputs={k: v for k, v in (("--json", args.json), ("--plot", args.plot))
                           if v},
                  folders={"--report": args.report} if args.report else {})
    progress("bridge model")
    bridge = bridge_from_scenario(sc, args.modes)
    model = campaign.passage_model(sc, args.passage, bridge)
    applied = []
    for text in args.effect:
        name, params = parse_effect(text)
        effect = get_effect(name)
        values = _fill(effect, params)
        model = effect.apply(model, values)
        applied.append((name, values))
    progress(f"simulate passage {args.passage}"
             + (" with " + ", ".join(n for n, _ in applied) if applied else " (baseline)"))
    simulated = campaign.simulate_passage(sc, model, args.passage)
    comp = campaign.compare_passage(sc, simulated, args.passage, modes_hz=bridge.frequency_hz)
    if args.report:
        with report_folder(args) as rf:
            campaign.comparison_figures(comp, rf.root, f"passage{args.passage}")
            rf.register_changed()
    if args.plot:
        from ..plot.comparison import plot_time_overlay

        sensor = comp.channels[int(np.argmax(np.abs(comp.measured.data).max(axis=1)))]
        fig, _ = plot_time_overlay(comp, sensor)
        save_figure(fig, args.plot)
    if args.json:
        write_json_output(args.json, {"passage": args.passage, "model": model.description,
                                      "effects": [{"effect": n, "parameters": v}
                                                  for n, v in applied], **comp.summary()})
        if args.json == "-":
            return 0
    print(f"model: {model.description}")
    print(f"passage {args.passage}: " + ("baseline" if not applied else
          "baseline + " + " + ".join(f"{n}({', '.join(f'{k}={v:g}' for k, v in p.items())})"
                                     for n, p in applied)))
    print(f"  nMAE {comp.nmae:.3f}   after DTW {comp.nmae_dtw:.3f}   "
          f"(noise floor {comp.noise_floor:.3f})")
    print(comp.table().to_string())
    if comp.excluded:
        print("left out: " + "; ".join(f"{k} ({v})" for k, v in comp.excluded.items()))
    rm = comp.residual_map
    share = rm.share.sum(axis=2)  # phase x band, summed over sensors
    print("share of the residual energy (phase x band, all sensors):")
    print("  " + " " * 10 + "".join(f"{b.name:>13s}" for b in rm.bands))
    for p, row in zip(rm.phases, share):
        print(f"  {p:10s}" + "".join(f"{100 * v:12.1f}%" for v in row))
    print("largest cells: " + "; ".join(f"{d['phase']} / {d['band']} / {d['sensor']} "
                                        f"{100 * d['share']:.0f} %" for d in rm.dominant(3)))
    return 0
