"""The sweep's neighbour pruning: a fish's box of predicted heads holds every head the prediction gives."""

from __future__ import annotations

import numpy as np
import pytest

from fishmotion.tank import load_scenario, tank_simulation
from fishmotion.tank.decide import NEIGHBOUR_CELL_M
from fishmotion.tank.sense import BOX_SLACK, Neighbours, _predict, build_grid, grid_cell_size


def test_predicted_heads_lie_in_their_boxes():
    sim = tank_simulation(load_scenario("paper-fig13", seconds=2))
    sim.run(1.5, 30.0, [])  # fish on turn paths, braking, coasting
    st = sim.state
    assert 10 < st.on_path.sum() < st.n  # both kinds of prediction are tested
    length = sim.table.length_m[st.species]
    nb = Neighbours(build_grid(st.position, sim.scene.size, grid_cell_size(sim.scene.size, NEIGHBOUR_CELL_M)),
                    st.position, np.ascontiguousarray(st.forward), st.speed, length, 0.1 * length, 1.0, st.path,
                    st.path_arc, st.path_s, st.on_path)
    box = np.empty_like(nb.boxes)
    box[nb.grid.order] = nb.boxes  # the boxes are in the grid's order: row q is fish order[q]
    out, before = np.empty(6), np.empty(6)
    worst = -np.inf  # largest excess of a predicted head over its box, m (≤ 0: inside)
    # and the predicted head moves no faster than the fish swims, within the arc table's error (BOX_SLACK): the
    # sweep skips predictions on that bound (`_sweep_one`)
    faster = -np.inf  # largest excess of a move between predictions over |speed|·Δτ, m
    # and from its head now (placed by the exact arc length; the prediction reads the linear arc table): within
    # BOX_SLACK on a path, exactly (but for rounding) off one
    from_head = {True: -np.inf, False: -np.inf}
    taus = np.linspace(0.0, nb.horizon, 41)
    for f in range(st.n):
        for k, tau in enumerate(taus):
            _predict(f, tau, nb.position, nb.forward, nb.speed, nb.path, nb.arc, nb.path_s, nb.on_path, out)
            worst = max(worst, (box[f, :3] - out[:3]).max(), (out[:3] - box[f, 3:]).max())
            on = bool(st.on_path[f])
            from_head[on] = max(from_head[on], np.linalg.norm(out[:3] - st.position[f]) - abs(st.speed[f]) * tau)
            for earlier in taus[:k:7]:
                _predict(f, earlier, nb.position, nb.forward, nb.speed, nb.path, nb.arc, nb.path_s, nb.on_path,
                         before)
                moved = np.linalg.norm(out[:3] - before[:3])
                faster = max(faster, moved - abs(st.speed[f]) * (tau - earlier))
    assert worst <= 0.0
    assert faster <= BOX_SLACK
    assert from_head[True] <= BOX_SLACK and from_head[False] <= 1e-12
    # and the box is not the whole tank: no wider than the distance swum in the horizon plus twice the slack
    width = box[:, 3:] - box[:, :3]
    assert (width <= 2 * (st.speed[:, None] * nb.horizon + 2 * BOX_SLACK) + 1e-9).all()


def test_a_sweep_of_few_paths_without_boxes_measures_the_same():
    """Boxes only let a sweep pass over neighbours that cannot come near: a sweep of few paths, which goes
    without them where they are not made yet, gives bitwise what it gives with them."""
    from fishmotion.tank.sense import FEW_PATHS, straight_paths, sweep

    sim = tank_simulation(load_scenario("paper-fig13", seconds=2))
    sim.run(1.5, 30.0, [])
    st = sim.state
    length = sim.table.length_m[st.species]

    def neighbours():
        return Neighbours(build_grid(st.position, sim.scene.size, grid_cell_size(sim.scene.size, NEIGHBOUR_CELL_M)),
                          st.position, np.ascontiguousarray(st.forward), st.speed, length, 0.1 * length, 1.0,
                          st.path, st.path_arc, st.path_s, st.on_path)

    paths = straight_paths(st.position, st.forward, 4 * length)
    boxed = sweep(sim.scene, paths, length, length, st.speed, np.arange(st.n), neighbours())
    assert st.n >= FEW_PATHS  # so that one path at a time goes without boxes
    for f in range(st.n):
        nb = neighbours()
        w, g = sweep(sim.scene, paths[f:f + 1], length[f:f + 1], length[f:f + 1], st.speed[f:f + 1], np.array([f]),
                     nb)
        assert "boxes" not in nb.__dict__
        assert (w[0], g[0]) == (boxed[0][f], boxed[1][f])
    assert (boxed[1] < 1e8).sum() >= 20  # neighbours were measured (1e9: none near)


