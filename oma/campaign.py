"""A measurement campaign from a scenario file, driven through the whole loop.

identify (ambient) -> damping (free decays) -> baseline model -> simulate -> compare ->
diagnose -> report.  The CLI (``oma diagnose``, ``oma demo``) and the notebooks call
these functions rather than a copy of the steps each.

Each step is a plain function over values; :func:`run_campaign` chains them and keeps
every intermediate value in a :class:`CampaignResult`, so a notebook can stop at any
step and look.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from .compare import Comparison, compare
from .compare.passages import alignment_limit
from .compare.result import num as _num
from .compare.result import strict_json
from .compare.sanity import unit_conflicts
from .core import ModalSet, Record
from .scenario import Scenario, load_scenario
from .sim import BridgeModel, PassageModel, simulate

__all__ = ["CampaignResult", "run_campaign", "identify_modes", "bridge_model",
           "estimate_damping", "passage_model", "baseline_models", "comparison_figures",
           "simulate_passage", "compare_passage", "write_report", "check_units",
           "damping_warnings", "baseline_description"]

log = logging.getLogger(__name__)


def _progress(progress: Callable[[str], None] | None, message: str) -> None:
    log.info(message)
    if progress is not None:
        progress(message)


# ---------------------------------------------------------------- the steps
def check_units(scenario: Scenario) -> None:
    """Refuse a record file that states a unit the scenario's ``[[sensors]] units``
    contradicts.

    Raises
    ------
    ValueError
        Naming the file, the sensor, and both units.
    """
    from .io import ReadError, read

    stated = {s.name: s.units for s in scenario.sensors if s.units}
    files = ([("ambient.file", scenario.ambient)] if scenario.ambient is not None else []) + \
        [(f"passages[{p.index}].file", p.file) for p in scenario.passages]
    seen = set()
    for where, f in files:
        if f is None or str(f) in seen:
            continue
        seen.add(str(f))
        try:
            rec = read(f)
        except (ReadError, OSError, ValueError):
            continue  # the scenario's own read reports an unreadable file
        in_file = rec.meta.get("units_in_file")
        if not in_file:
            continue
        bad = unit_conflicts(stated, dict(zip(rec.channels, in_file)), file=str(f))
        if bad:
            raise ValueError(f"{scenario.path}: {where}: " + "; ".join(bad))


def identify_modes(scenario: Scenario, *, method: str = "ssi-cov", progress=None,
                   **options) -> ModalSet | None:
    """Modes of the bridge from the scenario's ambient record (None with ``[bridge.beam]``
    and no ambient record).

    Parameters
    ----------
    scenario : Scenario
    method : str
        Any method of :func:`oma.identify.identify` (default ``'ssi-cov'``).
    **options
        Passed to :func:`oma.identify.identify`.
    """
    from .identify import identify

    if scenario.ambient is None:
        if scenario.bridge.beam is None:
            raise ValueError(f"{scenario.path}: the scenario has neither an [ambient] record to "
                             "identify modes from nor a [bridge.beam] table; add one of them")
        return None
    record = scenario.read_ambient()
    _progress(progress, f"identify: {method} on {record.n_channels} channels x "
                        f"{record.duration:.0f} s of ambient record")
    return identify(record, method=method, **options)


def _half_power(modes) -> bool:
    m = str(getattr(modes, "method", "") or "").lower()
    return m in ("fdd", "half_power", "half-power") or m.startswith("fdd")


def _free_decay_damping(damping, frequencies) -> np.ndarray:
    """Per mode of ``frequencies``: the mean free-decay damping of the mode within 8 %
    (NaN where none)."""
    out = np.full(len(frequencies), np.nan)
    if damping is None or not len(damping):
        return out
    rows = damping[damping["passage"].astype(str) == "mean"] if "passage" in damping else damping
    if "quality" in rows:
        rows = rows[rows["quality"].astype(str) != "bad"]
    for k, f0 in enumerate(frequencies):
        best = None
        for _, r in rows.iterrows():
            try:
                f, z = float(r["frequency_hz"]), float(r["damping_ratio"])
            except (TypeError, ValueError):
                continue
            if math.isfinite(f) and math.isfinite(z) and z > 0 and abs(f / f0 - 1) < 0.08:
                if best is None or abs(f / f0 - 1) < best[0]:
                    best = (abs(f / f0 - 1), z)
        if best is not None:
            out[k] = best[1]
    return out


def bridge_model(scenario: Scenario, modes: ModalSet | None = None, *,
                 max_frequency: float | None = None, damping=None) -> BridgeModel:
    """The baseline bridge: the identified (or given) modes, else the beam of ``[bridge.beam]``.

    Modal masses come from ``[bridge] mass_per_length`` when given.  When the modes come
    from FDD (half-power damping, biased by leakage) and ``damping`` (the free-decay
    table) has an estimate for a mode, that mode takes the free-decay damping.
    """
    if hasattr(scenario, "bridge_model"):
        bridge = scenario.bridge_model(modes, max_frequency=max_frequency)
    else:  # pragma: no cover - scenarios without the model builders
        spec = scenario.bridge
        decks = tuple((d.name, d.y) for d in spec.decks)
        spans = tuple(spec.spans) if len(spec.spans) > 1 else None
        if modes is None:
            beam = spec.beam
            bridge = BridgeModel.from_beam(spec.span, beam["EI"], beam["m"], beam.get("zeta", 0.0),
                                           max_frequency=beam.get("max_frequency")
                                           or max_frequency, decks=decks, spans=spans)
        else:
            bridge = BridgeModel.from_modal_set(modes, spec.span,
                                                mass_per_length=spec.mass_per_length,
                                                max_frequency=max_frequency, decks=decks,
                                                spans=spans)
    if modes is not None and damping is not None and _half_power(modes):
        z = _free_decay_damping(damping, bridge.frequency_hz)
        if np.isfinite(z).any():
            bridge = bridge.with_damping(np.where(np.isfinite(z), z, bridge.damping_ratio))
    return bridge


def estimate_damping(scenario: Scenario, *, n_modes: int | None = None, method: str = "prony",
                     uncertainty: bool = False, progress=None):
    """Damping per passage and mode from the free decay after each train.

    A passage whose free decay cannot be fitted gets one row with ``quality='bad'`` and
    its ``error``; the other passages keep their damping.  ``uncertainty=True`` adds the
    spread over later fit starts and single channels (``damping_std``; about five times
    slower).

    Returns
    -------
    pandas.DataFrame
        One row per passage and mode (see :func:`oma.damping.damping_table`).
    """
    from .damping import damping_table

    _progress(progress, f"damping: {method} on the free decay of {scenario.n_passages} "
                        "passage(s)")
    records, opts, names = [], [], []
    for p in scenario.passages:
        records.append(scenario.read_passage(p.index))
        train = scenario.passage_train(p.index)
        opts.append({"t_entry": p.t_entry, "speed": p.speed, "span": scenario.span,
                     "train_length": train.length})
        names.append(p.file.name)
    return damping_table(records, names=names, speeds=[p.speed for p in scenario.passages],
                         passage_options=opts, n_modes=n_modes, method=method,
                         uncertainty=uncertainty, on_error="record")


def damping_warnings(scenario: Scenario, damping) -> list[str]:
    """One line per passage whose free decay gave no damping (file, field, why)."""
    out = []
    if damping is None or not len(damping) or "error" not in damping:
        return out
    for _, r in damping.iterrows():
        err = r.get("error")
        if not isinstance(err, str) or not err:
            continue
        try:
            k = int(r["passage"])
        except (TypeError, ValueError):
            continue
        p = scenario.passage(k)
        out.append(f"{p.file.name}: passages[{k}]: no damping from a free decay after the "
                   f"train ({err}); the record needs several seconds of free vibration after "
                   "the last axle leaves")
    return out


def passage_model(scenario: Scenario, index: int, bridge: BridgeModel, *,
                  vehicle_model: str = "moving_force") -> PassageModel:
    """The model of passage ``index`` (1-based): the bridge under the scenario's train,
    each axle load spread over the deck as ``[track]`` says.

    ``vehicle_model='moving_force'`` (the baseline) keeps the static axle loads only.
    """
    if hasattr(scenario, "passage_model"):
        return scenario.passage_model(index, bridge, vehicle_model=vehicle_model)
    p = scenario.passage(index)  # pragma: no cover - scenarios without the model builders
    train = scenario.train(p.train_name)
    speed = p.speed if not p.acceleration else p.speed_profile()
    return PassageModel(bridge, train, speed, direction=p.direction, t_entry=p.t_entry,
                        track_y=p.track_y, vehicle_model=vehicle_model,
                        meta={"passage": p.index, "file": str(p.file),
                              "scenario": str(scenario.path)})


def baseline_models(scenario: Scenario, bridge: BridgeModel) -> dict[int, PassageModel]:
    """The baseline model of every passage: the bridge under the train's static axle loads."""
    return {p.index: passage_model(scenario, p.index, bridge) for p in scenario.passages}


