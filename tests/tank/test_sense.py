"""The sweep's neighbour pruning: a fish's box of predicted heads holds every head the prediction gives."""

from __future__ import annotations

import numba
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


@numba.njit(cache=True)
def _predicted_bodies(tau, position, forward, speed, path, arc, path_s, on_path, length):
    """(N, 2, 3) head and tail of every fish's predicted body in tau s (`_predict`)."""
    out, pred = np.empty((position.shape[0], 2, 3)), np.empty(6)
    for f in range(position.shape[0]):
        _predict(f, tau, position, forward, speed, path, arc, path_s, on_path, pred)
        for a in range(3):
            out[f, 0, a], out[f, 1, a] = pred[a], pred[a] - pred[3 + a] * length[f]
    return out


def _every_neighbour_measured(paths, span, length, swing, speed, self_id, nb):
    """The sweep's clearance to fish written out plainly, every neighbour measured at every sample within the
    horizon (no pruning): per path, the smallest gap between its body (laid along the tangent behind each head
    sample) and any other fish's predicted body (a segment head → head − length·forward, less its width)."""
    from fishmotion.propel import bezier_point, bezier_tangent
    from fishmotion.tank.sense import BODY_SAMPLES, EXTENSION_SAMPLES, PATH_SAMPLES, SAMPLE_SPACING

    def unit(p, t):
        v = np.array([bezier_tangent(p, t, a) for a in range(3)])
        return v / np.linalg.norm(v)

    out = np.full(len(paths), np.inf)
    for k, p in enumerate(paths):
        t0, t1, ext = span[k]
        bl, v = length[k], max(speed[k], 0.05)
        spacing = SAMPLE_SPACING * bl
        polygon = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
        n_path = min(PATH_SAMPLES, max(2, int(np.ceil((t1 - t0) * polygon / spacing))))
        n_ext = 0 if ext <= 0 else min(EXTENSION_SAMPLES, max(1, int(np.ceil(ext / spacing))))
        end, tip = np.empty(3), unit(p, t1)
        bezier_point(p, t1, end)
        heads, tangents = [], []
        for m in range(n_path):
            t = t0 + (t1 - t0) * (m + 1.0) / n_path
            r = np.empty(3)
            bezier_point(p, t, r)
            heads.append(r)
            tangents.append(unit(p, t))
        for m in range(n_ext):
            heads.append(end + tip * ext * (m + 1.0) / n_ext)
            tangents.append(tip)
        start = np.empty(3)
        bezier_point(p, t0, start)
        heads, tangents = np.array(heads), np.array(tangents)
        swum = np.cumsum(np.linalg.norm(np.diff(np.vstack([start, heads]), axis=0), axis=1))
        horizon = min(nb.horizon, swum[-1] / v)
        back = bl * np.arange(BODY_SAMPLES) / (BODY_SAMPLES - 1)
        allowance = swing[k] * np.arange(BODY_SAMPLES) / (BODY_SAMPLES - 1)
        for m in np.flatnonzero(swum / v <= horizon):
            body = heads[m] - tangents[m] * back[:, None]  # (B, 3)
            ends = _predicted_bodies(swum[m] / v, nb.position, nb.forward, nb.speed, nb.path, nb.arc, nb.path_s,
                                     nb.on_path, nb.length)
            u = ends[:, 1] - ends[:, 0]  # (N, 3)
            w = body[None] - ends[:, None, 0]  # (N, B, 3)
            s = np.clip((w * u[:, None]).sum(-1) / np.maximum((u * u).sum(-1), 1e-300)[:, None], 0.0, 1.0)
            gap = np.linalg.norm(w - s[..., None] * u[:, None], axis=-1) - nb.width[:, None] - allowance
            gap[self_id[k]] = np.inf
            out[k] = min(out[k], gap.min())
    return out


