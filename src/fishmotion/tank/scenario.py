"""Tank scenarios: TOML files validated by pydantic, every error one line naming the offending entry.

A scenario gives the tank's size, an optional sea bed (flat, Gaussian mounds or a grid of heights), obstacles
(boxes, spheres, upright cylinders), groups of fish (placed at random clear of everything, or at given positions),
behaviour parameters and the run's defaults. Unknown keys, wrong types and impossible values are rejected;
a fish placed inside an obstacle, under the sea bed, outside the water or into another fish is rejected too.

Shipped scenarios live in ``fishmotion/data/scenarios`` and are found by name (``paper-fig13``).
"""

from __future__ import annotations

import datetime
import json
import math
import tomllib
import warnings
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import FishmotionError, FishmotionNote, option, printable, read_user_text
from ..simulation import check_run, is_whole, run_problem
from ..species import get_species, species_names
from .sense import MAX_CELLS
from .world import Obstacle, Seabed, World, grid_seabed, mound_seabed

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Num = Annotated[float, Field(allow_inf_nan=False)]
# lengths, heights and places are at most 10 km: squares and volumes of 1e155 m overflowed to a traceback or
# spilled NumPy's overflow warnings (large-100k's tank is 30 m long)
MAX_LENGTH_M = 10_000.0
Length = Annotated[float, Field(gt=0, le=MAX_LENGTH_M, allow_inf_nan=False)]
Height = Annotated[float, Field(ge=0, le=MAX_LENGTH_M, allow_inf_nan=False)]
Place = Annotated[float, Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)]
# Brain.setup makes an array of decision batches ~10 per second of the interval: fish decide a few times a second,
# and a minute keeps that array small where 1e9 s asked for 74 GiB
MAX_DECISION_INTERVAL_S = 60.0
# mound_seabed rasterises the bed at its resolution over the whole floor: 10 M heights are 80 MB (large-100k's bed
# has 13,741); a finer grid or a larger floor is refused before it is allocated
MAX_BED_HEIGHTS = 10_000_000
# the lookup grids over the tank (sense.grid_cell_size, world.near_grid) keep to MAX_CELLS cells by its volume,
# but an axis thinner than a cell still gets one cell across: a long flat tank gets many more. Up to 4× that
# (an int64 per cell, refilled every step: 128 MB) for the cells' rounding up on thin axes
MAX_GRID_CELLS = 4 * MAX_CELLS


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class TankModel(_Model):
    size: tuple[Length, Length, Length]


class MoundModel(_Model):
    center: tuple[Place, Place]  # x, z metres
    radius: Length
    height: Length


# the sea bed kinds that use each key (build_world): "grid" takes its heights as they are
SEABED_KEYS = {"base": ("flat", "mounds"), "mounds": ("mounds",), "heights": ("grid",), "resolution": ("mounds",)}


class SeabedModel(_Model):
    kind: Literal["flat", "mounds", "grid"] = "mounds"
    base: Height = 0.0  # m above the tank floor
    mounds: list[MoundModel] = []
    heights: list[list[Height]] | None = None  # grid (nx, nz) over the whole floor, for kind = "grid"
    resolution: Length = 0.05  # m, grid spacing mounds are rasterised at

    @model_validator(mode="after")
    def _check(self):
        for key, kinds in SEABED_KEYS.items():  # a key the kind ignores would be dropped without a word
            if key in self.model_fields_set and self.kind not in kinds:
                raise ValueError(f"{key}: not used by kind = \"{self.kind}\" (only by kind = "
                                 + " or ".join(f'"{k}"' for k in kinds) + ")")
        for i, m in enumerate(self.mounds if self.kind == "mounds" else ()):
            # narrower, it falls between the grid's heights and is lost (or, 1e-300 m wide, makes them NaN)
            if m.radius < self.resolution:
                raise ValueError(f"mounds[{i}].radius: {m.radius:g} m is narrower than the bed's resolution "
                                 f"({self.resolution:g} m) and would not show; give a wider mound or a finer "
                                 "resolution")
        if self.kind == "grid":
            if not self.heights or len(self.heights) < 2 or len({len(r) for r in self.heights}) != 1 \
                    or len(self.heights[0]) < 2:
                raise ValueError("heights: a grid of at least 2 × 2 heights, rows of equal length, is needed")
        return self


