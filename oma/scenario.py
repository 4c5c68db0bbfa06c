"""The scenario file: what an engineer knows about a campaign, in one TOML file.

``load_scenario(path) -> Scenario`` parses the contract of SCENARIO.md: the bridge
(span or spans, mass per length, decks, optionally an analytical ``[bridge.beam]``),
the sensors, the ambient record, the passages, and explicit trains.  Paths are
relative to the file; units are SI.  Every bad input raises a ValueError that names
the file and the field (``campaign.toml: passages[2].t_entry=...``): a missing file,
an unknown train, a misspelt key, a sensor off the span, a direction other than
``x+`` / ``x-``; and, when records are read (:meth:`Scenario.read_passage`,
:meth:`Scenario.check_records`), a sensor absent from a record, an entry time outside
the record and a record too short for its train.

Defaults where SCENARIO.md is silent
------------------------------------
- ``decks`` default one deck ``"A"`` at ``y = 0``; a sensor without ``deck`` is on the
  first deck; a sensor without ``y`` takes its deck's ``y``; ``z`` defaults to 0 and
  ``direction`` to ``"z"``; ``units`` defaults to ``"m/s^2"``.
- A passage without ``track`` runs on the first deck's centreline; ``track = {deck}``
  takes that deck's ``y``; ``track = {y}`` alone takes the deck nearest that ``y``.
  ``direction`` defaults to ``"x+"``.  An optional ``acceleration`` (m/s^2, default 0)
  gives a constant acceleration from the entry (:class:`oma.sim.speed.SpeedProfile`).
- ``[[bridge.spans]]`` tables take ``length`` (m) and an optional ``name``; the bridge
  ``span`` is then their sum (a ``span`` given as well must agree).
- ``[bridge.beam]`` needs ``EI`` (N m^2), ``m`` (kg/m) and ``zeta``; ``max_frequency``
  (Hz) is optional.  Either ``[bridge.beam]`` or ``[ambient]`` must be given.
- ``[bridge.continuous] spans = [...]`` (m) makes one girder continuous over the
  intermediate supports (its modes live on the whole girder, sensors may sit on any
  span); ``span`` is then their sum (a ``span`` given as well must agree) and
  ``[[bridge.spans]]`` may not be given too.
- ``[track]`` (optional) says how the rails hand each axle load to the deck:
  ``kind = "ballasted"`` (default: EN 1991-2 6.3.6.2, 1/4 - 1/2 - 1/4 over three
  sleepers ``sleeper_spacing`` apart, default 0.6 m; an optional ``ballast_depth`` (m)
  adds the 4:1 spread through the ballast of 6.3.6.3), ``"slab"`` (rail on elastic
  pads: a beam on an elastic foundation, ``rail_EI`` default 6.4e6 N m^2 and
  ``foundation_modulus`` default 1e8 N/m^2, sampled at the rail supports every
  ``sleeper_spacing``) or ``"none"`` (point loads).  A ballasted track may instead
  take the rail's own distribution over the sleepers, ``distribution = "rail"``: the
  rail pair (``rail_EI``, default two UIC 60 rails, 1.28e7 N m^2) on the pads, sleepers
  and ballast (``foundation_modulus``, default 1.4e8 N/m^2) as a beam on an elastic
  foundation, its support pressure sampled at the sleepers (``distribution = "en1991"``,
  the default, is the rule of 6.3.6.2; giving ``rail_EI`` or ``foundation_modulus``
  with a ballasted track means ``"rail"``).  :meth:`Scenario.passage_model`
  spreads the loads so; :attr:`TrackSpec.description` says it in words.
- Speeds above 150 m/s and accelerations beyond +-5 m/s^2 are refused (no train runs so).
- Optional top-level ``title`` and ``description`` strings are kept.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, NamedTuple

import numpy as np

from .core import Sensor, SensorLayout
from .sim.limits import MAX_ACCELERATION, MAX_SPEED
from .sim.speed import SpeedProfile
from .sim.track import RAIL_EI_UIC60, LoadSpread, load_spread
from .sim.trains import CATALOGUE_NAMES, catalogue
from .sim.vehicles import Train, train_from_dict

__all__ = ["load_scenario", "Scenario", "BridgeSpec", "Deck", "Passage", "TrackSpec",
           "TRACK_KINDS"]

_TOP_KEYS = ("bridge", "sensors", "ambient", "passages", "trains", "track", "title",
             "description")
_BRIDGE_KEYS = ("span", "spans", "mass_per_length", "decks", "beam", "continuous", "name")
_CONTINUOUS_KEYS = ("spans",)
_TRACK_TABLE_KEYS = ("kind", "sleeper_spacing", "distribution", "rail_EI", "foundation_modulus",
                     "ballast_depth", "first_sleeper", "approach_modulus")
#: how a ballasted track spreads the loads when the file does not say: "rail", the rail pair as
#: a beam on the elastic support of pads, sleepers and ballast (what EN 1991-2 6.3.6.2
#: simplifies to a quarter, a half and a quarter on three sleepers: "en1991")
BALLASTED_DISTRIBUTION = "rail"
#: the rail pair of a ballasted track (two UIC 60 rails), N m^2
BALLASTED_RAIL_EI = 2 * RAIL_EI_UIC60
#: support modulus of the rail pair on pads, sleepers and ballast, N/m^2 (pads and ballast
#: in series, e.g. 3e8 and 1.2e8 N/m per sleeper 0.6 m apart)
BALLASTED_FOUNDATION_MODULUS = 1.4e8
#: support modulus of the rail pair on the approaches as a fraction of the deck's: ballast on
#: the embankment's subgrade is softer than ballast on a concrete deck (pads 3e8 and subgrade
#: 8e7 N/m per sleeper in series against pads and deck ballast 1.2e8 N/m)
APPROACH_MODULUS_RATIO = 0.7
#: the ``[track]`` kinds and the load spread each stands for
TRACK_KINDS = {"ballasted": "sleepers", "slab": "boef", "none": "none"}
#: default foundation modulus of the rail pads of a slab track, N/m^2
SLAB_FOUNDATION_MODULUS = 1.0e8
_BEAM_KEYS = ("EI", "m", "zeta", "max_frequency")
_BEAM_REQUIRED = ("EI", "m", "zeta")
_DECK_KEYS = ("name", "y")
_SPAN_KEYS = ("length", "name")
_SENSOR_KEYS = ("name", "x", "y", "z", "deck", "direction", "units", "sensitivity")
#: options of oma.io.read that a record table ([ambient], [[passages]]) may give for its file
RECORD_READ_KEYS = ("fs", "format", "time_column", "time_unit", "decimal", "delimiter",
                    "member", "variable", "dataset", "group", "fill_gaps", "resample",
                    "max_bytes")
_AMBIENT_KEYS = ("file",) + RECORD_READ_KEYS
_PASSAGE_KEYS = ("file", "speed", "t_entry", "direction", "track", "train",
                 "acceleration") + RECORD_READ_KEYS
_PASSAGE_REQUIRED = ("file", "speed", "t_entry", "train")
_TRACK_KEYS = ("deck", "y")


@dataclass(frozen=True)
class TrackSpec:
    """The ``[track]`` table: how the rails hand each axle load to the deck.

    Attributes
    ----------
    kind : {'ballasted', 'slab', 'none'}
    sleeper_spacing : float
        m (default 0.6); for 'slab' the spacing of the rail supports.
    rail_EI : float or None
        N m^2 ('slab'; default that of a UIC 60 rail, 6.4e6).
    foundation_modulus : float or None
        N/m^2 ('slab'; default 1e8).
    ballast_depth : float
        m ('ballasted'; 0: the 6.3.6.2 distribution over the sleepers only).
    distribution : {'en1991', 'rail'}
        'ballasted': the 1/4 - 1/2 - 1/4 rule of EN 1991-2 6.3.6.2, or the rail's own
        distribution over the sleepers (a beam on an elastic foundation).
    first_sleeper : float or None
        'rail' distribution: x of the first sleeper after the entry support, m (default
        half a spacing).  The sleepers are fixed on the deck: each takes the rail's share
        at its distance from the axle, so the load reaches the deck at the sleepers only.
    approach_modulus : float or None
        'rail' distribution: support modulus of the rail pair on the approaches, N/m^2
        (default 0.7 times the deck's: the embankment is softer than a concrete deck).
        The shares are the exact reactions of the rail on these discrete supports.
    """

    kind: str = "ballasted"
    sleeper_spacing: float = 0.6
    rail_EI: float | None = None
    foundation_modulus: float | None = None
    ballast_depth: float = 0.0
    distribution: str = BALLASTED_DISTRIBUTION
    first_sleeper: float | None = None
    approach_modulus: float | None = None

    def load_spread(self) -> LoadSpread:
        """The distribution of each axle load over the deck (:func:`oma.sim.load_spread`)."""
        if self.kind == "ballasted" and self.distribution == "rail":
            EI = self.rail_EI if self.rail_EI is not None else BALLASTED_RAIL_EI
            k = (self.foundation_modulus if self.foundation_modulus is not None
                 else BALLASTED_FOUNDATION_MODULUS)
            k_app = (self.approach_modulus if self.approach_modulus is not None
                     else APPROACH_MODULUS_RATIO * k)
            sp = load_spread("boef", self.sleeper_spacing, rail_EI=EI, foundation_modulus=k,
                             fixed_sleepers=True, first_sleeper=self.first_sleeper)
            beta = (k / (4 * EI)) ** 0.25
            first = sp.sleepers[1]
            return LoadSpread(sp.offsets, sp.weights, "boef",
                              f"each axle load spread by the rail over the sleepers "
                              f"{self.sleeper_spacing:g} m apart, fixed on the deck (the first "
                              f"{first:g} m after the support), the rail a beam on their elastic "
                              f"supports (rail EI {EI:.3g} N m^2, support modulus {k:.3g} N/m^2 "
                              f"on the deck, {k_app:.3g} N/m^2 on the approaches; characteristic "
                              f"length {1 / beta:.2f} m)", sleepers=sp.sleepers, rail=(EI, k, k_app))
        if self.kind == "slab":
            return load_spread("boef", self.sleeper_spacing,
                               rail_EI=self.rail_EI if self.rail_EI is not None else RAIL_EI_UIC60,
                               foundation_modulus=(self.foundation_modulus
                                                   if self.foundation_modulus is not None
                                                   else SLAB_FOUNDATION_MODULUS))
        if self.kind == "ballasted":
            return load_spread("sleepers", self.sleeper_spacing, ballast_depth=self.ballast_depth)
        return load_spread("none")

    @property
    def description(self) -> str:
        """The distribution in plain words, with the track kind."""
        return f"{self.kind} track: {self.load_spread().description}"


class Deck(NamedTuple):
    """A deck (track-carrying girder) of the bridge: its name and transverse position y (m)."""

    name: str
    y: float


@dataclass(frozen=True)
class BridgeSpec:
    """The ``[bridge]`` table.

    Attributes
    ----------
    span : float
        Total length, m (the sum of ``spans``).
    spans : tuple of float
        Span lengths, m, from the entry abutment (one entry for a single span).
    mass_per_length : float or None
        kg/m.
    decks : tuple of Deck
    beam : dict or None
        ``{'EI': N m^2, 'm': kg/m, 'zeta': -, 'max_frequency': Hz or None}``.
    span_names : tuple of str
    continuous : bool
        ``[bridge.continuous]``: one girder continuous over the intermediate supports
        (False: one span, or a chain of simply supported ``[[bridge.spans]]``).
    """

    span: float
    spans: tuple
    mass_per_length: float | None
    decks: tuple
    beam: dict | None = None
    span_names: tuple = ()
    continuous: bool = False

    def deck(self, name: str | None = None) -> Deck:
        """The deck named ``name`` (the first deck for None)."""
        if name is None:
            return self.decks[0]
        for d in self.decks:
            if d.name == name:
                return d
        raise ValueError(f"deck {name!r} is not a deck of the bridge; decks are "
                         f"{[d.name for d in self.decks]}")


@dataclass(frozen=True)
class Passage:
    """One ``[[passages]]`` entry (numbered from 1 in file order).

    Attributes
    ----------
    index : int
    file : Path
        Absolute path of the record.
    speed : float
        m/s at entry.
    t_entry : float
        s after the record's first sample at which the first axle is at the entry abutment.
    direction : {'x+', 'x-'}
    track_deck : str
    track_y : float
        m, where the wheels run.
    train_name : str
    acceleration : float
        m/s^2 (0: constant speed).
    """

    index: int
    file: Path
    speed: float
    t_entry: float
    direction: str
    track_deck: str
    track_y: float
    train_name: str
    acceleration: float = 0.0

    def speed_profile(self, *, allow_stop: bool = False) -> SpeedProfile:
        """The passage's :class:`~oma.sim.speed.SpeedProfile` (t in the record's time)."""
        return SpeedProfile(self.speed, self.acceleration, self.t_entry, allow_stop=allow_stop)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A parsed scenario file (see :func:`load_scenario`).

    Attributes
    ----------
    path : Path
        The scenario file (absolute).
    bridge : BridgeSpec
    sensors : oma.core.SensorLayout
        Positions (x, y, z) m, direction, units of the record values, deck.
    ambient : Path or None
        The ambient record (absolute), or None.
    passages : tuple of Passage
    trains : dict
        Name -> Train for the explicit ``[trains.NAME]`` tables.
    title, description : str
    track : TrackSpec
        The ``[track]`` table (default ballasted, sleepers 0.6 m apart).
    read_options : mapping
        Record file (absolute, as text) -> the :func:`oma.io.read` options its table gives
        (``fs``, ``time_column``, ``decimal``, ``member``, ... :data:`RECORD_READ_KEYS`).
    """

    path: Path
    bridge: BridgeSpec
    sensors: SensorLayout
    ambient: Path | None
    passages: tuple
    trains: dict
    title: str = ""
    description: str = ""
    _cache: dict = field(default_factory=dict, repr=False, compare=False)
    track: TrackSpec = field(default_factory=TrackSpec)
    read_options: Mapping = field(default_factory=dict)

    # ------------------------------------------------------------------ models
    @property
    def load_distribution(self) -> str:
        """How the baseline spreads each axle load (the ``[track]`` table), in plain words."""
        return self.track.description

    def bridge_model(self, modes=None, *, max_frequency: float | None = None):
        """The bridge of this scenario as an :class:`oma.sim.BridgeModel`.

        Parameters
        ----------
        modes : oma.ModalSet, optional
            Identified modes (shapes at the scenario's sensors); without them the
            analytical ``[bridge.beam]``.
        max_frequency : float, optional
            Hz; default ``[bridge.beam] max_frequency`` or the EN 1991-2 cut-off for a
            beam, every mode of ``modes``.

        Notes
        -----
        One span, a chain of simply supported ``[[bridge.spans]]``, or a girder
        continuous over the supports of ``[bridge.continuous]`` (modes along the whole
        girder, from the beam or interpolated from the identified shapes in the basis
        of the continuous girder's modes).
        """
        from .sim.bridge import BridgeModel

        spec = self.bridge
        decks = tuple((d.name, d.y) for d in spec.decks)
        spans = tuple(spec.spans) if len(spec.spans) > 1 else None
        cont = spec.continuous and spans is not None
        if modes is None:
            beam = spec.beam
            if beam is None:
                raise self._err("bridge", "no identified modes given and no [bridge.beam] table; "
                                          "add [bridge.beam] (EI, m, zeta) or an [ambient] record")
            try:
                return BridgeModel.from_beam(spec.span, beam["EI"], beam["m"], beam.get("zeta", 0.0),
                                             max_frequency=beam.get("max_frequency") or max_frequency,
                                             decks=decks, spans=spans, continuous=cont)
            except ValueError as exc:
                raise self._err("bridge.beam", str(exc)) from None
        try:
            return BridgeModel.from_modal_set(modes, spec.span, mass_per_length=spec.mass_per_length,
                                              max_frequency=max_frequency, decks=decks, spans=spans,
                                              continuous=cont)
        except ValueError as exc:
            raise self._err("bridge", str(exc)) from None

    def passage_model(self, i: int, bridge, *, vehicle_model: str = "moving_force",
                      load_spread="track"):
        """The :class:`oma.sim.PassageModel` of passage ``i`` (1-based) on ``bridge``.

        Parameters
        ----------
        i : int
        bridge : oma.sim.BridgeModel
            E.g. :meth:`bridge_model`.
        vehicle_model : {'moving_force', 'full'}
            The baseline keeps the static axle loads ('moving_force').
        load_spread : 'track', None or a LoadSpread
            Default: the ``[track]`` table's distribution (EN 1991-2 over the sleepers
            when the file has none); None for point loads.

        Returns
        -------
        PassageModel
            Its :attr:`~oma.sim.PassageModel.description` and ``meta['load_distribution']``
            say how the loads were spread.
        """
        from .sim.model import PassageModel

        p = self.passage(i)
        train = self.train(p.train_name)
        speed = p.speed if not p.acceleration else p.speed_profile()
        spread = self.track.load_spread() if (isinstance(load_spread, str)
                                              and load_spread == "track") else load_spread
        model = PassageModel(bridge, train, speed, direction=p.direction, t_entry=p.t_entry,
                             track_y=p.track_y, vehicle_model=vehicle_model, load_spread=spread,
                             meta={"passage": p.index, "file": str(p.file),
                                   "scenario": str(self.path)})
        model.meta["load_distribution"] = model.load_distribution
        return model

    # ------------------------------------------------------------------ lookup
    @property
    def span(self) -> float:
        return self.bridge.span

    @property
    def n_passages(self) -> int:
        return len(self.passages)

    @property
    def sensor_names(self) -> list:
        return self.sensors.names

    def _err(self, where: str, message: str) -> ValueError:
        return ValueError(f"{self.path}: {where}: {message}")

    def train(self, name: str) -> Train:
        """The train ``name``: an explicit ``[trains.NAME]`` table first, then the catalogue."""
        if name in self.trains:
            return self.trains[name]
        try:
            return catalogue(name)
        except ValueError:
            raise self._err(
                "train", f"{name!r} is neither a [trains.{name}] table of this file "
                         f"({', '.join(self.trains) or 'none'}) nor a catalogue train "
                         f"({', '.join(CATALOGUE_NAMES)}); fix the name or add the table") from None

    def passage(self, i: int) -> Passage:
        """Passage ``i`` (1-based, as ``--passage i``)."""
        n = len(self.passages)
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 1 <= int(i) <= n:
            raise self._err("passages", f"passage {i!r} does not exist: the file has {n} "
                                        f"passage(s), numbered 1..{n}")
        return self.passages[int(i) - 1]

    def passage_train(self, i: int) -> Train:
        """The Train of passage ``i``."""
        return self.train(self.passage(i).train_name)

    # ------------------------------------------------------------------ records
    def _read(self, file: Path, where: str):
        key = str(file)
        if key in self._cache:
            return self._cache[key]
        from .io import ReadError, read

        units = {s.name: s.units for s in self.sensors if s.units}
        options = dict(self.read_options.get(key, {}))
        try:
            rec = read(file, units=units, **options)
        except ReadError as exc:
            if "not in the file" not in str(exc):
                raise
            rec = read(file, **options)  # to name the missing sensors
        missing = [s for s in self.sensor_names if s not in rec.channels]
        if missing:
            raise self._err(where, f"record {file} has no channel for sensor(s) {missing} of "
                                   f"[[sensors]]; its channels are {list(rec.channels)}; rename the "
                                   f"columns or the sensors")
        rec = rec.select(channels=self.sensor_names).with_layout(self.sensors)
        self._cache[key] = rec
        return rec

    def read_ambient(self):
        """The ambient record (sensor channels in ``[[sensors]]`` order, SI units, positions set)."""
        if self.ambient is None:
            raise self._err("ambient", "the file has no [ambient] table with a record file; add "
                                       "[ambient] file = \"...\"")
        return self._read(self.ambient, "ambient.file")

    def read_passage(self, i: int):
        """The record of passage ``i`` (1-based), checked against the passage and its train.

        Raises
        ------
        ValueError
            For a sensor absent from the record, ``t_entry`` outside the record, or a record
            shorter than ``t_entry`` + the time the train takes to cross the span and leave it.
        """
        p = self.passage(i)
        where = f"passages[{p.index}]"
        rec = self._read(p.file, f"{where}.file")
        self._check_timing(p, rec.duration, where)
        return rec

    def check_records(self) -> "Scenario":
        """Read every record and check it (sensors present, entry time, duration); return self."""
        if self.ambient is not None:
            self.read_ambient()
        for p in self.passages:
            self.read_passage(p.index)
        return self

    def _check_timing(self, p: Passage, duration: float, where: str) -> None:
        if not 0.0 <= p.t_entry < duration:
            raise self._err(f"{where}.t_entry", f"t_entry={p.t_entry} s lies outside its record "
                                                f"{p.file.name} (0 to {duration:.4g} s); give the time "
                                                f"after the record's first sample at which the first "
                                                f"axle is at the entry abutment")
        train = self.train(p.train_name)
        distance = self.span + train.length
        prof = p.speed_profile()
        try:
            prof.check_clears(distance, what=f"the train of passage {p.index}")
        except ValueError as exc:
            raise self._err(f"{where}.acceleration", str(exc)) from None
        t_leave = float(prof.time_at(distance))
        if duration < t_leave:
            raise self._err(f"{where}.file",
                            f"record {p.file.name} lasts {duration:.4g} s but the train {p.train_name!r} "
                            f"({train.length:.1f} m of axles) needs until t = {t_leave:.4g} s (t_entry "
                            f"{p.t_entry} s + (span {self.span} m + {train.length:.1f} m) / {p.speed} m/s) "
                            f"to leave the span; check speed, t_entry and train, or give a longer record")


