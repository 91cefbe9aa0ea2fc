"""Sensing: what lies ahead of each fish, and whether a candidate path is free — vectorised, no O(N²).

Neighbours are found through a uniform grid over the tank (a counting sort of fish by cell, rebuilt every
step in O(N)); a query visits the 27 cells around a point, so the cell must be at least as large as the
distance at which fish can meet within the prediction horizon.

`sweep` is the one collision test: it samples a cubic Bezier path (Eq. 5–6) and the straight run past its end,
lays the body along the tangent (Eq. 7) behind each sample — the body frame's origin follows the path and X_b
stays along T (the head tip's own swing, A(0), lies within the clearances asked) — or (``train``) along the head's
track behind it, with room for the tail's beat and bend, and returns, per path, the smallest clearance of those
body points to the world and to the neighbours' predicted bodies (each neighbour along its own path if it is on
one, else coasting along its heading, as a segment head→tail). The look-ahead of a cruising fish is the same sweep
along a straight path whose length grows with speed.

Cost: O(K paths × samples × (obstacles + neighbours in 27 cells)), parallel over paths.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from ..kernels import PARALLEL_MIN_FISH, serial_and_parallel
from ..propel import arc_lookup, arc_walk, bezier_point, bezier_tangent
from .world import cell_of, clearance_at

PATH_SAMPLES = 14  # at most, along the Bezier, uniform in t
EXTENSION_SAMPLES = 4  # at most, along the straight run after the path
SAMPLE_SPACING = 0.25  # body lengths between samples at least: a short window needs only a few
BODY_SAMPLES = 4  # head tip, then L/3, 2L/3, L back along the tangent
MAX_CELLS = 4_000_000
# The real body is not the straight line behind the head: the tail beats (±0.1 L) and bends into the turn's
# C. Clearance asked of a body point grows toward the tail by this fraction of L.
TAIL_SWING = 0.2
OBSTACLE_MARGIN = 0.3  # m; clearances are exact up to this, and reported as at most this
MAX_NEAR = 2048  # neighbours considered per path (the nearest cells fill it first only by chance: keep it large)
FISH_FROM_SAMPLE = 0  # neighbours are checked from this sample on
PARALLEL_FROM = 256  # paths; below this one thread is faster than starting the pool
FEW_PATHS = 50  # a sweep of fewer paths than the fish over this makes no boxes of predicted heads (`Neighbours`)
# m, far above the rounding of a distance or an arc length (~1e-15 m): a bound this much looser never skips a tie
ROUNDING_M = 1e-9
BOX_SLACK = 0.01  # m added around a fish's box of predicted heads (the arc table's error, far less, and rounding)
NO_BOXES = np.empty((0, 6))  # a sweep without the neighbours' boxes (`sweep`)


@dataclass
class Grid:
    """Fish sorted by cell: ``order`` (N,) fish ids, ``start`` (cells + 1,) offsets; cells of ``cell`` m;
    ``points`` (N, 3) the points in that order (a cell's are read in one sweep of memory)."""

    origin: np.ndarray
    cell: float
    dims: np.ndarray  # (3,) int
    start: np.ndarray
    order: np.ndarray
    points: np.ndarray


def grid_cell_size(size, wanted: float) -> float:
    """The cell edge: ``wanted`` m, or larger so that the grid has at most MAX_CELLS cells."""
    volume = float(np.prod(size))
    return max(wanted, (volume / MAX_CELLS) ** (1 / 3))


def build_grid(points, size, cell: float, reuse: Grid | None = None) -> Grid:
    """A uniform grid over the tank ``size`` (3,) holding ``points`` (N, 3) (fish heads); into the arrays of
    ``reuse`` (a grid of as many points and cells, which it replaces) if given: for 100k fish a fresh array of
    cells costs more than filling it."""
    dims = np.maximum(1, np.ceil(np.asarray(size) / cell).astype(np.int64))
    n_cells = int(np.prod(dims))
    counts = None if reuse is None else reuse.start.base  # start is a view of the counting array
    if counts is not None and len(counts) == n_cells + 2 and len(reuse.order) == len(points):
        order, in_order = reuse.order, reuse.points
        counts[:] = 0
    else:
        counts, order = np.zeros(n_cells + 2, np.int64), np.empty(len(points), np.int64)
        in_order = np.empty((len(points), 3))
    _fill_grid(np.ascontiguousarray(points), cell, dims, counts, order, in_order)
    return Grid(np.zeros(3), cell, dims, counts[:n_cells + 1], order, in_order)


@numba.njit(cache=True)
def _fill_grid(points, cell, dims, counts, order, in_order):
    """Counting sort of the points by cell into order, and the points in that order into in_order; counts
    (cells + 2,) zeros on entry, its first cells + 1 the cells' start offsets on return (each cell's count sits
    two places on, so that filling moves every offset onto the next cell's start: no copy of the offsets is
    needed)."""
    n = points.shape[0]
    ids = np.empty(n, np.int64)
    for f in range(n):
        i, j, k = cell_of(points[f, 0], points[f, 1], points[f, 2], cell, dims)
        ids[f] = (i * dims[1] + j) * dims[2] + k
        counts[ids[f] + 2] += 1
    for c in range(1, counts.shape[0]):
        counts[c] += counts[c - 1]
    for f in range(n):  # counts[c + 1] is cell c's next free place, and ends at cell c + 1's start
        q = counts[ids[f] + 1]
        order[q] = f
        for a in range(3):
            in_order[q, a] = points[f, a]
        counts[ids[f] + 1] += 1


@numba.njit(cache=True, inline="always")
def cells_around(x, y, z, cell, dims):
    """The 27 grid cells around point (x, y, z) (fewer at the tank's edges) as (i0, i1, j0, j1, k0, k1), ends
    excluded. Read them row by row: cells k0 … k1 − 1 of row (i, j) hold one run of the grid's order,
    ``start[row + k0]`` to ``start[row + k1]`` with ``row = (i * dims[1] + j) * dims[2]``."""
    ci, cj, ck = cell_of(x, y, z, cell, dims)
    return (max(ci - 1, 0), min(ci + 2, dims[0]), max(cj - 1, 0), min(cj + 2, dims[1]), max(ck - 1, 0),
            min(ck + 2, dims[2]))


@numba.njit(cache=True, inline="always")
def heads_within(f, heads, reach, g_start, g_order, g_cell, g_dims, mark):
    """Is another head o within reach[f] + reach[o] of head f (the 27 grid cells around it)? With mark (N,) bool,
    mark every such o and say whether there was one; with a zero-length mark, stop at the first."""
    x, y, z = heads[f, 0], heads[f, 1], heads[f, 2]
    found = False
    i0, i1, j0, j1, k0, k1 = cells_around(x, y, z, g_cell, g_dims)
    for i in range(i0, i1):
        for j in range(j0, j1):
            row = (i * g_dims[1] + j) * g_dims[2]
            for q in range(g_start[row + k0], g_start[row + k1]):
                o = g_order[q]
                r = reach[f] + reach[o]
                if o != f and (heads[o, 0] - x) ** 2 + (heads[o, 1] - y) ** 2 + (heads[o, 2] - z) ** 2 < r * r:
                    if mark.shape[0] == 0:
                        return True
                    mark[o] = found = True
    return found


def reach_grid(world, heads, reach, reuse: Grid | None = None) -> Grid:
    """A grid of heads (N, 3) whose cells are large enough for `heads_within` with reach (N,) m (`build_grid`'s
    reuse)."""
    return build_grid(heads, world.size, grid_cell_size(world.size, 2.0 * float(reach.max(initial=0.0))), reuse)


@numba.njit(cache=True, inline="always")
def point_segment(px, py, pz, ax, ay, az, bx, by, bz):
    """Distance from point p to segment a-b."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    wx, wy, wz = px - ax, py - ay, pz - az
    uu = ux * ux + uy * uy + uz * uz
    t = 0.0 if uu <= 0.0 else min(max((wx * ux + wy * uy + wz * uz) / uu, 0.0), 1.0)
    dx, dy, dz = wx - t * ux, wy - t * uy, wz - t * uz
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, inline="always")
def _chord_d2(px, py, pz, ax, ay, az, ux, uy, uz, inv_uu):
    """Squared distance from point p to the segment a + s·u, s in [0, 1], inv_uu = 1/|u|² (0 for a point)."""
    wx, wy, wz = px - ax, py - ay, pz - az
    t = min(max((wx * ux + wy * uy + wz * uz) * inv_uu, 0.0), 1.0)
    dx, dy, dz = wx - t * ux, wy - t * uy, wz - t * uz
    return dx * dx + dy * dy + dz * dz


@numba.njit(cache=True)
def segment_segment(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz):
    """Distance between segments a-b and c-d: the closest parameters minimise |a + s·u − c − t·v|² over the unit
    square; the unconstrained minimum is clamped to an edge, the other parameter then re-solved on it."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = dx - cx, dy - cy, dz - cz
    wx, wy, wz = ax - cx, ay - cy, az - cz
    uu = ux * ux + uy * uy + uz * uz
    vv = vx * vx + vy * vy + vz * vz
    uv = ux * vx + uy * vy + uz * vz
    uw = ux * wx + uy * wy + uz * wz
    vw = vx * wx + vy * wy + vz * wz
    tiny = 1e-18
    if uu <= tiny and vv <= tiny:  # two points
        s, t = 0.0, 0.0
    elif uu <= tiny:  # a point and a segment
        s, t = 0.0, min(max(vw / vv, 0.0), 1.0)
    elif vv <= tiny:
        s, t = min(max(-uw / uu, 0.0), 1.0), 0.0
    else:
        det = uu * vv - uv * uv  # 0 for parallel segments: any s will do, take 0
        s = min(max((uv * vw - uw * vv) / det, 0.0), 1.0) if det > tiny * uu * vv else 0.0
        t = (uv * s + vw) / vv  # the nearest point of c-d's line to a + s·u
        if t < 0.0:
            s, t = min(max(-uw / uu, 0.0), 1.0), 0.0
        elif t > 1.0:
            s, t = min(max((uv - uw) / uu, 0.0), 1.0), 1.0
    ex, ey, ez = wx + s * ux - t * vx, wy + s * uy - t * vy, wz + s * uz - t * vz
    return np.sqrt(ex * ex + ey * ey + ez * ez)


@numba.njit(cache=True)
def facing_into(heads, forward, length, contact, rank, g_start, g_order, g_cell, g_dims, tie, out):
    """out[a] = the fish b (of K, heads (K, 3) in the grid g_*, whose cells are at least twice the largest
    length + contact; −1: none) whose straight body (head to head − length·forward) head a lies nearest, of those
    it lies within contact[a] + contact[b] m of and nearer than b's head lies to a's body — by more than tie m, or
    within tie and a of lower rank: of two fish in contact, the one that faces into the other, and which."""
    for a in range(heads.shape[0]):
        out[a] = -1
        nearest = np.inf
        x, y, z = heads[a, 0], heads[a, 1], heads[a, 2]
        i0, i1, j0, j1, k0, k1 = cells_around(x, y, z, g_cell, g_dims)
        for i in range(i0, i1):
            for j in range(j0, j1):
                row = (i * g_dims[1] + j) * g_dims[2]
                for q in range(g_start[row + k0], g_start[row + k1]):
                    b = g_order[q]
                    r = length[a] + contact[a] + length[b] + contact[b]  # a body lies within its length of its head
                    if b == a or (heads[b, 0] - x) ** 2 + (heads[b, 1] - y) ** 2 + (heads[b, 2] - z) ** 2 >= r * r:
                        continue
                    into_b = point_segment(x, y, z, heads[b, 0], heads[b, 1], heads[b, 2],
                                           heads[b, 0] - length[b] * forward[b, 0],
                                           heads[b, 1] - length[b] * forward[b, 1],
                                           heads[b, 2] - length[b] * forward[b, 2])
                    into_a = point_segment(heads[b, 0], heads[b, 1], heads[b, 2], x, y, z,
                                           x - length[a] * forward[a, 0], y - length[a] * forward[a, 1],
                                           z - length[a] * forward[a, 2])
                    if into_b < min(nearest, contact[a] + contact[b]) and \
                            (into_b < into_a - tie or (abs(into_b - into_a) <= tie and rank[a] < rank[b])):
                        out[a], nearest = b, into_b


@numba.njit(cache=True, inline="always")
def _predict(f, tau, nb_pos, nb_fwd, nb_speed, nb_path, nb_arc, nb_s, nb_on, out, hint=-1):
    """Head (out[0:3]) and forward (out[3:6]) of fish f in tau seconds: along its path if it is on one, else
    coasting along its heading. Returns the index of the arc table's sample below (−1 off a path): as hint, the
    next prediction of the same fish at a later tau walks on from it instead of bisecting (the same result)."""
    go = nb_speed[f] * tau
    lo = -1
    if nb_on[f]:
        s = nb_s[f] + go
        total = nb_arc[f, nb_arc.shape[1] - 1]
        # linear in the arc table: a prediction needs no more
        t, lo = arc_lookup(nb_arc[f], s) if hint < 0 else arc_walk(nb_arc[f], s, hint)
        p = nb_path[f]
        head = out[0:3]
        bezier_point(p, t, head)
        tx, ty, tz = bezier_tangent(p, t, 0), bezier_tangent(p, t, 1), bezier_tangent(p, t, 2)
        tn = np.sqrt(tx * tx + ty * ty + tz * tz)
        if tn > 0.0:
            out[3], out[4], out[5] = tx / tn, ty / tn, tz / tn
        else:
            out[3], out[4], out[5] = nb_fwd[f, 0], nb_fwd[f, 1], nb_fwd[f, 2]
        if s > total:
            for a in range(3):
                out[a] += out[3 + a] * (s - total)
    else:
        for a in range(3):
            out[a] = nb_pos[f, a] + nb_fwd[f, a] * go
            out[3 + a] = nb_fwd[f, a]
    return lo


def _prediction_boxes(ids, horizon, nb_pos, nb_fwd, nb_speed, nb_path, nb_arc, nb_s, nb_on, out):
    """out[q] (6,) for f = ids[q]: lower and upper corner of a box holding every head `_predict` gives for fish f
    and τ in [0, horizon], as its state is now."""
    for q in numba.prange(ids.shape[0]):
        f = ids[q]
        go = nb_speed[f] * horizon  # below 0 for a fish backing off
        for a in range(3):
            out[q, a] = min(nb_pos[f, a], nb_pos[f, a] + nb_fwd[f, a] * go)
            out[q, 3 + a] = max(nb_pos[f, a], nb_pos[f, a] + nb_fwd[f, a] * go)
        if nb_on[f]:
            # on its path: within the control points' hull (a Bezier lies in it), then straight on from the end
            # along the end tangent; and never farther from the head than it swims (BOX_SLACK covers the
            # linear arc table's error)
            p = nb_path[f]
            over = nb_s[f] + go - nb_arc[f, nb_arc.shape[1] - 1]
            tx, ty, tz = bezier_tangent(p, 1.0, 0), bezier_tangent(p, 1.0, 1), bezier_tangent(p, 1.0, 2)
            tn = np.sqrt(tx * tx + ty * ty + tz * tz)
            tip = (tx / tn, ty / tn, tz / tn) if tn > 0.0 else (nb_fwd[f, 0], nb_fwd[f, 1], nb_fwd[f, 2])
            for a in range(3):
                low = min(min(p[0, a], p[1, a]), min(p[2, a], p[3, a]))
                high = max(max(p[0, a], p[1, a]), max(p[2, a], p[3, a]))
                if over > 0.0:
                    low = min(low, p[3, a] + tip[a] * over)
                    high = max(high, p[3, a] + tip[a] * over)
                out[q, a] = max(low, nb_pos[f, a] - abs(go) - BOX_SLACK) - BOX_SLACK
                out[q, 3 + a] = min(high, nb_pos[f, a] + abs(go) + BOX_SLACK) + BOX_SLACK
        else:
            for a in range(3):
                out[q, a] -= BOX_SLACK
                out[q, 3 + a] += BOX_SLACK


_boxes_serial, _boxes_parallel = serial_and_parallel(_prediction_boxes)


@numba.njit(cache=True, inline="always")
def _box_segment_far(box, ax, ay, az, bx, by, bz, d):
    """Is every point of segment a-b farther than d from the box (6,)? (Tested on the segment's own box grown
    by d, so a False may be wrong, never a True.)"""
    return (min(ax, bx) - d > box[3] or max(ax, bx) + d < box[0] or min(ay, by) - d > box[4]
            or max(ay, by) + d < box[1] or min(az, bz) - d > box[5] or max(az, bz) + d < box[2])


@numba.njit(cache=True, inline="always")
def _box_distance(x, y, z, box):
    """Distance from point (x, y, z) to the box (6,) (0 inside)."""
    dx = max(box[0] - x, 0.0, x - box[3])
    dy = max(box[1] - y, 0.0, y - box[4])
    dz = max(box[2] - z, 0.0, z - box[5])
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, inline="always")
def _track_bodies(p, t0, head, tangent, swum, n, bl, body, start):
    """body[m, b] (n, BODY_SAMPLES, 3): the points bl·b/(BODY_SAMPLES − 1) behind head sample m along the head's
    track — the polyline from the path's point at t0 through the samples (swum: arc length to each), and straight
    behind that start along its tangent; start (3,) scratch."""
    bezier_point(p, t0, start)
    sx, sy, sz = bezier_tangent(p, t0, 0), bezier_tangent(p, t0, 1), bezier_tangent(p, t0, 2)
    sn = np.sqrt(sx * sx + sy * sy + sz * sz)
    if sn > 0.0:
        sx, sy, sz = sx / sn, sy / sn, sz / sn
    elif n > 0:
        sx, sy, sz = tangent[0, 0], tangent[0, 1], tangent[0, 2]
    for m in range(n):
        for a in range(3):
            body[m, 0, a] = head[m, a]
        j = m  # the first vertex at or beyond the body point's distance along the track, walking back
        for b in range(1, BODY_SAMPLES):
            d = swum[m] - bl * b / (BODY_SAMPLES - 1)
            if d <= 0.0:  # behind the start
                body[m, b, 0], body[m, b, 1], body[m, b, 2] = start[0] + sx * d, start[1] + sy * d, start[2] + sz * d
                continue
            while j > 0 and swum[j - 1] >= d:
                j -= 1
            s_lo = swum[j - 1] if j > 0 else 0.0
            w = (d - s_lo) / max(swum[j] - s_lo, 1e-12)
            for a in range(3):
                lo_a = head[j - 1, a] if j > 0 else start[a]
                body[m, b, a] = lo_a + w * (head[j, a] - lo_a)