class ObstacleModel(_Model):
    shape: Literal["box", "sphere", "cylinder"]
    center: tuple[Place, Place, Place]
    size: tuple[Length, Length, Length] | None = None  # box edge lengths
    radius: Length | None = None  # sphere, cylinder
    height: Length | None = None  # cylinder

    @model_validator(mode="after")
    def _check(self):
        need = {"box": ("size",), "sphere": ("radius",), "cylinder": ("radius", "height")}[self.shape]
        for key in need:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: required for a {self.shape}")
        for key in ("size", "radius", "height"):
            if key not in need and getattr(self, key) is not None:
                raise ValueError(f"{key}: not used by a {self.shape}")
        return self


class FishModel(_Model):
    species: str = "rainbow-trout"
    count: Annotated[int, Field(ge=0)] = 0
    # the body frames' origins (the straight bodies' head tips), metres; count is then their number
    positions: list[tuple[Place, Place, Place]] | None = None
    # with positions; left turn positive from +X_w (a turn either way at most: 1e300° was taken)
    headings_deg: list[Annotated[float, Field(ge=-360, le=360, allow_inf_nan=False)]] | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.species not in species_names():
            raise ValueError(f"species: unknown species {self.species!r}; choose one of: {', '.join(species_names())}")
        if self.positions is not None and not self.positions:
            raise ValueError("positions: empty (leave it out to place `count` fish at random)")
        if self.positions is not None:
            if self.count not in (0, len(self.positions)):
                raise ValueError("count: must match the number of positions (or be left out)")
            self.count = len(self.positions)
            if self.headings_deg is not None and len(self.headings_deg) != len(self.positions):
                raise ValueError("headings_deg: one per position")
        elif self.headings_deg is not None:
            raise ValueError("headings_deg: only with positions")
        return self


class BehaviourModel(_Model):
    """How fish sense and decide. Lengths in body lengths (L) where the name ends in ``_lengths``."""

    # each fish senses and decides this often (staggered)
    decision_interval_s: Annotated[Pos, Field(le=MAX_DECISION_INTERVAL_S)] = 0.05
    # generous tops: a sweep gathers the neighbours within reach of its path and horizon, so where these grow
    # without bound every sweep visits the whole tank (fish_clearance_lengths = 1e9 made a 10k tank ~100×
    # slower); the world's clearances only make fewer paths free, clearance_lengths topped as the fish's for
    # symmetry, clearance_m not at all
    look_ahead_lengths: Annotated[Pos, Field(le=100)] = 1.5  # look-ahead = this·L + look_ahead_s·speed
    look_ahead_s: Annotated[Pos, Field(le=60)] = 0.75
    clearance_lengths: Annotated[Pos, Field(le=10)] = 0.15  # body points keep this·L + clearance_m from the world
    clearance_m: Height = 0.015
    fish_clearance_lengths: Annotated[NonNeg, Field(le=10)] = 0.5  # and this·L from other fish's predicted bodies
    neighbour_horizon_s: Annotated[Pos, Field(le=60)] = 1.0  # how far ahead neighbours' positions are predicted
    spontaneous_turn_per_s: NonNeg = 0.06  # chance per second of an unprompted turn
    burst_per_s: NonNeg = 0.04  # chance per second of a burst-and-glide bout
    glide_end_per_s: NonNeg = 0.3  # chance per second a gliding fish goes back to cruising
    altitude_m: tuple[Height, Height] = (0.1, 0.5)  # preferred height above the sea bed, drawn per fish
    # climb or dive when the preferred height is this many L away
    follow_bed_lengths: Annotated[Pos, Field(le=100)] = 1.0
    # a fish off its preferred height climbs or dives toward it as it turns (`decide.TURN_RISE_LENGTHS`; our
    # addition, docs/tank.md measures it); false: turns are level, as the paper's
    turns_climb: bool = True

    @model_validator(mode="after")
    def _check(self):
        lo, hi = self.altitude_m
        if lo > hi:  # Brain.setup would draw every fish at the first
            raise ValueError(f"altitude_m: [{lo:g}, {hi:g}] is reversed: give the lower height first")
        return self


