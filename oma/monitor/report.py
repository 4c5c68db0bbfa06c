"""``report.html``: one self-contained page (figures inline) and the same figures as PNG."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

__all__ = ["write_report"]

_CSS = """body{font-family:sans-serif;max-width:60em;margin:1em auto;color:#222}
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}th{background:#f2f2f2}
img{max-width:100%}.alarm{color:#b00;font-weight:bold}"""


def _table(frame, columns, formats=None, limit=200):
    formats = formats or {}
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    rows = []
    for _, r in frame.head(limit).iterrows():
        cells = []
        for c in columns:
            v = r[c]
            if c in formats and v is not None and not (isinstance(v, float) and np.isnan(v)):
                v = formats[c].format(v)
            cells.append(f"<td>{html.escape(str(v))}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    more = (f"<p>... and {len(frame) - limit} more (see records.parquet)</p>"
            if len(frame) > limit else "")
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>{more}"


def write_report(out, result) -> Path:
    """Write ``out/report.html`` and the figures ``frequency_time.png``,
    ``frequency_temperature.png`` and ``novelty.png``.

    Parameters
    ----------
    out : path
        The output folder.
    result : MonitorResult

    Returns
    -------
    Path
        The HTML file.
    """
    from ..plot.monitor import (figure_png, plot_frequency_temperature, plot_frequency_time,
                                plot_novelty)

    out = Path(out)
    modes, recs, model = result.modes, result.records, result.model
    figs = {"frequency_time": plot_frequency_time(modes, recs),
            "novelty": plot_novelty(recs)}
    if np.isfinite(modes["temperature_degC"]).any():
        figs["frequency_temperature"] = plot_frequency_temperature(modes)
    else:
        stale = out / "frequency_temperature.png"
        if stale.exists():
            stale.unlink()
    imgs = {}
    for name, fig in figs.items():
        png = figure_png(fig)
        (out / f"{name}.png").write_bytes(png)
        imgs[name] = base64.b64encode(png).decode("ascii")
    failed = recs[recs["error"] != ""]
    alarms = recs[recs["alarm"]]
    n_train = int(recs["training"].sum())
    if model.get("kind") == "temperature":
        bp = model.get("breakpoint_degC")
        env = ("frequency on temperature per track, piecewise linear with a kink at "
               f"{bp:.2f} degC" if bp is not None else
               "frequency on temperature per track, linear (no kink found)")
    else:
        env = (f"output-only: {model.get('n_environment')} principal component(s) of the "
               "tracked frequencies taken as the environment")
    first = result.first_alarm
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>oma monitor report</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Monitoring report</h1>",
        f"<p>{len(recs)} records from {html.escape(str(recs['start'].min()))} to "
        f"{html.escape(str(recs['start'].max()))}; {len(failed)} failed; {n_train} training "
        f"records (until {html.escape(str(model.get('training_until')))}); method "
        f"{html.escape(str(model.get('method', '')))}.</p>",
        f"<p>Environmental model: {html.escape(env)}. Novelty: Hotelling T<sup>2</sup> of the "
        f"residuals of all tracks with the training covariance; threshold "
        f"{model.get('threshold', float('nan')):.3g} (F-based limit, alpha "
        f"{model.get('alpha', 0):g}); an alarm needs {model['persistence']['k']} of the last "
        f"{model['persistence']['m']} records above it.</p>",
        (f"<p class='alarm'>First alarm: {html.escape(str(first))} "
         f"({len(alarms)} alarm records).</p>" if first is not None
         else "<p>No alarm.</p>"),
        "<h2>Tracks</h2>",
        _table(result.tracks, ["track", "frequency_hz", "f_low_hz", "f_high_hz", "presence"],
               {"frequency_hz": "{:.4f}", "f_low_hz": "{:.4f}", "f_high_hz": "{:.4f}",
                "presence": "{:.0%}"}),
        "<h2>Frequencies against time</h2>",
        f"<img alt='frequency against time' src='data:image/png;base64,{imgs['frequency_time']}'>",
    ]
    if "frequency_temperature" in imgs:
        parts += ["<h2>Frequencies against temperature</h2>",
                  "<img alt='frequency against temperature' "
                  f"src='data:image/png;base64,{imgs['frequency_temperature']}'>"]
    parts += ["<h2>Novelty and alarms</h2>",
              f"<img alt='novelty' src='data:image/png;base64,{imgs['novelty']}'>"]
    if len(alarms):
        parts += ["<h3>Alarm records</h3>",
                  _table(alarms, ["record", "start", "novelty", "threshold", "temperature_degC"],
                         {"novelty": "{:.3g}", "threshold": "{:.3g}",
                          "temperature_degC": "{:.1f}"})]
    parts += ["<h2>Failed records</h2>",
              _table(failed, ["record", "start", "error"]) if len(failed)
              else "<p>None.</p>"]
    noted = recs[(recs["notes"] != "") & (recs["error"] == "")]
    if len(noted):
        parts += ["<h2>Records with notes</h2>", _table(noted, ["record", "start", "notes"])]
    parts.append("</body></html>")
    path = out / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
