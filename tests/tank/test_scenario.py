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


BAD = {
    "unknown key": (GOOD.replace("seed = 1", "seed = 1\ncolour = 'red'"), "colour: unknown key"),
    "unknown nested key": (GOOD.replace('shape = "box"', 'shape = "box"\nweight = 3'),
                           "obstacles[0].weight: unknown key"),
    "wrong type": (GOOD.replace("count = 5", 'count = "five"'), "fish[0].count"),
    "negative size": (GOOD.replace("size = [0.3, 0.6, 0.3]", "size = [0.3, -0.6, 0.3]"),
                      "obstacles[0].size: must be positive"),
    "negative tank": (GOOD.replace("size = [3.0, 1.2, 1.5]", "size = [3.0, 0.0, 1.5]"),
                      "tank.size: must be positive"),
    "unknown shape": (GOOD.replace('shape = "box"', 'shape = "cone"'), "obstacles[0].shape"),
    "sphere without radius": (GOOD.replace('shape = "box"', 'shape = "sphere"'), "obstacles[0].radius: required"),
    "unknown species": (GOOD.replace('"rainbow-trout"', '"shark"'), "fish[0].species: unknown species"),
    "no tank": (GOOD.replace("[tank]\nsize = [3.0, 1.2, 1.5]", ""), "tank: required"),
    "fish inside obstacle": (GOOD.replace("count = 5", "positions = [[0.2, 0.6, 0.2], [1.0, 0.3, 0.7]]"),
                             "fish[0].positions[1]: inside obstacles[0]"),
    "fish outside the water": (GOOD.replace("count = 5", "positions = [[0.5, 1.5, 0.7]]"),
                               "fish[0].positions[0]: outside the water"),
    "not toml": ("seed = = 1", "not valid TOML"),
    # more than could ever be kept apart in the water: at once, with the bound (place.py `_check_room`)
    "far too many fish": (GOOD.replace("count = 5", "count = 100000"),
                          "fish: too many fish for the tank (100000; no more than"),
    # fewer than that, but more than random placement finds room for: after its rounds, with how many it placed
    "too many fish": (GOOD.replace("count = 5", "count = 300"), "no room to keep them apart ("),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_exits_2_with_one_line(case, tmp_path, capsys):
    text, expected = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out.csv"
    assert main(["tank", str(path), "--out", str(out), "--seconds", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("fishmotion: error: scenario bad.toml: ")
    assert expected in err, err
    assert not out.exists()


@pytest.mark.parametrize("args", [["nope"], ["--fish", "0"], ["--seconds", "-1"], ["--fps", "0"]])
def test_bad_arguments_exit_2_with_one_line(args, tmp_path, capsys):
    out = tmp_path / "out.csv"
    assert main(["tank", *args, "--out", str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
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


def test_summary_of_a_tank_before_its_first_step():
    """A tank not yet stepped (or run for less than a step) has a summary too: nothing measured, nothing held."""
    from fishmotion.tank import summary, tank_simulation

    text = summary(tank_simulation(load_scenario("paper-fig13", fish=5, seconds=1)))
    assert "steps 0," in text and "0 steps/s" in text
    assert "held still 0 times" in text
    assert "none measured (no step run)" in text
    assert "time per stage: none" in text
