"""The campaign report as one self-contained HTML page.

:func:`write_html_report` turns a campaign result (``oma.campaign.run_campaign``) into
``report.html``: the verdict in words first, warnings at the top, the modes with their
uncertainty, damping with its quality, then per passage the measured and simulated
signals on a zoomable time axis, their spectra and the residual map with band edges in Hz,
the ranking of the effects tried (fits that ended on a parameter bound marked), the error
history, and the next step — the ``oma compare`` command that reproduces the fitted model.

The page embeds plotly.js from the installed ``plotly`` package once, so it opens
without a network connection.
"""

from __future__ import annotations

import html
import math
import shlex
from pathlib import Path

import numpy as np

from ._output import atomic_write_text

__all__ = ["write_html_report", "verdict_sentence", "next_step_commands", "html_page"]

#: what separates one effect from the others: the measurement that tells them apart
_DISCRIMINATORS = {
    "vehicle_dynamics": "a passage at another speed: vehicle-bridge interaction changes with "
                        "the ratio of the vehicles' and the bridge's frequencies",
    "damping": "the free decay of several passages: a damping error shows in every decay "
               "alike, whatever the amplitude",
    "amplitude_dependent_damping": "passages of different amplitude (speeds near and away "
                                   "from resonance): only this effect makes damping grow "
                                   "with amplitude",
    "track_irregularity": "a survey of the track's vertical profile, or passages of "
                          "different trains at one speed: irregularities act at wavelengths "
                          "fixed by the track",
    "traffic_stiffness": "the free-decay frequencies after each passage against the ambient "
                         "ones: softening under traffic lowers them right after the train",
    "approach_transition": "a sensor on the approach embankment or the entry sleepers: a dip "
                           "acts when the wheels pass it, before the bridge responds",
    "speed_variation": "the axle detector times at both abutments: they give the speed on "
                       "exit as well as on entry",
    "load_eccentricity": "a sensor on each side of the deck: an eccentric track drives "
                         "torsion, which the two sides see in opposite phase",
    "missing_mode": "a denser sensor layout or a longer ambient record, so that the mode the "
                    "modal set lacks is identified",
    "axle_load_scale": "a weigh-in-motion record or the train's loading: a payload change "
                       "scales the quasi-static response",
}

_PHASE_COLOURS = {"approach": "rgba(128,128,128,0.15)", "forced": "rgba(255,165,0,0.15)",
                  "free": "rgba(70,130,180,0.15)"}
_PHASE_WORDS = {"approach": "approach (before the first axle)",
                "forced": "train on the bridge", "free": "free decay"}
_MAX_POINTS = 6000


def _esc(v) -> str:
    return html.escape(str(v), quote=True)


def _num(v, fmt="{:.3g}") -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return ""
    return "" if not math.isfinite(x) else fmt.format(x)


def _units(effect: str) -> dict:
    """Parameter name -> units for an effect of the library ('-' when unknown)."""
    try:
        from .sim.effects import get_effect

        return {p.name: p.units for p in get_effect(effect).parameters}
    except (KeyError, ValueError):  # an effect outside the library: no units to show
        return {}


def _params_text(effect: str, params: dict) -> str:
    units = _units(effect)
    parts = []
    for k, v in (params or {}).items():
        u = units.get(k, "-")  # per-mode factors beyond the listed ones are ratios too
        u = "" if u in ("-", "") else f" {u}"
        parts.append(f"{k} = {_num(v, '{:.4g}')}{u}")
    return ", ".join(parts)