def baseline_description(modes, models: Mapping) -> str:
    """What the baseline is, in words: modes, loads and how the track spreads them."""
    src = "identified modes" if modes is not None else "analytical beam"
    dist = ""
    for m in models.values():
        dist = str(getattr(m, "load_distribution", "") or "")
        break
    return f"{src} + moving static axle loads" + (f"; {dist}" if dist else "")


def simulate_passage(scenario: Scenario, model: PassageModel, index: int, *,
                     quantity: str = "acceleration", fs: float | None = None) -> Record:
    """Simulate passage ``index`` with ``model`` on the measured record's time grid."""
    measured = scenario.read_passage(index)
    result = simulate(model, fs=fs or measured.fs, duration=measured.duration,
                      sensors=scenario.sensors, quantity=quantity)
    return result.record


def compare_passage(scenario: Scenario, simulated: Record, index: int, *,
                    modes_hz=None, **options) -> Comparison:
    """Compare a simulated passage with the measured one (aligned, low-passed, per phase).

    The alignment may shift the simulation by at most a quarter period of the first
    mode (``max_shift``): a larger shift could make an inverted signal look aligned.
    """
    p = scenario.passage(index)
    measured = scenario.read_passage(index)
    train = scenario.passage_train(index)
    if modes_hz is not None:
        options.setdefault("max_shift", alignment_limit(modes_hz))
    return compare(simulated, measured, t_entry=p.t_entry, speed=p.speed, train=train,
                   span=scenario.span, modes=modes_hz, **options)


