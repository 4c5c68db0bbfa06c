"""Figures without pyplot: a Figure on its own Agg canvas, and its PNG bytes.

Every figure of :mod:`oma.plot` is made here, so that no module changes pyplot's state or
the matplotlib backend.
"""

from __future__ import annotations

import io

__all__ = ["agg_figure", "with_canvas", "png_bytes"]


def with_canvas(fig):
    """``fig`` with an Agg canvas when it has none that can draw (returns ``fig``)."""
    if fig.canvas is None or type(fig.canvas).__name__ == "FigureCanvasBase":
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    return fig


def agg_figure(**figure_kw):
    """A :class:`matplotlib.figure.Figure` on an Agg canvas (keywords go to ``Figure``)."""
    from matplotlib.figure import Figure

    return with_canvas(Figure(**figure_kw))


def png_bytes(fig, dpi: float = 90, **savefig_kw) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    with_canvas(fig).savefig(buf, format="png", dpi=dpi, **savefig_kw)
    return buf.getvalue()