def verdict_sentence(doc: dict) -> str:
    """The verdict of a diagnosis JSON in plain words (the report's first sentence)."""
    verdict = doc.get("verdict", "not_diagnosed")
    reason = doc.get("reason") or ""
    added = doc.get("added") or []
    if verdict == "none":
        return ("The model is adequate: the calibrated baseline matches the validation "
                "passages within the measurement noise, and no effect of the library "
                "lowers the error beyond it.")
    if verdict == "unexplained":
        return ("The model misfits beyond the noise and no effect of the library explains "
                "it" + (f": {reason}" if reason else ".") +
                ("" if reason.endswith(".") or not reason else "."))
    if verdict == "not_diagnosed":
        return ("No diagnosis was made" + (f": {reason}" if reason else ".") +
                ("" if reason.endswith(".") or not reason else ".") +
                " This is not a statement that the model is adequate.")
    names = [a.get("effect", "") for a in added] or [verdict]
    first = added[0] if added else {}
    eb = (added[0].get("error_before") or {}).get("validation") if added else None
    ea = (added[-1].get("error_after") or {}).get("validation") if added else None
    what = " and ".join(f"<b>{_esc(n)}</b>" for n in names)
    fall = (f" The validation error falls from {_num(eb)} to {_num(ea)} "
            f"({(first.get('metric') or 'nmae')})." if eb is not None and ea is not None
            else "")
    return (f"The model lacks {what}: adding {'them' if len(names) > 1 else 'it'}, fitted on "
            f"some passages, lowers the error on passages it was not fitted to.{fall}")


def _effects_of(doc: dict) -> list[tuple[str, dict]]:
    added = doc.get("added") or []
    if added:
        return [(a["effect"], dict(a.get("parameters") or {})) for a in added]
    v = doc.get("verdict")
    for r in doc.get("ranking") or []:
        if r.get("effect") == v:
            return [(v, dict(r.get("parameters") or {}))]
    return []


def next_step_commands(doc: dict, scenario_path, passages) -> list[str]:
    """The ``oma compare`` commands that reproduce the fitted model on each passage."""
    effects = _effects_of(doc)
    if not effects:
        return []
    opts = []
    for name, params in effects:
        vals = ",".join(f"{k}={float(v):.6g}" for k, v in params.items()
                        if isinstance(v, (int, float)) and math.isfinite(float(v)))
        opts += ["--effect", f"{name}:{vals}" if vals else name]
    return [" ".join(["oma", "compare", shlex.quote(str(scenario_path)), "--passage", str(i)]
                     + [shlex.quote(o) for o in opts]) for i in passages]


# ------------------------------------------------------------------------ figures
def _decimate(t, *ys):
    n = len(t)
    step = max(1, int(math.ceil(n / _MAX_POINTS)))
    return (t[::step],) + tuple(y[::step] for y in ys)


def _time_figure(c, title: str):
    import plotly.graph_objects as go

    fig = go.Figure()
    t = np.asarray(c.time, dtype=float)
    for k, ch in enumerate(c.channels):
        tt, m, s = _decimate(t, np.asarray(c.measured.data[k]), np.asarray(c.simulated.data[k]))
        visible = True if k == 0 else "legendonly"
        fig.add_trace(go.Scattergl(x=tt, y=m, name=f"{ch} measured", mode="lines",
                                   line=dict(color="black", width=1), visible=visible,
                                   legendgroup=ch))
        fig.add_trace(go.Scattergl(x=tt, y=s, name=f"{ch} simulated", mode="lines",
                                   line=dict(color="#d62728", width=1), visible=visible,
                                   legendgroup=ch))
    for name, (t0, t1) in (c.phases or {}).items():
        if name not in _PHASE_COLOURS:
            continue
        fig.add_vrect(x0=t0, x1=t1, fillcolor=_PHASE_COLOURS[name], line_width=0, layer="below")
        # a legend entry for the shading
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="markers", name=_PHASE_WORDS[name],
                                 marker=dict(size=12, symbol="square",
                                             color=_PHASE_COLOURS[name].replace("0.15", "0.6")),
                                 showlegend=True, hoverinfo="skip"))
    unit = c.measured.units[0] if len(c.measured.units) else ""
    fig.update_layout(title=title, xaxis_title="time (s)", yaxis_title=f"acceleration ({unit})",
                      height=420, margin=dict(l=60, r=20, t=50, b=40),
                      legend=dict(orientation="v"))
    fig.update_xaxes(rangeslider=dict(visible=True))
    return fig