# ----------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class CampaignResult:
    """Every value the loop produced for one scenario.

    Attributes
    ----------
    scenario : Scenario
    modes : ModalSet or None
        Identified from the ambient record (None for an analytical beam).
    bridge : BridgeModel
        The baseline bridge.
    damping : pandas.DataFrame or None
        Damping per passage and mode from the free decays.
    models : mapping int -> PassageModel
        Baseline model per passage.
    simulated : mapping int -> Record
    comparisons : mapping int -> Comparison
        Baseline comparison per passage.
    diagnosis : Diagnosis or None
        When the diagnosis ran.
    timings : mapping str -> float
        Seconds per stage.
    report : Path or None
    reason : str
        Why the diagnosis did not run ('' when it ran).
    warnings : tuple of str
        What the campaign found before the diagnosis (no free decay, one speed, ...).
    """

    scenario: Scenario
    modes: ModalSet | None
    bridge: BridgeModel
    damping: object
    models: Mapping
    simulated: Mapping
    comparisons: Mapping
    diagnosis: object = None
    timings: Mapping = field(default_factory=dict)
    report: Path | None = None
    reason: str = ""
    warnings: tuple = ()

    @property
    def description(self) -> str:
        return baseline_description(self.modes, self.models)

    def baseline_error(self) -> dict:
        return {str(i): {"nmae": _num(c.nmae), "nmae_dtw": _num(c.nmae_dtw)}
                for i, c in self.comparisons.items()}

    def to_json(self) -> dict:
        """The JSON of SCENARIO.md ("What oma diagnose --json writes"); strict-JSON safe
        (NaN as None)."""
        modes = []
        if self.modes is not None:
            m = self.modes
            n = m.n_modes
            fstd = np.asarray(getattr(m, "frequency_std", np.full(n, np.nan)), dtype=float)
            zstd = np.asarray(getattr(m, "damping_std", np.full(n, np.nan)), dtype=float)
            mpc = np.asarray(getattr(m, "mpc", np.full(n, np.nan)), dtype=float)
            quality = tuple(getattr(m, "quality", ()) or ("",) * n)
            for k in range(n):
                modes.append({"frequency_hz": _num(m.frequency_hz[k]),
                              "damping_ratio": _num(m.damping_ratio[k]),
                              "frequency_std": _num(fstd[k]), "damping_std": _num(zstd[k]),
                              "mpc": _num(mpc[k]), "quality": quality[k] or None,
                              "source": "ambient"})
        else:
            for f, z in zip(self.bridge.frequency_hz, self.bridge.damping_ratio):
                modes.append({"frequency_hz": _num(f), "damping_ratio": _num(z),
                              "source": "beam"})
        damping = []
        if self.damping is not None and len(self.damping):
            for _, row in self.damping.iterrows():
                try:
                    passage = int(row["passage"])
                except (TypeError, ValueError):
                    continue
                entry = {"passage": passage, "frequency_hz": _num(row["frequency_hz"]),
                         "damping_ratio": _num(row["damping_ratio"]),
                         "method": str(row.get("method", ""))}
                if "quality" in row:
                    entry["quality"] = str(row["quality"])
                damping.append(entry)
        dist = ""
        for m in self.models.values():
            dist = str(getattr(m, "load_distribution", "") or "")
            break
        out = {"scenario": str(self.scenario.path), "modes": modes, "damping": damping,
               "baseline": {"description": self.description, "load_distribution": dist,
                            "error": self.baseline_error()},
               "warnings": list(self.warnings)}
        if self.diagnosis is not None:
            d = self.diagnosis.to_dict(**out)
            d["baseline"]["description"] = self.description
            out = d
        else:
            out.update({"ranking": [], "added": [], "verdict": "not_diagnosed",
                        "reason": self.reason or "the diagnosis did not run"})
        out["timings_s"] = {k: _num(v) for k, v in self.timings.items()}
        return out

    def json_text(self) -> str:
        """:meth:`to_json` as strict JSON text (NaN and infinities as null)."""
        return strict_json(self.to_json())


