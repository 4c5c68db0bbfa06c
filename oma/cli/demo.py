"""``oma demo``: the main job on sample records, from any folder.

Reads and summarises every sample record, then runs the whole loop (identify,
damping, simulate, compare, diagnose) on a sample scenario and writes the report
(markdown + figures) into the ``--report`` folder.

The sample records are taken from ``--samples DIR``, else ``./sample_records``,
else the source tree oma runs from; when none is found (an installed package)
a small sample campaign is generated once, with a fixed seed, into the user
cache folder (``$XDG_CACHE_HOME/oma/samples-N``, ``~/.cache/oma/...``) and
reused: a simply supported 15 m railway span with two bending modes (6.0 Hz,
1.5 %; 24.0 Hz, 1.0 %), six vertical accelerometers, a 10-minute ambient record
and two passages of a train of moving axle forces (see :func:`generate_samples`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ._common import (Progress, add_json, add_quiet_verbose, add_report, check_outputs, say,
                      scenario_inputs)

__all__ = ["add_parser", "run", "generate_samples", "find_samples", "SAMPLES_VERSION"]

#: bumped when the generated samples change (a new cache folder is then used)
SAMPLES_VERSION = 1
#: seed of the generated samples
SEED = 20240611


def add_parser(sub):
    p = sub.add_parser("demo", help="run the whole loop on sample records (from any folder)",
                       description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--samples", metavar="DIR", default=None,
                   help="a sample_records folder (default: ./sample_records, else the source "
                        "tree's, else samples generated into the user cache folder)")
    p.add_argument("--scenario", default=None,
                   help="scenario to diagnose: a folder name under SAMPLES/hidden, or a path to a "
                        "scenario file (default: the first hidden-effect scenario, else "
                        "SAMPLES/scenario.toml)")
    add_report(p, default="demo_report", help="report folder (created; a rerun replaces only "
                                              "oma's own files)")
    p.add_argument("--out", dest="report_alias", metavar="DIR", default=None,
                   help=argparse.SUPPRESS)
    add_json(p, help="write the diagnosis JSON here ('-' for standard output; default: "
                     "REPORT/diagnosis.json)")
    p.add_argument("--generate", action="store_true",
                   help="use the generated samples even when a sample_records folder is found")
    add_quiet_verbose(p)
    return p


# ----------------------------------------------------------------------------- samples
def _user_cache() -> Path:
    home = Path.home()
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA") or home / "AppData" / "Local") / "oma" / "cache"
    if sys.platform == "darwin":
        return home / "Library" / "Caches" / "oma"
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base and os.path.isabs(base) else home / ".cache") / "oma"


def _is_samples(d: Path) -> bool:
    return d.is_dir() and (d / "scenario.toml").is_file()


def find_samples(explicit=None, *, generate: bool = False) -> tuple[Path, str]:
    """The sample folder and where it came from ('given', 'here', 'source tree', 'generated')."""
    if explicit:
        d = Path(explicit)
        if not d.is_dir():
            raise ValueError(f"--samples {explicit}: not a folder; give the sample_records folder "
                             "or drop --samples to use generated samples")
        return d, "given"
    if not generate:
        here = Path.cwd() / "sample_records"
        if _is_samples(here):
            return here, "here"
        repo = Path(__file__).resolve().parents[2] / "sample_records"
        if _is_samples(repo):
            return repo, "source tree"
    d = _user_cache() / f"samples-{SAMPLES_VERSION}"
    if not (d / ".complete").is_file():
        say(f"no sample_records folder found: generating sample records into {d} (once)")
        generate_samples(d)
    return d, "generated"


# the generated campaign: simply supported span, two bending modes, moving axle forces
_SPAN, _MASS = 15.0, 12000.0                      # m, kg/m
_MODES = ((1, 6.0, 0.015), (2, 24.0, 0.010))      # (n, f Hz, zeta)
_DECKS = (("A", -1.4), ("B", 1.4))
_XS = (3.75, 7.5, 11.25)
_AXLES = ((0.0, 135e3), (-2.5, 135e3), (-12.0, 135e3), (-14.5, 135e3),
          (-20.5, 115e3), (-23.0, 115e3), (-37.5, 115e3), (-40.0, 115e3),
          (-46.0, 110e3), (-48.5, 110e3), (-63.0, 110e3), (-65.5, 110e3))
_PASSAGES = ((21.0, 2.0, "x+", "A"), (45.0, 1.5, "x-", "B"))   # m/s, t_entry s, direction, deck
_AMBIENT_FS, _AMBIENT_DURATION, _PASSAGE_FS = 128.0, 600.0, 512.0


def _modal_filter(f, zeta, fs):
    """Discrete (zero-order hold) filter from modal force (N) to modal acceleration (m/s^2 per
    unit shape) of a mode of modal mass ``_MASS * _SPAN / 2``."""
    import numpy as np
    from scipy import signal

    w = 2 * np.pi * f
    m = _MASS * _SPAN / 2
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    B = np.array([[0.0], [1.0 / m]])
    C = np.array([[-w * w, -2 * zeta * w]])
    D = np.array([[1.0 / m]])
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), 1.0 / fs, method="zoh")
    b, a = signal.ss2tf(Ad, Bd, Cd, Dd)
    return b[0], a


def _shapes(n, xs):
    import numpy as np

    return np.sin(n * np.pi * np.asarray(xs, float) / _SPAN)


def generate_samples(folder, seed: int = SEED) -> Path:
    """Write the generated sample campaign (records, sensors, scenario.toml) into ``folder``.

    Parameters
    ----------
    folder : path
        Created if missing; files are written atomically and a ``.complete``
        marker last, so an interrupted run is redone next time.
    seed : int
        Seed of the ambient loads and the sensor noise.

    Returns
    -------
    Path
        The folder.
    """
    import numpy as np
    from scipy import signal

    from .._output import atomic_path, atomic_write_text
    from ..core import Record
    from ..io import write

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    names = [f"{d}{i + 1}" for d, _ in _DECKS for i in range(len(_XS))]
    xs = [x for _ in _DECKS for x in _XS]
    ys = [y for _, y in _DECKS for _ in _XS]
    positions = [[x, y, 0.0] for x, y in zip(xs, ys)]

    def save(name, data, fs):
        rms = np.sqrt(np.mean(data ** 2, axis=1, keepdims=True))
        noisy = data + 0.02 * rms * rng.standard_normal(data.shape)
        rec = Record(noisy, fs, names, units=["m/s^2"] * len(names), positions=positions,
                     directions=["z"] * len(names))
        with atomic_path(folder / name) as tmp:
            write(rec, tmp)

    # ambient: broadband random modal loads
    n = int(_AMBIENT_DURATION * _AMBIENT_FS)
    amb = np.zeros((len(names), n))
    for k, f, z in _MODES:
        b, a = _modal_filter(f, z, _AMBIENT_FS)
        load = 2.0e3 * rng.standard_normal(n + 2000)
        q = signal.lfilter(b, a, load)[2000:]
        amb += np.outer(_shapes(k, xs), q)
    save("ambient.csv", amb, _AMBIENT_FS)

    # passages: the train's axle loads moving over the span (downwards)
    train_length = -min(p for p, _ in _AXLES)
    for i, (v, t_entry, direction, _deck) in enumerate(_PASSAGES, start=1):
        duration = t_entry + (_SPAN + train_length) / v + 6.0
        t = np.arange(int(duration * _PASSAGE_FS)) / _PASSAGE_FS
        acc = np.zeros((len(names), t.size))
        for k, f, z in _MODES:
            force = np.zeros(t.size)
            for pos, load in _AXLES:
                s = v * (t - t_entry) + pos
                x = s if direction == "x+" else _SPAN - s
                on = (s >= 0) & (s <= _SPAN)
                force[on] -= load * _shapes(k, x[on])
            b, a = _modal_filter(f, z, _PASSAGE_FS)
            acc += np.outer(_shapes(k, xs), signal.lfilter(b, a, force))
        save(f"passage_{i}.csv", acc, _PASSAGE_FS)

    lines = ["# Sample campaign generated by oma demo: a simply supported railway span with",
             f"# two bending modes ({_MODES[0][1]} Hz, {_MODES[1][1]} Hz), six vertical "
             "accelerometers, point axle loads.", "",
             "[bridge]", f"span = {_SPAN}", f"mass_per_length = {_MASS}   # kg/m",
             "decks = [ " + ", ".join(f'{{ name = "{d}", y = {y} }}' for d, y in _DECKS) + " ]",
             "", "[track]", 'kind = "none"   # point loads, as generated', ""]
    for name, x, y in zip(names, xs, ys):
        lines += ["[[sensors]]", f'name = "{name}"', f"x = {x}", f"y = {y}", "z = 0.0",
                  f'deck = "{name[0]}"', 'direction = "z"', 'units = "m/s^2"', ""]
    lines += ["[ambient]", 'file = "ambient.csv"', ""]
    for i, (v, t_entry, direction, deck) in enumerate(_PASSAGES, start=1):
        y = dict(_DECKS)[deck]
        lines += ["[[passages]]", f'file = "passage_{i}.csv"', f"speed = {v}",
                  f"t_entry = {t_entry}", f'direction = "{direction}"',
                  f'track = {{ deck = "{deck}", y = {y} }}', 'train = "demo_train"', ""]
    lines += ["[trains.demo_train]   # a locomotive and two coaches: moving axle forces",
              "[[trains.demo_train.vehicles]]", 'model = "moving_force"',
              "axle_positions = [" + ", ".join(f"{p}" for p, _ in _AXLES) + "]",
              "axle_loads = [" + ", ".join(f"{q}" for _, q in _AXLES) + "]   # N", ""]
    atomic_write_text(folder / "scenario.toml", "\n".join(lines))
    atomic_write_text(folder / ".complete", f"oma demo samples v{SAMPLES_VERSION} seed {seed}\n")
    return folder


def _pick_scenario(samples: Path, name: str | None) -> Path:
    hidden = samples / "hidden"
    if name:
        path = Path(name)
        if path.is_file():
            return path
        cand = hidden / name / "scenario.toml"
        if cand.is_file():
            return cand
        choices = sorted(p.parent.name for p in hidden.glob("*/scenario.toml"))
        raise ValueError(f"--scenario {name!r}: neither a file nor a folder of {hidden}"
                         + (f"; choose one of {choices}" if choices else ""))
    for preferred in ("traffic_stiffness", "vehicle_dynamics"):
        cand = hidden / preferred / "scenario.toml"
        if cand.is_file():
            return cand
    return samples / "scenario.toml"


def run(args) -> int:
    if args.report_alias is not None:  # --out DIR: the old name of --report, for one release
        say("--out DIR is now --report DIR (the old name goes in the next release)")
        args.report = args.report_alias
    samples, origin = find_samples(args.samples, generate=args.generate)
    scenario = _pick_scenario(samples, args.scenario)
    json_path = args.json
    check_outputs(args, inputs=scenario_inputs(scenario),
                  outputs={"--json": json_path} if json_path else {},
                  folders={"--report": args.report})

    from .. import io as oma_io
    from ..campaign import run_campaign
    from ._common import human_stream, report_folder, write_json_output

    out = human_stream(args)
    progress = Progress(args.quiet)
    print(f"sample records in {samples} ({origin}):", file=out)
    for path in sorted(samples.iterdir()):
        if path.suffix.lower() in (".toml", ".md", ".py", ".json") or path.is_dir():
            continue
        if path.name.startswith(("sensors", ".")):
            continue
        try:
            rec = oma_io.read(path)
        except ImportError as exc:  # a format whose optional reader is not installed
            print(f"  {path.name:22s} skipped: {exc}", file=out)
            continue
        flags = ", ".join(str(f) for f in rec.quality()) or "no quality flags"
        print(f"  {path.name:22s} {rec.n_channels} ch x {rec.n_samples} samples, "
              f"{rec.fs:g} Hz, {rec.duration:.1f} s; {flags}", file=out)
    print(f"diagnosing {scenario} ...", file=out)
    with report_folder(args) as rf:
        inner_json = None if json_path else rf.path("diagnosis.json")
        result = run_campaign(scenario, report_dir=rf.root, json_path=inner_json,
                              progress=progress)
        rf.register_changed()
    summary = result.to_json()
    if json_path:
        write_json_output(json_path, summary)
    for m in summary["modes"]:
        f, z = m.get("frequency_hz"), m.get("damping_ratio")
        print(f"  mode {f if f is not None else float('nan'):8.3f} Hz  zeta "
              f"{100 * z if z is not None else float('nan'):5.2f} %", file=out)
    for k, e in summary["baseline"]["error"].items():
        print(f"  baseline passage {k}: nMAE {e['nmae'] or float('nan'):.3f}, after DTW "
              f"{e['nmae_dtw'] or float('nan'):.3f}", file=out)
    print(f"verdict: {summary['verdict']}", file=out)
    print(f"report: {result.report}", file=out)
    return 0
