import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from oma.identify import fdd_svd, select_modes, ssi_cov, stabilization  # noqa: E402
from oma.plot.modes import plot_mac, plot_mode_shapes  # noqa: E402
from oma.plot.spectra import plot_singular_values, plot_spectrum  # noqa: E402
from oma.plot.stabilization import plot_stabilization  # noqa: E402
from oma.signal import anpsd  # noqa: E402


@pytest.fixture(scope="module")
def result(beam_case):
    rec, truth = beam_case
    poles = stabilization(ssi_cov(rec, orders=range(2, 41, 2)))
    return rec, truth, poles, select_modes(poles)


def test_stabilization_figure(result):
    rec, _, poles, modes = result
    fig, ax = plot_stabilization(poles, spectrum=anpsd(rec), modes=modes)
    assert ax.get_ylabel() == "model order" and len(ax.collections) >= 2
    plt.close(fig)
    with pytest.raises(ValueError, match="stabilization"):
        plot_stabilization(ssi_cov(rec, orders=[4, 8]))


def test_stabilization_legend_outside_and_mode_labels(result):
    """The legend sits below the diagram (never over the poles); each mode line is labelled
    with its frequency and styled by its quality class."""
    rec, _, poles, modes = result
    marked = modes.with_(quality=("certain",) * (modes.n_modes - 1) + ("uncertain",))
    fig, ax = plot_stabilization(poles, modes=marked)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = fig.legends + ([ax.get_legend()] if ax.get_legend() else [])
    assert len(legends) == 1
    box = legends[0].get_window_extent(renderer)
    axbox = ax.get_window_extent(renderer)
    assert box.y1 <= axbox.y0 + 1, (box, axbox)            # entirely below the axes
    labels = [t.get_text() for t in legends[0].get_texts()]
    assert "mode (certain)" in labels and "mode (uncertain)" in labels
    texts = [t.get_text().strip() for t in ax.texts]
    assert texts == [f"{f:.3g}" for f in marked.frequency_hz]
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert len(dashed) >= 1


def test_shapes_and_mac_figures(result):
    _, truth, _, modes = result
    fig, axes = plot_mode_shapes(modes)
    assert len(axes) == modes.n_modes
    assert len(axes[0].lines) >= 2          # two deck edges
    plt.close(fig)
    fig, ax = plot_mac(modes, truth)
    assert ax.images[0].get_array().shape == (modes.n_modes, truth.n_modes)
    plt.close(fig)


def test_spectrum_figures(result):
    rec, _, _, modes = result
    fig, ax = plot_spectrum(anpsd(rec), modes=modes)
    plt.close(fig)
    fig, ax = plot_singular_values(fdd_svd(rec, nperseg=1024), n=2)
    assert len(ax.lines) == 2
    plt.close(fig)
    assert np.isfinite(ax.get_xlim()).all()
