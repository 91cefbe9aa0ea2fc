"""Scenarios: shipped ones load; every bad one exits 2 with one line naming the entry; runs repeat by seed."""

from __future__ import annotations

import numpy as np
import pytest

from fishmotion.cli import main
from fishmotion.tank import load_scenario, scenario_names

GOOD = """
seed = 1
[tank]
size = [3.0, 1.2, 1.5]
[[obstacles]]
shape = "box"
center = [1.0, 0.3, 0.7]
size = [0.3, 0.6, 0.3]
[[fish]]
species = "rainbow-trout"
count = 5
"""


def test_shipped_scenarios_load():
    names = scenario_names()
    for name in ("paper-fig13", "paper-50", "large-10k", "large-100k"):
        assert name in names
    fig13 = load_scenario("paper-fig13")
    assert fig13.n_fish == 100 and len(fig13.world.obstacles) == 11
    assert all(o.shape == "box" and np.ptp(o.size) == 0 for o in fig13.world.obstacles)  # cubes
    assert np.ptp(fig13.world.seabed.heights) > 0.05  # uneven bed
    p50 = load_scenario("paper-50")
    assert p50.n_fish == 50 and len(p50.world.obstacles) == 10
    two = load_scenario("trout-and-goldfish")  # paper-fig13's world, half its trout goldfish instead
    assert two.n_fish == 100 and two.species_names == ("rainbow-trout", "goldfish")
    assert np.bincount(two.species).tolist() == [50, 50]
    assert [(o.center.tolist(), o.size.tolist()) for o in two.world.obstacles] == \
        [(o.center.tolist(), o.size.tolist()) for o in fig13.world.obstacles]
    assert np.array_equal(two.world.seabed.heights, fig13.world.seabed.heights)
    big = load_scenario("three-species")  # paper-fig13's world with every length doubled
    assert big.n_fish == 132 and big.species_names == ("rainbow-trout", "european-eel", "goldfish")
    assert big.world.size.tolist() == (2 * fig13.world.size).tolist()
    assert [(o.center.tolist(), o.size.tolist()) for o in big.world.obstacles] == \
        [((2 * o.center).tolist(), (2 * o.size).tolist()) for o in fig13.world.obstacles]


def test_random_placement_is_clear_and_fish_option_scales():
    sc = load_scenario("paper-fig13", fish=40)
    assert sc.n_fish == 40
    assert (sc.world.clearance(sc.position) > 0).all()
    assert sc.world.inside_obstacle(sc.position).max() < 0


def test_placement_reports_its_rounds():
    """load_scenario's progress(placed, total) after each round of random placement: the count placed never
    falls and ends at every fish; the same placement as without a callback."""
    calls = []
    sc = load_scenario("paper-fig13", fish=200, seed=1, progress=lambda done, total: calls.append((done, total)))
    assert len(calls) > 50  # 125 rounds for this seed (see below)
    assert {total for _, total in calls} == {200}
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[-1] == 200 and done[0] < 200
    np.testing.assert_array_equal(sc.position, load_scenario("paper-fig13", fish=200, seed=1).position)


def test_fish_placed_at_random_start_at_the_heights_they_prefer():
    """Random fish are placed at a height above the bed drawn from behaviour.altitude_m, as much of it as each
    species can reach (2 body lengths below the surface over the bed's lowest point), and prefer that height: no
    fish starts climbing or diving toward a height drawn apart from where it was placed. three-species' eels
    (0.3 m) reach 2.4 - 0.6 - 0.08 = 1.72 m of its 0.2-1.8; its trout and goldfish all of it."""
    from fishmotion.tank import tank_simulation

    sc = load_scenario("three-species", seed=2)
    length = np.array([0.105, 0.3, 0.08])[sc.species]  # trout, eel, goldfish
    lo, hi = sc.world.preferred_heights(sc.model.behaviour.altitude_m, length)
    assert lo == 0.2 and np.allclose(np.unique(hi), [1.72, 1.8])
    assert np.allclose(hi[sc.species == 1], 2.4 - 2 * 0.3 - 0.08)
    bed = sc.world.seabed.height_at(sc.position[:, 0], sc.position[:, 2])
    above = sc.position[:, 1] - bed
    assert np.all(above >= lo - 1e-12) and np.all(above <= hi + 1e-12)
    assert np.all(sc.position[:, 1] <= sc.world.size[1] - 2 * length + 1e-12)
    assert np.ptp(above[sc.species == 1]) > 0.5  # the eels spread over their range, not at one height
    np.testing.assert_array_equal(sc.altitude, above)
    sim = tank_simulation(sc)
    sim.step(1 / 200)
    np.testing.assert_array_equal(sim.brain.altitude, above)


def test_given_fish_and_a_band_with_no_room_draw_their_preferred_heights(tmp_path, capsys):
    """A fish at a given position has its preferred height drawn from the band (nan in Scenario.altitude). Where
    the band has no room for every random fish (150 trout asked to swim 0.3 m above the bed: one layer), they
    are placed through the whole water column instead, and draw theirs too."""
    from fishmotion.tank import tank_simulation

    given = tmp_path / "given.toml"
    given.write_text(GOOD.replace("count = 5", "positions = [[2.0, 0.6, 0.7], [2.5, 0.9, 1.0]]")
                     + "[behaviour]\naltitude_m = [0.2, 0.4]\n")
    crowded = tmp_path / "crowded.toml"
    crowded.write_text(GOOD.replace("count = 5", "count = 150") + "[behaviour]\naltitude_m = [0.3, 0.3]\n")
    import warnings

    from fishmotion.errors import FishmotionNote

    for path, band in ((given, (0.2, 0.4)), (crowded, (0.3, 0.3))):
        with warnings.catch_warnings(record=True) as noted:
            warnings.simplefilter("always", FishmotionNote)
            sc = load_scenario(path)
        # said where it happens: "...: placed through the water column, they climb or dive to their heights first"
        assert [str(w.message).split(": ", 2)[-1].startswith("no room for every fish placed at random")
                for w in noted] == ([True] if path == crowded else [])
        assert np.isnan(sc.altitude).all()
        sim = tank_simulation(sc)
        sim.step(1 / 200)
        assert np.all((sim.brain.altitude >= band[0]) & (sim.brain.altitude <= band[1]))
    assert np.ptp(sc.position[:, 1]) > 0.5  # the crowded ones: through the column
    assert main(["tank", str(crowded), "--out", str(tmp_path / "run.csv"), "--seconds", "0.05"]) == 0
    err = capsys.readouterr().err
    assert "\nnote: scenario " in err and "crowded.toml: behaviour.altitude_m: no room for every fish" in err


