"""The scenario TOML contract (SCENARIO.md): parsing, defaults and every bad input."""

import textwrap

import numpy as np
import pytest
from numpy.testing import assert_allclose

from oma.scenario import load_scenario
from oma.sim.vehicles import AxleDoubleOscillator, MovingForce, PitchPlaneCar

try:  # oma.io is written by another helper; the record tests need its reader
    from oma.io import read as _read  # noqa: F401

    HAVE_IO = True
except ImportError:  # pragma: no cover
    HAVE_IO = False

needs_io = pytest.mark.skipif(not HAVE_IO, reason="oma.io.read not available yet")

FULL = """
title = "test campaign"

[bridge]
span = 15.0
mass_per_length = 12000.0
decks = [ { name = "A", y = -1.4 }, { name = "B", y = 1.4 } ]

[[sensors]]
name = "A1"
x = 2.5
deck = "A"
direction = "z"
units = "m/s^2"

[[sensors]]
name = "B1"
x = 7.5
deck = "B"
y = 1.2
units = "g"

[ambient]
file = "ambient.csv"

[[passages]]
file = "passage_1.csv"
speed = 53.0
t_entry = 1.5
direction = "x+"
track = { deck = "A", y = -1.4 }
train = "alfa_pendular"

[[passages]]
file = "passage_2.csv"
speed = 20.0
t_entry = 0.5
direction = "x-"
train = "my_train"

[trains.my_train]
[[trains.my_train.vehicles]]
model = "moving_force"
axle_positions = [0.0, -2.7]
axle_loads = [100e3, 100e3]

[[trains.my_train.vehicles]]
model = "axle_double_oscillator"
axle_position = -15.0
sprung_mass = 7180.0
unsprung_mass = 1320.0
stiffness = 1.38e6
damping = 1.08e4

[[trains.my_train.vehicles]]
model = "pitch_plane_car"
centre = -40.0
car_body_mass = 38445.0
car_body_pitch_inertia = 1.475e6
bogie_mass = 4858.0
bogie_pitch_inertia = 1931.5
wheelset_mass = 1711.0
primary_stiffness_per_wheelset = 3.3056e6
primary_damping_per_wheelset = 3.3478e4
secondary_stiffness_per_bogie = 1.4697e6
secondary_damping_per_bogie = 7.0e4
half_bogie_distance = 9.5
half_wheelbase = 1.35
"""


def _record(path, duration, channels=("A1", "B1"), fs=50.0):
    t = np.arange(int(round(duration * fs))) / fs
    rng = np.random.default_rng(len(channels))
    cols = [rng.standard_normal(t.size) for _ in channels]
    lines = ["time," + ",".join(channels)]
    lines += [",".join(f"{v:.6g}" for v in row) for row in zip(t, *cols)]
    path.write_text("\n".join(lines) + "\n")


def _setup(tmp_path, text=FULL, durations=(10.0, 6.0, 10.0), channels=("A1", "B1")):
    _record(tmp_path / "ambient.csv", durations[0], channels)
    _record(tmp_path / "passage_1.csv", durations[1], channels)
    _record(tmp_path / "passage_2.csv", durations[2], channels)
    f = tmp_path / "campaign.toml"
    f.write_text(textwrap.dedent(text))
    return f


def _edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def test_full_scenario_parses(tmp_path):
    s = load_scenario(_setup(tmp_path))
    assert s.title == "test campaign"
    assert s.span == 15.0 and s.bridge.spans == (15.0,)
    assert s.bridge.mass_per_length == 12000.0
    assert [tuple(d) for d in s.bridge.decks] == [("A", -1.4), ("B", 1.4)]
    assert s.sensor_names == ["A1", "B1"]
    assert_allclose(s.sensors["A1"].position, [2.5, -1.4, 0.0])  # y from its deck
    assert_allclose(s.sensors["B1"].position, [7.5, 1.2, 0.0])
    assert s.sensors["B1"].units == "g" and s.sensors["B1"].deck == "B"
    assert s.ambient == (tmp_path / "ambient.csv").resolve()
    p1, p2 = s.passages
    assert (p1.index, p1.speed, p1.t_entry, p1.direction) == (1, 53.0, 1.5, "x+")
    assert (p1.track_deck, p1.track_y, p1.train_name) == ("A", -1.4, "alfa_pendular")
    assert (p2.direction, p2.track_deck, p2.track_y) == ("x-", "A", -1.4)  # default: first deck
    assert s.passage(2) is p2
    t = s.train("my_train")
    assert [type(v) for v in t.vehicles] == [MovingForce, AxleDoubleOscillator, PitchPlaneCar]
    assert t.n_axles == 7
    assert s.train("alfa_pendular").n_axles == 24
    assert s.passage_train(1).name == "alfa_pendular"


