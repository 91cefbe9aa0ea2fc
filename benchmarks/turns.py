"""Steps per second for 10k fish, each in one of the nine motions and at its own stage, all advancing together.

    python benchmarks/turns.py [--fish N] [--quick]

Fish are started on their motions in eight waves 0.1 s apart, so stages differ across the school; the table
gives the step (play + propel) and the step with a pose, against all-cruising fish measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fishmotion import FishState, Simulation, default_library, get_species, heading_rotation, start_motion
from fishmotion.play import current_gesture
from fishmotion.skeleton import pose_points
from fishmotion.species import SpeciesTable


def school(n, table, lib, mixed, seed=0):
    rng = np.random.default_rng(seed)
    state = FishState(species=np.zeros(n, int), position=rng.uniform(0, 20, (n, 3)),
                      rotation=heading_rotation(rng.uniform(-np.pi, np.pi, n)),
                      speed=np.full(n, table.cruise_speed_mps[0]), phase=rng.uniform(0, 2 * np.pi, n))
    sim = Simulation(table, lib, state)
    if mixed:
        motion = np.arange(n) % len(lib.names)
        wave = rng.integers(0, 8, n)
        side = rng.choice([-1.0, 1.0], n)
        for w in range(8):  # eight start times; each wave starts every motion kind at once (no loop over fish)
            for m in range(len(lib.names)):
                start_motion(lib, table, state, (motion == m) & (wave == w), m, side=side)
            for _ in range(20):
                sim.step(1 / 200)
    return sim


def rate(sim, seconds, pose):
    st, lib, table = sim.state, sim.library, sim.table
    dt = 1 / 200
    sim.step(dt)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        sim.step(dt)
        if pose:
            pose_points(table, st.species, st.position, st.rotation, st.phase, st.intensity, current_gesture(lib, st))
        steps += 1
    return steps / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fish", type=int, default=10_000)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    seconds = 0.5 if args.quick else 2.0
    table = SpeciesTable.of((get_species("rainbow-trout"),))
    lib = default_library()
    mixed = school(args.fish, table, lib, True)
    pairs = {(m, s) for m, s in zip(mixed.state.motion, mixed.state.stage)}
    print(f"{args.fish} fish in {len(set(mixed.state.motion))} motions, {len(pairs)} (motion, stage) pairs at once")
    print(f"{'school':>14} {'step/s':>9} {'step+pose/s':>12}")
    for label, sim in (("all cruising", school(args.fish, table, lib, False)), ("mixed motions", mixed)):
        print(f"{label:>14} {rate(sim, seconds, False):>9.1f} {rate(sim, seconds, True):>12.1f}")


if __name__ == "__main__":
    main()
