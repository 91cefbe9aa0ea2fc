"""A procedural, skinned fish mesh for every species, built from its body profile (Sec. III skeleton).

`fish_mesh(species)` gives one triangle mesh in the skeleton's rest pose: the head tip at the origin, the body along
−X, Y up, +Z the fish's right (see `fishmotion.skeleton`). The body is a tube of elliptic cross-sections whose half
width and half height follow the species' profile; flat fins (forked caudal, dorsal, adipose for trout, anal, pelvic,
pectoral) and two eyes are added, each a small grid. Vertex colours paint the species' look. Every vertex carries
≤ 4 linear-blend skin weights over the 18 skeleton nodes: body and median fins blend smoothly along the spine
(a quadratic B-spline over the segments, so at most 3 neighbouring nodes), pectoral fins ride their fin node alone.

Cost: built once per species (cached), ~2–3 thousand vertices, a few milliseconds; NumPy only, loops over rings of
fins and species parts, never over vertices. Fins are single sheets: draw the mesh with back faces on (the glTF
exporter marks its material double-sided).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from .species import N_CENTERLINE_JOINTS, N_POINTS, Species

N_NODES = N_CENTERLINE_JOINTS + 3  # root, 15 centerline joints, left and right pectoral fin
LEFT_FIN_NODE = N_CENTERLINE_JOINTS + 1
RIGHT_FIN_NODE = N_CENTERLINE_JOINTS + 2

# Mesh resolution: rings along the body and vertices around each ring (the seam column is duplicated for UVs).
BODY_RINGS = 44
RING_VERTICES = 24


@dataclass(frozen=True)
class FishMesh:
    """One species' mesh in the rest pose. V vertices, T triangles (counter-clockwise seen from outside)."""

    positions: np.ndarray  # (V, 3) float32, metres, rest pose frame
    normals: np.ndarray  # (V, 3) float32, unit
    uvs: np.ndarray  # (V, 2) float32 in [0, 1]: u along the body (head 0, tail 1), v around it
    colors: np.ndarray  # (V, 4) float32, linear RGBA
    joints: np.ndarray  # (V, 4) uint16, node indices 0..17
    weights: np.ndarray  # (V, 4) float32, each row sums to 1
    indices: np.ndarray  # (T, 3) uint32


@dataclass(frozen=True)
class _Look:
    """Shape and colour choices of one look (``Species.colour``). Positions are fractions of the body length."""

    back: tuple[int, int, int]  # sRGB 0-255
    belly: tuple[int, int, int]
    fin: tuple[int, int, int]
    band: tuple[int, int, int] | None = None  # lateral band (trout)
    spots: int = 0  # number of dark spots on back, upper flanks and the dorsal and caudal fins
    dorsal: tuple[float, float, float] = (0.40, 0.55, 0.12)  # start, end, height
    adipose: tuple[float, float, float] | None = None
    anal: tuple[float, float, float] = (0.64, 0.74, 0.08)
    pelvic: tuple[float, float, float] | None = (0.50, 0.56, 0.07)
    caudal_height: float = 0.11  # half height of the caudal fin at its trailing edge
    caudal_fork: float = 0.35  # depth of the fork as a fraction of the fin's length; negative rounds the edge
    eye: tuple[float, float] = (0.05, 0.022)  # position along the body, radius


# Trout: olive back with black spots, a pink lateral band, a silver belly; adipose fin (Behnke 2002, "Trout and
# Salmon of North America"). Goldfish: orange, deep body, long forked caudal. European eel: no pelvic fins; dorsal,
# caudal and anal fins form one low continuous fringe over the rear body (Tesch 2003, "The Eel"), dark back, yellow
# belly.
_LOOKS = {
    "trout": _Look(back=(84, 94, 48), belly=(214, 216, 220), fin=(150, 140, 100), band=(214, 118, 128), spots=70,
                   dorsal=(0.40, 0.54, 0.12), adipose=(0.75, 0.80, 0.035), anal=(0.65, 0.75, 0.085),
                   pelvic=(0.51, 0.57, 0.07), caudal_height=0.115, caudal_fork=0.35, eye=(0.05, 0.021)),
    "goldfish": _Look(back=(226, 96, 16), belly=(246, 186, 96), fin=(240, 140, 50),
                      dorsal=(0.36, 0.66, 0.14), anal=(0.70, 0.79, 0.10), pelvic=(0.46, 0.53, 0.09),
                      caudal_height=0.20, caudal_fork=0.55, eye=(0.07, 0.03)),
    "eel": _Look(back=(58, 54, 34), belly=(184, 166, 96), fin=(80, 74, 48),
                 dorsal=(0.35, 0.985, 0.035), anal=(0.45, 0.985, 0.03), pelvic=None,
                 caudal_height=0.03, caudal_fork=-0.5, eye=(0.022, 0.008)),
}


