"""The paper's tank (Fig. 13: 100 fish, 11 cubes, uneven sea bed) for a simulated minute: nothing is violated.

Takes about a minute and a half on two cores (12 600 steps of 100 fish with sensing, decisions and checks).
"""

from __future__ import annotations

from fishmotion.tank import load_scenario, summary, tank_simulation


def test_sixty_seconds_of_paper_fig13_without_violations():
    sc = load_scenario("paper-fig13", seconds=60.0)
    sim = tank_simulation(sc)
    sim.run(sc.seconds, 30.0, [])
    g = sim.guard
    assert sim.state.n == 100 and sim.steps >= 12_000
    assert g.checked_steps == sim.steps  # checked every step
    assert g.total == 0, summary(sim)
    assert g.smallest_clearance > 0 and g.smallest_gap > -sc.model.guarantees.overlap_tolerance_m
    # they did decide: every kind of avoidance was used, and they cruised with variety
    for kind in ("s-turn", "l-turn", "c-turn", "ascend", "descend"):
        assert sim.brain.chosen[kind] > 0, kind
    assert sim.brain.chosen["burst"] > 0
