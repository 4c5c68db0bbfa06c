"""Figures of a Diagnosis (ranking with errors before / after) and of an ErrorHistory."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_diagnosis", "plot_error_history"]


def plot_diagnosis(diagnosis, *, ax=None, n: int | None = None):
    """Ranked candidates: validation error before and after fitting each effect.

    Bars: the error of the validation passage with each effect (its own
    metric), the baseline as a grey tick, the required fall as a dashed line;
    significant effects in colour, the verdict highlighted.

    Returns
    -------
    fig, ax
    """
    from matplotlib.figure import Figure

    ranking = list(diagnosis.ranking)[: n or len(diagnosis.ranking)]
    if not ranking:
        raise ValueError("the diagnosis has no candidate to plot")
    if ax is None:
        fig = Figure(figsize=(8, 0.45 * len(ranking) + 1.6), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    y = np.arange(len(ranking))[::-1]
    val = diagnosis.validation_passage
    for yi, r in zip(y, ranking):
        before, after = r.error_before["validation"], r.error_after["validation"]
        rel = after / before if before > 0 else np.nan
        colour = ("C3" if r.effect == diagnosis.verdict else "C0") if r.significant else "0.7"
        bound = " [fit at a bound]" if getattr(r, "at_bound", ()) else ""
        ax.barh(yi, rel, color=colour, height=0.6)
        need = 1.0 - diagnosis.thresholds[val][r.metric] / before if before > 0 else np.nan
        ax.plot([need, need], [yi - 0.35, yi + 0.35], color="k", ls="--", lw=0.8)
        ax.text(min(rel, 1.9) + 0.02 if np.isfinite(rel) else 0.02, yi,
                f"{before:.3f} -> {after:.3f} ({r.metric}), score {r.score:.2f}{bound}",
                va="center", fontsize=7)
    ax.axvline(1.0, color="0.4", lw=1.0)
    ax.set_yticks(y, [r.effect for r in ranking], fontsize=8)
    ax.set_xlim(0, 2.0)
    ax.set_xlabel(f"validation error with the effect / baseline (passage {val}); "
                  "dashed: required")
    ax.set_title(f"diagnosis: verdict {diagnosis.verdict}", fontsize=10, loc="left")
    return fig, ax


def plot_error_history(history, *, ax=None):
    """The error of each passage as effects are added (baseline, + A, + B, ...).

    Accepts an ErrorHistory or a Diagnosis (its :attr:`history`).
    """
    from matplotlib.figure import Figure

    h = getattr(history, "history", history)
    if callable(h) and not hasattr(h, "values"):
        h = h()
    if ax is None:
        fig = Figure(figsize=(1.4 * len(h.labels) + 3, 3.2), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    x = np.arange(len(h.labels))
    vals = h.values
    for j, p in enumerate(h.passages):
        role = (" (fit)" if p == h.fit_passage else
                " (validation)" if p == h.validation_passage else "")
        ax.plot(x, vals[:, j], marker="o", lw=1.5, ls="-" if role != " (fit)" else "--",
                label=f"passage {p}{role}")
        for xi, v in zip(x, vals[:, j]):
            ax.annotate(f"{v:.3f}", (xi, v), textcoords="offset points",
                        xytext=(5, 5 if j % 2 == 0 else -11), fontsize=7, color=f"C{j}")
    ax.set_xticks(x, h.labels, fontsize=8)
    ax.set_ylabel(h.metric)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.set_title("error history", fontsize=10, loc="left")
    return fig, ax