def _spectrum_figure(c, title: str):
    import plotly.graph_objects as go

    from .compare.metrics import amplitude_spectrum

    fig = go.Figure()
    sl = c.phase_slice("response")
    top = c.fs / 2 if c.lowpass is None else min(c.fs / 2, c.lowpass.cutoff * 1.2)
    for k, ch in enumerate(c.channels):
        f, am = amplitude_spectrum(np.asarray(c.measured.data[k, sl]), c.fs)
        _, asim = amplitude_spectrum(np.asarray(c.simulated.data[k, sl]), c.fs)
        keep = f <= top
        visible = True if k == 0 else "legendonly"
        fig.add_trace(go.Scatter(x=f[keep], y=am[keep], name=f"{ch} measured", mode="lines",
                                 line=dict(color="black", width=1), visible=visible,
                                 legendgroup=ch))
        fig.add_trace(go.Scatter(x=f[keep], y=asim[keep], name=f"{ch} simulated", mode="lines",
                                 line=dict(color="#d62728", width=1), visible=visible,
                                 legendgroup=ch))
    for j, fm in enumerate(np.atleast_1d(c.modes_hz)):
        fig.add_vline(x=float(fm), line=dict(color="gray", dash="dash", width=1),
                      annotation_text=f"mode {j + 1} {float(fm):.2f} Hz",
                      annotation_position="top", annotation_font_size=9)
    for name, fp in (c.passing_frequencies or {}).items():
        if np.isfinite(fp) and fp <= top:
            fig.add_vline(x=float(fp), line=dict(color="green", dash="dot", width=1),
                          annotation_text=f"{name} {float(fp):.2f} Hz",
                          annotation_position="bottom", annotation_font_size=9)
    fig.update_layout(title=title, xaxis_title="frequency (Hz)",
                      yaxis_title="amplitude", yaxis_type="log", height=380,
                      margin=dict(l=60, r=20, t=50, b=40))
    return fig


def _residual_figure(c, title: str):
    import plotly.graph_objects as go

    rmap = c.residual_map
    share = np.asarray(rmap.share)  # (phases, bands, sensors)
    n_p, n_b, n_s = share.shape
    grid = share.transpose(0, 2, 1).reshape(n_p * n_s, n_b) * 100
    rows = [f"{p} / {s}" for p in rmap.phases for s in rmap.sensors]
    cols = [f"{b.name}<br>{b.low:.1f}-{b.high:.1f} Hz" for b in rmap.bands]
    text = [[f"{v:.0f}" if v >= 0.5 else "" for v in row] for row in grid]
    fig = go.Figure(go.Heatmap(z=grid, x=cols, y=rows, colorscale="Viridis", zmin=0,
                               text=text, texttemplate="%{text}",
                               colorbar=dict(title="% of residual energy")))
    fig.update_layout(title=title, height=max(300, 22 * len(rows) + 140),
                      margin=dict(l=120, r=20, t=50, b=80), yaxis_autorange="reversed")
    return fig


def _history_figure(doc: dict):
    import plotly.graph_objects as go

    added = doc.get("added") or []
    if not added:
        return None
    labels = ["baseline"] + [f"+ {a['effect']}" for a in added]
    fit = [(added[0].get("error_before") or {}).get("fit")] + \
        [(a.get("error_after") or {}).get("fit") for a in added]
    val = [(added[0].get("error_before") or {}).get("validation")] + \
        [(a.get("error_after") or {}).get("validation") for a in added]
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=labels, y=fit, mode="lines+markers", name="fit passages"))
    fig.add_trace(go.Scatter(x=labels, y=val, mode="lines+markers", name="validation passages"))
    fig.update_layout(title="Error history", yaxis_title=added[0].get("metric", "nmae"),
                      height=340, margin=dict(l=60, r=20, t=50, b=40))
    return fig