class GuaranteesModel(_Model):
    # two bodies may touch this deep before it counts as an overlap; deeper than a goldfish is wide (14 mm), the
    # guarantee would say nothing
    overlap_tolerance_m: Annotated[NonNeg, Field(le=0.01)] = 0.002


class RunModel(_Model):
    seconds: Pos = 20.0
    fps: Pos = 30.0

    @model_validator(mode="after")
    def _check(self):
        problem = run_problem(self.seconds, self.fps)  # the command line's bounds, named as the file's entries
        if problem is not None:
            raise ValueError(": ".join(problem))
        return self


class ScenarioModel(_Model):
    seed: Annotated[int, Field(ge=0)] = 0
    description: str = ""
    tank: TankModel
    seabed: SeabedModel | None = None
    obstacles: list[ObstacleModel] = []
    fish: list[FishModel] = Field(min_length=1)
    behaviour: BehaviourModel = BehaviourModel()
    guarantees: GuaranteesModel = GuaranteesModel()
    run: RunModel = RunModel()

    @model_validator(mode="after")
    def _check(self):
        room = 0.5 * min(self.tank.size)
        if self.behaviour.clearance_m >= room:  # every fish braked at once where 15 (meant as mm) was given
            raise ValueError(f"behaviour.clearance_m: {self.behaviour.clearance_m:g} m is no less than half the "
                             f"tank's narrowest side ({room:g} m): no fish could keep it from the water's edges "
                             "(it is in metres: 0.015 is 15 mm)")
        # a mound more than twice its radius off the floor raises no part of it by more than e^-8 of its height:
        # a mistyped centre (or a floor taken as x, y) that would otherwise leave the bed flat without a word
        sx, sz = self.tank.size[0], self.tank.size[2]
        for i, m in enumerate(self.seabed.mounds if self.seabed is not None and self.seabed.kind == "mounds" else ()):
            x, z = m.center
            off = math.hypot(max(0.0, -x, x - sx), max(0.0, -z, z - sz))
            if off > 2.0 * m.radius:
                raise ValueError(f"seabed.mounds[{i}].center: [{x:g}, {z:g}] lies {off:.3g} m off the floor (x "
                                 f"from 0 to {sx:g} m, z from 0 to {sz:g} m), more than twice the mound's radius: "
                                 "it would not show in the tank")
        return self


class Scenario:
    """A validated scenario with its world built and its fish placed.

    ``world`` the `World`; ``species`` (N,) int indexes ``species_names``; ``position`` (N, 3) m the body frames'
    origins (the straight bodies' head tips); ``heading`` (N,) rad; ``model`` the validated `ScenarioModel`;
    ``seconds``, ``fps``, ``seed`` the run's; ``altitude`` (N,) m each fish's preferred height above the sea bed
    where the placement chose it (the height it was placed at), nan where its position was given.
    """

    def __init__(self, name, model, world, species_names_, species, position, heading, seconds, fps, seed,
                 altitude=None):
        self.name = name
        self.model = model
        self.world = world
        self.species_names = species_names_
        self.species = species
        self.position = position
        self.heading = heading
        self.seconds = seconds
        self.fps = fps
        self.seed = seed
        self.altitude = np.full(len(species), np.nan) if altitude is None else altitude

    @property
    def n_fish(self) -> int:
        return len(self.species)

    def __repr__(self) -> str:
        counts = np.bincount(self.species, minlength=len(self.species_names))
        fish = ", ".join(f"{c} {n}" for n, c in zip(self.species_names, counts, strict=True) if c)
        size = " × ".join(f"{v:g}" for v in self.world.size)
        return (f"<Scenario {self.name!r}: {fish or 'no fish'} in a {size} m tank with "
                f"{len(self.world.obstacles)} obstacles; {self.seconds:g} s at {self.fps:g} fps, seed {self.seed}>")


