"""Helpers for exporter tests: recordings of one or many fish, and the Khronos glTF validator."""

import json
import os
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from fishmotion import FishState, Recording, Simulation, SpeciesTable, default_library, get_species, heading_rotation

ROOT = Path(__file__).resolve().parents[2]
VALIDATE = Path(__file__).with_name("validate_gltf.mjs")


def missing_tool(reason: str):
    """Skip when a test's tool is not installed here; in CI (CI=true) a missing tool is a failure."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI must install it: see .ci/setup-gltf.sh)")
    pytest.skip(reason)


def validate(*paths) -> list[dict]:
    """The Khronos glTF-Validator's report (its "issues" object) for each file."""
    if shutil.which("node") is None or not (ROOT / "node_modules" / "gltf-validator").is_dir():
        missing_tool("gltf-validator not installed: run `npm ci` in the repository root")
    out = subprocess.run(["node", str(VALIDATE), *map(str, paths)], capture_output=True, text=True, check=True,
                         timeout=120)
    return [json.loads(line)["issues"] for line in out.stdout.splitlines()]


def many_fish(n=3, names=("rainbow-trout", "goldfish"), seconds=1.0, fps=30.0, scene=None, seed=1):
    """A recording of ``n`` cruising fish of the given species, spread on a line, headings random."""
    rng = np.random.default_rng(seed)
    species = tuple(get_species(s) for s in names)
    table = SpeciesTable.of(species)
    which = np.arange(n) % len(species)
    state = FishState(
        species=which,
        position=np.c_[np.arange(n) * 0.2, np.full(n, 0.5), rng.uniform(0, 0.5, n)],
        rotation=heading_rotation(rng.uniform(-np.pi, np.pi, n)),
        speed=table.cruise_speed_mps[which],
        phase=rng.uniform(0.0, 2 * np.pi, n),
    )
    rec = Recording()
    sim = Simulation(table, default_library(), state, scene=scene)
    return sim, rec, seconds, fps


def fake_tank():
    """A tank as `fishmotion.tank` describes one: size, a sea bed height grid and obstacles of each shape."""
    ob = SimpleNamespace
    heights = 0.05 + 0.03 * np.sin(np.linspace(0, 3, 9))[:, None] * np.cos(np.linspace(0, 2, 7))[None, :]
    return SimpleNamespace(
        size=np.array([2.0, 1.0, 1.5]),
        seabed=SimpleNamespace(heights=heights, dx=2.0 / 8, dz=1.5 / 6),
        obstacles=(ob(shape="box", center=np.array([0.5, 0.3, 0.5]), size=np.array([0.2, 0.4, 0.3])),
                   ob(shape="sphere", center=np.array([1.2, 0.4, 0.7]), size=np.array([0.15, 0.15, 0.15])),
                   ob(shape="cylinder", center=np.array([1.6, 0.3, 1.0]), size=np.array([0.1, 0.6, 0.1]))),
    )
