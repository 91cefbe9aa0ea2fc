"""The paper's tanks for a simulated half minute or minute, over several seeds: nothing is ever violated.

paper-fig13 (Fig. 13: 100 fish, 11 cubes, uneven sea bed) at its shipped seed for 60 s and at two more seeds for
30 s, and paper-50 (50 fish, 10 obstacles) at seed 2 for 30 s: every step checked, zero violations. The seeds are
ones where fish used to be hemmed in by a cube or a corner and pressed into each other in confined water (the
guard rail now holds such a fish still instead). About five minutes on two cores in all.
"""

from __future__ import annotations

import pytest

from fishmotion.tank import load_scenario, summary, tank_simulation


@pytest.mark.parametrize(("name", "seed", "seconds"), [
    ("paper-fig13", 1, 60.0),
    ("paper-fig13", 2, 30.0),
    ("paper-fig13", 3, 30.0),
    ("paper-50", 2, 30.0),
])
def test_paper_tanks_without_violations(name, seed, seconds):
    sc = load_scenario(name, seconds=seconds, seed=seed)
    sim = tank_simulation(sc)
    sim.run(sc.seconds, 30.0, [])
    g = sim.guard
    assert sim.steps >= int(seconds * 200)
    assert g.checked_steps == sim.steps  # checked every step
    assert g.total == 0, summary(sim)
    assert g.smallest_clearance > 0 and g.smallest_gap > -sc.model.guarantees.overlap_tolerance_m
    # they did decide and move: avoidance was used, they cruised with variety, and most swim at the end (a fish
    # held still by the guard rail stays until a way out is free)
    kinds = ("s-turn", "l-turn", "c-turn") + (("ascend", "descend") if seconds >= 60 else ())
    for kind in kinds:
        assert sim.brain.chosen[kind] > 0, kind
    assert sim.brain.chosen["burst"] > 0
    moving = sim.state.speed > 0.0
    assert moving.mean() > 0.4, summary(sim)

