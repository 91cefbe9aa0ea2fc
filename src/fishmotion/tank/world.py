"""The tank's fixed geometry: walls, surface, sea bed and obstacles, with a signed clearance for many points at once.

Clearance of a point is its distance to the nearest thing that is not water (positive in the water, negative
inside an obstacle, the sea bed or beyond a wall or the surface). Walls, surface and obstacles give exact
Euclidean distances (box, sphere, upright cylinder); the sea bed gives its height above the bed times
1/√(1 + G²), G the steepest slope anywhere on the bed: never more than the distance to the bed, and
1-Lipschitz, as the guard's certificates need. One steep cell lowers it everywhere: a bed that somewhere rises
1 in 1 scales it by 1/√2 (the shipped tanks: 0.93–0.99).

Cost: one numba kernel, parallel over points, O(points × obstacles); the sea bed is a regular grid of heights,
interpolated bilinearly (mounds are rasterised into it once when the world is built).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

BOX, SPHERE, CYLINDER = 0, 1, 2
SHAPES = {"box": BOX, "sphere": SPHERE, "cylinder": CYLINDER}
# what a clearance is measured to, for counting violations by kind
WALL, SURFACE, SEABED, OBSTACLE = 0, 1, 2, 3
CONSTRAINT_NAMES = ("wall", "surface", "seabed", "obstacle")
PARALLEL_FROM = 4096  # points; fewer are faster on one thread than waking the pool
# Clearance to many points visits only the obstacles listed for each point's cell of a coarse grid: those that
# come within NEAR_RANGE of the cell. Clearances are exact below NEAR_RANGE (more than any margin the tank asks).
NEAR_RANGE = 1.0  # m
NEAR_CELL = 0.5  # m
NEAR_MAX_CELLS = 200_000
SURFACE_LENGTHS = 2.0  # fish aim no higher than this many body lengths below the surface (`World.ceiling`)


@dataclass(frozen=True, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class Obstacle:
    """One obstacle. ``shape`` "box", "sphere" or "cylinder" (upright, axis along Y_w); ``center`` (3,) m.

    ``size`` (3,) m: box edge lengths along x, y, z; a sphere's (radius, radius, radius); a cylinder's
    (radius, height, radius). ``half`` (3,) m is the half extent used by the clearance kernel.
    """

    shape: str
    center: np.ndarray
    size: np.ndarray

    @property
    def half(self) -> np.ndarray:
        if self.shape == "box":
            return self.size / 2
        if self.shape == "sphere":
            return self.size.copy()
        return np.array([self.size[0], self.size[1] / 2, self.size[0]])


@dataclass(frozen=True, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class Seabed:
    """Sea bed height y = h(x, z) on a regular grid: ``heights`` (nx, nz) metres at x = i·dx, z = j·dz."""

    heights: np.ndarray
    dx: float
    dz: float

    @cached_property
    def steepest(self) -> float:
        """G, the largest |∇h| of the bilinear bed: in each cell at a corner (dh/dx is linear in z and dh/dz in x
        there, so |∇h|² is largest where both are)."""
        h = self.heights
        gx, gz = np.diff(h, axis=0) / self.dx, np.diff(h, axis=1) / self.dz  # (nx−1, nz), (nx, nz−1)
        across = np.maximum(gx[:, :-1] ** 2, gx[:, 1:] ** 2)  # per cell, the larger of its two x edges
        along = np.maximum(gz[:-1, :] ** 2, gz[1:, :] ** 2)
        return float(np.sqrt((across + along).max(initial=0.0)))

    @cached_property
    def kernel_params(self) -> np.ndarray:
        """(dx, dz, 1/√(1 + G²)) for the clearance kernels."""
        return np.array([self.dx, self.dz, 1.0 / np.sqrt(1.0 + self.steepest**2)])

    def height_at(self, x, z):
        """Height of the bed (same shape as x and z), metres; bilinear between grid nodes, clamped at the walls."""
        x, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float))
        out = np.empty(x.shape)
        _bed_heights(self.heights, self.dx, self.dz, x.ravel(), z.ravel(), out.reshape(-1))
        return out

    @property
    def top(self) -> float:
        return float(self.heights.max())


def mound_seabed(size, base: float, mounds, resolution: float) -> Seabed:
    """A bed ``base`` m high with Gaussian mounds, each (x, z, radius, height) in metres, on a grid of spacing
    ``resolution`` m. ``radius`` is where the mound has fallen to e^-2 (about 14 %) of its height."""
    nx = max(2, int(np.ceil(size[0] / resolution)) + 1)
    nz = max(2, int(np.ceil(size[2] / resolution)) + 1)
    x = np.linspace(0.0, size[0], nx)[:, None]
    z = np.linspace(0.0, size[2], nz)[None, :]
    h = np.full((nx, nz), float(base))
    for cx, cz, radius, height in mounds:  # once per mound when the world is built
        h += height * np.exp(-2.0 * ((x - cx) ** 2 + (z - cz) ** 2) / radius**2)
    return Seabed(h, size[0] / (nx - 1), size[2] / (nz - 1))


def grid_seabed(size, heights) -> Seabed:
    """A bed from a grid of heights (nx, nz) spanning the whole floor, metres."""
    h = np.asarray(heights, float)
    return Seabed(h, size[0] / (h.shape[0] - 1), size[2] / (h.shape[1] - 1))


@dataclass(frozen=True, eq=False)  # holds arrays: == is identity, not NumPy's ambiguous truth
class World:
    """The tank: water fills [0, size] on each axis (Y up) above the sea bed and outside the obstacles."""

    size: np.ndarray  # (3,) m
    obstacles: tuple[Obstacle, ...]
    seabed: Seabed
    kind: np.ndarray  # (K,) int shape codes, for the kernels
    center: np.ndarray  # (K, 3)
    half: np.ndarray  # (K, 3)
    near: tuple  # `near_grid`: the obstacles near each cell of a coarse grid

    @classmethod
    def build(cls, size, obstacles, seabed: Seabed) -> World:
        obstacles = tuple(obstacles)
        size = np.asarray(size, float)
        kind = np.array([SHAPES[o.shape] for o in obstacles], np.int64)
        center = np.array([o.center for o in obstacles], float).reshape(-1, 3)
        half = np.array([o.half for o in obstacles], float).reshape(-1, 3)
        return cls(size=size, obstacles=obstacles, seabed=seabed, kind=kind, center=center, half=half,
                   near=near_grid(size, kind, center, half))

    @property
    def arrays(self) -> tuple:
        """The world as the numba kernels take it: size, the bed's heights and (dx, dz, slope factor), obstacles."""
        return self.size, self.seabed.heights, self.seabed.kernel_params, self.kind, self.center, self.half

    def clearance(self, points) -> np.ndarray:
        """Signed clearance (...,) metres of points (..., 3), world frame: > 0 in the water."""
        p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3))
        out = np.empty(len(p))
        what = np.empty(len(p), np.int64)
        _clearance_many(p, self, out, what)
        return out.reshape(np.shape(points)[:-1])

    def nearest(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(clearance, kind) of points (M, 3): kind indexes CONSTRAINT_NAMES, what the clearance is measured to."""
        p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3))
        out = np.empty(len(p))
        what = np.empty(len(p), np.int64)
        _clearance_many(p, self, out, what)
        return out, what

    def ceiling(self, length):
        """m: the highest fish of lengths length (K,) m aim to swim, SURFACE_LENGTHS below the surface."""
        return self.size[1] - SURFACE_LENGTHS * np.asarray(length, float)

    def reach(self, length):
        """m above the bed's lowest point that fish of lengths length (K,) m can aim to swim (`ceiling`)."""
        return self.ceiling(length) - float(self.seabed.heights.min())

    def preferred_heights(self, altitude_m, length) -> tuple[float, np.ndarray]:
        """(low, high (K,)) m above the sea bed that fish of lengths length (K,) m prefer, of altitude_m (low,
        high): the part of it they can reach (`reach`), where `decide.Brain` aims them (all of it where none is:
        they swim as high as they may). Clipping each fish's height at the ceiling instead, the eels of a tank
        too shallow for their range all took the one height 2 L below the surface, and lay in each other's way."""
        lo, hi = altitude_m
        return lo, np.maximum(lo, np.minimum(hi, self.reach(length)))

    def inside_obstacle(self, points) -> np.ndarray:
        """(M,) index of the obstacle each point (M, 3) lies inside, −1 for none."""
        p = np.asarray(points, float).reshape(-1, 3)
        hit = np.full(len(p), -1)
        for k in range(len(self.obstacles)):  # once per obstacle
            d = _obstacle_distance_np(p, self.kind[k], self.center[k], self.half[k])
            hit = np.where((hit < 0) & (d < 0), k, hit)
        return hit


def _obstacle_distance_np(p, kind, center, half):
    q = p - center
    if kind == BOX:
        d = np.abs(q) - half
        return np.linalg.norm(np.maximum(d, 0), axis=1) + np.minimum(d.max(axis=1), 0)
    if kind == SPHERE:
        return np.linalg.norm(q, axis=1) - half[0]
    radial = np.hypot(q[:, 0], q[:, 2]) - half[0]
    vertical = np.abs(q[:, 1]) - half[1]
    return np.hypot(np.maximum(radial, 0), np.maximum(vertical, 0)) + np.minimum(np.maximum(radial, vertical), 0)


@numba.njit(cache=True, inline="always")
def bed_height(heights, dx, dz, x, z):
    """Height of the bed at (x, z), bilinear, clamped to the grid."""
    nx, nz = heights.shape
    fx = min(max(x / dx, 0.0), nx - 1.000001)
    fz = min(max(z / dz, 0.0), nz - 1.000001)
    i, j = int(fx), int(fz)
    u, v = fx - i, fz - j
    h00, h10, h01, h11 = heights[i, j], heights[i + 1, j], heights[i, j + 1], heights[i + 1, j + 1]
    return (1 - u) * (1 - v) * h00 + u * (1 - v) * h10 + (1 - u) * v * h01 + u * v * h11


@numba.njit(cache=True, inline="always")
def cell_of(x, y, z, cell, dims):
    """(i, j, k) of the grid cell of edge ``cell`` holding point (x, y, z), clamped to the grid's dims."""
    i = min(max(int(x / cell), 0), dims[0] - 1)
    j = min(max(int(y / cell), 0), dims[1] - 1)
    k = min(max(int(z / cell), 0), dims[2] - 1)
    return i, j, k


@numba.njit(cache=True, inline="always")
def bounds_clearance(x, y, z, size, heights, bed):
    """(clearance, what) of one point to the walls, the surface and the sea bed."""
    best, what = x, WALL
    for d in (size[0] - x, z, size[2] - z):
        if d < best:
            best = d
    surface = size[1] - y
    if surface < best:
        best, what = surface, SURFACE
    # the height over the bed times 1/√(1 + G²), G the bed's steepest slope: no more than the distance to the bed
    # (a surface no steeper than G lies outside the cone of slope G below the point), and 1-Lipschitz like every
    # other clearance here (|∇| = √(1 + |∇h|²)/√(1 + G²) ≤ 1), which the guard's certificates rely on
    over = (y - bed_height(heights, bed[0], bed[1], x, z)) * bed[2]
    if over < best:
        best, what = over, SEABED
    return best, what


@numba.njit(cache=True, inline="always")
def obstacle_distance(x, y, z, kind, center, half, k):
    """Signed distance of one point to obstacle k."""
    qx, qy, qz = x - center[k, 0], y - center[k, 1], z - center[k, 2]
    if kind[k] == BOX:
        ax, ay, az = abs(qx) - half[k, 0], abs(qy) - half[k, 1], abs(qz) - half[k, 2]
        out = np.sqrt(max(ax, 0.0) ** 2 + max(ay, 0.0) ** 2 + max(az, 0.0) ** 2)
        return out + min(max(ax, max(ay, az)), 0.0)
    if kind[k] == SPHERE:
        return np.sqrt(qx * qx + qy * qy + qz * qz) - half[k, 0]
    radial = np.sqrt(qx * qx + qz * qz) - half[k, 0]
    vertical = abs(qy) - half[k, 1]
    return np.sqrt(max(radial, 0.0) ** 2 + max(vertical, 0.0) ** 2) + min(max(radial, vertical), 0.0)


@numba.njit(cache=True, inline="always")
def clearance_at(x, y, z, size, heights, bed, kind, center, half):
    """(clearance, what) of one point: signed distance to the nearest non-water (every obstacle given), and its
    CONSTRAINT kind."""
    best, what = bounds_clearance(x, y, z, size, heights, bed)
    for k in range(kind.shape[0]):
        d = obstacle_distance(x, y, z, kind, center, half, k)
        if d < best:
            best, what = d, OBSTACLE
    return best, what


@numba.njit(cache=True, inline="always")
def clearance_near(x, y, z, size, heights, bed, kind, center, half, n_cell, n_dims, n_start, n_items):
    """`clearance_at` with only the obstacles listed for the point's cell of the world's near grid: exact below
    NEAR_RANGE, at least NEAR_RANGE otherwise (an unlisted obstacle is farther)."""
    best, what = bounds_clearance(x, y, z, size, heights, bed)
    i, j, k = cell_of(x, y, z, n_cell, n_dims)
    c = (i * n_dims[1] + j) * n_dims[2] + k
    near = NEAR_RANGE
    for q in range(n_start[c], n_start[c + 1]):
        near = min(near, obstacle_distance(x, y, z, kind, center, half, n_items[q]))
    if near < best:
        best, what = near, OBSTACLE
    return best, what


@numba.njit(cache=True, parallel=True)
def _clearance_parallel(points, size, heights, bed, kind, center, half, n_cell, n_dims, n_start, n_items, out,
                        what):
    for m in numba.prange(points.shape[0]):
        out[m], what[m] = clearance_near(points[m, 0], points[m, 1], points[m, 2], size, heights, bed,
                                         kind, center, half, n_cell, n_dims, n_start, n_items)


@numba.njit(cache=True)
def _clearance_serial(points, size, heights, bed, kind, center, half, n_cell, n_dims, n_start, n_items, out,
                      what):
    for m in range(points.shape[0]):
        out[m], what[m] = clearance_near(points[m, 0], points[m, 1], points[m, 2], size, heights, bed,
                                         kind, center, half, n_cell, n_dims, n_start, n_items)


def _clearance_many(points, world, out, what):
    """Clearance (exact below NEAR_RANGE) and constraint kind of every point (M, 3) into out, what (M,); threads
    only for many points."""
    kernel = _clearance_parallel if len(points) >= PARALLEL_FROM else _clearance_serial
    kernel(points, *world.arrays, *world.near, out, what)


def near_grid(size, kind, center, half, cell=NEAR_CELL):
    """(cell m, dims (3,), start (C + 1,), items): for each cell of a grid over the tank, the obstacles that come
    within NEAR_RANGE of any point of it (bounding spheres against the cell's circumscribed sphere)."""
    cell = max(cell, (float(np.prod(size)) / NEAR_MAX_CELLS) ** (1 / 3))
    dims = np.maximum(1, np.ceil(np.asarray(size) / cell).astype(np.int64))
    axes = [(np.arange(d) + 0.5) * cell for d in dims]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    radius = np.linalg.norm(half, axis=1)  # encloses a box, a sphere (half = r, r, r) and a cylinder
    cells, items = [], []
    for o in range(0, len(center), 64):  # 64 obstacles at a time: all at once took GBs for thousands of them
        part = slice(o, o + 64)
        gap = np.linalg.norm(centres[:, None, :] - center[None, part, :], axis=2) - radius[None, part]
        c, k = np.nonzero(gap <= NEAR_RANGE + cell * np.sqrt(3) / 2)
        cells.append(c)
        items.append(k + o)
    cells, items = (np.concatenate(a).astype(np.int64) if a else np.zeros(0, np.int64) for a in (cells, items))
    order = np.lexsort((items, cells))  # by cell, then obstacle: each cell's list in one run, as before
    start = np.concatenate([[0], np.cumsum(np.bincount(cells, minlength=len(centres)))]).astype(np.int64)
    return float(cell), dims, start, items[order]


@numba.njit(cache=True)
def _bed_heights(heights, dx, dz, x, z, out):
    for m in range(x.shape[0]):
        out[m] = bed_height(heights, dx, dz, x[m], z[m])