def _check_passages(sc: Scenario, fit_passage, validation_passage) -> None:
    n = sc.n_passages
    for what, k in (("fit_passage", fit_passage), ("validation_passage", validation_passage)):
        if k is None:
            continue
        for v in (k if isinstance(k, (list, tuple)) else [k]):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= n:
                raise ValueError(f"{what}={v!r}: the scenario has {n} passage(s), numbered "
                                 f"1..{n}")
    if validation_passage is not None:
        f = set(fit_passage if isinstance(fit_passage, (list, tuple)) else [fit_passage])
        v = set(validation_passage if isinstance(validation_passage, (list, tuple))
                else [validation_passage])
        both = sorted(f & v)
        if both:
            raise ValueError(f"fit_passage and validation_passage are both {both[0]}: the "
                             "improvement must be shown on a passage not used for the fit; "
                             "give another validation passage")


def run_campaign(scenario, *, method: str = "ssi-cov", diagnose: bool = True,
                 report_dir=None, json_path=None, fit_passage: int = 1,
                 validation_passage: int | None = None, candidates=None,
                 progress: Callable[[str], None] | None = None, options=None,
                 **tuning) -> CampaignResult:
    """Run the whole loop on a scenario and (optionally) write the report and the JSON.

    Parameters
    ----------
    scenario : str, Path or Scenario
        The scenario file (see SCENARIO.md) or a loaded scenario.
    method : str
        Identification method for the ambient record.
    diagnose : bool
        Add the missing effects in turn (needs two passages: one to fit, one to
        validate); False gives the verdict 'not_diagnosed'.
    report_dir : path, optional
        Folder for ``report.md`` and its PNG figures.
    json_path : path, optional
        Where to write the diagnosis JSON (strict JSON).
    fit_passage : int or sequence of int
        1-based passage number(s) to fit on (default 1).
    validation_passage : int or sequence of int, optional
        Passage(s) to validate on (default every other passage).
    candidates : sequence of str, optional
        Effect names to try (default all).
    progress : callable, optional
        Called with a line of text at the start of each stage.
    options : DiagnoseOptions, optional
    **tuning
        Fields of :class:`oma.compare.DiagnoseOptions`.

    Raises
    ------
    ValueError
        The same passage to fit and to validate, a passage that does not exist, a unit
        that contradicts the record file, a record shorter than the train's crossing.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    _check_passages(sc, fit_passage, validation_passage)
    check_units(sc)
    for p in sc.passages:  # a record shorter than the crossing: an error naming the file
        sc.read_passage(p.index)
    timings = {}
    warnings: list[str] = []
    t = time.perf_counter()
    modes = identify_modes(sc, method=method, progress=progress)
    timings["identify"] = time.perf_counter() - t

    t = time.perf_counter()
    damping = None
    try:
        damping = estimate_damping(sc, progress=progress)
    except ValueError as exc:  # no free decay at all: report, do not stop the loop
        log.warning("damping: %s", exc)
        _progress(progress, f"damping: skipped ({exc})")
        warnings.append(f"damping: no free decay could be fitted ({exc})")
    warnings += damping_warnings(sc, damping)
    timings["damping"] = time.perf_counter() - t

    t = time.perf_counter()
    bridge = bridge_model(sc, modes, damping=damping)
    models = baseline_models(sc, bridge)
    desc = baseline_description(modes, models)
    _progress(progress, f"baseline: {bridge.n_modes} modes, {len(models)} passage(s); {desc}")
    simulated = {i: simulate_passage(sc, m, i) for i, m in models.items()}
    modes_hz = bridge.frequency_hz
    comparisons = {i: compare_passage(sc, simulated[i], i, modes_hz=modes_hz) for i in models}
    timings["baseline"] = time.perf_counter() - t

    diagnosis, reason = None, ""
    if not diagnose:
        reason = "the diagnosis was switched off (--no-diagnose)"
    elif len(models) < 2:
        reason = (f"the scenario has {len(models)} passage; the diagnosis needs two: one to fit "
                  "the effects on and one to validate them (add a [[passages]] entry)")
    if reason:
        _progress(progress, f"diagnose: not run ({reason})")
    else:
        from .compare import diagnose_scenario

        t = time.perf_counter()
        _progress(progress, f"diagnose: fit on passage {fit_passage}, validate on "
                            + (f"passage {validation_passage}" if validation_passage
                               else "the other passages"))
        diagnosis = diagnose_scenario(sc, models, fit_passage=fit_passage,
                                      validation_passage=validation_passage,
                                      candidates=candidates, damping=damping, modes=modes,
                                      options=options, description=desc, progress=progress,
                                      **tuning)
        timings["diagnose"] = time.perf_counter() - t

    result = CampaignResult(sc, modes, bridge, damping, models, simulated, comparisons,
                            diagnosis, timings, None, reason, tuple(warnings))
    if report_dir is not None:
        t = time.perf_counter()
        _progress(progress, f"report: writing {report_dir}")
        path = write_report(result, report_dir)
        timings["report"] = time.perf_counter() - t
        result = replace(result, report=path, timings=timings)
    if json_path is not None:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(result.json_text())
    return result


# ------------------------------------------------------------------ report
def _save(fig, path: Path, dpi: int = 110) -> None:
    """Save a matplotlib Figure (made without pyplot) as PNG."""
    from .plot._figure import with_canvas

    with_canvas(fig).savefig(path, dpi=dpi, bbox_inches="tight")


def write_report(result: CampaignResult, folder) -> Path:
    """Write ``report.md`` and its figures (PNG) into ``folder``; return the report path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sc = result.scenario
    j = result.to_json()
    lines = [f"# oma report: {sc.title or sc.path.parent.name + '/' + sc.path.name}", ""]
    if sc.description:
        lines += [sc.description, ""]
    lines += [f"**Verdict: {j['verdict']}**" + (f" — {j['reason']}" if j.get("reason") else ""),
              ""]
    if j.get("warnings"):
        lines += ["## Warnings", ""] + [f"- {w}" for w in j["warnings"]] + [""]

    lines += ["## Modes", ""]
    if result.modes is not None:
        lines += ["Identified from the ambient record "
                  f"(`{sc.ambient.name}`, method {result.modes.method}).", "",
                  "| mode | f (Hz) | zeta (%) | poles |", "|---|---|---|---|"]
        for i in range(result.modes.n_modes):
            lines.append(f"| {i + 1} | {result.modes.frequency_hz[i]:.3f} | "
                         f"{100 * result.modes.damping_ratio[i]:.2f} | "
                         f"{int(result.modes.n_poles[i])} |")
    else:
        lines += ["Analytical beam ([bridge.beam]).", "",
                  "| mode | f (Hz) | zeta (%) |", "|---|---|---|"]
        for i in range(result.bridge.n_modes):
            lines.append(f"| {i + 1} | {result.bridge.frequency_hz[i]:.3f} | "
                         f"{100 * result.bridge.damping_ratio[i]:.2f} |")
    lines.append("")

    if result.damping is not None and len(result.damping):
        lines += ["## Damping from the free decay after each passage", "",
                  "| passage | speed (m/s) | mode | f (Hz) | zeta (%) | method | quality |",
                  "|---|---|---|---|---|---|---|"]
        for _, row in result.damping.iterrows():
            speed = row.get("speed")
            try:
                speed = "" if not np.isfinite(float(speed)) else f"{float(speed):.1f}"
            except (TypeError, ValueError):
                speed = ""
            try:
                zstd = float(row.get("damping_std"))
                zstd = f" ± {100 * zstd:.2f}" if np.isfinite(zstd) else ""
            except (TypeError, ValueError):
                zstd = ""
            f, z = _num(row.get("frequency_hz")), _num(row.get("damping_ratio"))
            lines.append(f"| {row['passage']} | {speed} | {row.get('mode', '')} | "
                         f"{'' if f is None else f'{f:.3f}'} | "
                         f"{'' if z is None else f'{100 * z:.2f}'}{zstd} | "
                         f"{row.get('method', '')} | {row.get('quality', '')} |")
        lines.append("")

    lines += [f"## Baseline: {result.description}", "",
              "| passage | nMAE | nMAE after DTW |", "|---|---|---|"]
    for i, c in result.comparisons.items():
        lines.append(f"| {i} | {c.nmae:.3f} | {c.nmae_dtw:.3f} |")
    lines.append("")
    for i, c in result.comparisons.items():
        sensor, names = comparison_figures(c, folder, f"passage{i}")
        lines += [f"### Passage {i}: sensor {sensor}", "",
                  f"Sensor {sensor} is shown because it measured the largest response of this "
                  "passage; `report.html` shows every sensor.", ""]
        lines += [f"![{title}]({name})\n" for title, name in
                  zip(("time overlay", "spectrum overlay", "residual map"), names)]
        if c.excluded:
            lines += ["Left out of the metrics: " + "; ".join(f"{k} ({v})"
                                                            for k, v in c.excluded.items()), ""]
    if result.diagnosis is not None:
        lines += _diagnosis_section(result, j, folder)
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    try:
        from .html_report import write_html_report
    except ImportError:  # pragma: no cover - the page is optional
        return path
    try:
        write_html_report(result, folder / "report.html")
    except (ValueError, KeyError, TypeError, ImportError) as exc:
        log.warning("report.html: %s", exc)
    return path