def _scenarios_dir():
    return resources.files("fishmotion") / "data" / "scenarios"


def scenario_names() -> tuple[str, ...]:
    return tuple(sorted(p.name[:-5] for p in _scenarios_dir().iterdir() if p.name.endswith(".toml")))


def _where(loc) -> str:
    """'obstacles[3].size' from pydantic's ('obstacles', 3, 'size', 0): a vector's element index is dropped."""
    loc = list(loc)
    if len(loc) >= 2 and isinstance(loc[-1], int) and loc[-2] in VECTOR_FIELDS:
        loc.pop()
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + printable(str(part))
    return out


VECTOR_FIELDS = {"size", "center", "altitude_m"}


def _file_keys(raw, loc) -> list:
    """pydantic's loc with the tags it adds for a union or a validator ('tuple[float, float]', 'function-after[…]')
    dropped, the file's own keys kept, brackets and all ("size(2)")."""
    kept, node = [], raw
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(part, str) and ("[" in part or "(" in part):  # a tag: not the file's
            continue
        else:  # a field the file leaves out ("required"), an item past a vector's end
            node = None
        kept.append(part)
    return kept


def _message(err) -> str:
    kind, ctx = err["type"], err.get("ctx", {})
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required"
    if kind == "greater_than" and ctx.get("gt") == 0:
        return "must be positive"
    if kind == "greater_than_equal" and ctx.get("ge") == 0:
        return "must not be negative"
    if kind == "greater_than_equal":
        return f"must be at least {ctx['ge']:g}"
    if kind == "less_than_equal":
        return f"must be at most {ctx['le']:g}"
    if kind == "too_long" and ctx.get("field_type") == "Tuple":
        return f"needs {ctx['max_length']} numbers, not {ctx['actual_length']}"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    return err["msg"][0].lower() + err["msg"][1:]


MAX_NESTING = 5  # the deepest any value lies: fish[0].positions[1][2], seabed.mounds[0].center[1]


def _plain(value, loc, marks):
    """value as the models' JSON can take it, where each TOML date or time (it would become a string) and each array
    or table nested deeper than any entry (pydantic reported "invalid JSON" at 250 levels, at a JSON column) is a
    marker no field takes, its place and what is wrong with it in marks: an error there is reported as that, and
    an unknown key holding one as an unknown key."""
    if isinstance(value, (datetime.date, datetime.time)):  # (a datetime is a date)
        marks.append((loc, "a date or time is no value a scenario takes"))
        return {MARKER: True}
    if isinstance(value, (dict, list)) and len(loc) >= MAX_NESTING:
        marks.append((loc, "nested deeper than any entry takes"))
        return {MARKER: True}
    if isinstance(value, dict):
        return {key: _plain(item, [*loc, key], marks) for key, item in value.items()}
    if isinstance(value, list):
        return [_plain(item, [*loc, i], marks) for i, item in enumerate(value)]
    return value


MARKER = "(not a value)"  # a key no model has (no TOML bare key has brackets or spaces): unknown wherever it lands


