"""Helpers for tank tests: small scenarios written as TOML text."""

from __future__ import annotations

import numpy as np
import pytest

from fishmotion.tank import load_scenario, tank_simulation

BASE = """
seed = 3
[tank]
size = [3.0, 1.2, 1.5]
[behaviour]
spontaneous_turn_per_s = 0.0
burst_per_s = 0.0
"""


@pytest.fixture
def tank_run(tmp_path):
    """Run a one-fish (or few-fish) scenario from TOML text; returns (sim, track) with track a dict of (steps, …)
    arrays: position (T, N, 3), forward (T, N, 3), speed (T, N). setup(sim), if given, is called before the first
    step (to put fish in a state that placement does not make)."""

    def run(text: str, seconds: float, behaviour: str = "", name: str = "case.toml", setup=None):
        path = tmp_path / name
        path.write_text(BASE + behaviour + "\n" + text)
        sim = tank_simulation(load_scenario(path, seconds=seconds))
        if setup is not None:
            setup(sim)
        dt = 1.0 / 200.0
        pos, fwd, speed = [], [], []
        for _ in range(int(round(seconds / dt))):
            sim.step(dt)
            pos.append(sim.state.position.copy())
            fwd.append(sim.state.forward.copy())
            speed.append(sim.state.speed.copy())
        return sim, {"position": np.array(pos), "forward": np.array(fwd), "speed": np.array(speed)}

    return run
