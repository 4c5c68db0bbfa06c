"""``oma diagnose SCENARIO --report DIR [--json FILE]``: the whole loop on a scenario file."""

from __future__ import annotations

import sys

from ._common import (Progress, add_json, add_quiet_verbose, add_report, check_outputs,
                      report_folder, scenario_inputs, write_json_output)


def _passages(text):
    """'2' or '2,3' -> int or list of int."""
    parts = [t.strip() for t in str(text).split(",") if t.strip()]
    vals = [int(t) for t in parts]
    return vals[0] if len(vals) == 1 else vals


def add_parser(sub):
    p = sub.add_parser(
        "diagnose", help="identify, estimate damping, simulate, compare and diagnose a campaign",
        description="Run the whole loop on a scenario file (SCENARIO.md): identify the modes "
                    "from the ambient record, damping from the free decays, simulate the "
                    "baseline (identified modes + moving axle loads spread by the track), "
                    "compare with every passage, add the missing physical effects in turn "
                    "(fit on some passages, validate on the others) and write the report.")
    p.add_argument("scenario", help="scenario TOML file")
    add_report(p, help="folder for report.md, report.html and their figures (created; a "
                       "rerun replaces only oma's own files; default: none)")
    add_json(p, help="write the diagnosis JSON here ('-' for standard output; default: none)")
    p.add_argument("--method", default="ssi-cov",
                   help="identification method for the ambient record (default: ssi-cov)")
    p.add_argument("--fit", type=_passages, default=1, metavar="N[,N]",
                   help="passage(s) to fit the effects on (default: 1)")
    p.add_argument("--validate", type=_passages, default=None, metavar="N[,N]",
                   help="passage(s) to validate on (default: every other passage)")
    p.add_argument("--effects", default=None,
                   help="comma-separated effect names to try (default: all)")
    p.add_argument("--no-diagnose", action="store_true",
                   help="stop after the baseline comparison (verdict not_diagnosed; "
                        "default: diagnose)")
    add_quiet_verbose(p)
    return p


def _fail(message: str) -> int:
    print(f"oma diagnose: error: {message}", file=sys.stderr)
    return 2


def run(args) -> int:
    from ..campaign import run_campaign
    from ..scenario import load_scenario

    fit = args.fit if isinstance(args.fit, list) else [args.fit]
    val = (None if args.validate is None else
           args.validate if isinstance(args.validate, list) else [args.validate])
    if val is not None and set(fit) & set(val):
        return _fail(f"--fit {args.fit} and --validate {args.validate} name the same passage "
                     f"{sorted(set(fit) & set(val))[0]}; the improvement must be shown on a "
                     "passage not used for the fit: give another --validate")
    scenario = load_scenario(args.scenario)
    check_outputs(args, inputs=scenario_inputs(scenario),
                  outputs={"--json": args.json} if args.json else {},
                  folders={"--report": args.report} if args.report else {})
    candidates = None if not args.effects else [e.strip() for e in args.effects.split(",")
                                                if e.strip()]
    def campaign(report_dir):
        return run_campaign(scenario, method=args.method, diagnose=not args.no_diagnose,
                            report_dir=report_dir, json_path=None,
                            fit_passage=args.fit, validation_passage=args.validate,
                            candidates=candidates, progress=Progress(args.quiet))

    if args.report:
        # an owned folder: a manifest of what oma wrote, stale files of an earlier run
        # removed, a lock against a second run into the same folder
        with report_folder(args) as rf:
            result = campaign(rf.root)
            summary = result.to_json()
            if args.json:
                write_json_output(args.json, summary)
            rf.register_changed()
    else:
        result = campaign(None)
        summary = result.to_json()
        if args.json:
            write_json_output(args.json, summary)
    if args.json == "-":
        return 0
    print(f"scenario: {args.scenario}")
    print(f"  baseline: {summary['baseline'].get('description', '')}")
    for m in summary["modes"]:
        f, z = m["frequency_hz"], m["damping_ratio"]
        print(f"  mode {f if f is not None else float('nan'):8.3f} Hz  zeta "
              f"{100 * z if z is not None else float('nan'):5.2f} %  ({m['source']})")
    for k, e in summary["baseline"]["error"].items():
        print(f"  baseline passage {k}: nMAE {e['nmae'] or float('nan'):.3f}, after DTW "
              f"{e['nmae_dtw'] or float('nan'):.3f}")
    for a in summary.get("added", []):
        eb, ea = a["error_before"], a["error_after"]
        ps = ", ".join(f"{k} = {v:.4g}" for k, v in a["parameters"].items() if v is not None)
        print(f"  + {a['effect']:26s} {ps}; validation {a['metric']} "
              f"{eb.get('validation') or float('nan'):.3f} -> "
              f"{ea.get('validation') or float('nan'):.3f}")
    for w in summary.get("warnings", []):
        print(f"  warning: {w}")
    print(f"verdict: {summary['verdict']}"
          + (f" ({summary['reason']})" if summary.get("reason") else ""))
    if args.report:
        print(f"report: {result.report}")
    if args.json:
        print(f"json: {args.json}")
    return 0
