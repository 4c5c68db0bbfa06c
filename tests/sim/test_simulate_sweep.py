"""sweep(): resonance marks, the characteristic spacing, the ``oma sweep`` command and the figures."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from oma.cli import main  # noqa: E402
from oma.cli.sweep import parse_speeds  # noqa: E402
from oma.sim import (BridgeModel, PassageModel, characteristic_spacing, resonance_speeds,  # noqa: E402
                     simulate, sweep)
from oma.sim.trains import catalogue  # noqa: E402
from oma.sim.vehicles import MovingForce, PitchPlaneCar, Train  # noqa: E402

SAMPLES = Path(__file__).resolve().parents[2] / "sample_records"


def test_characteristic_spacing():
    assert characteristic_spacing(catalogue("hslm_a4")) == 21.0
    tr = Train("reg", (MovingForce(tuple(-np.concatenate([[0, 2.5]] * 1) - 0.0), (1e5, 1e5)),
                       MovingForce((-17.0, -19.5), (1e5, 1e5)), MovingForce((-34.0, -36.5), (1e5, 1e5)),
                       MovingForce((-51.0, -53.5), (1e5, 1e5))))
    assert characteristic_spacing(tr) == pytest.approx(17.0, abs=0.06)
    assert_speeds = resonance_speeds(4.0, 17.0, orders=(1, 2))
    np.testing.assert_allclose(assert_speeds, [68.0, 34.0])


def test_parse_speeds():
    np.testing.assert_allclose(parse_speeds("100:110:5"), [100, 105, 110])
    np.testing.assert_allclose(parse_speeds("120, 150"), [120, 150])
    with pytest.raises(ValueError, match="must be start:stop:step"):
        parse_speeds("100:90:1")
    with pytest.raises(ValueError, match="> 0 km/h"):
        parse_speeds("0,100")


def test_sweep_result_and_figure():
    from oma.plot.sweep import plot_sweep

    b = BridgeModel.from_beam(15.0, 6e9, 12000.0, 0.02)
    res = sweep(b, catalogue("hslm_a1"), np.linspace(100, 400, 31) / 3.6)
    assert res.max_acceleration.shape == (31, 3)
    assert res.meta["spacing"] == 18.0
    fig, ax = plot_sweep(res)
    assert ax.get_xlabel() == "speed (km/h)"
    assert any(abs(line.get_ydata()[0] - 3.5) < 1e-12 for line in ax.get_lines()
               if len(line.get_ydata()) == 2)
    # the default points at L/4 and 3L/4 have the same curve: one legend entry names both,
    # and every legend entry has a visible curve of its own
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    curves = [line for line in ax.get_lines() if len(line.get_ydata()) == len(res.speeds)]
    assert len(labels) == len(curves) + 1  # + the limit line
    for i in range(len(curves)):
        for j in range(i + 1, len(curves)):
            assert not np.allclose(curves[i].get_ydata(), curves[j].get_ydata())
    assert sum(" = " in t for t in labels) == (len(res.points) - len(curves) > 0)
    with pytest.raises(ValueError, match="speed_unit"):
        plot_sweep(res, speed_unit="mph")
    with pytest.raises(ValueError, match="speeds must be finite and > 0"):
        sweep(b, catalogue("hslm_a1"), [0.0, 50.0])


def test_simulation_figures():
    from oma.plot.simulation import plot_contact_forces, plot_simulation

    b = BridgeModel.from_beam(25.0, 8.3e9, 2303.0, 0.02)
    car = PitchPlaneCar(centre=-10.85, car_body_mass=38445.0, car_body_pitch_inertia=1.475e6,
                        bogie_mass=4858.0, bogie_pitch_inertia=1931.5, wheelset_mass=1711.0,
                        primary_stiffness_per_wheelset=3.3e6, primary_damping_per_wheelset=3.3e4,
                        secondary_stiffness_per_bogie=1.47e6, secondary_damping_per_bogie=7e4,
                        half_bogie_distance=9.5, half_wheelbase=1.35)
    res = simulate(PassageModel(b, Train("c", (car,)), 30.0, t_entry=0.5, vehicle_model="full"),
                   fs=200.0, duration=3.0, sensors=[("m", 12.5, 0.0), ("q", 6.25, 0.0)])
    fig, axes = plot_simulation(res)
    assert len(axes) == 2
    fig, ax = plot_contact_forces(res)
    assert len(ax.get_lines()) == 4
    with pytest.raises(ValueError, match="channel 'x' is not in the simulated record"):
        plot_simulation(res, channels="x")


@pytest.mark.skipif(not (SAMPLES / "scenario.toml").exists(), reason="sample_records/ not generated")
def test_sweep_cli_writes_figure_and_table(tmp_path, capsys):
    text = (SAMPLES / "scenario.toml").read_text().replace(
        "[bridge]\n", "[bridge]\nbeam = { EI = 6e9, m = 12000.0, zeta = 0.02 }\n", 1)
    sc = tmp_path / "beam.toml"
    sc.write_text(text)
    for f in SAMPLES.iterdir():  # the scenario names its record files
        if f.suffix in (".csv", ".gz"):
            (tmp_path / f.name).write_bytes(f.read_bytes())
    png, csv = tmp_path / "sweep.png", tmp_path / "sweep.csv"
    rc = main(["sweep", str(sc), "--train", "hslm_a1", "--speeds", "100:400:10", "--plot", str(png),
               "--csv", str(csv)])
    assert rc == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "max deck acceleration" in out
    assert png.stat().st_size > 10_000
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert table.shape == (31, 1 + 2 + 6)  # speed, two deck midspans, six sensors
    rc = main(["sweep", str(sc), "--train", "nope", "--speeds", "100:110:10"])
    assert rc == 2
    assert "'nope' is neither" in capsys.readouterr().err


def test_sweep_matches_simulate_at_one_speed():
    b = BridgeModel.from_beam(15.0, 6e9, 12000.0, 0.02)
    tr = catalogue("hslm_a3")
    v = 250 / 3.6
    res = sweep(b, tr, [v], points=[("mid", 7.5, 0.0)], free_decay=1.0)
    dt = res.dt
    dur = (15.0 + tr.length) / v + 1.0
    sim = simulate(PassageModel(b, tr, v), fs=1 / dt, duration=dur, sensors=[("mid", 7.5, 0.0)],
                   dt=dt)
    assert np.abs(sim.record.data).max() == pytest.approx(res.max_acceleration[0, 0], rel=2e-3)


def test_sweep_figure_draws_coinciding_curves_once():
    from types import SimpleNamespace

    from oma.plot.sweep import plot_sweep

    v = np.linspace(20, 100, 41)
    y = np.column_stack([np.sin(v / 10) ** 2, np.sin(v / 10) ** 2, np.cos(v / 10) ** 2])
    res = SimpleNamespace(speeds=v, max_acceleration=y, points=("A", "B", "C"), train="t",
                          bridge=SimpleNamespace(n_modes=2, frequency_hz=np.array([3.0])),
                          meta={})
    fig, ax = plot_sweep(res, limit=None)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["A = B", "C"]
