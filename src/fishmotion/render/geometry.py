"""Static scene geometry, built once per run: sea bed, tank walls, obstacles, or an open-water floor grid.

Each builder returns interleaved float32 vertices (V, 10): position (3), normal (3), colour rgb (3) and material
(1; 0 plain, 0.1 sand, 0.2 grid, 0.3 rock — tenths so they fit one float) as triangles (3 rows per triangle).
"""

from __future__ import annotations

import numpy as np

SAND = (0.78, 0.70, 0.52)
WALL = (0.24, 0.40, 0.44)
ROCK = (0.46, 0.42, 0.38)
GRID = (0.22, 0.32, 0.34)


def _pack(tris, normals, colour, material):
    """(T*3, 10) from triangle corners (T, 3, 3) and per-corner normals (T, 3, 3)."""
    t = len(tris)
    out = np.empty((t, 3, 10), np.float32)
    out[..., :3] = tris
    out[..., 3:6] = normals
    out[..., 6:9] = colour
    out[..., 9] = material
    return out.reshape(-1, 10)


def _grid_triangles(xs, zs, ys, normals):
    """Triangles of a height field sampled at xs (I,) × zs (J,) with heights/normals (I, J[, 3])."""
    x, z = np.meshgrid(xs, zs, indexing="ij")
    p = np.stack([x, ys, z], axis=-1)
    a, b, c, d = p[:-1, :-1], p[1:, :-1], p[1:, 1:], p[:-1, 1:]
    na, nb, nc, nd = normals[:-1, :-1], normals[1:, :-1], normals[1:, 1:], normals[:-1, 1:]
    # winding counter-clockwise seen from above (+Y)
    tris = np.concatenate([np.stack([a, d, c], -2).reshape(-1, 3, 3), np.stack([a, c, b], -2).reshape(-1, 3, 3)])
    norms = np.concatenate([np.stack([na, nd, nc], -2).reshape(-1, 3, 3), np.stack([na, nc, nb], -2).reshape(-1, 3, 3)])
    return tris, norms


def seabed(size, height_at, resolution: int = 120):
    """The uneven sea bed over [0, size_x] × [0, size_z], heights from ``height_at(x, z)`` (vectorised)."""
    sx, _, sz = (float(v) for v in size)
    nx = resolution
    nz = max(8, int(round(resolution * sz / sx)))
    xs, zs = np.linspace(0, sx, nx), np.linspace(0, sz, nz)
    x, z = np.meshgrid(xs, zs, indexing="ij")
    y = np.asarray(height_at(x, z), float).reshape(x.shape)
    gx = np.gradient(y, xs, axis=0)
    gz = np.gradient(y, zs, axis=1)
    n = np.stack([-gx, np.ones_like(y), -gz], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    tris, norms = _grid_triangles(xs, zs, y, n)
    return _pack(tris, norms, SAND, 0.1)


def _quad(corners, normal):
    """Two triangles from 4 corners in order (counter-clockwise seen from the side ``normal`` points to)."""
    c = np.asarray(corners, float)
    tris = np.stack([c[[0, 1, 2]], c[[0, 2, 3]]])
    return tris, np.broadcast_to(np.asarray(normal, float), tris.shape)


def tank_walls(size):
    """Back, side walls and a floor under the sea bed, facing inward (cull back faces: the glass nearest the
    camera disappears by itself)."""
    sx, sy, sz = (float(v) for v in size)
    faces = [
        _quad([(0, 0, 0), (sx, 0, 0), (sx, sy, 0), (0, sy, 0)], (0, 0, 1)),  # back, z = 0
        _quad([(sx, 0, sz), (0, 0, sz), (0, sy, sz), (sx, sy, sz)], (0, 0, -1)),  # front, z = size
        _quad([(0, 0, sz), (0, 0, 0), (0, sy, 0), (0, sy, sz)], (1, 0, 0)),  # left, x = 0
        _quad([(sx, 0, 0), (sx, 0, sz), (sx, sy, sz), (sx, sy, 0)], (-1, 0, 0)),  # right, x = size
    ]
    tris = np.concatenate([f[0] for f in faces])
    norms = np.concatenate([f[1] for f in faces])
    return _pack(tris, norms, WALL, 0.2)


def floor_grid(centre, half: float, y: float):
    """Open water: a flat floor of side 2·half m centred under ``centre`` at height ``y``, with grid lines."""
    cx, _, cz = centre
    tris, norms = _quad([(cx - half, y, cz - half), (cx - half, y, cz + half), (cx + half, y, cz + half),
                         (cx + half, y, cz - half)], (0, 1, 0))
    return _pack(tris, norms, GRID, 0.2)


def _unit_sphere(rings: int = 12, segments: int = 20):
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments + 1)
    t, p = np.meshgrid(th, ph, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1)
    a, b, c, d = v[:-1, :-1], v[1:, :-1], v[1:, 1:], v[:-1, 1:]
    tris = np.concatenate([np.stack([a, c, b], -2).reshape(-1, 3, 3), np.stack([a, d, c], -2).reshape(-1, 3, 3)])
    return tris, tris.copy()


def _unit_cylinder(segments: int = 24):
    """Radius 1, height 1 centred on the origin, axis Y, with caps."""
    ph = np.linspace(0, 2 * np.pi, segments + 1)
    ring = np.stack([np.cos(ph), np.zeros_like(ph), np.sin(ph)], axis=-1)
    lo, hi = ring - [0, 0.5, 0], ring + [0, 0.5, 0]
    side = np.concatenate([np.stack([lo[:-1], hi[1:], lo[1:]], 1), np.stack([lo[:-1], hi[:-1], hi[1:]], 1)])
    side_n = side * [1, 0, 1]
    top = np.stack([np.broadcast_to([0, 0.5, 0], hi[:-1].shape), hi[1:], hi[:-1]], 1)
    bottom = np.stack([np.broadcast_to([0, -0.5, 0], lo[:-1].shape), lo[:-1], lo[1:]], 1)
    tris = np.concatenate([side, top, bottom])
    norms = np.concatenate([side_n, np.broadcast_to([0, 1, 0], top.shape), np.broadcast_to([0, -1, 0], bottom.shape)])
    return tris, norms


def _unit_box():
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1
            w = np.cross(n, u)
            c = n * 0.5
            faces.append(_quad([c - u / 2 - w / 2, c + u / 2 - w / 2, c + u / 2 + w / 2, c - u / 2 + w / 2], n))
    return np.concatenate([f[0] for f in faces]), np.concatenate([f[1] for f in faces])


_UNIT = {"box": _unit_box, "sphere": _unit_sphere, "cylinder": _unit_cylinder}


def obstacles(items):
    """Rocks: each item has ``.shape`` (box, sphere, cylinder), ``.center`` (3,) m and ``.size`` (3,) m (box
    edges, or radius, height, radius). A loop over obstacles, once per run (a tank has tens, not thousands)."""
    parts = []
    for item in items:
        tris, norms = _UNIT[item.shape]()
        size = np.asarray(item.size, float)
        scale = np.full(3, size[0]) if item.shape == "sphere" else size  # unit shapes: edge 1, radius 1, height 1
        n = norms / scale
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
        parts.append(_pack(tris * scale + np.asarray(item.center, float), n, ROCK, 0.3))
    return np.concatenate(parts) if parts else np.zeros((0, 10), np.float32)
