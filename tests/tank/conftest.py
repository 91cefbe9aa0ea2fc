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
    arrays: position (T, N, 3), forward (T, N, 3)."""

    def run(text: str, seconds: float, behaviour: str = "", name: str = "case.toml"):
        path = tmp_path / name
        path.write_text(BASE + behaviour + "\n" + text)
        sim = tank_simulation(load_scenario(path, seconds=seconds))
        dt = 1.0 / 200.0
        pos, fwd = [], []
        for _ in range(int(round(seconds / dt))):
            sim.step(dt)
            pos.append(sim.state.position.copy())
            fwd.append(sim.state.forward.copy())
        return sim, {"position": np.array(pos), "forward": np.array(fwd)}

    return run