# ------------------------------------------------------------------------ page
_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1150px;
margin:1.5em auto;padding:0 1em;color:#222}
h1{font-size:1.5em} h2{font-size:1.2em;border-bottom:1px solid #ddd;padding-bottom:.2em;
margin-top:1.6em} table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.verdict{font-size:1.1em;background:#f6f8fa;border-left:4px solid #3572a5;padding:.6em 1em}
.warn{background:#fff4e5;border-left:4px solid #e69500;padding:.4em 1em}
.bound{color:#b35900} code,pre{background:#f3f3f3;padding:.1em .3em}
pre{padding:.6em;overflow-x:auto} .fig{margin:.8em 0}
"""


def html_page(title: str, body: str) -> str:
    """A complete HTML document around ``body``."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_esc(title)}</title><style>{_CSS}</style></head>"
            f"<body>{body}</body></html>\n")


class _Figures:
    """Collects plotly figures; plotly.js goes inline with the first one only."""

    def __init__(self):
        self.first = True
        self.count = 0

    def __call__(self, fig) -> str:
        if fig is None:
            return ""
        self.count += 1
        div = fig.to_html(full_html=False, include_plotlyjs=self.first,
                          div_id=f"fig{self.count}", config={"displaylogo": False,
                                                            "responsive": True})
        self.first = False
        return f'<div class="fig">{div}</div>'


def _table(header, rows, left=()) -> str:
    th = "".join(f'<th class="{"l" if i in left else ""}">{_esc(h)}</th>'
                 for i, h in enumerate(header))
    body = "".join("<tr>" + "".join(f'<td class="{"l" if i in left else ""}">{c}</td>'
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _modes_section(doc: dict) -> str:
    modes = doc.get("modes") or []
    if not modes:
        return ""
    rows = []
    for k, m in enumerate(modes):
        fstd, zstd = m.get("frequency_std"), m.get("damping_std")
        rows.append([str(k + 1), _num(m.get("frequency_hz"), "{:.3f}"),
                     _num(fstd, "{:.3f}"), _num(100 * m["damping_ratio"], "{:.2f}")
                     if m.get("damping_ratio") is not None else "",
                     _num(100 * zstd, "{:.2f}") if zstd is not None else "",
                     _esc(m.get("quality", "")), _esc(m.get("source", ""))])
    return ("<h2>Modes</h2>" +
            _table(["mode", "f (Hz)", "std f (Hz)", "ζ (%)", "std ζ (%)", "quality", "source"],
                   rows, left=(5, 6)))


def _damping_section(doc: dict) -> str:
    rows = []
    for d in doc.get("damping") or []:
        z = d.get("damping_ratio")
        zs = d.get("damping_std")
        rows.append([_esc(d.get("passage", "")), _num(d.get("frequency_hz"), "{:.3f}"),
                     _num(100 * z, "{:.2f}") if z is not None else "",
                     _num(100 * zs, "{:.2f}") if zs is not None else "",
                     _esc(d.get("quality", "")), _esc(d.get("method", ""))])
    if not rows:
        return ""
    return ("<h2>Damping from the free decay after each passage</h2>" +
            _table(["passage", "f (Hz)", "ζ (%)", "std ζ (%)", "quality", "method"], rows,
                   left=(4, 5)))


def _ranking_section(doc: dict) -> str:
    ranking = doc.get("ranking") or []
    if not ranking:
        return ""
    added = {a.get("effect") for a in doc.get("added") or []}
    rows = []
    for k, r in enumerate(ranking):
        eb, ea = r.get("error_before") or {}, r.get("error_after") or {}
        bound = r.get("at_bound") or []
        mark = (f' <span class="bound">(ended on a bound: {_esc(", ".join(bound))})</span>'
                if bound else "")
        rows.append([str(k + 1), _esc(r.get("effect", "")) + (" ✔" if r.get("effect") in added
                                                              else "") + mark,
                     _num(r.get("score"), "{:.2f}"), _num(eb.get("fit")), _num(ea.get("fit")),
                     _num(eb.get("validation")), _num(ea.get("validation")),
                     _esc(_params_text(r.get("effect", ""), r.get("parameters") or {}))])
    ev = "".join(f"<li><b>{_esc(r['effect'])}</b>: {_esc(r['evidence'])}</li>"
                 for r in ranking[:4] if r.get("evidence"))
    return ("<h2>Effects tried</h2><p>✔ added to the model. Fitted on the fit passages, "
            "judged on the validation passages.</p>" +
            _table(["rank", "effect", "score", "fit before", "fit after", "validation before",
                    "validation after", "parameters"], rows, left=(1, 7)) +
            (f"<ul>{ev}</ul>" if ev else ""))


def write_html_report(result, path) -> Path:
    """Write the report of a campaign result as one self-contained HTML file.

    Parameters
    ----------
    result : oma.campaign.CampaignResult
        What :func:`oma.campaign.run_campaign` returned.
    path : str or Path
        The ``.html`` file to write (its folder must exist).

    Returns
    -------
    Path
    """
    doc = result.to_json()
    path = Path(path)
    html_text = render_html_report(doc, result.comparisons, scenario=result.scenario)
    atomic_write_text(path, html_text)
    return path


def render_html_report(doc: dict, comparisons, *, scenario=None) -> str:
    """The HTML text of the report (see :func:`write_html_report`)."""
    figures = _Figures()
    sc_path = getattr(scenario, "path", doc.get("scenario", "scenario.toml"))
    title = getattr(scenario, "title", "") or f"{Path(str(sc_path)).parent.name}/" \
                                              f"{Path(str(sc_path)).name}"
    parts = [f"<h1>oma report: {_esc(title)}</h1>",
             f'<p class="verdict"><b>Verdict: {_esc(doc.get("verdict", ""))}.</b> '
             f"{verdict_sentence(doc)}</p>"]
    warnings = doc.get("warnings") or []
    if warnings:
        parts.append('<div class="warn"><b>Check first</b><ul>' +
                     "".join(f"<li>{_esc(w)}</li>" for w in warnings) + "</ul></div>")
    desc = getattr(scenario, "description", "")
    if desc:
        parts.append(f"<p>{_esc(desc)}</p>")
    parts.append(_modes_section(doc))
    parts.append(_damping_section(doc))
    base = doc.get("baseline") or {}
    parts.append("<h2>Baseline</h2>")
    parts.append(f"<p>{_esc(base.get('description', ''))}</p>")
    err = base.get("error") or {}
    parts.append(_table(["passage", "nMAE", "nMAE after DTW"],
                        [[_esc(k), _num(v.get("nmae")), _num(v.get("nmae_dtw"))]
                         for k, v in err.items()]))
    for i, c in (comparisons or {}).items():
        parts.append(f"<h3>Passage {_esc(i)}</h3>")
        parts.append("<p>Measured (black) and simulated by the baseline (red), after the "
                     "common low-pass. Every sensor is in the legend: click a name to show "
                     "it; drag on the plot or the slider to zoom.</p>")
        parts.append(figures(_time_figure(c, f"Passage {i}: acceleration")))
        parts.append(figures(_spectrum_figure(c, f"Passage {i}: amplitude spectrum, "
                                                 "train on the bridge and free decay")))
        parts.append(figures(_residual_figure(c, f"Passage {i}: where the residual sits "
                                                 "(phase / sensor × band)")))
        if getattr(c, "excluded", None):
            parts.append("<p>Left out of the metrics: " + "; ".join(
                f"{_esc(k)} ({_esc(v)})" for k, v in c.excluded.items()) + "</p>")
    parts.append(_ranking_section(doc))
    hist = _history_figure(doc)
    if hist is not None:
        parts.append("<h2>Error history</h2>" + figures(hist))
    parts.append(_next_step_section(doc, sc_path, list((comparisons or {}).keys())))
    return html_page(f"oma report: {title}", "\n".join(p for p in parts if p))


def _next_step_section(doc: dict, sc_path, passages) -> str:
    verdict = doc.get("verdict")
    out = ["<h2>Next step</h2>"]
    cmds = next_step_commands(doc, sc_path, passages)
    if cmds:
        out.append("<p>Reproduce the fitted model, passage by passage:</p><pre>" +
                   "\n".join(_esc(c) for c in cmds) + "</pre>")
    elif verdict == "none":
        out.append("<p>Nothing to add: use the calibrated baseline. A passage at another "
                   "speed would confirm it.</p>")
    elif verdict == "not_diagnosed":
        out.append("<p>Record at least two passages (at different speeds if you can), so "
                   "that an effect fitted on one can be judged on another, and run "
                   f"<code>oma diagnose {_esc(sc_path)} --report DIR</code> again.</p>")
    else:
        out.append("<p>The residual is outside what the library models: look at the residual "
                   "map for the phase and band, and at the sensors named above.</p>")
    chosen = {e for e, _ in _effects_of(doc)}
    rivals = [r for r in (doc.get("ranking") or [])
              if r.get("effect") not in chosen and not r.get("at_bound")][:2]
    tips = [f"<li><b>{_esc(r['effect'])}</b>: {_esc(_DISCRIMINATORS[r['effect']])}</li>"
            for r in rivals if r.get("effect") in _DISCRIMINATORS]
    if tips:
        out.append("<p>To tell the runners-up apart, measure:</p><ul>" + "".join(tips) +
                   "</ul>")
    return "".join(out)