def _validate(raw: dict, origin: str) -> ScenarioModel:
    marks = []
    plain = _plain(raw, [], marks)
    try:
        return ScenarioModel.model_validate_json(json.dumps(plain), strict=True)
    except ValidationError as exc:
        errors = exc.errors()
        err = errors[0]
        msg = _message(err)
        loc = list(err["loc"])
        if err["type"] == "missing" and isinstance(loc[-1], int):  # a vector too short: each missing item is one
            short = [e["loc"][-1] for e in errors if e["type"] == "missing" and list(e["loc"][:-1]) == loc[:-1]]
            loc.pop()
            msg = f"needs {max(short) + 1} numbers, not {len(err['input'])}"
        # union/literal branches add their tag to loc (e.g. 'tuple[...]'): kept only where it is a key of the file
        loc = _file_keys(plain, loc)
        taken_for_table = loc[-1:] == [MARKER]  # a marker where a table goes: its one key is unknown
        if taken_for_table:
            loc.pop()
        if err["type"] != "extra_forbidden" or taken_for_table:  # a marker's entry (or one holding it) refused
            for at, what in marks:
                if at[:len(loc)] == loc:
                    loc, msg = at, what
                    break
        if err["type"] == "value_error" and ": " in msg:  # our validators name the field
            key, msg = msg.split(": ", 1)
            loc.append(key)
        msg += _hint(err["type"], loc, err.get("input"))
        raise FishmotionError(f"scenario {origin}: {_where(loc) or 'file'}: {msg}") from None


LISTS_OF_TABLES = ("fish", "obstacles")


def _hint(kind, loc, given) -> str:
    """What a TOML beginner likely meant, for two mistakes of layout; else ''."""
    if kind == "list_type" and len(loc) == 1 and loc[0] in LISTS_OF_TABLES and isinstance(given, dict):
        return f" (write [[{loc[0]}]], two brackets, above each entry: [{loc[0]}] makes one table, not a list)"
    if kind == "extra_forbidden" and len(loc) > 1 and loc[-1] in ("seed", "description"):  # keys, not tables
        return f" ({loc[-1]} belongs at the top of the file, before the first [table])"
    return ""


def _resolve(name_or_path) -> tuple[str, str]:
    p = Path(str(name_or_path))
    if str(name_or_path) and (p.suffix == ".toml" or p.exists()):  # '' would be Path('.'), the directory
        # named as typed, folder too (sub/a.toml, not a.toml), a newline in it escaped: the error is one line
        return printable(str(p)), read_user_text(p, f"scenario {printable(str(p))}")
    if str(name_or_path) in scenario_names():
        f = _scenarios_dir() / f"{name_or_path}.toml"
        return str(name_or_path), f.read_text(encoding="utf-8")  # named as given: "scenario paper-50: …"
    raise FishmotionError(f"unknown scenario {str(name_or_path)!r}; give a .toml file or one of: "
                          f"{', '.join(scenario_names())}")


def _check_grids(model: ScenarioModel, origin: str) -> None:
    """Refuse a sea bed or a tank whose grids would not fit in memory, before any is allocated."""
    size = np.array(model.tank.size)
    bed = model.seabed
    if bed is not None and bed.kind == "mounds" and bed.mounds:
        # as mound_seabed rasterises: a height every resolution m along x and z, both ends (floats: no overflow)
        heights = float(np.prod(np.ceil(size[[0, 2]] / bed.resolution) + 1))
        if heights > MAX_BED_HEIGHTS:
            raise FishmotionError(f"scenario {origin}: seabed.resolution: {bed.resolution:g} m over the "
                                  f"{size[0]:g} × {size[2]:g} m floor (tank.size) makes {heights:,.0f} heights "
                                  f"(no more than {MAX_BED_HEIGHTS:,})")
    # every lookup grid's cell is at least the volume's share of MAX_CELLS (in logs: the volume may overflow)
    finest = math.exp((float(np.log(size).sum()) - math.log(MAX_CELLS)) / 3)
    cells = float(np.prod(np.maximum(1.0, np.ceil(size / finest))))
    if cells > MAX_GRID_CELLS:
        raise FishmotionError(f"scenario {origin}: tank.size: {size[0]:g} × {size[1]:g} × {size[2]:g} m is too "
                              f"long for how thin it is: its lookup grids would take up to {cells:,.0f} cells "
                              f"(no more than {MAX_GRID_CELLS:,})")