@pytest.mark.parametrize("fish", [100, 250])
def test_a_sweep_measures_every_neighbour_that_matters(fish):
    """Every bound the sweep skips neighbours, predictions and bodies on (grid cells, the samples' chord, boxes,
    how far a head can swim by then, the nearest found so far) skips only what cannot be nearer: against every
    neighbour measured at every sample, its clearance to fish is exact wherever that is below the margin it
    promises (margin_lengths body lengths), and never below the plain value anywhere. Straight runs ahead of every
    fish, and the rest of the path of each fish on one, in paper-fig13 with fish on turn paths, braking, coasting."""
    from fishmotion.tank.decide import _path_t
    from fishmotion.tank.sense import TAIL_SWING, straight_paths, sweep

    sim = tank_simulation(load_scenario("paper-fig13", fish=fish, seconds=2))
    sim.run(1.5, 30.0, [])
    st = sim.state
    length = sim.table.length_m[st.species]
    nb = Neighbours(build_grid(st.position, sim.scene.size, grid_cell_size(sim.scene.size, NEIGHBOUR_CELL_M)),
                    st.position, np.ascontiguousarray(st.forward), st.speed, length, 0.1 * length, 1.0, st.path,
                    st.path_arc, st.path_s, st.on_path)
    on = np.flatnonzero(st.on_path)
    assert len(on) > 10
    paths = np.concatenate([straight_paths(st.position, st.forward, 4 * length), st.path[on]])
    ids = np.concatenate([np.arange(st.n), on])
    t0 = np.concatenate([np.zeros(st.n), _path_t(on, np.ones(len(on), bool), st.path_arc, st.path_s)])
    extension = np.concatenate([length, 2 * length[on]])
    speed = np.abs(st.speed[ids])
    _, fast = sweep(sim.scene, paths, extension, length[ids], speed, ids, nb, t_start=t0)
    span = np.stack([t0, np.ones(len(ids)), extension], axis=1)
    plain = _every_neighbour_measured(paths, span, length[ids], TAIL_SWING * length[ids], speed, ids, nb)
    promised = nb.margin_lengths * length[ids]
    assert (fast >= np.minimum(plain, 1e9) - 1e-9).all()  # 1e9: nothing measured
    exact = plain < promised
    assert exact.sum() > len(ids) // 4  # many paths have a neighbour within the margin
    np.testing.assert_allclose(fast[exact], plain[exact], rtol=0, atol=1e-9)


@pytest.mark.parametrize("on_path", [False, True])
def test_a_neighbour_just_within_the_margin_is_measured_where_the_reach_bounds_are_tight(tmp_path, on_path):
    """Where the per-sample reach bounds are tight: a fish backing toward another's tail along its line, as fast as
    that one swims, its tail end first — its head, the point those bounds start from, lies a whole body length
    farther back than its nearest point, and the gap stays the same at every sample. A gap 1e-6 m within the
    promised margin (margin_lengths body lengths) is measured exactly. On a path, the backing fish's head now lies
    1e-5 m behind where its (linear) arc table puts it, as the exact arc length can: the bounds allow BOX_SLACK for
    that (without, this neighbour was skipped and the clearance read 1e9)."""
    from fishmotion.tank.sense import TAIL_SWING, straight_paths, sweep
    from fishmotion.turns import arc_table

    path = tmp_path / "open.toml"
    path.write_text('seed = 1\n[tank]\nsize = [3.0, 1.2, 1.5]\n[[fish]]\npositions = [[1.5, 0.6, 0.75]]\n')
    world = load_scenario(path, seconds=1).world
    bl, wf, v, margin = 0.3, 0.03, 0.4, 1.0
    sw = TAIL_SWING * bl
    gap = margin * bl - 1e-6
    head = np.array([1.6, 0.6, 0.75])  # the sweeping fish, along +x
    # the other: facing −x, backing at v along +x; its tail end (head + bl·x) lies gap (+ widths) behind the
    # sweeping fish's tail tip
    other = head - np.array([bl + sw + gap + wf + bl, 0.0, 0.0])
    paths, arcs, path_s = np.zeros((2, 4, 3)), np.zeros((2, 65)), np.zeros(2)
    if on_path:  # a straight path ahead of it (backward, toward +x), 0.5 m of it swum, the head 1e-5 m behind
        start = other + np.array([0.5, 0.0, 0.0])
        paths[1] = start + np.array([-1.0, 0.0, 0.0]) * np.arange(4)[:, None] / 3
        arcs[1], path_s[1] = arc_table(paths[1:])[0], 0.5
        other = other - np.array([1e-5, 0.0, 0.0])
    position = np.array([head, other])
    forward = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    speed = np.array([v, -v])
    length, width = np.full(2, bl), np.full(2, wf)
    nb = Neighbours(build_grid(position, world.size, grid_cell_size(world.size, NEIGHBOUR_CELL_M)), position,
                    forward, speed, length, width, 1.0, paths, arcs, path_s, np.array([False, on_path]), margin)
    run = straight_paths(position[:1], forward[:1], np.full(1, 4 * bl))
    plain = _every_neighbour_measured(run, np.array([[0.0, 1.0, 0.0]]), length[:1], np.full(1, sw), np.full(1, v),
                                      np.array([0]), nb)
    assert plain[0] == pytest.approx(gap, abs=1e-9)
    for boxed in (False, True):
        if boxed:
            assert nb.boxes.shape == (2, 6)  # made: the sweep of one path reads them
        _, fast = sweep(world, run, np.zeros(1), length[:1], np.full(1, v), np.array([0]), nb)
        assert fast[0] == pytest.approx(plain[0], abs=1e-12)