# ---------------------------------------------------------------------------- parsing

class _Ctx:
    def __init__(self, path: Path):
        self.path = path

    def err(self, where: str, message: str) -> ValueError:
        return ValueError(f"{self.path}: {where}: {message}")

    def keys(self, table: Mapping, allowed, where: str, *, required=()) -> None:
        if not isinstance(table, Mapping):
            raise self.err(where, f"must be a table, got {type(table).__name__} {table!r}")
        for k in table:
            if k not in allowed:
                raise self.err(where, f"unknown key {k!r}; allowed keys are {', '.join(allowed)}")
        for k in required:
            if k not in table:
                raise self.err(where, f"missing key {k!r} (required: {', '.join(required)})")

    def num(self, value, where: str, *, unit: str, positive=False, nonneg=False) -> float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise self.err(where, f"{value!r} must be a number ({unit})")
        v = float(value)
        if not math.isfinite(v):
            raise self.err(where, f"{value!r} must be finite ({unit})")
        if positive and v <= 0:
            raise self.err(where, f"{v!r} must be > 0 ({unit})")
        if nonneg and v < 0:
            raise self.err(where, f"{v!r} must be >= 0 ({unit})")
        return v

    def text(self, value, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.err(where, f"{value!r} must be a non-empty string")
        return value.strip()

    def file(self, value, where: str) -> Path:
        name = self.text(value, where)
        p = Path(name)
        if not p.is_absolute():
            p = self.path.parent / p
        p = p.resolve()
        if not p.is_file():
            raise self.err(where, f"file {name!r} not found (looked for {p}); paths are relative "
                                  f"to the scenario file")
        return p


def _parse_bridge(c: _Ctx, b) -> BridgeSpec:
    if b is None:
        raise c.err("bridge", "the [bridge] table is missing; give at least span = ... (m)")
    c.keys(b, _BRIDGE_KEYS, "bridge")
    spans, names = [], []
    if "spans" in b:
        lst = b["spans"]
        if not isinstance(lst, list) or not lst:
            raise c.err("bridge.spans", "must be a non-empty array of [[bridge.spans]] tables")
        for i, t in enumerate(lst, 1):
            w = f"bridge.spans[{i}]"
            c.keys(t, _SPAN_KEYS, w, required=("length",))
            spans.append(c.num(t["length"], f"{w}.length", unit="m", positive=True))
            names.append(str(t.get("name", f"span{i}")))
    if "span" in b:
        span = c.num(b["span"], "bridge.span", unit="m", positive=True)
        if spans and abs(span - sum(spans)) > 1e-6 * span:
            raise c.err("bridge.span", f"span={span} m disagrees with the sum of [[bridge.spans]] "
                                       f"lengths {sum(spans)} m; give one of them")
        if not spans:
            spans, names = [span], ["span1"]
    elif not spans and "continuous" not in b:
        raise c.err("bridge", "missing key 'span' (m), or [[bridge.spans]] tables with 'length', "
                              "or [bridge.continuous] spans = [...]")
    continuous = False
    if "continuous" in b:
        t = b["continuous"]
        c.keys(t, _CONTINUOUS_KEYS, "bridge.continuous", required=("spans",))
        if "spans" in b:
            raise c.err("bridge.continuous", "give either [[bridge.spans]] (simply supported spans) "
                                             "or [bridge.continuous] spans (one continuous girder), "
                                             "not both")
        lst = t["spans"]
        if not isinstance(lst, list) or len(lst) < 2:
            raise c.err("bridge.continuous.spans", f"{lst!r} must be an array of at least two span "
                                                   "lengths (m), e.g. [15.0, 18.0, 15.0]")
        cspans = [c.num(v, f"bridge.continuous.spans[{i}]", unit="m", positive=True)
                  for i, v in enumerate(lst, 1)]
        if "span" in b and abs(b["span"] - sum(cspans)) > 1e-6 * sum(cspans):
            raise c.err("bridge.span", f"span={b['span']} m disagrees with the sum of "
                                       f"[bridge.continuous] spans {sum(cspans):g} m; give one of them")
        spans, names, continuous = cspans, [f"span{i}" for i in range(1, len(cspans) + 1)], True
    span = float(sum(spans))
    mpl = None
    if "mass_per_length" in b:
        mpl = c.num(b["mass_per_length"], "bridge.mass_per_length", unit="kg/m", positive=True)
    decks = []
    if "decks" in b:
        lst = b["decks"]
        if not isinstance(lst, list) or not lst:
            raise c.err("bridge.decks", "must be a non-empty array of {name = ..., y = ...}")
        for i, d in enumerate(lst, 1):
            w = f"bridge.decks[{i}]"
            c.keys(d, _DECK_KEYS, w, required=("name",))
            decks.append(Deck(c.text(d["name"], f"{w}.name"),
                              c.num(d.get("y", 0.0), f"{w}.y", unit="m")))
        dn = [d.name for d in decks]
        dup = sorted({n for n in dn if dn.count(n) > 1})
        if dup:
            raise c.err("bridge.decks", f"deck name(s) {dup} given more than once")
    else:
        decks = [Deck("A", 0.0)]
    beam = None
    if "beam" in b:
        t = b["beam"]
        c.keys(t, _BEAM_KEYS, "bridge.beam", required=_BEAM_REQUIRED)
        beam = {"EI": c.num(t["EI"], "bridge.beam.EI", unit="N m^2", positive=True),
                "m": c.num(t["m"], "bridge.beam.m", unit="kg/m", positive=True),
                "zeta": c.num(t["zeta"], "bridge.beam.zeta", unit="damping ratio", nonneg=True),
                "max_frequency": None}
        if beam["zeta"] >= 1:
            raise c.err("bridge.beam.zeta", f"{beam['zeta']} must be a damping ratio < 1 (0.02 is 2 %)")
        if "max_frequency" in t:
            beam["max_frequency"] = c.num(t["max_frequency"], "bridge.beam.max_frequency", unit="Hz",
                                          positive=True)
            from .sim.limits import MAX_FREQUENCY

            if beam["max_frequency"] > MAX_FREQUENCY:
                raise c.err("bridge.beam.max_frequency",
                            f"{beam['max_frequency']:g} Hz is above the limit of {MAX_FREQUENCY:g} Hz "
                            "of a train-bridge model (EN 1991-2 keeps max(30 Hz, 1.5 f1, f3)); give a "
                            "lower max_frequency or leave it out")
    return BridgeSpec(span, tuple(spans), mpl, tuple(decks), beam, tuple(names), continuous)


def _parse_track(c: _Ctx, t) -> TrackSpec:
    if t is None:
        return TrackSpec()
    c.keys(t, _TRACK_TABLE_KEYS, "track")
    kind = t.get("kind", "ballasted")
    if kind not in TRACK_KINDS:
        raise c.err("track.kind", f"{kind!r} must be one of {', '.join(map(repr, TRACK_KINDS))} "
                                  "(ballasted: EN 1991-2 over the sleepers; slab: rail on elastic "
                                  "pads; none: point loads)")
    spacing = 0.6
    if "sleeper_spacing" in t:
        spacing = c.num(t["sleeper_spacing"], "track.sleeper_spacing", unit="m", positive=True)
        if spacing > 2.0:
            raise c.err("track.sleeper_spacing", f"{spacing:g} m is implausible: sleepers lie "
                                                 "0.5-0.75 m apart (limit 2 m); give it in m")
    distribution = t.get("distribution")
    if distribution is not None:
        if kind != "ballasted":
            raise c.err("track.distribution", f"distribution belongs to kind = \"ballasted\"; kind = "
                                              f"{kind!r} has its own: remove it")
        if distribution not in ("en1991", "rail"):
            raise c.err("track.distribution", f"{distribution!r} must be 'en1991' (1/4 - 1/2 - 1/4 "
                                              "over three sleepers) or 'rail' (the rail's own "
                                              "distribution over the sleepers)")
    out = {}
    for key, unit in (("rail_EI", "N m^2"), ("foundation_modulus", "N/m^2")):
        if key in t:
            if kind == "none" or (kind == "ballasted" and distribution == "en1991"):
                raise c.err(f"track.{key}", f"{key} belongs to kind = \"slab\" or to a ballasted "
                                            f"track with distribution = \"rail\"; kind = {kind!r}"
                                            + (" with distribution = \"en1991\"" if distribution
                                               else "") + " does not use it: remove it")
            out[key] = c.num(t[key], f"track.{key}", unit=unit, positive=True)
    if kind == "ballasted" and distribution is None:
        # rail_EI / foundation_modulus belong to the rail distribution, a ballast depth to
        # the code's rule: either one, given alone, says which is meant
        distribution = ("rail" if out else "en1991" if "ballast_depth" in t
                        else BALLASTED_DISTRIBUTION)
    depth = 0.0
    if "ballast_depth" in t:
        if kind == "ballasted" and distribution == "rail":
            raise c.err("track.ballast_depth", "ballast_depth belongs to distribution = \"en1991\" "
                                               "(the 4:1 spread of 6.3.6.3); the rail distribution "
                                               "has its own foundation_modulus: remove one of them")
        if kind != "ballasted":
            raise c.err("track.ballast_depth", f"ballast_depth belongs to kind = \"ballasted\"; "
                                               f"kind = {kind!r} has no ballast: remove it")
        depth = c.num(t["ballast_depth"], "track.ballast_depth", unit="m", nonneg=True)
        if depth > 2.0:
            raise c.err("track.ballast_depth", f"{depth:g} m is implausible (limit 2 m); give it in m")
    for key in ("approach_modulus", "first_sleeper"):   # keys of the rail on fixed sleepers
        if key in t and not (kind == "ballasted" and distribution == "rail"):
            raise c.err(f"track.{key}", f"{key} belongs to a ballasted track with distribution = "
                                        f"\"rail\" (sleepers fixed on the deck); kind = {kind!r}"
                                        + (f" with distribution = {distribution!r}"
                                           if kind == "ballasted" else "")
                                        + " does not use it: remove it")
    if "approach_modulus" in t:
        out["approach_modulus"] = c.num(t["approach_modulus"], "track.approach_modulus",
                                        unit="N/m^2", positive=True)
    first = None
    if "first_sleeper" in t:
        first = c.num(t["first_sleeper"], "track.first_sleeper", unit="m", nonneg=True)
        if not first < spacing:
            raise c.err("track.first_sleeper", f"{first:g} m must be less than the sleeper "
                                               f"spacing ({spacing:g} m): the first sleeper lies "
                                               "within one spacing of the entry support")
    spec = TrackSpec(kind, spacing, out.get("rail_EI"), out.get("foundation_modulus"), depth,
                     distribution if kind == "ballasted" else BALLASTED_DISTRIBUTION, first,
                     out.get("approach_modulus"))
    try:
        spec.load_spread()
    except ValueError as exc:
        raise c.err("track", str(exc)) from None
    return spec


def _parse_sensors(c: _Ctx, lst, bridge: BridgeSpec) -> SensorLayout:
    if lst is None:
        raise c.err("sensors", "no [[sensors]] given; list at least one sensor (name, x)")
    if not isinstance(lst, list) or not lst:
        raise c.err("sensors", "must be an array of [[sensors]] tables")
    sensors, seen = [], set()
    for i, s in enumerate(lst, 1):
        w = f"sensors[{i}]"
        c.keys(s, _SENSOR_KEYS, w, required=("name", "x"))
        name = c.text(s["name"], f"{w}.name")
        w = f"sensors[{i}] ({name})"
        if name in seen:
            raise c.err(f"{w}.name", f"sensor {name!r} is listed twice; names must be unique")
        seen.add(name)
        x = c.num(s["x"], f"{w}.x", unit="m")
        if not 0.0 <= x <= bridge.span:
            if len(bridge.spans) == 1:
                raise c.err(f"{w}.x", f"x={x} m lies outside the span [0, {bridge.span}] m; x runs "
                                      f"from the entry abutment")
            raise c.err(f"{w}.x", f"sensor {name!r} at x={x} m lies off every span: the "
                                  f"{len(bridge.spans)} spans cover [0, {bridge.span:g}] m; x runs "
                                  f"from the entry abutment")
        deck_name = s.get("deck")
        try:
            deck = bridge.deck(None if deck_name is None else c.text(deck_name, f"{w}.deck"))
        except ValueError as exc:
            raise c.err(f"{w}.deck", str(exc)) from None
        y = c.num(s["y"], f"{w}.y", unit="m") if "y" in s else deck.y
        z = c.num(s["z"], f"{w}.z", unit="m") if "z" in s else 0.0
        direction = s.get("direction", "z")
        if direction not in ("x", "y", "z"):
            raise c.err(f"{w}.direction", f"{direction!r} must be 'x', 'y' or 'z'")
        units = c.text(s["units"], f"{w}.units") if "units" in s else "m/s^2"
        _check_unit(c, units, s.get("sensitivity"), f"{w}.units")
        sensors.append(Sensor(name, np.array([x, y, z]), direction, units, s.get("sensitivity"),
                              deck.name))
    return SensorLayout(tuple(sensors))


def _check_unit(c: _Ctx, units: str, sensitivity, where: str) -> None:
    from .core.units import to_si

    try:  # the spellings oma.io accepts in files
        from .io._build import unit_alias
    except ImportError:  # pragma: no cover
        def unit_alias(u):
            return u
    try:
        to_si(np.zeros(1), unit_alias(units), sensitivity)
    except ValueError as exc:
        raise c.err(where, f"{units!r}: {exc}") from None


def _parse_passages(c: _Ctx, lst, bridge: BridgeSpec) -> tuple:
    if lst is None:
        return ()
    if not isinstance(lst, list):
        raise c.err("passages", "must be an array of [[passages]] tables")
    out = []
    for i, p in enumerate(lst, 1):
        w = f"passages[{i}]"
        c.keys(p, _PASSAGE_KEYS, w, required=_PASSAGE_REQUIRED)
        f = c.file(p["file"], f"{w}.file")
        speed = c.num(p["speed"], f"{w}.speed", unit="m/s", positive=True)
        if speed > MAX_SPEED:
            raise c.err(f"{w}.speed", f"{speed:g} m/s is above the limit of {MAX_SPEED:g} m/s "
                                      f"({3.6 * MAX_SPEED:.0f} km/h): no train runs that fast; give "
                                      "the speed in m/s (km/h / 3.6)")
        t_entry = c.num(p["t_entry"], f"{w}.t_entry", unit="s")
        if t_entry < 0:
            raise c.err(f"{w}.t_entry", f"t_entry={t_entry} s lies outside its record (before the "
                                        f"first sample); give the time after the first sample")
        direction = p.get("direction", "x+")
        if direction not in ("x+", "x-"):
            raise c.err(f"{w}.direction", f"{direction!r} must be 'x+' (entering at x = 0) or 'x-' "
                                          f"(entering at x = span)")
        track = p.get("track", {})
        c.keys(track, _TRACK_KEYS, f"{w}.track")
        if "deck" in track:
            try:
                deck = bridge.deck(c.text(track["deck"], f"{w}.track.deck"))
            except ValueError as exc:
                raise c.err(f"{w}.track.deck", str(exc)) from None
            y = c.num(track["y"], f"{w}.track.y", unit="m") if "y" in track else deck.y
        elif "y" in track:
            y = c.num(track["y"], f"{w}.track.y", unit="m")
            deck = min(bridge.decks, key=lambda d: abs(d.y - y))
        else:
            deck = bridge.decks[0]
            y = deck.y
        train = c.text(p["train"], f"{w}.train")
        acc = c.num(p.get("acceleration", 0.0), f"{w}.acceleration", unit="m/s^2")
        if abs(acc) > MAX_ACCELERATION:
            raise c.err(f"{w}.acceleration", f"{acc:g} m/s^2 is beyond the limit of "
                                             f"+-{MAX_ACCELERATION:g} m/s^2 (trains brake at about "
                                             "1-2.5 m/s^2); give it in m/s^2")
        out.append(Passage(i, f, speed, t_entry, direction, deck.name, y, train, acc))
    return tuple(out)


def _read_options(c: _Ctx, table, where: str) -> dict:
    """The :func:`oma.io.read` options a record table gives for its file, checked by type."""
    out = {}
    for key in RECORD_READ_KEYS:
        if key not in table:
            continue
        v = table[key]
        if key == "fs":
            v = c.num(v, f"{where}.fs", unit="Hz", positive=True)
        elif key == "fill_gaps":
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise c.err(f"{where}.fill_gaps", f"{v!r} must be a whole number of samples >= 0")
        elif key == "resample":
            if not isinstance(v, bool):
                raise c.err(f"{where}.resample", f"{v!r} must be true or false")
        elif key == "time_column":
            if isinstance(v, bool) or not isinstance(v, (int, str)):
                raise c.err(f"{where}.time_column", f"{v!r} must be a column name, a 0-based "
                                                    "index, or \"none\"")
        elif not isinstance(v, (str, int)) or isinstance(v, bool):
            raise c.err(f"{where}.{key}", f"{v!r} must be a string")
        out[key] = v
    return out


def _parse_trains(c: _Ctx, tables) -> dict:
    if tables is None:
        return {}
    if not isinstance(tables, Mapping):
        raise c.err("trains", "must be [trains.NAME] tables")
    out = {}
    for name, t in tables.items():
        try:
            out[name] = train_from_dict(name, t)
        except ValueError as exc:
            raise c.err(f"trains.{name}", str(exc)) from None
    return out


def load_scenario(path, *, check_records: bool = False) -> Scenario:
    """Parse a scenario TOML file (SCENARIO.md).

    Parameters
    ----------
    path : str or path-like
    check_records : bool, optional
        Also read every record now and check it (sensor channels present, entry times
        inside the records, records long enough for their trains).  Otherwise these
        checks run when a record is read.

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        Naming the file and the field, for every bad input (see the module docstring).
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise ValueError(f"{p}: scenario file not found; check the path")
    p = p.resolve()
    c = _Ctx(p)
    try:
        with p.open("rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not valid TOML ({exc}); fix the syntax") from None
    for k in doc:
        if k not in _TOP_KEYS:
            raise c.err(k, f"unknown top-level table or key {k!r}; allowed are {', '.join(_TOP_KEYS)}")
    bridge = _parse_bridge(c, doc.get("bridge"))
    sensors = _parse_sensors(c, doc.get("sensors"), bridge)
    ambient = None
    read_options = {}
    if "ambient" in doc:
        c.keys(doc["ambient"], _AMBIENT_KEYS, "ambient", required=("file",))
        ambient = c.file(doc["ambient"]["file"], "ambient.file")
        read_options[str(ambient)] = _read_options(c, doc["ambient"], "ambient")
    if ambient is None and bridge.beam is None:
        raise c.err("ambient", "give an [ambient] record to identify the modes from, or an "
                               "analytical [bridge.beam] (EI, m, zeta)")
    trains = _parse_trains(c, doc.get("trains"))
    passages = _parse_passages(c, doc.get("passages"), bridge)
    for ps, table in zip(passages, doc.get("passages") or []):
        read_options[str(ps.file)] = _read_options(c, table, f"passages[{ps.index}]")
    track = _parse_track(c, doc.get("track"))
    scen = Scenario(p, bridge, sensors, ambient, passages, trains,
                    str(doc.get("title", "")), str(doc.get("description", "")), track=track,
                    read_options=read_options)
    for ps in passages:
        if ps.train_name not in trains and ps.train_name.lower().replace("-", "_") not in CATALOGUE_NAMES:
            raise c.err(f"passages[{ps.index}].train",
                        f"{ps.train_name!r} is neither a [trains.{ps.train_name}] table of this file "
                        f"({', '.join(trains) or 'none'}) nor a catalogue train "
                        f"({', '.join(CATALOGUE_NAMES)}); fix the name or add the table")
    if check_records:
        scen.check_records()
    return scen