def _linear(srgb) -> np.ndarray:
    """sRGB 0-255 to linear 0-1 (IEC 61966-2-1), as glTF vertex colours are linear."""
    c = np.asarray(srgb, float) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _profile(sp: Species, u):
    """Half width and half height (metres) at fractions ``u`` of the body length; the nose is rounded (an
    elliptic cap over the head's first segment) rather than the cone a linear profile would give."""
    x = np.asarray(sp.points_x)
    u = np.asarray(u, float)
    hw = np.interp(u, x, sp.half_width)
    hh = np.interp(u, x, sp.half_height)
    nose = u < x[1]
    cap = np.sqrt(np.clip(1.0 - (1.0 - u / x[1]) ** 2, 0.0, 1.0))
    hw = np.where(nose, sp.half_width[1] * cap, hw)
    hh = np.where(nose, sp.half_height[1] * cap, hh)
    return hw * sp.length_m, hh * sp.length_m


def _spine_weights(sp: Species, s):
    """Dense (V, 18) skin weights for points at distance ``s`` (metres) behind the head tip.

    Node n (0..15) owns segment n (from centerline point n to n+1; node 0 is the root). A continuous segment
    index t runs through the segment midpoints, from −0.5 at the head tip to 15.5 at the tail tip, and the weights
    are the uniform quadratic B-spline basis in t: a partition of unity, smooth, at most three nodes, and rigid
    (one node) at both ends.
    """
    pts = sp.points_m
    mid = 0.5 * (pts[:-1] + pts[1:])
    n_seg = len(mid)
    knots = np.concatenate([[pts[0]], mid, [pts[-1]]])
    t = np.interp(s, knots, np.concatenate([[-0.5], np.arange(n_seg), [n_seg - 0.5]]))
    i = np.floor(t + 0.5).astype(int)
    f = t - i + 0.5
    dense = np.zeros((len(s), N_NODES))
    rows = np.arange(len(s))
    for k, b in ((-1, 0.5 * (1 - f) ** 2), (0, 0.5 + f - f * f), (1, 0.5 * f * f)):
        np.add.at(dense, (rows, np.clip(i + k, 0, n_seg - 1)), b)
    return dense


def _sheet(base, edge, nv):
    """A grid between a base curve and an outer edge curve, both (nu, 3): positions (nu*nv, 3) and triangles."""
    v = np.linspace(0.0, 1.0, nv)
    pos = base[:, None, :] + (edge - base)[:, None, :] * v[None, :, None]
    nu = len(base)
    a = (np.arange(nu - 1)[:, None] * nv + np.arange(nv - 1)[None, :]).ravel()
    tris = np.concatenate([np.stack([a, a + nv, a + 1], 1), np.stack([a + 1, a + nv, a + nv + 1], 1)])
    return pos.reshape(-1, 3), tris


class _Builder:
    """Collects parts (positions, triangles, dense weights, colours, uvs) and joins them."""

    def __init__(self):
        self.parts = []

    def add(self, pos, tris, weights, colors, uvs):
        self.parts.append((pos, tris, weights, colors, uvs))

    def build(self) -> FishMesh:
        offset = 0
        pos, tris, w, col, uv = [], [], [], [], []
        for p, t, wt, c, u in self.parts:
            pos.append(p)
            tris.append(t + offset)
            w.append(wt)
            col.append(c)
            uv.append(u)
            offset += len(p)
        pos = np.concatenate(pos)
        tris = np.concatenate(tris)
        normals = _vertex_normals(pos, tris)
        joints, weights = _top4(np.concatenate(w))
        return FishMesh(
            positions=pos.astype(np.float32),
            normals=normals.astype(np.float32),
            uvs=np.clip(np.concatenate(uv), 0.0, 1.0).astype(np.float32),
            colors=np.concatenate(col).astype(np.float32),
            joints=joints.astype(np.uint16),
            weights=weights.astype(np.float32),
            indices=tris.astype(np.uint32),
        )


