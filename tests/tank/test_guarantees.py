"""The guarantee check measures what it claims: body gaps and world clearances against a brute-force reference."""

from __future__ import annotations

import numpy as np

from fishmotion.skeleton import pose_now
from fishmotion.tank import load_scenario, tank_simulation
from fishmotion.tank.guarantees import GAP_EXACT_M
from fishmotion.tank.world import _clearance_many


def _crowd(tmp_path, n=60, seed=4):
    """A small tank crowded with fish (random places and headings, some overlapping), a few steps in."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0.3, 0.2, 0.3], [0.9, 0.5, 0.7], (n, 3))
    text = f"""seed = {seed}
[tank]
size = [1.2, 0.7, 1.0]
[[fish]]
positions = {pos.tolist()}
headings_deg = {rng.uniform(-180, 180, n).tolist()}
"""
    path = tmp_path / "crowd.toml"
    path.write_text(text)
    sim = tank_simulation(load_scenario(path, seconds=1.0))
    for _ in range(5):
        sim.step(1 / 200)
    return sim


def test_body_gaps_match_all_pairs(tmp_path):
    sim = _crowd(tmp_path)
    g, st = sim.guard, sim.state
    points = pose_now(g.table, g.library, st)
    r = g.radius[st.species]  # (N, 17)
    d = np.linalg.norm(points[:, None, :, None, :] - points[None, :, None, :, :], axis=-1)  # (N, N, 17, 17)
    gap = d - r[:, None, :, None] - r[None, :, None, :]
    gap = gap.min(axis=(2, 3))
    np.fill_diagonal(gap, np.inf)
    ref = gap.min(axis=1)
    near = ref < GAP_EXACT_M
    assert near.sum() >= 10 and (~near).sum() >= 1  # both kinds of fish are there
    np.testing.assert_allclose(g.body_gap[near], ref[near], rtol=0, atol=1e-12)
    assert np.all(np.isinf(g.body_gap[~near]))
    assert g.smallest_gap <= ref.min() + 1e-12


def test_world_clearance_of_fish_near_the_world(tmp_path):
    sim = _crowd(tmp_path, n=20, seed=5)
    g, st = sim.guard, sim.state
    points = pose_now(g.table, g.library, st)
    flat = np.ascontiguousarray(points.reshape(-1, 3))
    c, what = np.empty(len(flat)), np.empty(len(flat), np.int64)
    _clearance_many(flat, g.world, c, what)
    ref = c.reshape(st.n, -1).min(axis=1)
    measured = np.isfinite(g.body_clearance)
    # every fish within a body length of the world is measured exactly; the others are too far to touch it
    length = g.table.length_m[st.species]
    assert np.all(measured[ref < 0.5 * length])
    np.testing.assert_allclose(g.body_clearance[measured], ref[measured], atol=1e-12)
    assert np.all(ref[~measured] > 0)