def _segment_distance(a0, a1, b0, b1, samples=201):
    """Distance between segments a0-a1 and b0-b1 (3,) each, by dense sampling of the first against the second:
    never below the exact value."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    p = a0 + t * (a1 - a0)
    u = b1 - b0
    w = np.clip(((p - b0) @ u) / (u @ u), 0.0, 1.0)[:, None]
    return np.linalg.norm(p - (b0 + w * u), axis=1).min()


@pytest.mark.parametrize("name, seed, fish", [("paper-50", 3, None), ("paper-50", 1, None), ("paper-fig13", 2, None),
                                             ("paper-fig13", 1, 200)])
def test_random_placement_keeps_every_pair_apart(name, seed, fish):
    """Every pair of randomly placed fish: the body with the 2 L of water ahead of each keeps 1 L from the other's
    (place.py). paper-50 seed 3 once placed two trout with their heads 22 mm apart: two fish redrawn in different
    rounds could get the same rank, and then neither checked the other; and the check sampled 5 points of a
    segment, passing pairs down to ~0.93 L. 200 trout in paper-fig13's tank take 125 rounds of redrawing (seed 1;
    those redrawn late are checked against all kept before them); until redrawing went on while it gained, it gave
    up after 80 rounds with ~190 placed."""
    from fishmotion.tank.place import FRONT_LENGTHS, GAP_LENGTHS

    sc = load_scenario(name, seed=seed, fish=fish)
    assert sc.n_fish == (fish or sc.n_fish)
    L = 0.105  # rainbow trout, the only species of both scenarios
    forward = np.stack([np.cos(sc.heading), np.zeros_like(sc.heading), -np.sin(sc.heading)], axis=1)
    fronts, tails = sc.position + FRONT_LENGTHS * L * forward, sc.position - L * forward
    closest = min(_segment_distance(fronts[a], tails[a], fronts[b], tails[b])
                  for a in range(sc.n_fish) for b in range(a + 1, sc.n_fish))
    assert closest >= GAP_LENGTHS * L  # the sampled distance is never below the exact one


EELS = """
seed = 1
[tank]
size = [2.2, 1.0, 1.0]
[[fish]]
species = "european-eel"
count = 2
"""
# the sea bed kinds, each with every key it uses (SEABED_KEYS)
BEDS = {"flat": 'kind = "flat"\nbase = 0.1\n',
        "mounds": 'kind = "mounds"\nbase = 0.1\nresolution = 0.1\n'
                  "mounds = [{ center = [2.5, 0.7], radius = 0.3, height = 0.1 }]\n",
        "grid": 'kind = "grid"\nheights = [[0.1, 0.1], [0.1, 0.2]]\n'}
UNUSED = {"base": "base = 0.1\n", "mounds": "mounds = []\n", "heights": "heights = [[0.1, 0.1], [0.1, 0.1]]\n",
          "resolution": "resolution = 0.1\n"}
USED_BY = {"base": '"flat" or "mounds"', "mounds": '"mounds"', "heights": '"grid"', "resolution": '"mounds"'}
# a key the kind does not use was dropped without a word (kind = "flat" with mounds ran on a level bed)
UNUSED_KEYS = {f"seabed {kind} with {key}": (GOOD + "[seabed]\n" + BEDS[kind] + UNUSED[key],
                                             f'seabed.{key}: not used by kind = "{kind}" (only by kind = '
                                             f"{USED_BY[key]})")
               for kind in BEDS for key in UNUSED if key not in BEDS[kind]}
# two trout heading +x (0.105 m long, widest radius 11.55 mm: side by side they overlap nearer than 21.1 mm with
# the 2 mm tolerance); the second crossing the first's middle at right angles
TWO = GOOD.replace("count = 5", "positions = [[1.5, 0.6, 0.75], [1.5, 0.6, {z}]]\nheadings_deg = [0.0, {h}]")

BAD = {
    **UNUSED_KEYS,
    # altitude_m is the preferred height above the sea bed (decide.py), a range drawn from per fish
    "altitude reversed": (GOOD + "[behaviour]\naltitude_m = [0.5, 0.1]\n",
                          "behaviour.altitude_m: [0.5, 0.1] is reversed: give the lower height first"),
    "altitude negative": (GOOD + "[behaviour]\naltitude_m = [-0.1, 0.5]\n",
                          "behaviour.altitude_m: must not be negative"),
    # fish aim no higher than 2 L below the surface: in a tank 0.5 m deep, trout no higher than 0.29 m over the bed
    "altitude out of the water": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [3.0, 0.5, 1.5]")
                                  + "[behaviour]\naltitude_m = [5, 6]\n",
                                  "behaviour.altitude_m: [5, 6] m above the sea bed is out of reach: fish swim no "
                                  "higher than 0.29 m above it here (2 body lengths of rainbow-trout below the "
                                  "surface at 0.5 m, over the bed's lowest point at 0 m)"),
    # ...measured from the bed's lowest point: 1.2 − 0.21 − 0.3
    "altitude over a raised bed": (GOOD + "[behaviour]\naltitude_m = [0.7, 0.8]\n[seabed]\nbase = 0.3\n",
                                   "behaviour.altitude_m: [0.7, 0.8] m above the sea bed is out of reach: fish swim "
                                   "no higher than 0.69 m above it"),
    # given fish that would start in each other ran and counted an overlap every step (exit 0, "violations 200")
    "two entries at one place": (GOOD + '[[fish]]\npositions = [[1.5, 0.6, 0.75]]\n[[fish]]\nspecies = "goldfish"\n'
                                 "positions = [[2.5, 0.6, 0.75], [1.5, 0.6, 0.75]]\n",
                                 "fish[1].positions[0]: its head is 0 mm from that of fish[2].positions[1]: with "
                                 "headings drawn (no headings_deg) heads must be 35 mm apart (the widest radii of "
                                 "both bodies, each widened by its tail beat's swing, less "
                                 "guarantees.overlap_tolerance_m); move them apart"),
    "tail beat through a wall": (GOOD.replace("count = 5", "positions = [[1.5, 0.6, 1.499]]\nheadings_deg = [0.0]"),
                                 "fish[0].positions[0]: at the heading given its tail beat would carry midline point "
                                 "16 14 mm too near the water's edges or an obstacle (keeping 2.6 mm for a step); "
                                 "move it or turn it"),
    "body out of the water": (GOOD.replace("count = 5", "positions = [[0.05, 0.6, 0.75]]\nheadings_deg = [0.0]"),
                              "fish[0].positions[0]: the body reaches out of the water or into an obstacle"),
    "heads 1 cm apart": (GOOD.replace("count = 5", "positions = [[1.5, 0.6, 0.75], [1.5, 0.6, 0.76]]"),
                         "fish[0].positions[0]: its head is 10 mm from that of fish[0].positions[1]: with headings "
                         "drawn (no headings_deg) heads must be 37.9 mm apart"),
    "side by side": (TWO.format(z=0.77, h=0.0),
                     "fish[0].positions[0]: its body and that of fish[0].positions[1] would overlap by up to 17.2 mm "
                     "as their tails beat (at the headings given, each midline point anywhere its beat and a step "
                     "take it), more than guarantees.overlap_tolerance_m (2 mm); move them apart"),
    # one above the other: the beat is sideways, so they may lie nearer than side by side (26.7 mm, not 37.9)
    "one above the other": (TWO.format(z=0.75, h=0.0).replace("[1.5, 0.6, 0.75]]", "[1.5, 0.62, 0.75]]"),
                            "fish[0].positions[0]: its body and that of fish[0].positions[1] would overlap by up to "
                            "8.68 mm"),
    "crossing": (TWO.format(z=0.7, h=90.0).replace("[1.5, 0.6, 0.7]", "[1.45, 0.6, 0.7]"),
                 "fish[0].positions[0]: its body and that of fish[0].positions[1] would overlap by up to 26.6 mm"),
    "side by side, --fish": (TWO.format(z=0.77, h=0.0),
                             "fish[0].positions[0]: its body and that of fish[0].positions[1] would overlap by up to "
                             "17.2 mm",
                             "--fish", "5"),
    "two entries at one place, --fish": (GOOD + "[[fish]]\npositions = [[1.5, 0.6, 0.75]]\n[[fish]]\n"
                                         "positions = [[1.5, 0.6, 0.75]]\n",
                                         "fish[1].positions[0]: its head is 0 mm from that of fish[2].positions[0]",
                                         "--fish", "5"),
    "unknown key": (GOOD.replace("seed = 1", "seed = 1\ncolour = 'red'"), "colour: unknown key"),
    # two mistakes of TOML layout a beginner makes, with what was likely meant
    "one [fish] table": (GOOD.replace("[[fish]]", "[fish]"), "fish: input should be a valid array (write [[fish]], "
                         "two brackets, above each entry: [fish] makes one table, not a list)"),
    "seed under a table": (GOOD.replace("seed = 1\n", "").replace("size = [3.0, 1.2, 1.5]",
                                                                  "size = [3.0, 1.2, 1.5]\nseed = 1"),
                           "tank.seed: unknown key (seed belongs at the top of the file, before the first [table])"),
    # a length's square overflowed to a traceback (1e155 m), a width's underflowed to NaN heights (1e-300 m)
    "mound too wide": (GOOD + '[seabed]\nmounds = [{center=[1.0, 0.6], radius=1e155, height=0.1}]\n',
                       "seabed.mounds[0].radius: must be at most 10000"),
    "mound too narrow": (GOOD + '[seabed]\nmounds = [{center=[1.0, 0.6], radius=1e-300, height=0.5}]\n',
                         "seabed.mounds[0].radius: 1e-300 m is narrower than the bed's resolution (0.05 m) and "
                         "would not show; give a wider mound or a finer resolution"),
    "tank too big": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [1e300, 1.2, 1.5]"), "tank.size: must be at most"),
    "nested too deeply": (GOOD.replace("seed = 1", "seed = " + "[" * 3000 + "]" * 3000), "not valid TOML (nested too"),
    "nested past any entry": (GOOD.replace("seed = 1", "seed = 1\ndescription = " + "[" * 250 + "]" * 250),
                              "description[0][0][0][0]: nested deeper than any entry takes"),
    "a date": (GOOD.replace("seed = 1", "seed = 1\ndescription = 1979-05-27T07:32:00Z"),
               "description: a date or time is no value a scenario takes"),
    # what is wrong with an unknown key is that it is unknown, whatever it holds
    "a date under an unknown key": (GOOD.replace("seed = 1", "seed = 1\nwhen = 1979-05-27"), "when: unknown key"),
    "a deep unknown key": (GOOD.replace("seed = 1", "seed = 1\ndeep = [[[[[[[1]]]]]]]"), "deep: unknown key"),
    "a date for a table": (GOOD.replace("seed = 1", "seed = 1\nseabed = 07:32:00"),
                           "seabed: a date or time is no value a scenario takes"),
    "a date in a vector": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [3.0, 1979-05-27, 1.5]"),
                           "tank.size: a date or time is no value a scenario takes"),
    # a mound off the floor left the bed flat without a word
    "mound off the floor": (GOOD + '[seabed]\nmounds = [{center=[4.0, 0.6], radius=0.3, height=0.2}]\n',
                            "seabed.mounds[0].center: [4, 0.6] lies 1 m off the floor (x from 0 to 3 m, z from 0 to "
                            "1.5 m), more than twice the mound's radius: it would not show in the tank"),
    "a key with brackets": (GOOD.replace("size = [3.0, 1.2, 1.5]", 'size = [3.0, 1.2, 1.5]\n"size(2)" = 1'),
                            "tank.size(2): unknown key"),
    "a key with a newline": (GOOD.replace("size = [3.0, 1.2, 1.5]", 'size = [3.0, 1.2, 1.5]\n"a\\nb" = 1'),
                             "tank.a\\nb: unknown key"),
    "tolerance deeper than a body": (GOOD + "[guarantees]\noverlap_tolerance_m = 1.0\n",
                                     "guarantees.overlap_tolerance_m: must be at most 0.01"),
    "unknown nested key": (GOOD.replace('shape = "box"', 'shape = "box"\nweight = 3'),
                           "obstacles[0].weight: unknown key"),
    "wrong type": (GOOD.replace("count = 5", 'count = "five"'), "fish[0].count"),
    "negative size": (GOOD.replace("size = [0.3, 0.6, 0.3]", "size = [0.3, -0.6, 0.3]"),
                      "obstacles[0].size: must be positive"),
    "negative tank": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [3.0, 0.0, 1.5]"),
                      "tank.size: must be positive"),
    "unknown shape": (GOOD.replace('shape = "box"', 'shape = "cone"'), "obstacles[0].shape"),
    # a radius in cm taken as metres: "no room for 5 rainbow-trout", naming the fish
    "clearance in mm": (GOOD + "[behaviour]\nclearance_m = 15\n",
                        "behaviour.clearance_m: 15 m is no less than half the tank's narrowest side (0.6 m)"),
    "heading past a turn": (GOOD.replace("count = 5", "positions = [[1.5, 0.6, 0.75]]\nheadings_deg = [1e300]"),
                            "fish[0].headings_deg[0]: must be at most 360"),
    "obstacle fills the tank": (GOOD.replace('shape = "box"', 'shape = "sphere"').replace(
        "size = [0.3, 0.6, 0.3]", "radius = 20"), "obstacles[0]: fills the tank (3 × 1.2 × 1.5 m): no water is left"),
    "sphere without radius": (GOOD.replace('shape = "box"', 'shape = "sphere"'), "obstacles[0].radius: required"),
    "unknown species": (GOOD.replace('"rainbow-trout"', '"shark"'), "fish[0].species: unknown species"),
    "no tank": (GOOD.replace("[tank]\nsize = [3.0, 1.2, 1.5]", ""), "tank: required"),
    "fish inside obstacle": (GOOD.replace("count = 5", "positions = [[0.2, 0.6, 0.2], [1.0, 0.3, 0.7]]"),
                             "fish[0].positions[1]: inside obstacles[0]"),
    "fish outside the water": (GOOD.replace("count = 5", "positions = [[0.5, 1.5, 0.7]]"),
                               "fish[0].positions[0]: outside the water"),
    # a head in a mound was "outside the water"
    "fish under the sea bed": (GOOD.replace("count = 5", "positions = [[2.0, 0.1, 0.7]]")
                               + "[seabed]\nmounds = [{center = [2.0, 0.7], radius = 0.4, height = 0.3}]\n",
                               "fish[0].positions[0]: under the sea bed (its head 0.1 m up, the bed 0.3 m there)"),
    "not toml": ("seed = = 1", "not valid TOML"),
    # more than could ever be kept apart in the water: at once, with the bound (place.py `_check_room`)
    "far too many fish": (GOOD.replace("count = 5", "count = 100000"),
                          "fish: too many fish for the tank (100000; no more than"),
    # fewer than that, but more than random placement finds room for: after its rounds, naming who is left
    "too many fish": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [1.0, 0.6, 0.8]")
                      .replace("center = [1.0, 0.3, 0.7]", "center = [0.5, 0.3, 0.4]")
                      .replace("size = [0.3, 0.6, 0.3]", "size = [0.1, 0.2, 0.1]").replace("count = 5", "count = 60"),
                      "no room found to keep 60 fish placed at random a body length apart: "),
    # refused from the counts before any pose is drawn (drawing them first wanted ~30 GB)
    "no positions": (GOOD.replace("count = 5", "positions = []"),
                     "fish[0].positions: empty (leave it out to place `count` fish at random)"),
    # random placement finds no pose at all: what it must keep clear of, said in full
    "no room clear of the walls": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [0.12, 1.2, 3.0]")
                                   .replace("center = [1.0, 0.3, 0.7]", "center = [0.06, 0.3, 2.9]")
                                   .replace("size = [0.3, 0.6, 0.3]", "size = [0.01, 0.01, 0.01]"),
                                   "fish[0]: no room for 5 rainbow-trout: each needs at least 0.21 m of clear water "
                                   "straight ahead (2 body lengths) and, with its body, 0.0625 m from the walls, the "
                                   "surface, the sea bed and the obstacles (room found for 0); give a bigger tank, "
                                   "fewer fish or fewer obstacles"),
    # what an eel needs is mostly the water ahead of it: the message says so (it said "no room for 2 fish"); in
    # a 1.2 m tank it finds room with 2 L ahead (0.6 m) where 5 L (1.5 m) is more than the tank
    "no room for eels": (EELS.replace("size = [2.2, 1.0, 1.0]", "size = [0.8, 1.0, 0.8]"),
                         "fish[0]: no room for 2 european-eel: each needs at least 0.6 m of clear water straight "
                         "ahead (2 body lengths) and, with its body, 0.16 m from the walls"),
    # the sea bed must lie below the surface everywhere (the fish are drawn between the two)
    "flat sea bed at the surface": (GOOD + '[seabed]\nkind = "flat"\nbase = 1.2\n',
                                    "seabed: rises to 1.2 m, not below the surface at 1.2 m (tank.size[1])"),
    "mound above the surface": (GOOD + "[seabed]\nmounds = [{ center = [2.5, 0.7], radius = 0.3, height = 2.0 }]\n",
                                "seabed: rises to 2 m, not below the surface at 1.2 m (tank.size[1])"),
    "grid above the surface": (GOOD + '[seabed]\nkind = "grid"\nheights = [[0.1, 0.1], [0.1, 1.5]]\n',
                               "seabed: rises to 1.5 m, not below"),
    # grids too large to allocate, refused before they are
    "sea bed too fine": (GOOD + "[seabed]\nresolution = 1e-6\nmounds = [{ center = [2.5, 0.7], radius = 0.3, "
                         "height = 0.1 }]\n",
                         "seabed.resolution: 1e-06 m over the 3 × 1.5 m floor (tank.size) makes 4,500,004,500,001 "
                         "heights (no more than 10,000,000)"),
    "sea bed over a huge floor": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [1e4, 1.2, 1e4]")
                                  + "[seabed]\nmounds = [{ center = [2.5, 0.7], radius = 0.3, height = 0.1 }]\n",
                                  "seabed.resolution: 0.05 m over the 10000 × 10000 m floor (tank.size) makes"),
    "long flat tank": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [1e4, 0.05, 1e4]"),
                       "tank.size: 10000 × 0.05 × 10000 m is too long for how thin it is: its lookup grids would "
                       "take up to"),
    "decision interval too long": (GOOD + "[behaviour]\ndecision_interval_s = 1e9\n",
                                   "behaviour.decision_interval_s: must be at most 60"),
    # the file's run is checked as the options are, and named as the file's entries (not --fps, --seconds)
    "fps too high": (GOOD + "[run]\nfps = 1e6\n", "run.fps: must be between 0.1 and 1000"),
    "seconds too long": (GOOD + "[run]\nseconds = 1e9\n", "run.seconds: must be at most 86400"),
    "vector too short": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [3.0, 1.2]"),
                         "tank.size: needs 3 numbers, not 2"),
    "pair too short": (GOOD + "[behaviour]\naltitude_m = [0.1]\n", "behaviour.altitude_m: needs 2 numbers, not 1"),
    "position too short": (GOOD.replace("count = 5", "positions = [[0.5, 0.6]]"),
                           "fish[0].positions[0]: needs 3 numbers, not 2"),
    # given positions are wrong whatever the run does, also where --fish places every fish at random
    "fish inside obstacle, --fish": (GOOD.replace("count = 5", "positions = [[0.2, 0.6, 0.2], [1.0, 0.3, 0.7]]"),
                                     "fish[0].positions[1]: inside obstacles[0]", "--fish", "5"),
    "fish outside the water, --fish": (GOOD.replace("count = 5", "positions = [[0.5, 1.5, 0.7]]"),
                                       "fish[0].positions[0]: outside the water", "--fish", "5"),
    "fish clearance without bound": (GOOD + "[behaviour]\nfish_clearance_lengths = 1e9\n",
                                     "behaviour.fish_clearance_lengths: must be at most 10"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_exits_2_with_one_line(case, tmp_path, capsys):
    text, expected, *options = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out.csv"
    assert main(["tank", str(path), "--out", str(out), "--seconds", "0.1", *options]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"fishmotion: error: scenario {path}: ")  # the file as given, folder and all
    assert expected in err, err
    assert not out.exists()


@pytest.mark.parametrize("case", ["lowest altitude within reach", "altitude of one height", "flat sea bed",
                                  "sea bed of mounds", "grid sea bed", "side by side, tail beats clear",
                                  "one above the other, tail beats clear", "in line head to tail",
                                  "heads drawn just apart", "eels in a tank just long enough"])
def test_a_scenario_near_an_edge_loads(case, tmp_path):
    """Just inside each rule above: the file loads. Trout reach 1.2 − 0.21 = 0.99 m above a level bed; side by
    side, 37.9 mm is where their bodies as their tails beat (`swing_m`, `beat_sweep`) would overlap deeper than
    the tolerance (and heads with drawn headings are refused nearer than that); one above the other, 26.7 mm (the
    beat is sideways); head to tail, 0.24 mm from one's tail tip to the other's head (a bent tail's tip lies
    forward of the straight one's); an eel needs 0.16 + 0.3 + 1.5 + 0.16 = 2.12 m along the tank."""
    text = {"lowest altitude within reach": GOOD + "[behaviour]\naltitude_m = [0.98, 5.0]\n",
            "altitude of one height": GOOD + "[behaviour]\naltitude_m = [0.3, 0.3]\n",
            "flat sea bed": GOOD + "[seabed]\n" + BEDS["flat"],
            "sea bed of mounds": GOOD + "[seabed]\n" + BEDS["mounds"],
            "grid sea bed": GOOD + "[seabed]\n" + BEDS["grid"],
            "side by side, tail beats clear": TWO.format(z=0.7884, h=0.0),
            "one above the other, tail beats clear": TWO.format(z=0.75, h=0.0).replace("[1.5, 0.6, 0.75]]",
                                                                                       "[1.5, 0.6270, 0.75]]"),
            "in line head to tail": TWO.format(z=0.75, h=0.0).replace("[1.5, 0.6, 0.75]]", "[1.3945, 0.6, 0.75]]"),
            "heads drawn just apart": GOOD.replace("count = 5", "positions = [[1.5, 0.6, 0.75], [1.5, 0.6, 0.7884]]"),
            "eels in a tank just long enough": EELS}[case]
    path = tmp_path / "edge.toml"
    path.write_text(text)
    for seed in range(6):  # whatever the seed (headings not given are drawn clear of the rest)
        sc = load_scenario(path, seed=seed)
        assert sc.n_fish == (5 if "altitude" in case or "bed" in case else 2)


@pytest.mark.parametrize("case", ["wall", "bed", "side by side", "one above the other", "nose to tail"])
def test_given_fish_just_clear_of_their_tail_beats_keep_the_guarantees(case, tmp_path):
    """Given 0.5 mm farther than the least the check takes (a wall 15.0 mm from a trout's straight midline, the sea
    bed 2.7 mm below it, two trout side by side 37.9 mm apart, one above the other 26.7 mm, one's nose 0.24 mm
    behind the other's tail tip), 3 s of swimming make no violation. Before the tail beat was checked, a trout
    1 mm from a wall made 8–10 and two 21.5 mm apart overlapped at every step."""
    from fishmotion.tank import tank_simulation

    positions = {"wall": "[[1.5, 0.6, 1.48447]]", "bed": "[[1.5, 0.00315, 0.3]]",
                 "side by side": "[[1.5, 0.6, 0.75], [1.5, 0.6, 0.78838]]",
                 "one above the other": "[[1.5, 0.6, 0.75], [1.5, 0.6272, 0.75]]",
                 "nose to tail": "[[1.5, 0.6, 0.75], [1.60574, 0.6, 0.75]]"}[case]
    path = tmp_path / "near.toml"
    headings = [0.0] * (positions.count("[") - 1)
    path.write_text(GOOD.replace("count = 5", f"positions = {positions}\nheadings_deg = {headings}"))
    sim = tank_simulation(load_scenario(path, seconds=3))
    sim.run(3, 30)
    assert sim.guard.total == 0 and sim.guard.checked_steps == 630, dict(sim.guard.violations)


def test_headings_not_given_are_drawn_clear_of_the_world_and_each_other(tmp_path):
    """Three trout given side by side 40 mm apart, a fourth 20 mm from a wall, none with a heading: for every seed
    they load, each body posed over its tail beat (`tail_beat`, turned to its heading) keeps a step (`step_m`)
    from the world and from every other so posed, at every phase of each (a quarter of the phases, by brute
    force over every pair of midline points, no deeper than the tolerance; drawn again where one did not), each
    seed with headings of its own."""
    from fishmotion.species import get_species
    from fishmotion.state import heading_rotation
    from fishmotion.tank.place import step_m, tail_beat

    path = tmp_path / "close.toml"
    path.write_text(GOOD.replace("count = 5", "positions = [[1.5, 0.6, 0.70], [1.5, 0.6, 0.74], [1.5, 0.6, 0.78], "
                                              "[0.02, 0.6, 0.4]]"))
    trout, step = get_species("rainbow-trout"), step_m("rainbow-trout")
    radius = np.maximum(trout.half_width, trout.half_height) * trout.length_m
    headings = set()
    for seed in range(8):
        sc = load_scenario(path, seed=seed)
        beating = np.stack([sc.position[k] + tail_beat("rainbow-trout") @ heading_rotation(sc.heading[k:k + 1])[0].T
                            for k in range(4)])  # (4 fish, 256 phases, 17, 3)
        for k in range(4):
            assert sc.world.clearance(beating[k].reshape(-1, 3)).min() >= step, (seed, k)
        some = beating[:, ::4]
        for k in range(4):
            for j in range(k + 1, 4):
                for p in range(17):  # point p of fish k, every phase, against every point of fish j, every phase
                    d = np.linalg.norm(some[k][:, None, p, None] - some[j][None, :, :], axis=-1)  # (64, 64, 17)
                    gap = d.min(axis=(0, 1)) - radius[p] - radius - 2 * step
                    assert gap.min() >= -sc.model.guarantees.overlap_tolerance_m, (seed, k, j, p)
        headings.add(tuple(np.round(sc.heading, 6)))
    assert len(headings) == 8


@pytest.mark.parametrize("data", [GOOD.replace("seed = 1", "description = 'café'\nseed = 1").encode("latin-1"),
                                  bytes(range(256))], ids=["latin-1", "binary"])
def test_scenario_not_utf8_exits_2_with_one_line(data, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    out = tmp_path / "out.csv"
    assert main(["tank", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"fishmotion: error: scenario {path}: not UTF-8 text (byte 0x"), err
    assert not out.exists()


def test_a_scenario_with_a_byte_order_mark_loads_as_without(tmp_path):
    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    plain.write_text(GOOD, encoding="utf-8")
    marked.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())  # as some Windows editors save UTF-8
    np.testing.assert_array_equal(load_scenario(marked).position, load_scenario(plain).position)


@pytest.mark.parametrize("count", [10**8, 10**9])
def test_far_too_many_fish_are_refused_from_the_counts(tmp_path, monkeypatch, count):
    """A hundred million or a billion fish, in a file or by --fish: refused by the capacity bound before a pose is
    drawn (drawing them first wanted ~10 and ~100 GB; a draw here fails the test instead)."""
    from fishmotion.errors import FishmotionError
    from fishmotion.tank import place

    def no_draw(*args, **kwargs):
        raise AssertionError("poses drawn before the capacity check")

    monkeypatch.setattr(place, "_draw", no_draw)
    path = tmp_path / "many.toml"
    path.write_text(GOOD.replace("count = 5", f"count = {count}"))
    expected = rf"fish: too many fish for the tank \({count}; no more than"
    with pytest.raises(FishmotionError, match=expected):
        load_scenario(str(path))
    path.write_text(GOOD)
    with pytest.raises(FishmotionError, match=expected):
        load_scenario(str(path), fish=count)


def test_empty_scenario_name_is_unknown(tmp_path, capsys):
    """'' is no file (as a path it is the working directory): the unknown-scenario line."""
    from fishmotion.errors import FishmotionError

    with pytest.raises(FishmotionError, match="unknown scenario ''"):
        load_scenario("")
    out = tmp_path / "out.csv"
    assert main(["tank", "", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().startswith("fishmotion: error: unknown scenario ''")
    assert not out.exists()


def test_a_sea_bed_of_no_mounds_is_flat(tmp_path):
    """[seabed] with a base only (kind "mounds", none given) is level: 2 × 2 heights, not a raster of the floor."""
    path = tmp_path / "flat.toml"
    path.write_text(GOOD + "[seabed]\nbase = 0.1\n")
    bed = load_scenario(str(path)).world.seabed
    assert bed.heights.shape == (2, 2)
    np.testing.assert_allclose(bed.height_at([0.0, 1.7, 3.0], [0.0, 0.4, 1.5]), 0.1)


@pytest.mark.parametrize("args, message", [
    (["nope"], "unknown scenario 'nope'; give a .toml file or one of: large-100k, large-10k, paper-50, paper-fig13"),
    (["--fish", "0"], "--fish must be a whole number ≥ 1, got 0"),
    (["--seconds", "-1"], "--seconds must be a positive finite number, got -1"),
    (["--fps", "0"], "--fps must be between 0.1 and 1000, got 0"),
])
def test_bad_arguments_exit_2_with_one_line(args, message, tmp_path, capsys):
    out = tmp_path / "out.csv"
    assert main(["tank", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fishmotion: error: ") and message in err
    assert not out.exists()


def test_same_seed_gives_identical_tables(tmp_path, capsys):
    paths = [tmp_path / f"run{i}.csv" for i in range(3)]
    for path, seed in zip(paths, (5, 5, 6), strict=True):
        assert main(["tank", "paper-50", "--out", str(path), "--fish", "12", "--seconds", "2", "--seed",
                     str(seed)]) == 0
    a, b, c = (p.read_bytes() for p in paths)
    assert a == b
    assert a != c
    assert "violations 0" in capsys.readouterr().err


def test_a_tank_mostly_taken_by_obstacles_still_loads(tmp_path):
    """Only an obstacle that holds the whole tank is refused as filling it: a box leaving a shell of water 15 cm
    wide, or 64 thin pillars on a grid, load (a check of 512 points inside obstacles refused both)."""
    shell = tmp_path / "shell.toml"
    shell.write_text(GOOD.replace("center = [1.0, 0.3, 0.7]\nsize = [0.3, 0.6, 0.3]",
                                  "center = [1.5, 0.6, 0.75]\nsize = [2.7, 1.1, 1.35]")
                     .replace("count = 5", "positions = [[0.075, 0.6, 0.3]]\nheadings_deg = [-90]"))
    assert load_scenario(shell).n_fish == 1
    pillars = tmp_path / "pillars.toml"
    pillars.write_text("[tank]\nsize = [2.0, 1.0, 2.0]\n[[fish]]\ncount = 5\n" + "".join(
        f'[[obstacles]]\nshape = "cylinder"\ncenter = [{x}, 0.5, {z}]\nradius = 0.01\nheight = 1.0\n'
        for x in np.arange(0.125, 2.0, 0.25) for z in np.arange(0.125, 2.0, 0.25)))
    assert load_scenario(pillars).n_fish == 5


def test_summary_of_a_tank_before_its_first_step():
    """A tank not yet stepped (or run for less than a step) has a summary too: nothing measured, nothing held."""
    from fishmotion.tank import summary, tank_simulation

    text = summary(tank_simulation(load_scenario("paper-fig13", fish=5, seconds=1)))
    assert "steps 0," in text and "0 steps/s" in text
    assert "held still 0 times" in text
    assert "none measured (no step run)" in text
    assert "time per stage: none" in text
    assert "a fish-second: none (no time simulated)" in text


def test_summary_gives_rates_a_fish_second():
    from fishmotion.tank import summary, tank_simulation

    sim = tank_simulation(load_scenario("paper-fig13", fish=20, seconds=2))
    sim.run(2.0, 30.0, [])
    (line,) = [x for x in summary(sim).splitlines() if x.startswith("a fish-second: ")]
    turns = sum(sim.brain.chosen[k] for k in ("c-turn", "l-turn", "s-turn"))
    assert turns > 0
    fish_s = 20 * sim.state.time
    assert fish_s == pytest.approx(40.0)
    assert line == (f"a fish-second: {turns / fish_s:.2f} turns (C, L, S), {sim.brain.stuck / fish_s:.2f} decisions "
                    f"with no free candidate, {sim.brain.rail.held / fish_s:.3f} holds")


def test_summary_says_a_clearance_no_body_came_near_enough_to_measure_is_a_bound(tmp_path):
    """A trout alone in the middle of a 20 m tank: no body comes near enough the world for its points to be
    measured, and the bound the heads give (895 mm, where the table's points lie 2.9 m from the world) is not
    printed as the smallest clearance."""
    from fishmotion.tank import summary, tank_simulation

    path = tmp_path / "big.toml"
    path.write_text("[tank]\nsize = [20.0, 20.0, 20.0]\n[[fish]]\npositions = [[10.0, 3.0, 10.0]]\n"
                    "headings_deg = [0]\n")
    sim = tank_simulation(load_scenario(path, seconds=1))
    sim.run(0.2, 30.0, [])
    text = summary(sim)
    assert sim.guard.clearance_bound and "smallest clearance to the world" not in text, text
    assert f"no fish within {sim.guard.smallest_clearance * 1000:.0f} mm of the world" in text
    near = tank_simulation(load_scenario("paper-fig13", fish=20, seconds=1))
    near.run(0.2, 30.0, [])
    assert not near.guard.clearance_bound and "smallest clearance to the world" in summary(near)


def test_given_fish_without_headings_are_checked_by_their_heads_only_under_fish(tmp_path):
    """A head 3 cm from a wall, its heading left to the draw: whether its body fits depends on the draws before
    it, which a run with --fish (all placed at random) does not make; that run checks the head alone (the file's
    own run checks the body at the heading it draws)."""
    path = tmp_path / "near_wall.toml"
    path.write_text(GOOD + '[[fish]]\nspecies = "rainbow-trout"\npositions = [[0.03, 0.6, 0.75]]\n')
    for seed in range(1, 9):
        assert load_scenario(path, fish=10, seed=seed).n_fish == 10


def test_fish_asked_for_are_shared_out_among_the_groups_exactly(tmp_path):
    """--fish N over groups is N fish in all, each group's share whole and ≥ 0 by the largest remainders: 2 over
    groups of 1, 3, 3, 3 made −1, 1, 1, 1 (each rounded, the first given the difference) and simulated 3 fish."""
    from fishmotion.tank.scenario import _shares

    path = tmp_path / "groups.toml"
    path.write_text(GOOD.replace("count = 5", "count = 1\n[[fish]]\ncount = 3\n[[fish]]\ncount = 3\n[[fish]]\n"
                                              "count = 3"))
    assert load_scenario(path, fish=2).n_fish == 2
    assert _shares(2, [1, 3, 3, 3]) == [0, 1, 1, 0]
    assert _shares(10, [1, 3, 3, 3]) == [1, 3, 3, 3] and _shares(7, [0, 5]) == [0, 7]
    for total in range(30):
        shares = _shares(total, [2, 7, 1, 5])
        assert sum(shares) == total and min(shares) >= 0
        assert all(abs(s - total * w / 15) < 1 for s, w in zip(shares, [2, 7, 1, 5], strict=True))


def _lengths_and_segments_apart(sc, seed):
    """(N,) body lengths of a loaded scenario's fish; asserts, by brute force over every pair of segments (body
    and the 2 L of water ahead, `place._separate`), that none comes nearer than the shorter one's gap."""
    from fishmotion import get_species
    from fishmotion.tank.place import FRONT_LENGTHS, GAP_LENGTHS, _forward
    from fishmotion.tank.sense import segment_segment

    length = np.array([get_species(n).length_m for n in sc.species_names])[sc.species]
    f = _forward(sc.heading)
    tails, fronts = sc.position - f * length[:, None], sc.position + f * FRONT_LENGTHS * length[:, None]
    for a in range(sc.n_fish):
        for b in range(a + 1, sc.n_fish):
            d = segment_segment(*fronts[a], *tails[a], *fronts[b], *tails[b])
            assert d >= GAP_LENGTHS * min(length[a], length[b]) - 1e-9, (seed, a, b, d)
    return length


def test_long_fish_short_of_water_ahead_are_placed_with_less(tmp_path):
    """8 eels (0.3 m) among 30 trout and 30 goldfish in paper-fig13's world: 5 L of clear water ahead is 1.5 m,
    half the tank, and with it alone placement found room at 2 seeds of 8 (seed 4: 6 such places for eels in
    3,840 draws). Fish short of it are drawn with 3.5 L, then 2 L (place.AHEAD_STEPS): 7 seeds of 8 loaded; and
    a fish still crowded then takes the first clear place of SEARCH_DRAWS: all 8 load. Every random fish keeps 5,
    3.5 or 2 L ahead clear of the world, few take less than 5 L, and (by brute force over every pair of
    segments, body and 2 L ahead) none comes within a body length of another."""
    from tank_helpers import mixed_fig13

    from fishmotion.errors import FishmotionError
    from fishmotion.tank.place import AHEAD_STEPS, ROOM_LENGTHS, _forward

    path = mixed_fig13(tmp_path)
    loaded, short = 0, {}
    for seed in range(1, 9):
        try:
            sc = load_scenario(path, seed=seed)
        except FishmotionError:
            continue
        loaded += 1
        length = _lengths_and_segments_apart(sc, seed)
        # the 6 points of the run ahead that place._draw measures, as a share of the run: the longest run of
        # AHEAD_STEPS whose points are all clear
        run = np.linspace(0.0, 1.0, 6)[None, :, None] * length[:, None, None] * _forward(sc.heading)[:, None, :]
        longest = np.zeros(sc.n_fish)
        for ahead in AHEAD_STEPS[::-1]:
            points = (sc.position[:, None, :] + ahead * run).reshape(-1, 3)
            clear = sc.world.clearance(points).reshape(sc.n_fish, -1).min(axis=1) >= ROOM_LENGTHS * length + 0.01
            longest[clear] = ahead
        assert (longest > 0).all(), seed
        for name in sc.species_names:
            short[name] = short.get(name, 0) + int((longest[sc.species == sc.species_names.index(name)] <
                                                    AHEAD_STEPS[0]).sum())
    assert loaded == 8
    # the eels use the shorter runs (9 of 64), a few trout and goldfish redrawn beside them too (10 of 480): the
    # rest keep 5 L
    assert 0 < short["european-eel"] <= 0.25 * 8 * loaded
    assert short["rainbow-trout"] + short["goldfish"] <= 0.05 * 60 * loaded


def test_several_species_placed_at_random_keep_apart(tmp_path):
    """Trout, goldfish and eels (40 + 40 + 8) with a given trout and goldfish: longer species are placed first
    (3 eels among 20 trout and goldfish gave up with 4 seeds of 12, 40 + 40 + 6 with all 8 tried) and every
    random fish is looked at again each round, since a redrawn eel may crowd a short fish kept before it. By
    brute force over every pair of segments (body and the water ahead, `place._separate`): none nearer than
    the shorter one's gap, and nearly every seed loads."""
    from fishmotion.errors import FishmotionError

    path = tmp_path / "mixed.toml"
    path.write_text("seed = 1\n[tank]\nsize = [3.0, 1.2, 1.5]\n"
                    "[[fish]]\nspecies = \"rainbow-trout\"\ncount = 40\n[[fish]]\nspecies = \"goldfish\"\ncount = 40\n"
                    "[[fish]]\nspecies = \"european-eel\"\ncount = 8\n"
                    "[[fish]]\npositions = [[1.5, 0.6, 0.75]]\nheadings_deg = [0.0]\n"
                    "[[fish]]\nspecies = \"goldfish\"\npositions = [[0.5, 0.6, 0.3]]\nheadings_deg = [90.0]\n")
    loaded = 0
    for seed in range(6):
        try:
            sc = load_scenario(path, seed=seed)
        except FishmotionError:
            continue
        loaded += 1
        _lengths_and_segments_apart(sc, seed)
    assert loaded >= 5


def test_scenario_by_option_is_the_scenario_by_position(tmp_path, capsys):
    """`tank --scenario S` is `tank S` (as `demo` has it); two that differ are refused with one line."""
    by_position, by_option = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["tank", "paper-50", "--fish", "3", "--seconds", "0.2", "--out", str(by_position)]) == 0
    assert main(["tank", "--scenario", "paper-50", "--fish", "3", "--seconds", "0.2", "--out", str(by_option)]) == 0
    assert by_position.read_bytes() == by_option.read_bytes()
    capsys.readouterr()
    assert main(["tank", "paper-50", "--scenario", "paper-fig13", "--out", str(tmp_path / "c.csv")]) == 2
    err = capsys.readouterr().err
    assert err == "fishmotion: error: two scenarios given: 'paper-50' and --scenario 'paper-fig13'\n"
    assert not (tmp_path / "c.csv").exists()
