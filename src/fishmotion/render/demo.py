"""`fishmotion demo`: the paper's tank (Fig. 13) simulated and rendered to a video, with a cost profile.

The profile groups the run's time as the paper's Table 3 does: motion models (play, propel, pose), sensing and
decisions (the tank's behaviour stage, which senses and decides in one pass), collision checks (the guarantees
after each step), rendering and encoding (the video writer's own split; MP4 encoding runs on its own thread,
overlapping the rest, so the parts add up to more than the wall time and percentages are of the work done).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import FishmotionError, option
from ..exporters import PICTURE_SUFFIXES, exporter_for

DEMO_SUFFIXES = PICTURE_SUFFIXES  # video or a sheet of snapshots


def run_demo(out="fishmotion-demo.mp4", scenario="paper-fig13", fish=None, seconds=None, fps=None,
             size=(1280, 720), camera=None, seed=None, still=None, progress=None):
    """Simulate ``scenario`` (for its run's seconds and fps where these are None: paper-fig13's 20 s at 30 fps) and
    write it to ``out``, a video seen from ``camera`` (default front); returns (simulation, writer, wall seconds,
    the `Scenario`)."""
    from ..tank import load_scenario, tank_simulation

    suffix = Path(out).suffix.lower()
    if suffix not in DEMO_SUFFIXES:
        raise FishmotionError(f"demo writes video or a snapshot sheet: {option('out')} must end in "
                              f"{', '.join(DEMO_SUFFIXES)}, got {str(out)!r}")
    if still and suffix == ".png":
        raise FishmotionError(f"{option('still')} saves a frame of a video: with a snapshot sheet (.png) out, "
                              "leave it out")
    if camera is not None and suffix == ".png":
        raise FishmotionError(f"{option('camera')}: a sheet of snapshots (.png) has its own views; leave it out")
    sc = load_scenario(scenario, fish=fish, seconds=seconds, seed=seed, fps=fps)
    sim = tank_simulation(sc)
    if suffix == ".png":
        options = {"size": size}
    else:
        # render and encode beside the simulation
        options = {"size": size, "camera": camera or "front", "background": True}
        if still:
            options["still"] = still
    writer = exporter_for(out, **options)
    t0 = time.perf_counter()
    sim.run(sc.seconds, sc.fps, [writer], progress=progress, title=f"fishmotion demo: {sc.name}")
    return sim, writer, time.perf_counter() - t0, sc


def cost_profile(timings: dict, writer_timings: dict | None, wall: float) -> list[tuple[str, float, float]]:
    """[(part, seconds, percent of all the work)] in the paper's Table 3 grouping, plus setup and bookkeeping
    (wall time on the main thread not in any stage)."""
    t = dict(timings)
    output = sum(v for k, v in t.items() if k.startswith("output:"))
    render = (writer_timings or {}).get("render", 0.0)
    encode = (writer_timings or {}).get("encode", output - render)
    main_thread = sum(v for k, v in t.items() if not k.startswith("output:")) + output
    parts = [
        ("motion models", t.get("play", 0.0) + t.get("propel", 0.0) + t.get("pose", 0.0)),
        ("sensing & decisions", t.get("behaviour", 0.0)),
        ("collision checks", t.get("checks", 0.0)),
        ("rendering", render),
        ("encoding", encode),
        ("other (setup, bookkeeping)", max(wall - main_thread, 0.0)),
    ]
    work = sum(v for _, v in parts)
    return [(name, v, 100.0 * v / work if work > 0 else 0.0) for name, v in parts]