def _check_world(world: World, origin: str) -> None:
    top = world.seabed.top
    if top >= world.size[1]:
        raise FishmotionError(f"scenario {origin}: seabed: rises to {top:g} m, not below the surface at "
                              f"{world.size[1]:g} m (tank.size[1])")
    for i, o in enumerate(world.obstacles):
        if np.any(o.center < 0) or np.any(o.center > world.size):
            raise FishmotionError(f"scenario {origin}: obstacles[{i}].center: outside the tank")
    # an obstacle that holds the whole tank (a radius in cm taken as m) was reported as no room for the fish: one
    # that holds its eight corners holds it all (boxes, spheres and upright cylinders are convex)
    corners = np.stack(np.meshgrid(*[[0.0, s] for s in world.size], indexing="ij"), axis=-1).reshape(-1, 3)
    holder = world.inside_obstacle(corners)
    if holder[0] >= 0 and np.all(holder == holder[0]):
        raise FishmotionError(f"scenario {origin}: obstacles[{holder[0]}]: fills the tank ({world.size[0]:g} × "
                              f"{world.size[1]:g} × {world.size[2]:g} m): no water is left")


def _check_altitude(model: ScenarioModel, world: World, origin: str) -> None:
    """Refuse a given altitude_m no fish can swim at: Brain._cruise aims at the bed's height plus the fish's
    altitude but no higher than 2 L below the surface, so none rises more than that above the bed's lowest point
    (the default is left alone: a shallow tank simply caps it)."""
    if "altitude_m" not in model.behaviour.model_fields_set:
        return
    shortest = min((get_species(g.species) for g in model.fish), key=lambda s: s.length_m)
    reach = max(0.0, float(world.reach(shortest.length_m)))
    lo, hi = model.behaviour.altitude_m
    if lo > reach:
        raise FishmotionError(f"scenario {origin}: behaviour.altitude_m: [{lo:g}, {hi:g}] m above the sea bed is "
                              f"out of reach: fish swim no higher than {reach:.3g} m above it here (2 body lengths "
                              f"of {shortest.name} below the surface at {world.size[1]:g} m, over the bed's lowest "
                              f"point at {float(world.seabed.heights.min()):.3g} m)")


def build_world(model: ScenarioModel) -> World:
    size = np.array(model.tank.size)
    bed = model.seabed
    if bed is None or bed.kind == "flat" or (bed.kind == "mounds" and not bed.mounds):  # level: 2 × 2 suffice
        seabed = Seabed(np.full((2, 2), bed.base if bed else 0.0), size[0], size[2])
    elif bed.kind == "mounds":
        seabed = mound_seabed(size, bed.base, [(*m.center, m.radius, m.height) for m in bed.mounds], bed.resolution)
    else:
        seabed = grid_seabed(size, bed.heights)
    obstacles = []
    for o in model.obstacles:
        if o.shape == "box":
            dims = o.size
        elif o.shape == "sphere":
            dims = (o.radius, o.radius, o.radius)
        else:
            dims = (o.radius, o.height, o.radius)
        obstacles.append(Obstacle(o.shape, np.array(o.center, float), np.array(dims, float)))
    return World.build(size, obstacles, seabed)