def test_grid_is_a_stable_sort_of_points_by_cell_and_reuse_refills_it():
    rng = np.random.default_rng(2)
    size = np.array([3.0, 1.2, 1.5])
    points = rng.uniform(-0.1, 1.1, (500, 3)) * size  # some outside the tank: clamped to its edge cells
    for cell in (0.1, 0.25, 2.0):
        grid = build_grid(points, size, cell)
        ijk = np.clip((points / cell).astype(np.int64), 0, grid.dims - 1)
        ids = (ijk[:, 0] * grid.dims[1] + ijk[:, 1]) * grid.dims[2] + ijk[:, 2]
        order = np.argsort(ids, kind="stable")
        np.testing.assert_array_equal(grid.order, order)
        np.testing.assert_array_equal(grid.start, np.searchsorted(ids[order], np.arange(np.prod(grid.dims) + 1)))
        fresh = build_grid(points[::-1], size, cell)
        again = build_grid(points[::-1], size, cell, reuse=grid)
        assert again.order is grid.order  # the same arrays, refilled
        np.testing.assert_array_equal(again.order, fresh.order)
        np.testing.assert_array_equal(again.start, fresh.start)


def test_prediction_boxes_follow_motions_started_during_a_step(monkeypatch):
    """Fish start new paths between the sweeps of one step (a decision, then the climbs, dives and turns of others,
    then the rail): every sweep must see boxes made from the state as it is then, or it skips neighbours that
    turned toward it (a review found 1,252 of 4,769 sweeps in 10 s of paper-fig13 with boxes gone stale)."""
    import dataclasses

    from fishmotion.tank import decide, rail, sense

    sweeps, stale = [0], [0]
    real = sense.sweep

    def checked(world, paths, extension, body, speed, self_id, nb, *args, **kw):
        sweeps[0] += 1
        stale[0] += not np.array_equal(nb.boxes, dataclasses.replace(nb).boxes)  # a fresh copy makes its own
        return real(world, paths, extension, body, speed, self_id, nb, *args, **kw)

    monkeypatch.setattr(decide, "sweep", checked)
    monkeypatch.setattr(rail, "sweep", checked)
    sim = tank_simulation(load_scenario("paper-fig13", seconds=3))
    sim.run(3.0, 30.0, [])
    assert sweeps[0] > 500 and sim.brain.chosen.total() > 100
    assert stale[0] == 0


def test_segment_segment_is_the_exact_distance_between_segments():
    """Against dense sampling of both segments (an upper bound within 1/800 of a segment's length): never above it,
    and within that; crossing, parallel, collinear and point cases included."""
    from fishmotion.tank.sense import segment_segment

    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.0, 801)[:, None]
    for k in range(400):
        a, b, c, d = rng.normal(size=(4, 3))
        if k % 5 == 0:
            d = c + (b - a) * rng.uniform(-2, 2)  # parallel
        if k % 11 == 0:
            c, d = a + 0.3 * (b - a), a + 1.7 * (b - a)  # collinear, overlapping
        if k % 7 == 0:
            b = a.copy()  # a point
        exact = segment_segment(*a, *b, *c, *d)
        dense = np.linalg.norm((a + t * (b - a))[:, None] - (c + t * (d - c))[None], axis=2).min()
        step = (np.linalg.norm(b - a) + np.linalg.norm(d - c)) / 800
        assert dense - step - 1e-12 <= exact <= dense + 1e-12
    assert segment_segment(0, 0, 0, 1, 0, 0, 0.5, -1, 2, 0.5, 1, 2) == pytest.approx(2.0)  # crossing, 2 apart


def test_a_body_along_the_head_track_clears_the_wall_a_turn_leaves(tmp_path):
    """A trout 6 cm from a side wall, heading along it, turns away (L-turn): laid along the tangent at the head,
    the swept body's tail swings toward the wall (the head turns 90°, the straight body behind it points back
    at the wall); laid along the head's track, it stays near the path, as the real body bent into the turn does.
    On a straight run the two are the same body."""
    from fishmotion.tank.sense import straight_paths, sweep
    from fishmotion.turns import plan_paths

    path = tmp_path / "wall.toml"
    path.write_text('seed = 1\n[tank]\nsize = [3.0, 1.2, 1.5]\n[[fish]]\npositions = [[1.5, 0.6, 1.44]]\n'
                    'headings_deg = [0.0]\n')
    sim = tank_simulation(load_scenario(path, seconds=1))
    sim.step(1 / 200)
    world, st = sim.brain.world, sim.state
    length = sim.table.length_m[st.species]
    nb = Neighbours(build_grid(st.position, world.size, grid_cell_size(world.size, NEIGHBOUR_CELL_M)),
                    st.position, np.ascontiguousarray(st.forward), st.speed, length, 0.1 * length, 1.0, st.path,
                    st.path_arc, st.path_s, st.on_path)
    turn = plan_paths(sim.table, st.species, st.position, st.rotation, "l-turn", np.array([1.0]))  # left: −z
    assert turn[0, 3, 2] < st.position[0, 2] - 0.1  # away from the wall at z = 1.5
    args = (np.zeros(1), length, np.full(1, 0.25), np.array([0]), nb)
    tangent_w, _ = sweep(world, turn, *args)
    track_w, _ = sweep(world, turn, *args, train=True)
    # the tangent body's tail reaches into the wall; the track body comes no nearer it than where the fish starts
    # (6 cm, less the tail's allowance)
    from fishmotion.tank.sense import TAIL_SWING

    assert tangent_w[0] < 0.0
    assert track_w[0] >= 0.06 - TAIL_SWING * length[0] - 1e-9
    run = straight_paths(st.position, st.forward, np.full(1, 0.5))
    np.testing.assert_allclose(sweep(world, run, *args)[0], sweep(world, run, *args, train=True)[0], atol=1e-12)
