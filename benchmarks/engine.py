"""Steps per second of the engine for 1, 100, 10k and 100k cruising fish, with a pose every step, against a plain
per-fish Python loop (the same model written fish by fish) measured in the same run.

    python benchmarks/engine.py [--quick]

The baseline is timed on min(N, 200) fish and scaled to N (it is linear in N); the ratio column is engine/baseline.
The engine's pose is `skeleton.pose_now`: every fish's motion gesture evaluated inside the pose kernel, equal bit for
bit to `pose_points(..., current_gesture(...))` (tests/test_skeleton.py), without the (N, 17) gesture array.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from fishmotion import FishState, Simulation, default_library, get_species, heading_rotation
from fishmotion.skeleton import pose_now
from fishmotion.species import SpeciesTable


def tank_of(n, table, seed=0):
    rng = np.random.default_rng(seed)
    return FishState(species=np.zeros(n, int), position=rng.uniform(0, 10, (n, 3)),
                     rotation=heading_rotation(rng.uniform(-np.pi, np.pi, n)),
                     speed=np.full(n, table.cruise_speed_mps[0]), phase=rng.uniform(0, 2 * np.pi, n))


def engine_rate(n, table, lib, seconds):
    sim = Simulation(table, lib, tank_of(n, table))
    st = sim.state
    dt = 1 / 200

    def one():
        sim.step(dt)
        pose_now(table, lib, st)

    one()  # compile / warm caches
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        one()
        steps += 1
    return steps / (time.perf_counter() - t0)


def python_loop_rate(n, sp, seconds):
    """The same cruise physics and pose, one fish at a time in plain Python (math module)."""
    rng = np.random.default_rng(0)
    L, b = sp.length_m, sp.glide_drag
    uc = sp.cruise_speed_mps / L
    k = 2 * math.pi / sp.wavelength_m
    omega = 2 * math.pi * sp.wave_speed_mps / sp.wavelength_m
    xs = list(sp.points_m)
    amp = [a * L for a in sp.amplitude]
    fish = [{"pos": list(rng.uniform(0, 10, 3)), "h": float(rng.uniform(-3, 3)), "u": uc, "ph": 0.0}
            for _ in range(n)]
    dt = 1 / 200
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for f in fish:
            f["ph"] += omega * dt
            f["u"] += dt * b * (uc * uc - f["u"] * abs(f["u"]))
            ch, sh = math.cos(f["h"]), math.sin(f["h"])
            d = f["u"] * L * dt
            f["pos"][0] += ch * d
            f["pos"][2] -= sh * d
            zs = [a * math.sin(k * x - f["ph"]) for a, x in zip(amp, xs)]
            bx = bz = 0.0
            pts = [tuple(f["pos"])]
            for i in range(16):
                ds, dz = xs[i + 1] - xs[i], zs[i + 1] - zs[i]
                psi = math.atan2(-dz, ds)
                bx -= ds * math.cos(psi)
                bz += ds * math.sin(psi)
                pts.append((f["pos"][0] + ch * bx - sh * bz, f["pos"][1], f["pos"][2] - sh * bx - ch * bz))
        steps += 1
    return steps / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter timings")
    args = ap.parse_args()
    seconds = 0.5 if args.quick else 2.0
    sp = get_species("rainbow-trout")
    table = SpeciesTable.of((sp,))
    lib = default_library()
    print(f"{'fish':>8} {'engine steps/s':>15} {'python loop steps/s':>20} {'ratio':>8} {'fish-steps/s':>14}")
    for n in (1, 100, 10_000, 100_000):
        rate = engine_rate(n, table, lib, seconds)
        m = min(n, 200)
        base = python_loop_rate(m, sp, seconds) * m / n
        print(f"{n:>8} {rate:>15.1f} {base:>20.2f} {rate / base:>8.1f} {rate * n:>14.3g}")


if __name__ == "__main__":
    main()