def _shares(total: int, weights: list[int]) -> list[int]:
    """``total`` split in proportion to ``weights`` (whole numbers ≥ 0 summing to total; the largest remainders
    round up, earlier groups first on a tie): --fish 2 over groups of 1, 3, 3, 3 is 0, 1, 1, 0, where rounding
    each and giving the first the difference made −1, 1, 1, 1 and simulated 3 fish."""
    whole = sum(weights)
    if whole == 0:
        return [total] + [0] * (len(weights) - 1)
    base = [total * w // whole for w in weights]
    by_remainder = sorted(range(len(weights)), key=lambda i: (-(total * weights[i] % whole), i))
    for i in by_remainder[:total - sum(base)]:
        base[i] += 1
    return base


def read_scenario_file(name_or_path) -> tuple[str, ScenarioModel]:
    """(its name: a shipped one's, or the file's; the validated ScenarioModel) of a shipped scenario or a TOML file,
    nothing built or placed.
    FishmotionError (one line) where it cannot be read or is invalid."""
    origin, text = _resolve(name_or_path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FishmotionError(f"scenario {origin}: not valid TOML ({exc})") from None
    except RecursionError:  # arrays in arrays a few thousand deep
        raise FishmotionError(f"scenario {origin}: not valid TOML (nested too deeply)") from None
    return origin, _validate(raw, origin)


def load_scenario(name_or_path="paper-fig13", fish: int | None = None, seconds: float | None = None,
                  seed: int | None = None, fps: float | None = None, progress=None) -> Scenario:
    """Read, validate and place a scenario. ``fish`` scales the groups to that many fish in all (random
    placement); ``seconds``, ``seed``, ``fps`` override the file's. ``progress(placed, total)``, if given, is
    called after each round of random placement (hundreds of thousands of fish take rounds of seconds).
    FishmotionError (one line) on any problem."""
    origin, model = read_scenario_file(name_or_path)
    for key, value, least in (("fish", fish, 1), ("seed", seed, 0)):
        if value is not None and (not is_whole(value) or value < least):
            raise FishmotionError(f"{option(key)} must be a whole number ≥ {least}, got {value!r}")
    # the run's options, before placement (seconds for 100k fish), by the command line's bounds
    check_run(model.run.seconds if seconds is None else seconds, model.run.fps if fps is None else fps)
    seed = model.seed if seed is None else seed
    _check_grids(model, origin)
    world = build_world(model)
    _check_world(world, origin)
    _check_altitude(model, world, origin)
    from .place import check_given, place_fish

    groups = model.fish
    if fish is not None:
        # the file's own fish are wrong whatever this run places
        check_given(world, groups, origin, tolerance=model.guarantees.overlap_tolerance_m)
        counts = _shares(fish, [g.count for g in groups])
        groups = [g.model_copy(update={"count": c, "positions": None, "headings_deg": None})
                  for g, c in zip(groups, counts, strict=True)]
    names = tuple(dict.fromkeys(g.species for g in groups))
    species, position, heading, banded = place_fish(world, groups, names, seed, origin, progress,
                                                    tolerance=model.guarantees.overlap_tolerance_m,
                                                    altitude=model.behaviour.altitude_m)
    if len(species) == 0:
        raise FishmotionError(f"scenario {origin}: fish: no fish to simulate")
    if not banded and any(g.positions is None for g in groups):
        warnings.warn(f"scenario {origin}: behaviour.altitude_m: no room for every fish placed at random at its "
                      "preferred height: placed through the water column, they climb or dive to their heights "
                      "first", FishmotionNote, stacklevel=2)
    # a fish placed at random in the altitude band prefers the height above the bed it was placed at; a given one
    # (or one placed through the whole water column: the band had no room for all) has its own drawn by the brain
    random = np.concatenate([np.full(len(g.positions) if g.positions is not None else g.count,
                                     g.positions is None and banded) for g in groups])
    altitude = np.where(random, position[:, 1] - world.seabed.height_at(position[:, 0], position[:, 2]), np.nan)
    return Scenario(Path(origin).name.removesuffix(".toml"), model, world, names, species, position, heading,
                    model.run.seconds if seconds is None else float(seconds),
                    model.run.fps if fps is None else float(fps), seed, altitude)