@numba.njit(cache=True, inline="always")
def _sweep_one(k, paths, span, bodies, speed, self_id, size, heights, bed, kind, center,
               half, g_start, g_order, g_cell, g_dims, g_points, nb_pos, nb_fwd, nb_speed, nb_body,
               nb_path, nb_arc, nb_s, nb_on, nb_box, limits, out, scratch):
    # work arrays, one set per thread (`_scratch`): allocating them per path cost ~0.4 µs of 3–8
    vec, head, tangent, swum, body, o_kind, o_center, o_half, near = scratch
    boxed = nb_box.shape[0] > 0  # the neighbours' boxes of predicted heads, where made (`NO_BOXES`)
    bl, sw = bodies[k, 0], bodies[k, 1]  # m body length, m of extra clearance asked at the tail
    rank = bodies[k, 2]  # a fish at rest looks past the resting neighbours of lower rank (they wait for it)
    n_world = BODY_SAMPLES if bodies[k, 3] > 0.0 else 0  # body points tested against the world at each sample
    # the sweeping body's reach (a length), with the margin to which fish are measured: a margin_lengths of the
    # length, or only the clearance asked (bodies[k, 4]) where the caller needs an exact value only below that
    grown = min((1.0 + limits[3]) * bl, bl + bodies[k, 4] + 1e-9)
    p = paths[k]
    v = max(speed[k], 0.05)
    ext = span[k, 2]  # m of straight run after the span
    polygon = ext  # the control polygon and the extension: no shorter than the path swept
    for c in range(3):
        polygon += np.sqrt((p[c + 1, 0] - p[c, 0]) ** 2 + (p[c + 1, 1] - p[c, 1]) ** 2 + (p[c + 1, 2] - p[c, 2]) ** 2)
    t0, t1 = span[k, 0], span[k, 1]
    spacing = max(SAMPLE_SPACING * bl, 1e-9)  # a body of no length still samples its path (a few times)
    n_path = min(PATH_SAMPLES, max(2, int(np.ceil((t1 - t0) * (polygon - ext) / spacing))))
    n_ext = 0 if ext <= 0.0 else min(EXTENSION_SAMPLES, max(1, int(np.ceil(ext / spacing))))
    end, pred, tip, r, prev, lo, hi = vec[0, :3], vec[1], vec[2, :3], vec[3, :3], vec[4, :3], vec[5, :3], vec[6, :3]
    bezier_point(p, t1, end)  # where the straight run starts
    tx, ty, tz = bezier_tangent(p, t1, 0), bezier_tangent(p, t1, 1), bezier_tangent(p, t1, 2)
    tn = max(np.sqrt(tx * tx + ty * ty + tz * tz), 1e-12)
    tip[0], tip[1], tip[2] = tx / tn, ty / tn, tz / tn
    # the head's samples first: points, unit tangents and the distance swum to each (samples without a tangent
    # are left out), so that neighbours are gathered only as far as this fish swims in the span
    n_s = n_path + n_ext
    bezier_point(p, t0, prev)
    s = 0.0
    n_ok = 0
    for m in range(n_s):
        if m < n_path:
            t = t0 + (t1 - t0) * (m + 1.0) / n_path
            bezier_point(p, t, r)
            tx, ty, tz = bezier_tangent(p, t, 0), bezier_tangent(p, t, 1), bezier_tangent(p, t, 2)
        else:
            tx, ty, tz = tip[0], tip[1], tip[2]
        tn = np.sqrt(tx * tx + ty * ty + tz * tz)
        if tn <= 0.0:
            continue
        tx, ty, tz = tx / tn, ty / tn, tz / tn
        if m >= n_path:
            e = ext * (m - n_path + 1.0) / n_ext
            r[0], r[1], r[2] = end[0] + tx * e, end[1] + ty * e, end[2] + tz * e
        s += np.sqrt((r[0] - prev[0]) ** 2 + (r[1] - prev[1]) ** 2 + (r[2] - prev[2]) ** 2)
        prev[0], prev[1], prev[2] = r[0], r[1], r[2]
        head[n_ok, 0], head[n_ok, 1], head[n_ok, 2] = r[0], r[1], r[2]
        tangent[n_ok, 0], tangent[n_ok, 1], tangent[n_ok, 2] = tx, ty, tz
        swum[n_ok] = s
        n_ok += 1
    # neighbours are predicted up to the horizon, or to when this fish has swum its last sample: a short window
    # asks only of near neighbours
    horizon = min(limits[0], s / v)  # s of neighbour prediction
    # m a neighbour head can be from the path and still matter (BOX_SLACK: a prediction on a path reads the
    # linear arc table, its head now the exact arc length)
    nb_reach = limits[1] * horizon + limits[2] + BOX_SLACK
    around = nb_reach + grown + sw  # the same from the sampled head points
    best_w = 1e9
    best_f = 1e9
    # the obstacles near the path: the others are farther than OBSTACLE_MARGIN from every body point, and the
    # clearance reported is then at most that margin (enough: what matters is clearance against a small need);
    # the path lies in the box of its control points (a Bezier lies in their convex hull) and the run after it
    body_reach = (1.0 + limits[3]) * bl + sw + OBSTACLE_MARGIN
    for a in range(3):
        e = end[a] + tip[a] * ext
        low, high = e, e
        for c in range(4):
            low = min(low, p[c, a])
            high = max(high, p[c, a])
        lo[a] = low - body_reach
        hi[a] = high + body_reach
    n_obs = 0
    for o in range(kind.shape[0] if n_world else 0):
        gap = 0.0
        extent = max(half[o, 0], max(half[o, 1], half[o, 2]))
        for a in range(3):
            gap = max(gap, max(lo[a] - (center[o, a] + extent), (center[o, a] - extent) - hi[a]))
        if gap <= 0.0:
            o_kind[n_obs] = kind[o]
            for a in range(3):
                o_center[n_obs, a] = center[o, a]
                o_half[n_obs, a] = half[o, a]
            n_obs += 1
    # neighbours are tested only at the samples the fish reaches within the horizon, and only those whose head
    # lies within `around` of one of them can matter: gathered once from the grid cells of those samples' box,
    # then by distance to their chord (every such sample lies within dev of it)
    n_rel = 0
    while n_rel < n_ok and swum[n_rel] / v <= horizon:
        n_rel += 1
    n_near = 0
    if nb_pos.shape[0] > 0 and n_rel > 0:
        for a in range(3):
            low, high = head[0, a], head[0, a]
            for m in range(1, n_rel):
                low = min(low, head[m, a])
                high = max(high, head[m, a])
            lo[a] = low - around
            hi[a] = high + around
        last = n_rel - 1
        ax, ay, az = head[0, 0], head[0, 1], head[0, 2]
        bx, by, bz = head[last, 0], head[last, 1], head[last, 2]
        dev = 0.0
        for m in range(1, last):
            dev = max(dev, point_segment(head[m, 0], head[m, 1], head[m, 2], ax, ay, az, bx, by, bz))
        ux, uy, uz = bx - ax, by - ay, bz - az
        uu = ux * ux + uy * uy + uz * uz
        inv_uu = 1.0 / uu if uu > 0.0 else 0.0
        far2 = (around + dev) ** 2  # a head farther from the chord lies farther than around from every sample
        i0, j0, k0 = cell_of(lo[0], lo[1], lo[2], g_cell, g_dims)
        i1, j1, k1 = cell_of(hi[0], hi[1], hi[2], g_cell, g_dims)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                row = (i * g_dims[1] + j) * g_dims[2]  # cells k0 … k1 of a row hold one run of the grid's order
                for q in range(g_start[row + k0], g_start[row + k1 + 1]):
                    # read in the grid's order (one sweep of memory per row, not a fish's rows here and there)
                    if _chord_d2(g_points[q, 0], g_points[q, 1], g_points[q, 2], ax, ay, az, ux, uy, uz, inv_uu) > far2:
                        continue
                    f = g_order[q]
                    if f == self_id[k] or n_near >= MAX_NEAR or (nb_body[f, 2] >= 0.0 and nb_body[f, 2] < rank):
                        continue
                    # its predicted heads all lie in its box: a box farther than the bodies' margin from every
                    # sample (each within dev of the chord) cannot come near enough to be measured
                    if boxed and _box_segment_far(nb_box[q], ax, ay, az, bx, by, bz,
                                                  dev + nb_body[f, 0] + grown + nb_body[f, 1] + sw):
                        continue
                    near[n_near] = q
                    n_near += 1
    # the body points at the samples measured: all against the world, the first n_rel against fish
    n_body = n_ok if n_world else n_rel
    if bodies[k, 5] > 0.0:
        _track_bodies(p, t0, head, tangent, swum, n_body, bl, body, vec[7])
    else:
        for m in range(n_body):
            for b in range(BODY_SAMPLES):
                back = bl * b / (BODY_SAMPLES - 1)
                for a in range(3):
                    body[m, b, a] = head[m, a] - tangent[m, a] * back
    for m in range(n_ok):
        for b in range(n_world):
            c, _ = clearance_at(body[m, b, 0], body[m, b, 1], body[m, b, 2],
                                size, heights, bed, o_kind[:n_obs], o_center[:n_obs], o_half[:n_obs])
            c = min(c, OBSTACLE_MARGIN)
            c -= sw * b / (BODY_SAMPLES - 1)
            if c < best_w:
                best_w = c
    # each neighbour against the samples reached within the horizon (the first n_rel), one neighbour at a time
    for i in range(n_near):
        q = near[i]
        f = g_order[q]
        # |speed|: a fish backing off (rail.py) coasts backward
        px, py, pz, vf = nb_pos[f, 0], nb_pos[f, 1], nb_pos[f, 2], abs(nb_speed[f])
        ln, wf = nb_body[f, 0], nb_body[f, 1]
        hint = -1  # its last prediction's place in its arc table (tau grows with m)
        # a point its predicted head passes and when (its head now, then its last prediction): at τ the head lies
        # within vf·(τ − then) of it, and slack more where the prediction reads the linear arc table (its head now
        # was placed by the exact arc length: the two differ by the table's error, which BOX_SLACK covers)
        on_slack = BOX_SLACK if nb_on[f] else 0.0
        slack = on_slack
        kx, ky, kz, then = px, py, pz, 0.0
        reach = ln + grown + wf + sw  # of its predicted head from this sample's, for the bodies to matter
        for m in range(max(FISH_FROM_SAMPLE, 0), n_rel):
            r0, r1, r2 = head[m, 0], head[m, 1], head[m, 2]
            tau = swum[m] / v
            # too far to reach this sample in time: skip the prediction
            far = vf * tau + on_slack + reach + ROUNDING_M
            if (px - r0) ** 2 + (py - r1) ** 2 + (pz - r2) ** 2 > far * far:
                continue
            # nor can it lower the nearest found: this sample's body lies within bl of its head, the neighbour's
            # within ln of its own (ROUNDING_M: never skip a tie)
            useful = min(reach, best_f + bl + ln + wf + sw + ROUNDING_M)
            known = useful + vf * (tau - then) + slack + ROUNDING_M
            if (kx - r0) ** 2 + (ky - r1) ** 2 + (kz - r2) ** 2 > known * known:
                continue
            if boxed and _box_distance(r0, r1, r2, nb_box[q]) > reach:  # its head cannot come within reach in its box
                continue
            hint = _predict(f, tau, nb_pos, nb_fwd, nb_speed, nb_path, nb_arc, nb_s, nb_on, pred, hint)
            hx, hy, hz = pred[0], pred[1], pred[2]
            kx, ky, kz, then, slack = hx, hy, hz, tau, BOX_SLACK
            # where it will be, the two bodies lie farther apart than the margin or the nearest found: not measured
            if (hx - r0) ** 2 + (hy - r1) ** 2 + (hz - r2) ** 2 > useful * useful:
                continue
            ex, ey, ez = hx - pred[3] * ln, hy - pred[4] * ln, hz - pred[5] * ln
            for b in range(BODY_SAMPLES):
                d = point_segment(body[m, b, 0], body[m, b, 1], body[m, b, 2], hx, hy, hz, ex, ey, ez) - wf
                d -= sw * b / (BODY_SAMPLES - 1)
                if d < best_f:
                    best_f = d
    out[k, 0] = best_w
    out[k, 1] = best_f