def comparison_figures(comparison: Comparison, folder, stem: str, sensor: str | None = None):
    """Time overlay, spectrum overlay and residual map of a comparison as PNG files.

    The sensor shown is ``sensor`` or the one with the largest measured response.
    Returns ``(sensor, file names)``.
    """
    from .plot.comparison import plot_residual_map, plot_spectrum_overlay, plot_time_overlay

    c = comparison
    if sensor is None:
        sensor = c.channels[int(np.argmax(np.abs(c.measured.data).max(axis=1)))]
    names = []
    for kind, fn in (("time", lambda: plot_time_overlay(c, sensor)),
                     ("spectrum", lambda: plot_spectrum_overlay(c, sensor)),
                     ("residual_map", lambda: plot_residual_map(c.residual_map))):
        fig, _ = fn()
        name = f"{stem}_{kind}.png"
        _save(fig, Path(folder) / name)
        names.append(name)
    return sensor, names


def _fmt(v) -> str:
    return "" if v is None else f"{float(v):.3f}"


def _params(p: Mapping) -> str:
    return ", ".join(f"{a} = {b:.4g}" if isinstance(b, (int, float)) else f"{a} = {b}"
                     for a, b in (p or {}).items())


def _diagnosis_section(result: CampaignResult, j: dict, folder: Path) -> list[str]:
    d = result.diagnosis
    lines = ["## Diagnosis", "",
             f"Fit on passage(s) {', '.join(d.fit_passages)}, validated on passage(s) "
             f"{', '.join(d.validation_passages)}.", ""]
    added = j.get("added") or []
    lines += ["### Error history", "", "| step | parameters | metric | fit | validation |",
              "|---|---|---|---|---|"]
    if added:
        eb = added[0]["error_before"]
        lines.append(f"| baseline (calibrated) | | {added[0]['metric']} | {_fmt(eb.get('fit'))} "
                     f"| {_fmt(eb.get('validation'))} |")
    else:
        cal = j["baseline"].get("calibrated_error", {})
        fit = [cal[p]["nmae"] for p in d.fit_passages if p in cal]
        val = [cal[p]["nmae"] for p in d.validation_passages if p in cal]
        lines.append(f"| baseline (calibrated) | | nmae | "
                     f"{_fmt(np.mean(fit) if fit else None)} | "
                     f"{_fmt(np.mean(val) if val else None)} |")
    for a in added:
        ea = a["error_after"]
        lines.append(f"| + {a['effect']} | {_params(a.get('parameters'))} | {a['metric']} | "
                     f"{_fmt(ea.get('fit'))} | {_fmt(ea.get('validation'))} |")
    lines.append("")
    if j.get("ranking"):
        lines += ["### Candidates of the first step", "",
                  "| rank | effect | score | fit before | fit after | validation before | "
                  "validation after | spread | parameters | note |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for k, r in enumerate(j["ranking"]):
            eb, ea = r.get("error_before", {}), r.get("error_after", {})
            note = ("fit at a bound: " + ", ".join(r["at_bound"]) if r.get("at_bound")
                    else "beyond the noise" if r.get("significant") else "")
            lines.append(f"| {k + 1} | {r['effect']} | {_fmt(r.get('score'))} | "
                         f"{_fmt(eb.get('fit'))} | {_fmt(ea.get('fit'))} | "
                         f"{_fmt(eb.get('validation'))} | {_fmt(ea.get('validation'))} | "
                         f"{_fmt(r.get('spread'))} | {_params(r.get('parameters'))} | {note} |")
        lines.append("")
        ties = d.near_ties()
        if ties:
            lines += ["Close rivals of the verdict (within 10 % of its validation error): "
                      + ", ".join(r.effect for r in ties), ""]
        shown = [s.candidate for s in d.steps] or [r for r in d.ranking[:2]]
        for r in shown:
            lines += [f"- **{r.effect}**: {r.evidence}", ""]
    try:
        from .plot.diagnosis import plot_diagnosis, plot_error_history
    except ImportError:
        return lines
    for fn, obj, name, title in ((plot_diagnosis, d, "diagnosis.png", "ranking"),
                                 (plot_error_history, d.history, "error_history.png",
                                  "error history")):
        try:
            fig, _ = fn(obj)
        except (TypeError, ValueError, AttributeError, KeyError) as exc:
            log.warning("figure %s: %s", name, exc)
            continue
        _save(fig, folder / name)
        lines += [f"![{title}]({name})", ""]
    return lines