def test_defaults_and_beam(tmp_path):
    text = """
    [bridge]
    span = 25.0
    [bridge.beam]
    EI = 2.87e9
    m = 2303.0
    zeta = 0.02
    max_frequency = 30.0
    [[sensors]]
    name = "mid"
    x = 12.5
    """
    f = tmp_path / "beam.toml"
    f.write_text(textwrap.dedent(text))
    s = load_scenario(f)
    assert s.bridge.beam == {"EI": 2.87e9, "m": 2303.0, "zeta": 0.02, "max_frequency": 30.0}
    assert s.bridge.decks == (("A", 0.0),)
    assert s.sensors["mid"].direction == "z" and s.sensors["mid"].units == "m/s^2"
    assert s.ambient is None and s.passages == ()
    with pytest.raises(ValueError, match=r"beam\.toml: ambient: .*no \[ambient\]"):
        s.read_ambient()
    with pytest.raises(ValueError, match="has 0 passage"):
        s.passage(1)


def test_several_spans(tmp_path):
    text = """
    [bridge]
    [[bridge.spans]]
    length = 10.0
    [[bridge.spans]]
    length = 12.0
    name = "main"
    [bridge.beam]
    EI = 1e9
    m = 1000.0
    zeta = 0.01
    [[sensors]]
    name = "s"
    x = 21.0
    """
    f = tmp_path / "spans.toml"
    f.write_text(textwrap.dedent(text))
    s = load_scenario(f)
    assert s.span == 22.0 and s.bridge.spans == (10.0, 12.0)
    assert s.bridge.span_names == ("span1", "main")


@needs_io
def test_read_records_units_and_positions(tmp_path):
    s = load_scenario(_setup(tmp_path), check_records=True)
    amb = s.read_ambient()
    assert amb.channels == ("A1", "B1")
    raw = np.loadtxt(tmp_path / "ambient.csv", delimiter=",", skiprows=1)
    assert_allclose(amb["A1"], raw[:, 1])
    assert_allclose(amb["B1"], raw[:, 2] * 9.80665)  # g -> m/s^2
    assert_allclose(amb.positions[1], [7.5, 1.2, 0.0])
    rec = s.read_passage(1)
    assert rec.n_samples == 300


BAD = [
    # (old, new, regex of the message)
    ('span = 15.0\n', 'span = 15.0\nspam = 1\n', r"bridge: unknown key 'spam'"),
    ('title = "test campaign"', 'titel = "x"', r"titel: unknown top-level table or key 'titel'"),
    ('x = 7.5', 'x = 16.0', r"sensors\[2\] \(B1\)\.x: x=16.0 m lies outside the span \[0, 15.0\]"),
    ('x = 7.5', 'x = -1.0', r"sensors\[2\] \(B1\)\.x"),
    ('deck = "B"\n', 'deck = "C"\n', r"sensors\[2\] \(B1\)\.deck: deck 'C' is not a deck"),
    ('direction = "x-"', 'direction = "left"', r"passages\[2\]\.direction: 'left' must be 'x\+'"),
    ('file = "passage_2.csv"', 'file = "missing.csv"', r"passages\[2\]\.file: file 'missing.csv' not found"),
    ('file = "ambient.csv"', 'file = "nope.csv"', r"ambient\.file: file 'nope.csv' not found"),
    ('train = "my_train"', 'train = "ice"', r"passages\[2\]\.train: 'ice' is neither.*hslm_a1"),
    ('speed = 20.0', 'speed = -20.0', r"passages\[2\]\.speed: -20.0 must be > 0"),
    ('t_entry = 0.5', 't_entry = -0.5', r"passages\[2\]\.t_entry: t_entry=-0.5 s lies outside"),
    ('units = "g"', 'units = "furlongs"', r"sensors\[2\] \(B1\)\.units: 'furlongs'"),
    ('model = "moving_force"', 'model = "moving_farce"',
     r"trains\.my_train: .*vehicles\[0\].*model='moving_farce'.*moving_force"),
    ('sprung_mass = 7180.0', 'sprung_mas = 7180.0', r"trains\.my_train.*unknown key 'sprung_mas'"),
    ('half_wheelbase = 1.35', 'half_wheelbase = 1.35\naxle_positions = [0.0, -1.0, -2.0, -3.0]',
     r"trains\.my_train.*axle_positions.*disagree"),
    ('track = { deck = "A", y = -1.4 }', 'track = { deck = "A", z = 0.0 }',
     r"passages\[1\]\.track: unknown key 'z'"),
    ('speed = 53.0\n', '', r"passages\[1\]: missing key 'speed'"),
]