@numba.njit(cache=True, inline="always")
def _scratch(n_obstacles):
    """One thread's work arrays for `_sweep_one`: points (8, 6), head samples, their tangents and distances, body
    points, the obstacles near a path, the neighbours near it."""
    n = PATH_SAMPLES + EXTENSION_SAMPLES
    return (np.empty((8, 6)), np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty((n, BODY_SAMPLES, 3)),
            np.empty(n_obstacles, np.int64), np.empty((n_obstacles, 3)), np.empty((n_obstacles, 3)),
            np.empty(MAX_NEAR, np.int64))


# error_model "numpy": no zero-division checks in the sweep's loops (each divisor is guarded, or positive by how it
# is made: the grid's cell, the sea bed's spacing, an arc table's bracketing samples); bitwise the same clearances,
# 7 % less time (a 10k decision pass's captured sweeps on one thread, 158 → 146 ms, alternated)
@numba.njit(cache=True, parallel=True, error_model="numpy")
def _sweep_parallel(parts, visit, paths, span, bodies, speed, self_id, size, heights, bed, kind, center,
        half, g_start, g_order, g_cell, g_dims, g_points, nb_pos, nb_fwd, nb_speed, nb_body, nb_path, nb_arc, nb_s,
        nb_on, nb_box, limits, out):
    n = visit.shape[0]
    for c in numba.prange(parts):  # one run of visit per thread (parts: the threads), with its own work arrays
        scratch = _scratch(kind.shape[0])
        for a in range(c * n // parts, (c + 1) * n // parts):
            _sweep_one(visit[a], paths, span, bodies, speed, self_id, size, heights, bed, kind, center,
                       half, g_start, g_order, g_cell, g_dims, g_points, nb_pos, nb_fwd, nb_speed, nb_body, nb_path,
                       nb_arc, nb_s, nb_on, nb_box, limits, out, scratch)


@numba.njit(cache=True, error_model="numpy")
def _sweep_serial(parts, visit, paths, span, bodies, speed, self_id, size, heights, bed, kind, center,
        half, g_start, g_order, g_cell, g_dims, g_points, nb_pos, nb_fwd, nb_speed, nb_body, nb_path, nb_arc, nb_s,
        nb_on, nb_box, limits, out):
    # (parts: the parallel twin's, unused)
    scratch = _scratch(kind.shape[0])
    for a in range(visit.shape[0]):
        _sweep_one(visit[a], paths, span, bodies, speed, self_id, size, heights, bed, kind, center,
                   half, g_start, g_order, g_cell, g_dims, g_points, nb_pos, nb_fwd, nb_speed, nb_body, nb_path,
                   nb_arc, nb_s, nb_on, nb_box, limits, out, scratch)


@dataclass
class Neighbours:
    """What a sweep needs to know of all fish: a grid of their heads and their predicted motion."""

    grid: Grid
    position: np.ndarray  # (N, 3) heads
    forward: np.ndarray  # (N, 3)
    speed: np.ndarray  # (N,)
    length: np.ndarray  # (N,) m
    width: np.ndarray  # (N,) m, widest half width
    horizon: float  # s, how far ahead neighbours are predicted
    path: np.ndarray  # (N, 4, 3) their Bezier paths, followed where on_path
    arc: np.ndarray  # (N, 65)
    path_s: np.ndarray  # (N,)
    on_path: np.ndarray  # (N,) bool
    margin_lengths: float = 1.0  # clearances to fish are exact up to this many of the sweeping fish's lengths
    yield_rank: np.ndarray = None  # (N,) rank ≥ 0 of a fish at rest (it lets resting fish of higher rank by), −1

    @cached_property
    def body(self) -> np.ndarray:
        """(N, 3) length m, width m and yield rank of every fish, as the sweep kernel takes them."""
        rank = np.full(len(self.speed), -1.0) if self.yield_rank is None else self.yield_rank
        return np.ascontiguousarray(np.stack([self.length, self.width, rank], axis=1), dtype=float)

    @cached_property
    def boxes(self) -> np.ndarray:
        """(N, 6) lower and upper corners of a box around each fish's predicted heads within the horizon, in the
        grid's order (row q: fish grid.order[q]). The prediction reads the fish's state as it is (its path arrays
        are the state's): whoever starts a motion while these are in use calls `restarted`."""
        out = np.empty((len(self.speed), 6))
        self._fill_boxes(self.grid.order, out)
        return out

    def restarted(self, ids) -> None:
        """Fish ids (K,) started a motion (a new path, or none): their boxes again, if made already."""
        if "boxes" in self.__dict__ and len(ids):
            ids = np.ascontiguousarray(ids, dtype=np.int64)
            part = np.empty((len(ids), 6))
            self._fill_boxes(ids, part)
            self.boxes[self.rows[ids]] = part

    @cached_property
    def rows(self) -> np.ndarray:
        """(N,) each fish's row in the grid's order (the inverse of grid.order)."""
        rows = np.empty(len(self.speed), np.int64)
        rows[self.grid.order] = np.arange(len(rows))
        return rows

    def _fill_boxes(self, ids, out):
        """out[q] (6,): the box of fish ids[q]."""
        kernel = _boxes_parallel if len(ids) >= PARALLEL_MIN_FISH else _boxes_serial
        kernel(ids, self.horizon, self.position, self.forward, self.speed, self.path, self.arc, self.path_s,
               self.on_path, out)

    @cached_property
    def limits(self) -> np.ndarray:
        """(horizon s, fastest neighbour m/s, m of neighbour body, margin in body lengths): no neighbour head
        farther than fastest·τ + body from a path's body (grown by the margin) can matter within τ ≤ horizon."""
        if len(self.speed) == 0:
            return np.array([self.horizon, 0.0, 0.0, self.margin_lengths])
        fastest = np.abs(self.speed).max()  # a fish backing off has a speed below 0
        return np.array([self.horizon, fastest, self.length.max() + self.width.max(), self.margin_lengths])


def sweep(world, paths, extension, body, speed, self_id, nb: Neighbours, t_start=None, t_end=None,
          swing=None, margin_lengths=None, rank=None, world_too=None, need_f=None, train=False
          ) -> tuple[np.ndarray, np.ndarray]:
    """Smallest clearance of each path's swept body: (to the world (K,), to other fish (K,)), metres.

    paths (K, 4, 3) m, swept from Bezier parameter t_start (K,) (default 0) to t_end (K,) (default 1, the end);
    extension (K,) m of straight run on from there; body (K,) m body length laid behind the head; speed (K,)
    m/s (when neighbours are where); self_id (K,) the sweeping fish (skipped among the neighbours); swing (K,) m
    asked in addition at the tail, growing linearly from none at the head (default TAIL_SWING × body: the beat
    and a turn's bend); margin_lengths: clearances to fish are exact up to this many body lengths (default
    nb.margin_lengths; a farther neighbour is not looked at); rank (K,): for a fish at rest its rank, and the
    resting neighbours of lower rank (nb.yield_rank) are looked past — of two fish at rest in each other's way,
    one goes first (default −1: no neighbour is looked past); world_too (K,) bool: sweep against the world too
    (default all; where False the world clearance reads 1e9: a path chosen clear of the fixed world stays so);
    need_f (K,) m: the clearance to fish asked, where only whether it is met matters above it — the clearance to
    fish is then exact only below need_f, and otherwise reads need_f or more (fewer neighbours measured); train:
    lay each body along the head's track (the samples' polyline, straight behind the start along its tangent)
    instead of along the tangent at the head — nearer a body bent into its turn.
    """
    k = len(paths)
    out = np.empty((2, k))  # clearances to the world and to fish, each row contiguous for the caller
    g = nb.grid
    limits = nb.limits
    if margin_lengths is not None:
        limits = limits.copy()
        limits[3] = margin_lengths
    span = np.empty((k, 3))  # Bezier parameters from and to, m of straight run after
    span[:, 0] = 0.0 if t_start is None else t_start
    span[:, 1] = 1.0 if t_end is None else t_end
    span[:, 2] = extension
    kernel = _sweep_parallel if k >= PARALLEL_FROM else _sweep_serial
    body = np.ascontiguousarray(body, dtype=float)
    swing = TAIL_SWING * body if swing is None else np.ascontiguousarray(swing, dtype=float)
    rank = np.full(k, -1.0) if rank is None else rank
    world_too = np.ones(k) if world_too is None else np.asarray(world_too, dtype=float)
    need_f = np.full(k, np.inf) if need_f is None else np.asarray(need_f, dtype=float)
    paths = np.ascontiguousarray(paths)
    if k >= PARALLEL_FROM:  # paths that start in the same grid cell one after another: their neighbours stay cached
        cell = np.clip((paths[:, 0] / g.cell).astype(np.int64), 0, g.dims - 1)
        visit = np.argsort((cell[:, 0] * g.dims[1] + cell[:, 1]) * g.dims[2] + cell[:, 2], kind="stable")
    else:
        visit = np.arange(k)
    # a few paths read few neighbours' boxes: they go without (none: zero rows) where the boxes are not made yet, as
    # making them all (~0.5 ms at 10k fish) would cost a step's few rail windows more than it saves them; a box only
    # lets a sweep pass over a neighbour that cannot come near, so the result is the same
    boxes = nb.boxes if "boxes" in nb.__dict__ or k * FEW_PATHS >= len(nb.speed) else NO_BOXES
    kernel(numba.get_num_threads(), visit, paths, span,
           np.ascontiguousarray(np.stack([body, swing, rank, world_too, need_f, np.full(k, float(train))], axis=1)),
           np.ascontiguousarray(speed, dtype=float),
           np.ascontiguousarray(self_id, dtype=np.int64), *world.arrays, g.start, g.order, g.cell, g.dims,
           g.points, nb.position, nb.forward, nb.speed, nb.body, nb.path, nb.arc, nb.path_s, nb.on_path, boxes,
           limits, out.T)
    return out[0], out[1]


def straight_paths(position, forward, distance) -> np.ndarray:
    """(K, 4, 3) Bezier control points of straight runs of ``distance`` (K,) m along ``forward`` (K, 3)."""
    step = forward * (np.asarray(distance)[:, None] / 3.0)
    return np.stack([position, position + step, position + 2 * step, position + 3 * step], axis=1)
