"""The Comparison figures draw (Agg) and return (fig, axes)."""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from oma.compare import compare  # noqa: E402
from oma.plot.comparison import (plot_residual_map, plot_residual_spectrogram,  # noqa: E402
                                 plot_spectrum_overlay, plot_time_overlay)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _compare_synthetic import T_ENTRY, T_EXIT, record  # noqa: E402


@pytest.fixture(scope="module")
def comparison():
    return compare(record(scale=1.1), record(noise=0.01), t_entry=T_ENTRY, t_exit=T_EXIT,
                   modes=[3.0, 9.0], speed=50.0, train={"car": 25.0})


@pytest.mark.parametrize("func", [plot_time_overlay, plot_spectrum_overlay,
                                  plot_residual_spectrogram])
def test_per_sensor_figures(comparison, func):
    fig, axes = func(comparison)
    assert len(axes) == 3
    fig2, ax = plt.subplots()
    fig3, axes3 = func(comparison, "S2", ax=ax)
    assert fig3 is fig2
    plt.close("all")


def test_residual_map_figure(comparison):
    fig, ax = plot_residual_map(comparison.residual_map)
    assert len(ax.get_xticklabels()) == len(comparison.residual_map.bands)
    plt.close("all")


def test_unknown_sensor(comparison):
    with pytest.raises(ValueError, match="sensor 'X' is not among the compared channels"):
        plot_time_overlay(comparison, "X")


def test_time_overlay_legend_names_the_phases(comparison):
    fig, axes = plot_time_overlay(comparison, "S1")
    labels = [t.get_text() for t in axes[0].get_legend().get_texts()]
    for word in ("measured", "simulated", "train on the bridge", "free decay"):
        assert word in labels
    plt.close("all")


def test_spectrum_labels_modes_and_passing_frequencies_without_overlap():
    c = compare(record(scale=1.1), record(noise=0.01), t_entry=T_ENTRY, t_exit=T_EXIT,
                modes=[3.0, 9.0], speed=50.0, train={"car": 25.0, "bogie": 17.5})
    fig, axes = plot_spectrum_overlay(c, "S1")
    ax = axes[0]
    texts = [t for t in ax.texts if t.get_text().strip()]
    words = " ".join(t.get_text() for t in texts)
    assert "mode 1" in words and "3.00 Hz" in words and "car" in words and "bogie" in words
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    passing = [t.get_window_extent(renderer) for t in texts if "Hz" in t.get_text()
               and "mode" not in t.get_text()]
    for i in range(len(passing)):
        for j in range(i + 1, len(passing)):
            assert not passing[i].overlaps(passing[j])
    plt.close("all")


def test_residual_map_bands_carry_their_edges_in_hz(comparison):
    fig, ax = plot_residual_map(comparison.residual_map)
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert all("Hz" in t for t in ticks)
    b = comparison.residual_map.bands[1]
    assert any(f"{b.low:.1f}-{b.high:.1f} Hz" in t for t in ticks)
    plt.close("all")
