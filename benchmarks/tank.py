"""Steps per second of the tank at 100, 1k, 10k and 100k fish, beside Mesa's boid flockers at the same N.

    python benchmarks/tank.py                 # fishmotion only, unless .venv-bench exists
    python -m venv .venv-bench && .venv-bench/bin/pip install mesa    # once, for the Mesa column

A tank step is the whole recipe — sense, decide (candidate paths swept against world and neighbours), play,
propel, and the guarantee checks — with poses computed only at recorded frames (30 fps), timed after the first
3 s (--settle): freshly placed fish all make their first decision at once, and only then meet each other as
they will go on doing (large-10k, fish placed at their preferred heights: 101, 75, 66 and 73 steps/s over the
legs to 1, 3, 6 and 10 s, in one process). Rows: 100 fish in paper-fig13
(11 cubes); 1k fish in large-10k's tank (44 obstacles, a tenth of its density); 10k in large-10k; 100k in
large-100k (100 obstacles); the large ones decide ten times a second (their scenario's decision_interval_s).
Mesa runs its BoidFlockers example (2-D, vision 10, default rules) at the density of its defaults (100 boids
in 100 × 100) in the venv's own interpreter, measured in the same run; Mesa is not a dependency of fishmotion.
A Mesa row whose first step would take longer than --mesa-budget seconds (estimated from the previous row, its
cost grows as N²) is skipped and the estimate shown. sim s/wall s is how many simulated seconds a wall second
makes (steps of 1/210 s at 30 fps). CPU ms/step is the process's CPU time over the timed steps
(all threads): on a shared machine it moves less than wall time when other jobs take the cores.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

ROWS = (  # fish, scenario, simulated seconds measured
    (100, "paper-fig13", 2.0),
    (1_000, "large-10k", 1.0),
    (10_000, "large-10k", 0.5),
    (100_000, "large-100k", 0.1),
)

# simulated seconds run before timing: freshly placed fish all decide at once; the step costs a quarter more once
# they meet each other (sessions before the ninth timed after 1 s; until the twenty-fifth, placed through the
# water column, the fish also climbed or dived to their heights first: 8,000 of 10k in large-10k's first 0.5 s)
SETTLE_S = 3.0

MESA = r"""
import json, os, sys, time, types
import mesa
pkg = types.ModuleType("mesa.examples")  # the examples package imports every example (and their extras)
pkg.__path__ = [os.path.join(os.path.dirname(mesa.__file__), "examples")]
sys.modules["mesa.examples"] = pkg
from mesa.examples.basic.boid_flockers.model import BoidFlockers
n, budget = int(sys.argv[1]), float(sys.argv[2])
side = 100 * (n / 100) ** 0.5
t0 = time.perf_counter()
m = BoidFlockers(population_size=n, width=side, height=side, seed=1)
build = time.perf_counter() - t0
steps, t0 = 0, time.perf_counter()
while steps < 3 or time.perf_counter() - t0 < min(budget, 5.0):
    m.step()
    steps += 1
    if time.perf_counter() - t0 > budget:
        break
print(json.dumps({"steps_per_s": steps / (time.perf_counter() - t0), "version": mesa.__version__}))
"""


def run_tank(n, scenario, seconds, settle=SETTLE_S):
    from fishmotion.tank import load_scenario, tank_simulation

    t0 = time.perf_counter()
    sim = tank_simulation(load_scenario(scenario, fish=n, seconds=seconds))
    setup = time.perf_counter() - t0
    sim.run(settle, 30.0, [])  # the first decisions of freshly placed fish (all at once) are not steady state
    sim.timings.clear()
    sim.brain.timings.clear()
    steps0, t_sim0 = sim.steps, sim.state.time
    t0, c0 = time.perf_counter(), time.process_time()
    sim.run(seconds, 30.0, [])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    g = sim.guard
    return {"steps_per_s": (sim.steps - steps0) / wall, "steps": sim.steps - steps0, "setup_s": setup,
            "realtime": (sim.state.time - t_sim0) / wall,
            "cpu_ms": cpu * 1e3 / (sim.steps - steps0),
            "share": {k: v / wall for k, v in {**sim.timings, **{f"behaviour:{k}": v for k, v in
                                                             sim.brain.timings.items()}}.items()},
            "violations": g.total,
            "clearance_mm": g.smallest_clearance * 1000}


def run_mesa(python, n, budget):
    out = subprocess.run([str(python), "-c", MESA, str(n), str(budget)], capture_output=True, text=True,
                         timeout=budget * 4 + 600)
    if out.returncode:
        raise RuntimeError(out.stderr.strip().splitlines()[-1])
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-fish", type=int, default=100_000)
    ap.add_argument("--mesa", default=str(ROOT / ".venv-bench" / "bin" / "python"), help="Python with mesa")
    ap.add_argument("--mesa-budget", type=float, default=60.0, help="seconds one Mesa row may take")
    ap.add_argument("--settle", type=float, default=SETTLE_S, help="simulated seconds run before timing")
    args = ap.parse_args()
    mesa = Path(args.mesa)
    if not mesa.is_file():
        print(f"(no {mesa}: python -m venv .venv-bench && .venv-bench/bin/pip install mesa — Mesa column skipped)")
    run_tank(50, "paper-fig13", 0.2)  # compile the numba kernels (cached on disk after the first run)
    print(f"timed after {args.settle:g} simulated s")
    print(f"{'fish':>8} {'fishmotion steps/s':>19} {'sim s/wall s':>12} {'CPU ms/step':>12} {'mesa boids steps/s':>19} "
          f"{'ratio':>8}  violations  time per stage (share of wall time)")
    mesa_prev = None
    for n, scenario, seconds in ROWS:
        if n > args.max_fish:
            continue
        r = run_tank(n, scenario, seconds, args.settle)
        m_text, ratio = "-", ""
        if mesa.is_file():
            estimate = None if mesa_prev is None else mesa_prev[1] * (n / mesa_prev[0]) ** 2
            if estimate is not None and estimate > args.mesa_budget:
                m_text = f"~{1 / estimate:.1e} est."
                ratio = f"~{r['steps_per_s'] * estimate:.0f}×"
            else:
                m = run_mesa(mesa, n, args.mesa_budget)
                mesa_prev = (n, 1 / m["steps_per_s"])
                m_text = f"{m['steps_per_s']:.3g}"
                ratio = f"{r['steps_per_s'] / m['steps_per_s']:.0f}×"
        share = ", ".join(f"{k} {v:.0%}" for k, v in sorted(r["share"].items(), key=lambda kv: -kv[1]))
        print(f"{n:>8} {r['steps_per_s']:>19.1f} {r['realtime']:>12.3f} {r['cpu_ms']:>12.2f} {m_text:>19} {ratio:>8}  "
              f"{r['violations']:>10}  "
              f"{share}",
              flush=True)


if __name__ == "__main__":
    main()
