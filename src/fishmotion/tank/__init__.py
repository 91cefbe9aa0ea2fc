"""The tank: many autonomous fish that sense, choose a feasible motion and steer (Sec. VI.2, Fig. 13).

    >>> from fishmotion.tank import load_scenario, summary, tank_simulation
    >>> sim = tank_simulation(load_scenario("paper-fig13", seconds=2))   # doctest: +SKIP
    >>> sim.run(2, 30, [])                                              # doctest: +SKIP
    >>> print(summary(sim))                                             # doctest: +SKIP

A step is sense → decide (`decide.Brain`, the Simulation's behaviour) → play → propel → check
(`guarantees.Guard`, its after_step). ``sim.scene`` is the `world.World` (size, obstacles, seabed) for renderers.
"""

from __future__ import annotations

import os

# OpenMP threads that spin between kernel launches take the cores other work needs on a small, shared machine
# (a 10k tank while another process keeps one of two cores busy: 30–38 steps/s spinning, 57–62 sleeping; on an
# idle machine spinning wins, 77–91 against 60–64: set OMP_WAIT_POLICY=active on a machine of your own). Set
# before the first parallel kernel runs (the user's value wins).
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import numpy as np  # noqa: E402

from ..errors import FishmotionError  # noqa: E402
from ..motions import default_library  # noqa: E402
from ..simulation import Simulation  # noqa: E402
from ..species import SpeciesTable, get_species  # noqa: E402
from ..state import FishState, heading_rotation  # noqa: E402
from .decide import Brain  # noqa: E402
from .guarantees import Guard  # noqa: E402
from .scenario import Scenario, load_scenario, scenario_names  # noqa: E402
from .world import Obstacle, Seabed, World  # noqa: E402

__all__ = ["Obstacle", "Scenario", "Seabed", "World", "load_scenario", "scenario_names", "summary",
           "tank_simulation", "violations_line"]


def tank_simulation(scenario: Scenario | str | os.PathLike) -> Simulation:
    """A Simulation of the scenario's fish (a `load_scenario`, or a shipped name or TOML file to load), cruising
    from their placed poses; checks every step.

    ``sim.brain`` (decisions, motions chosen) and ``sim.guard`` (violations, smallest clearance) hold the counts.
    """
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    table = SpeciesTable.of(tuple(get_species(n) for n in scenario.species_names))
    lib = default_library()
    rng = np.random.default_rng(scenario.seed)
    state = FishState(
        species=scenario.species,
        position=scenario.position.copy(),
        rotation=heading_rotation(scenario.heading),
        speed=table.cruise_speed_mps[scenario.species].copy(),
        phase=rng.uniform(0.0, 2 * np.pi, scenario.n_fish),
    )
    brain = Brain(scenario.world, scenario.model.behaviour, scenario.seed, placed_altitude=scenario.altitude)
    guard = Guard.of(scenario.world, table, lib, scenario.model.guarantees.overlap_tolerance_m)
    sim = Simulation(table, lib, state, behaviour=brain, scene=scenario.world, after_step=guard)
    sim.brain, sim.guard = brain, guard
    return sim


TURNS = ("c-turn", "l-turn", "s-turn")


def summary(sim: Simulation, wall_s: float | None = None) -> str:
    """The end-of-run report: fish, steps, steps/s, violations by kind, motions chosen, smallest clearances."""
    if not hasattr(sim, "guard"):
        raise FishmotionError("summary reports on a tank's simulation (tank_simulation), not a single motion's")
    g, b = sim.guard, sim.brain
    spent = sum(v for k, v in sim.timings.items() if not k.startswith("output"))
    wall = spent if wall_s is None else wall_s
    rate = sim.steps / wall if wall > 0 else 0.0
    rail = b.rail  # made at the first step: none where no step has run
    held, held_for = (rail.held, rail.held_for) if rail is not None else (0, {})
    fish_s = sim.state.n * sim.state.time  # rates a fish-second compare runs of other sizes and lengths
    turns = sum(v for k, v in b.chosen.items() if k in TURNS)
    lines = [
        f"fish {sim.state.n}, steps {sim.steps}, simulated {sim.state.time:.2f} s, {rate:.0f} steps/s",
        violations_line(g),
        "motions chosen: " + (", ".join(f"{k} {v}" for k, v in sorted((+b.chosen).items())) or "none")
        + f"; replanned {_times(b.replanned)}; no free candidate {_times(b.stuck)}; held still {_times(held)}"
        + (" (" + ", ".join(f"{k} {v}" for k, v in sorted(held_for.items())) + ")" if held_for else ""),
        (f"a fish-second: {turns / fish_s:.2f} turns (C, L, S), {b.stuck / fish_s:.2f} decisions with no free "
         f"candidate, {held / fish_s:.3f} holds" if fish_s > 0 else "a fish-second: none (no time simulated)"),
        ("smallest clearance to the world: none measured (no step run)" if not g.checked_steps else
         (f"no fish within {g.smallest_clearance * 1000:.0f} mm of the world, " if g.clearance_bound else
          f"smallest clearance to the world {g.smallest_clearance * 1000:.1f} mm, ")
         + (f"between bodies {g.smallest_gap * 1000:.1f} mm" if np.isfinite(g.smallest_gap)
            else "one fish: no gap between bodies" if sim.state.n == 1
            else f"no two bodies within {g.exact_m * 1000:.0f} mm")),
        "time per stage: " + (", ".join(f"{_stage_label(k)} {v:.2f} s" for k, v in sim.timings.items()) or "none"),
    ]
    if g.first:
        lines.append("first violations (time s, fish, kind): " + ", ".join(map(str, g.first)))
    return "\n".join(lines)


def violations_line(guard: Guard) -> str:
    """The summary's line on the guarantees: "violations 0: wall 0, surface 0, …" (the demo prints it too)."""
    return f"violations {guard.total}: " + ", ".join(f"{k} {v}" for k, v in guard.violations.items())


def _times(n: int) -> str:
    return "once" if n == 1 else f"{n} times"


def _stage_label(key: str) -> str:
    """A timing's name as the summary shows it: "output:ParquetWriter" (the run waiting on a sink) as "writing
    parquet"."""
    if key.startswith("output:"):
        return "writing " + key.removeprefix("output:").removesuffix("Writer").lower()
    return key