@pytest.mark.parametrize("old, new, message", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_input_names_file_and_field(tmp_path, old, new, message):
    f = _setup(tmp_path, _edit(FULL, old, new))
    with pytest.raises(ValueError, match=r"campaign\.toml: " + message):
        load_scenario(f)


def test_beam_keys_strict(tmp_path):
    text = """
    [bridge]
    span = 25.0
    [bridge.beam]
    EI = 2.87e9
    m = 2303.0
    zeta = 0.02
    max_freq = 30.0
    [[sensors]]
    name = "mid"
    x = 12.5
    """
    f = tmp_path / "beam.toml"
    f.write_text(textwrap.dedent(text))
    with pytest.raises(ValueError, match=r"bridge\.beam: unknown key 'max_freq'.*EI, m, zeta, max_frequency"):
        load_scenario(f)


def test_missing_scenario_file_and_bad_toml(tmp_path):
    with pytest.raises(ValueError, match="scenario file not found"):
        load_scenario(tmp_path / "none.toml")
    f = tmp_path / "broken.toml"
    f.write_text("[bridge\nspan = 1\n")
    with pytest.raises(ValueError, match=r"broken\.toml: not valid TOML"):
        load_scenario(f)


@needs_io
def test_sensor_absent_from_record(tmp_path):
    f = _setup(tmp_path, channels=("A1", "C9"))
    s = load_scenario(f)
    with pytest.raises(ValueError, match=r"campaign\.toml: passages\[1\]\.file: .*no channel for sensor\(s\) \['B1'\]"):
        s.read_passage(1)
    with pytest.raises(ValueError, match=r"ambient\.file: .*\['B1'\]"):
        load_scenario(f, check_records=True)


@needs_io
def test_t_entry_outside_record(tmp_path):
    f = _setup(tmp_path, _edit(FULL, "t_entry = 0.5", "t_entry = 12.0"))
    s = load_scenario(f)
    with pytest.raises(ValueError, match=r"passages\[2\]\.t_entry: t_entry=12.0 s lies outside its record"):
        s.read_passage(2)


@needs_io
def test_record_too_short_for_train(tmp_path):
    # alfa pendular: 151.2 m of axles + 15 m span at 53 m/s from t = 1.5 s -> leaves at 4.64 s
    f = _setup(tmp_path, durations=(10.0, 4.0, 10.0))
    s = load_scenario(f)
    with pytest.raises(ValueError, match=r"passages\[1\]\.file: record passage_1.csv lasts 4 s .*4.636"):
        s.read_passage(1)
    s2 = load_scenario(_setup(tmp_path, durations=(10.0, 5.0, 10.0)))
    assert s2.read_passage(1).duration == pytest.approx(5.0)


@needs_io
def test_braking_train_that_stops_on_the_span(tmp_path):
    f = _setup(tmp_path, _edit(FULL, "t_entry = 0.5", "t_entry = 0.5\nacceleration = -4.0"))
    s = load_scenario(f)
    assert s.passage(2).speed_profile().stop_distance == pytest.approx(50.0)
    with pytest.raises(ValueError, match=r"passages\[2\]\.acceleration: .*stops after 50.0 m"):
        s.read_passage(2)


def test_unknown_train_lookup_names_file(tmp_path):
    s = load_scenario(_setup(tmp_path))
    with pytest.raises(ValueError, match=r"campaign\.toml: train: 'tgv' is neither.*my_train.*en57"):
        s.train("tgv")
    with pytest.raises(ValueError, match=r"passage 3 does not exist: the file has 2 passage"):
        s.passage(3)


def test_sample_scenario_loads():
    from pathlib import Path

    f = Path(__file__).resolve().parents[1] / "sample_records" / "scenario.toml"
    if not f.is_file():
        pytest.skip("sample_records/scenario.toml not generated yet")
    s = load_scenario(f)
    assert s.n_passages == 2 and s.span == 15.0
    assert s.passage_train(1).n_axles == 16


# ------------------------------------------------------------------ [track]
TRACK_DOC = """
[track]
kind = "ballasted"
sleeper_spacing = 0.6
"""


def _with_track(table):
    return _edit(FULL, "[bridge]", textwrap.dedent(table) + "\n[bridge]")


def test_track_table_of_the_contract_parses(tmp_path):
    from oma.sim.track import LoadSpread

    s = load_scenario(_setup(tmp_path, _with_track(TRACK_DOC)))
    assert (s.track.kind, s.track.sleeper_spacing) == ("ballasted", 0.6)
    sp = s.track.load_spread()
    assert isinstance(sp, LoadSpread)
    # default: the rail pair on its elastic support, spread over the sleepers
    assert s.track.distribution == "rail" and sp.weights.sum() == pytest.approx(1.0)
    assert len(sp.weights) > 3 and sp.weights.argmax() == len(sp.weights) // 2
    assert s.load_distribution == s.track.description
    # the code's simplification on request
    en = load_scenario(_setup(tmp_path, _with_track(TRACK_DOC + 'distribution = "en1991"\n')))
    sp = en.track.load_spread()
    assert_allclose(sp.weights, [0.25, 0.5, 0.25]) and sp.weights.sum() == pytest.approx(1.0)
    assert "EN 1991-2" in en.track.description
    # no [track]: ballasted at 0.6 m, as the contract says
    d = load_scenario(_setup(tmp_path))
    assert d.track.kind == "ballasted" and d.track.sleeper_spacing == 0.6
    slab = load_scenario(_setup(tmp_path, _with_track(
        '[track]\nkind = "slab"\nrail_EI = 6.4e6\nfoundation_modulus = 1.0e8\n')))
    assert slab.track.load_spread().kind == "boef"
    assert "elastic foundation" in slab.track.description
    slab_default = load_scenario(_setup(tmp_path, _with_track('[track]\nkind = "slab"\n')))
    assert_allclose(slab_default.track.load_spread().weights, slab.track.load_spread().weights,
                    rtol=2e-2, atol=1e-3)  # the default rail is a UIC 60 (EI 6.4155e6)
    none = load_scenario(_setup(tmp_path, _with_track('[track]\nkind = "none"\n')))
    assert none.track.load_spread().n_points == 1
    bal = load_scenario(_setup(tmp_path, _with_track('[track]\nballast_depth = 0.35\n')))
    assert bal.track.load_spread().n_points == 15
    # the rail's own distribution over the sleepers (beam on an elastic foundation)
    rail = load_scenario(_setup(tmp_path, _with_track('[track]\ndistribution = "rail"\n')))
    assert rail.track.distribution == "rail" and rail.track.load_spread().kind == "boef"
    sp = rail.track.load_spread()
    # the sleepers are fixed on the deck, the first half a spacing after the support
    assert sp.sleepers == (0.6, pytest.approx(0.3))
    xs = sp.sleeper_x(15.0)
    assert_allclose(np.diff(xs), 0.6) and np.any(np.isclose(xs, 0.3))
    shares = sp.sleeper_shares([7.5, 7.8, 0.0], xs, 15.0)
    assert_allclose(shares.sum(axis=1), 1.0, atol=1e-6)
    # an axle over a sleeper: the rail on discrete supports gives 0.386 / 0.252 / 0.084
    # (the BOEF pressure times the spacing: 0.388 / 0.253 / 0.084)
    at = shares[0][np.argsort(np.abs(xs - 7.5))[:5]]
    assert_allclose(sorted(at, reverse=True)[:5], [0.386, 0.252, 0.252, 0.084, 0.084], atol=2e-3)
    # the approaches are softer (0.7 x the deck's modulus by default): an axle on the
    # abutment hands the deck more than half its load
    assert sp.rail[2] == pytest.approx(0.7 * sp.rail[1])
    assert 0.5 < shares[2][(xs > 0) & (xs < 15.0)].sum() < 0.7
    assert "sleepers 0.6 m apart, fixed on the deck" in rail.track.description
    moved = load_scenario(_setup(tmp_path, _with_track('[track]\nfirst_sleeper = 0.1\n')))
    assert moved.track.load_spread().sleepers == (0.6, pytest.approx(0.1))
    stiff = load_scenario(_setup(tmp_path, _with_track('[track]\napproach_modulus = 2.0e8\n')))
    assert stiff.track.load_spread().rail[2] == 2.0e8
    implied = load_scenario(_setup(tmp_path, _with_track('[track]\nfoundation_modulus = 1.4e8\n')))
    assert implied.track.distribution == "rail"
    assert_allclose(implied.track.load_spread().weights, rail.track.load_spread().weights)
    assert d.track.distribution == "rail"


@pytest.mark.parametrize("table, message", [
    ('[track]\nfirst_sleeper = 0.7\n', r"track\.first_sleeper: 0.7 m must be less than the sleeper"),
    ('[track]\nkind = "slab"\napproach_modulus = 1e8\n',
     r"track\.approach_modulus: approach_modulus belongs to a ballasted track"),
    ('[track]\ndistribution = "en1991"\nfirst_sleeper = 0.3\n',
     r"track\.first_sleeper: first_sleeper belongs to a ballasted track with distribution"),
    ('[track]\nkind = "ballast"\n', r"track\.kind: 'ballast' must be one of 'ballasted', 'slab', 'none'"),
    ('[track]\nsleeper_spacing = -0.6\n', r"track\.sleeper_spacing: -0.6 must be > 0 \(m\)"),
    ('[track]\nsleeper_spacing = 6.0\n', r"track\.sleeper_spacing: 6 m is implausible"),
    ('[track]\ndistribution = "en1991"\nrail_EI = 6.4e6\n',
     r"track\.rail_EI: rail_EI belongs to kind = \"slab\" or to a ballasted track with"),
    ('[track]\nkind = "none"\nfoundation_modulus = 1e8\n', r"track\.foundation_modulus: .*belongs"),
    ('[track]\ndistribution = "uniform"\n', r"track\.distribution: 'uniform' must be 'en1991'"),
    ('[track]\nkind = "slab"\ndistribution = "rail"\n', r"track\.distribution: distribution belongs"),
    ('[track]\ndistribution = "rail"\nballast_depth = 0.3\n', r"track\.ballast_depth: ballast_depth "
                                                              r"belongs to distribution"),
    ('[track]\nkind = "slab"\nfoundation_modulus = "soft"\n',
     r"track\.foundation_modulus: 'soft' must be a number \(N/m\^2\)"),
    ('[track]\nkind = "none"\nballast_depth = 0.3\n', r"track\.ballast_depth: ballast_depth belongs"),
    ('[track]\nspacing = 0.6\n', r"track: unknown key 'spacing'"),
])
def test_bad_track_names_file_and_field(tmp_path, table, message):
    with pytest.raises(ValueError, match=r"campaign\.toml: " + message):
        load_scenario(_setup(tmp_path, _with_track(table)))


def test_passage_model_spreads_the_loads_as_the_track_says(tmp_path):
    from oma.sim import BridgeModel

    s = load_scenario(_setup(tmp_path))
    b = BridgeModel.from_beam(15.0, 2e9, 12000.0, 0.02, decks=(("A", -1.4), ("B", 1.4)))
    m = s.passage_model(1, b)
    assert m.load_spread is not None and m.load_spread.kind == "boef"
    assert "sleepers" in m.description and m.meta["load_distribution"] == m.load_distribution
    assert m.speed == 53.0 and m.track_y == -1.4 and m.t_entry == 1.5
    assert s.passage_model(1, b, load_spread=None).load_spread is None
    none = load_scenario(_setup(tmp_path, _with_track('[track]\nkind = "none"\n')))
    assert "point loads" in none.passage_model(2, b).load_distribution


# ------------------------------------------------------------------ [bridge.continuous]
def _continuous(spans="[15.0, 18.0, 15.0]", extra=""):
    """FULL with its span replaced by a [bridge.continuous] table (``extra`` keys in [bridge])."""
    text = _edit(FULL, "[bridge]\nspan = 15.0\n", f"[bridge]\n{extra}")
    return _edit(text, "[[sensors]]", f"[bridge.continuous]\nspans = {spans}\n\n[[sensors]]")


def test_continuous_girder_parses_and_builds(tmp_path):
    text = _edit(_continuous(), "x = 7.5", "x = 40.0")  # a sensor on the third span
    s = load_scenario(_setup(tmp_path, text))
    assert s.bridge.continuous and s.bridge.spans == (15.0, 18.0, 15.0) and s.span == 48.0
    assert s.sensors["B1"].position[0] == 40.0
    with_beam = _edit(text, "[ambient]", "[bridge.beam]\nEI = 1e10\nm = 1e4\nzeta = 0.02\n\n[ambient]")
    s2 = load_scenario(_setup(tmp_path, with_beam))
    b = s2.bridge_model()
    assert b.continuous and b.spans == (15.0, 18.0, 15.0)
    assert b.shape([15.0, 33.0]).max() < 1e-3  # the intermediate supports
    assert load_scenario(_setup(tmp_path, _continuous(extra="span = 48.0\n"))).span == 48.0


@pytest.mark.parametrize("spans, extra, message", [
    ("[15.0]", "", r"bridge\.continuous\.spans: \[15\.0\] must be an array of at least two"),
    ("[15.0, -18.0]", "", r"bridge\.continuous\.spans\[2\]: -18.0 must be > 0 \(m\)"),
    ("[15.0, 18.0]", "span = 40.0\n", r"bridge\.span: span=40.0 m disagrees with the sum"),
    ("[15.0, 18.0]", "[[bridge.spans]]\nlength = 33.0\n[bridge.more]\n", None),
])
def test_bad_continuous_names_file_and_field(tmp_path, spans, extra, message):
    if message is None:  # [[bridge.spans]] and [bridge.continuous] together
        text = FULL.replace("[bridge]\nspan = 15.0\n", "[bridge]\n") + \
            f"\n[[bridge.spans]]\nlength = 33.0\n\n[bridge.continuous]\nspans = {spans}\n"
        message = r"bridge\.continuous: give either \[\[bridge\.spans\]\]"
    else:
        text = _continuous(spans, extra)
    with pytest.raises(ValueError, match=r"campaign\.toml: " + message):
        load_scenario(_setup(tmp_path, text))


def test_sensor_off_every_span_names_file_and_sensor(tmp_path):
    text = _edit(_continuous(), "x = 7.5", "x = 50.0")
    with pytest.raises(ValueError, match=r"campaign\.toml: sensors\[2\] \(B1\)\.x: sensor 'B1' at "
                                         r"x=50.0 m lies off every span"):
        load_scenario(_setup(tmp_path, text))


# ------------------------------------------------------------------ implausible inputs
@pytest.mark.parametrize("old, new, message", [
    ("speed = 53.0", "speed = 530.0", r"passages\[1\]\.speed: 530 m/s is above the limit of 150 m/s"),
    ("speed = 53.0", "speed = 0.0", r"passages\[1\]\.speed: 0.0 must be > 0"),
    ("t_entry = 1.5", "t_entry = 1.5\nacceleration = 9.0",
     r"passages\[1\]\.acceleration: 9 m/s\^2 is beyond the limit of \+-5 m/s\^2"),
    ("[ambient]", "[bridge.beam]\nEI = 1e10\nm = 1e4\nzeta = 0.02\nmax_frequency = 1e9\n\n[ambient]",
     r"bridge\.beam\.max_frequency: 1e\+09 Hz is above the limit of 500 Hz"),
])
def test_implausible_inputs_refused_with_the_limit(tmp_path, old, new, message):
    with pytest.raises(ValueError, match=r"campaign\.toml: " + message):
        load_scenario(_setup(tmp_path, _edit(FULL, old, new)))


# ------------------------------------------------------------------ read options of record tables
_BEAM_SCENARIO = """
[bridge]
span = 15.0
[bridge.beam]
EI = 2.0e9
m = 12000.0
zeta = 0.02

[[sensors]]
name = "A1"
x = 7.5

[[passages]]
file = "p1.txt"
speed = 20.0
t_entry = 0.5
train = "t"
{extra}

[trains.t]
[[trains.t.vehicles]]
model = "moving_force"
axle_positions = [0.0, -2.5]
axle_loads = [1e5, 1e5]
"""


def test_record_tables_take_the_read_options(tmp_path):
    # a logger export: no time column, decimal commas, semicolons
    x = 0.001 * np.sin(2 * np.pi * 5 * np.arange(0, 8.0, 1 / 256))
    (tmp_path / "p1.txt").write_text("A1\n" + "\n".join(f"{v:.6f}".replace(".", ",")
                                                        for v in x) + "\n")
    (tmp_path / "s.toml").write_text(_BEAM_SCENARIO.format(
        extra='fs = 256.0\ndecimal = ","\ntime_column = "none"'))
    s = load_scenario(tmp_path / "s.toml")
    rec = s.read_passage(1)
    assert rec.fs == 256.0 and rec.n_samples == x.size
    assert_allclose(rec.data[0], np.round(x, 6), atol=1e-9)
    bad = tmp_path / "bad.toml"
    bad.write_text(_BEAM_SCENARIO.format(extra="fill_gaps = -1"))
    with pytest.raises(ValueError, match=r"passages\[1\]\.fill_gaps"):
        load_scenario(bad)