def _vertex_normals(pos, tris):
    """Area-weighted vertex normals; vertices at the same position (UV seams) share theirs."""
    face = np.cross(pos[tris[:, 1]] - pos[tris[:, 0]], pos[tris[:, 2]] - pos[tris[:, 0]])
    acc = np.zeros_like(pos)
    for k in range(3):
        np.add.at(acc, tris[:, k], face)
    # weld seams: sum over vertices with identical positions
    _, inverse = np.unique(np.round(pos, 7), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    welded = np.zeros((inverse.max() + 1, 3))
    np.add.at(welded, inverse, acc)
    n = welded[inverse]
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


def _top4(dense):
    """The four largest weights of each row of (V, 18) and their node indices, renormalised to sum to 1."""
    order = np.argsort(-dense, axis=1, kind="stable")[:, :4]
    w = np.take_along_axis(dense, order, axis=1)
    w = w / w.sum(axis=1, keepdims=True)
    joints = np.where(w > 0, order, 0)  # unused slots point at node 0 with weight 0
    return joints, w


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _spots(sp: Species, look: _Look, s, across, span, seed):
    """Darkness 0..1 of round spots on a surface with coordinates ``s`` (m behind the head) and ``across`` (m,
    measured on the surface at right angles to s); spot centres fill s in [0.12 L, L], across in ``span`` (m)."""
    rng = np.random.default_rng(seed)  # a fixed pattern, the same every build
    cs = rng.uniform(0.12, 1.0, look.spots) * sp.length_m
    ca = rng.uniform(*span, look.spots)
    d2 = ((s[:, None] - cs) ** 2 + (across[:, None] - ca) ** 2) / (0.014 * sp.length_m) ** 2
    return np.clip(1.5 - d2, 0.0, 1.0).max(axis=1)


def _paint(sp: Species, look: _Look, s, elev):
    """Linear RGBA of the body at distance ``s`` (m) behind the head and elevation ``elev`` (−1 belly … +1 back)."""
    back, belly = _linear(look.back), _linear(look.belly)
    up = _smoothstep(-0.45, 0.25, elev)[:, None]
    rgb = belly * (1 - up) + back * up
    if look.band is not None:
        u = s / sp.length_m
        band = (np.exp(-((elev + 0.02) / 0.16) ** 2) * _smoothstep(0.12, 0.22, u) * (1 - _smoothstep(0.82, 0.9, u)))
        rgb = rgb * (1 - 0.8 * band[:, None]) + _linear(look.band) * 0.8 * band[:, None]
    if look.spots:
        # around the body: arc length from the lateral line, ~ angle × mean radius of the ellipse
        hw, hh = _profile(sp, s / sp.length_m)
        across = np.arcsin(np.clip(elev, -1, 1)) * 0.5 * (hw + hh)
        top = 0.5 * np.pi * 0.5 * (max(sp.half_width) + max(sp.half_height)) * sp.length_m
        rgb = rgb * (1 - 0.85 * _spots(sp, look, s, across, (-0.05 * top, top), seed=7)[:, None])
    return np.concatenate([rgb, np.ones((len(s), 1))], axis=1)


def _body(sp: Species, look: _Look, out: _Builder):
    x = np.asarray(sp.points_x)
    end = x[-2] + 0.3 * (x[-1] - x[-2])  # the tube closes a little behind the caudal fin base
    # rings closer together at the head, where the profile curves most
    u = end * np.linspace(0.0, 1.0, BODY_RINGS + 1)[1:] ** 1.15
    hw, hh = _profile(sp, u)
    phi = np.linspace(0.0, 2 * np.pi, RING_VERTICES + 1)  # last column duplicates the first (UV seam)
    m = len(phi)
    ring = np.stack([np.broadcast_to(-u[:, None] * sp.length_m, (len(u), m)),
                     hh[:, None] * np.sin(phi), hw[:, None] * np.cos(phi)], axis=-1).reshape(-1, 3)
    tip = np.zeros((1, 3))
    tail = np.array([[-end * sp.length_m, 0.0, 0.0]])
    pos = np.concatenate([tip, ring, tail])
    k = np.arange(len(u) - 1)[:, None] * m + np.arange(m - 1)[None, :] + 1
    quads = np.concatenate([np.stack([k, k + 1, k + m], -1).reshape(-1, 3),
                            np.stack([k + 1, k + m + 1, k + m], -1).reshape(-1, 3)])
    j = np.arange(m - 1)
    last = 1 + (len(u) - 1) * m
    fan_head = np.stack([np.zeros_like(j), j + 2, j + 1], 1)
    fan_tail = np.stack([np.full_like(j, len(pos) - 1), last + j, last + j + 1], 1)
    tris = np.concatenate([fan_head, quads, fan_tail])
    s = -pos[:, 0]
    elev = np.concatenate([[0.0], np.tile(np.sin(phi), len(u)), [0.0]])
    v = np.concatenate([[0.5], np.tile(phi / (2 * np.pi), len(u)), [0.5]])
    uv = np.stack([s / sp.length_m, v], 1)
    out.add(pos, tris, _spine_weights(sp, s), _paint(sp, look, s, elev), uv)


def _median_fin(sp, look, out, start, stop, height, below, nu=8, nv=3, spotted=0.0):
    """Dorsal (below=False), adipose or anal (below=True) fin in the median plane, swept back."""
    L = sp.length_m
    u = np.linspace(start, stop, nu)
    _, hh = _profile(sp, u)
    sign = -1.0 if below else 1.0
    t = np.linspace(0.0, 1.0, nu)
    shape = np.sqrt(np.clip(4 * t ** 0.6 * (1 - t ** 0.6), 0, 1))  # tallest ahead of the middle
    h = height * L * shape
    base = np.stack([-u * L, sign * 0.9 * hh, np.zeros(nu)], 1)
    edge = np.stack([-u * L - 0.6 * h, sign * (hh + h), np.zeros(nu)], 1)
    pos, tris = _sheet(base, edge, nv)
    if below:
        tris = tris[:, ::-1]
    _add_fin(sp, look, out, pos, tris, spotted)


def _caudal(sp, look, out, nu=9, nv=4):
    L = sp.length_m
    x = np.asarray(sp.points_x)
    s0 = x[-3] + 0.5 * (x[-2] - x[-3])
    _, hb = _profile(sp, s0)
    a = np.linspace(-1.0, 1.0, nu)
    if look.caudal_fork >= 0:  # forked: lobes reach the tail tip, the notch lies caudal_fork of the way back
        s_edge = 1.0 - look.caudal_fork * (1.0 - s0) * (1 - np.abs(a))
    else:  # rounded
        s_edge = 1.0 + look.caudal_fork * (1.0 - s0) * a * a
    base = np.stack([np.full(nu, -s0 * L), a * 0.9 * hb, np.zeros(nu)], 1)
    edge = np.stack([-s_edge * L, a * look.caudal_height * L, np.zeros(nu)], 1)
    pos, tris = _sheet(base, edge, nv)
    _add_fin(sp, look, out, pos, tris[:, ::-1], 1.0)


def _add_fin(sp, look, out, pos, tris, spotted, node=None):
    s = -pos[:, 0]
    weights = _spine_weights(sp, s)
    if node is not None:
        weights = np.zeros((len(pos), N_NODES))
        weights[:, node] = 1.0
    rgb = np.broadcast_to(_linear(look.fin), (len(pos), 3))
    col = np.concatenate([rgb, np.ones((len(pos), 1))], 1)
    if spotted and look.spots:  # spots on the fin's own plane: s and height
        h = sp.length_m * max(sp.half_height)
        col[:, :3] *= 1 - 0.85 * _spots(sp, look, s, pos[:, 1], (-2 * h, 2 * h), seed=11)[:, None]
    uv = np.stack([s / sp.length_m, 0.5 + pos[:, 1] / (0.5 * sp.length_m)], 1)
    out.add(pos, tris, weights, col, uv)


def _paired_fins(sp, look, out):
    L = sp.length_m
    pj = sp.pectoral_joint + 1
    fwd, up, right = np.asarray(sp.pectoral_offset) * L
    length = sp.pectoral_length * L
    for side, node in ((-1.0, LEFT_FIN_NODE), (1.0, RIGHT_FIN_NODE)):
        root = np.array([-sp.points_m[pj] + fwd, up, side * right])
        t = np.linspace(0.0, 1.0, 6)
        base = root + np.outer(t, [-0.3 * length, 0.0, 0.0])
        out_dir = np.array([-0.75, -0.3, side * 0.6])
        out_dir /= np.linalg.norm(out_dir)
        edge = base + np.outer(length * (1 - 0.65 * t), out_dir)
        pos, tris = _sheet(base, edge, 3)
        _add_fin(sp, look, out, pos, tris if side > 0 else tris[:, ::-1], 0.0, node=node)
    if look.pelvic is not None:
        start, stop, height = look.pelvic
        for side in (-1.0, 1.0):
            u = np.linspace(start, stop, 5)
            hw, hh = _profile(sp, u)
            base = np.stack([-u * L, -0.8 * hh, side * 0.35 * hw], 1)
            t = np.linspace(1.0, 0.3, 5)[:, None]
            edge = base + height * L * t * np.array([-0.7, -0.5, side * 0.5])
            pos, tris = _sheet(base, edge, 3)
            _add_fin(sp, look, out, pos, tris if side > 0 else tris[:, ::-1], 0.0)


def _eyes(sp, look, out, n_around=10, n_rings=6):
    L = sp.length_m
    u0, radius = look.eye
    hw, hh = _profile(sp, u0)
    theta = np.linspace(0.0, np.pi, n_rings + 1)[1:-1]
    phi = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    # unit sphere with its poles on ±Z (the outward axis of the right eye)
    ring = np.stack([np.sin(theta)[:, None] * np.cos(phi), np.sin(theta)[:, None] * np.sin(phi),
                     np.broadcast_to(np.cos(theta)[:, None], (len(theta), n_around))], -1).reshape(-1, 3)
    unit = np.concatenate([[[0, 0, 1.0]], ring, [[0, 0, -1.0]]])
    n, r = n_around, len(theta)
    a = np.arange(n)
    a1 = (a + 1) % n
    ring_i = 1 + np.arange(r - 1)[:, None] * n
    bottom = 1 + r * n
    tris = np.concatenate([
        np.stack([np.zeros(n, int), 1 + a, 1 + a1], 1),
        np.stack([ring_i + a, ring_i + n + a, ring_i + a1], -1).reshape(-1, 3),
        np.stack([ring_i + a1, ring_i + n + a, ring_i + n + a1], -1).reshape(-1, 3),
        np.stack([np.full(n, bottom), 1 + (r - 1) * n + a1, 1 + (r - 1) * n + a], 1),
    ])
    elev = 0.3
    for side in (-1.0, 1.0):
        centre = np.array([-u0 * L, elev * hh, side * (hw * np.sqrt(1 - elev ** 2) - 0.35 * radius * L)])
        sph = unit * np.array([1.0, 1.0, side])
        pos = centre + radius * L * sph
        outward = sph[:, 2] * side  # +1 at the pupil's centre
        pupil = _smoothstep(0.55, 0.75, outward * side)[:, None]
        rgb = _linear((200, 170, 90)) * (1 - pupil) + _linear((8, 8, 10)) * pupil
        col = np.concatenate([rgb, np.ones((len(pos), 1))], 1)
        weights = np.zeros((len(pos), N_NODES))
        weights[:, 0] = 1.0
        uv = np.stack([np.full(len(pos), u0), 0.5 + 0.5 * sph[:, 1]], 1)
        out.add(pos, tris if side > 0 else tris[:, ::-1], weights, col, uv)


@cache
def fish_mesh(species: Species) -> FishMesh:
    """The skinned mesh of ``species`` in the rest pose (see the module docstring); cached per species."""
    look = _LOOKS[species.colour]
    out = _Builder()
    _body(species, look, out)
    _median_fin(species, look, out, *look.dorsal, below=False, nu=24 if species.colour == "eel" else 8,
                spotted=1.0)
    if look.adipose is not None:
        _median_fin(species, look, out, *look.adipose, below=False, nu=5, nv=2)
    _median_fin(species, look, out, *look.anal, below=True, nu=20 if species.colour == "eel" else 7)
    _caudal(species, look, out)
    _paired_fins(species, look, out)
    _eyes(species, look, out)
    return out.build()


def rest_node_translations(species: Species) -> np.ndarray:
    """(18, 3) metres: each skeleton node's position in the rest pose (all node rotations are identity there)."""
    t = np.zeros((N_NODES, 3))
    t[: N_POINTS - 1, 0] = -species.points_m[: N_POINTS - 1]
    parent = t[species.pectoral_joint + 1]
    off = np.asarray(species.pectoral_offset) * species.length_m
    t[LEFT_FIN_NODE] = parent + off * np.array([1.0, 1.0, -1.0])
    t[RIGHT_FIN_NODE] = parent + off
    return t


def inverse_bind_matrices(species: Species) -> np.ndarray:
    """(18, 4, 4) float32 inverse bind matrices (row-major, column vectors): the inverse of each node's rest
    world transform. The rest pose has no rotations, so each is a pure translation by −(node position)."""
    m = np.tile(np.eye(4), (N_NODES, 1, 1))
    m[:, :3, 3] = -rest_node_translations(species)
    return m.astype(np.float32)
