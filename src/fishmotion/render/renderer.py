"""The renderer: one frame of a recording to pixels, on moderngl.

Cost per frame: forward kinematics of the 18 skeleton nodes and the skin matrices in NumPy (vectorised over the
fish in view), one texture upload (54 texels per fish), one instanced draw per species and detail level with
skinning in the vertex shader (fish binned by their size on screen each frame, see `Renderer.bins`), a copy of
the cached static scene under them, and an MSAA resolve plus read-back when rendering offscreen (RGB, or
yuv420p converted on the GPU for video, `render_yuv420`). Under a still
camera the static scene is drawn once without its caustics, which a pass over the sea bed adds ``caustic_fps``
times a second. Rows of the skin texture are the visible fish sorted by (species, level), so each draw is one
contiguous range of instances.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from ..skeleton import joint_frames
from . import geometry
from .camera import Camera, camera_rig
from .context import offscreen_context

TRIANGLE_BUDGET = 14_000  # fish triangles per frame on llvmpipe, which sets up ~1M triangles/s on one thread
GPU_TRIANGLE_BUDGET = 4_000_000  # on a hardware GPU the budget is only a safety net
LOD_DIVISIONS = (0, 24, 16, 12, 8, 6, 4)  # level 0 the full mesh, then clustering cells of L/24 … L/4
PIXEL_ERROR = 1.5  # px: a fish gets the coarsest level whose clustering cell projects to at most this
FISH_PER_ROW = 64  # fish per line of the skin texture (54 texels each; see fish.vert)
TEXELS_PER_FISH = 18 * 3
BOUND_RADIUS = 0.65  # bounding sphere of a fish about its mid-body joint, in body lengths (bent, fins spread)
SOFTWARE_CAUSTIC_FPS = 10.0  # llvmpipe: the caustics of a still camera move on 10 times a second (a ~10 ms pass)
LIGHT_DIR = np.array([0.3, 1.0, 0.25]) / np.linalg.norm([0.3, 1.0, 0.25])
CAUSTIC_TILE = 16  # px: the caustic pass covers the tiles of this size holding pixels that face up
# The caustic pass's vertices: rectangles of tiles in clip space (caustic.vert draws one screen-wide triangle).
CAUSTIC_TILES_VERT = """#version 330
in vec2 in_position;
void main() { gl_Position = vec4(in_position, 0.0, 1.0); }
"""


def shader_source(name: str, defines: dict | None = None) -> str:
    """A shader from ``fishmotion/data/shaders`` with ``#include water`` expanded and ``defines`` (name → value)
    set after its ``#version`` line."""
    text = (resources.files("fishmotion") / "data" / "shaders" / name).read_text()
    water = (resources.files("fishmotion") / "data" / "shaders" / "water.glsl").read_text()
    version, _, rest = text.partition("\n")
    lines = "".join(f"#define {k} {v}\n" for k, v in (defines or {}).items())
    return f"{version}\n{lines}{rest.replace('#include water', water)}"


def _program(ctx, name: str, defines: dict | None = None):
    return ctx.program(vertex_shader=shader_source(f"{name}.vert"),
                       fragment_shader=shader_source(f"{name}.frag", defines))


def default_mesh_for(species):
    """(FishMesh, inverse bind matrices (18, 4, 4)) of a species, from `fishmotion.mesh`."""
    from .. import mesh

    return mesh.fish_mesh(species), np.asarray(mesh.inverse_bind_matrices(species), float)


ATTRIBUTES = ("positions", "normals", "colors", "joints", "weights")


def _arrays(mesh) -> dict:
    """The mesh's vertex arrays and triangles (T, 3) as a dict (from a FishMesh or such a dict)."""
    get = mesh.get if isinstance(mesh, dict) else (lambda k, d=None: getattr(mesh, k, d))
    out = {k: np.asarray(get(k)) for k in ATTRIBUTES}
    out["indices"] = np.asarray(get("indices")).reshape(-1, 3)
    if get("solid") is not None:
        out["solid"] = np.asarray(get("solid"), bool)
    return out


def _components(indices: np.ndarray, n_vertices: int) -> np.ndarray:
    """Connected component label of each vertex (label propagation over triangles; a mesh has a few parts)."""
    label = np.arange(n_vertices)
    while True:
        low = label[indices].min(axis=1)
        new = label.copy()
        for k in range(3):
            np.minimum.at(new, indices[:, k], low)
        new = new[new]  # pointer jumping: long chains settle in a few rounds
        if np.array_equal(new, label):
            return label
        label = new


def solid_parts(mesh) -> dict:
    """The mesh with its closed parts (body tube, eyes) wound outward and marked ``solid`` per triangle, listed
    before the open sheets (fins).

    Solid triangles can be drawn with back faces culled, which halves what llvmpipe rasterises for the body;
    fins are single sheets seen from both sides. A part is closed when nearly every edge of its triangles
    (≥ 90 %: seams where vertices are duplicated for colour do not count) meets the same edge reversed.
    """
    m = _arrays(mesh)
    tris, pos = m["indices"], np.asarray(m["positions"], float)
    label = _components(tris, len(pos))
    part = label[tris[:, 0]]
    v = len(pos)
    edges = np.stack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]], axis=1)  # (T, 3, 2)
    key = edges[..., 0] * v + edges[..., 1]
    paired = np.isin(key, edges[..., 1] * v + edges[..., 0]).all(axis=1)
    parts = np.unique(part)
    closed = np.array([paired[part == q].mean() >= 0.9 for q in parts])  # a loop over parts, not triangles
    solid = closed[np.searchsorted(parts, part)]
    # signed volume of each part: negative means wound inward, so flip it
    a, b, c = pos[tris[:, 0]], pos[tris[:, 1]], pos[tris[:, 2]]
    volume = np.bincount(np.searchsorted(parts, part), np.einsum("ij,ij->i", a, np.cross(b, c)), len(parts))
    inward = (volume < 0)[np.searchsorted(parts, part)] & solid
    tris = np.where(inward[:, None], tris[:, ::-1], tris)
    first = np.argsort(~solid, kind="stable")
    m["indices"], m["solid"] = tris[first], solid[first]
    return m


def simplified(mesh, cell: float) -> dict:
    """A coarser copy of ``mesh`` by vertex clustering on a grid of ``cell`` m in the rest pose.

    llvmpipe sets up triangles on one thread, so a crowd of full meshes (~2500 triangles each) costs more than
    the pixels; a fish 40 pixels long looks nearly the same with a fifth of the triangles. Vertices of the closed
    parts (body, eyes; see `solid_parts`) and of the fins cluster apart. A body cluster takes the mean position,
    colour and normal of its vertices, so a coarse fish keeps the shading and the mean colouring of the full
    one; a fin cluster keeps its first vertex's normal (the fins are two-sided sheets of different directions,
    whose normals would cancel) and skin. A mesh without the ``solid`` marks is taken as all fins.
    """
    m = _arrays(mesh)
    pos = np.asarray(m["positions"], float)
    solid_vertex = np.zeros(len(pos), bool)
    if "solid" in m:
        solid_vertex[m["indices"][m["solid"]].ravel()] = True
    keys = np.column_stack([np.floor(pos / cell).astype(np.int64), solid_vertex])
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse)

    def mean(values):
        values = np.asarray(values, float)
        return np.stack([np.bincount(inverse, values[:, a]) / counts for a in range(values.shape[1])], axis=1)

    normals = np.asarray(m["normals"], float)[first]
    body = solid_vertex[first]
    averaged = mean(m["normals"])[body]
    normals[body] = averaged / np.maximum(np.linalg.norm(averaged, axis=1, keepdims=True), 1e-12)
    tris = inverse[m["indices"]]
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return {"positions": mean(pos), "normals": normals, "colors": mean(m["colors"]), "joints": m["joints"][first],
            "weights": m["weights"][first], "indices": tris[keep]}


def lod_levels(distance_px: np.ndarray, divisions, pixel_error: float) -> np.ndarray:
    """Detail level per fish (index into ``divisions``, 0 the finest) from its length on screen in pixels (N,).

    A level with clustering cell L/d is good enough while the cell spans at most ``pixel_error`` pixels,
    i.e. d ≥ length_px / pixel_error; a fish gets the coarsest good-enough level (division 0, the full mesh,
    is good at any size)."""
    d = np.asarray(divisions, float)
    d = np.where(d > 0, d, np.inf)
    need = np.asarray(distance_px, float)[:, None] / pixel_error
    return np.maximum(np.sum(d[None, :] >= need, axis=1) - 1, 0)


def caustic_rects(mask: np.ndarray, tile: int) -> np.ndarray:
    """(R, 4) int rectangles (x, y, w, h) in pixels covering the ``tile``-sized tiles of ``mask`` (H, W) bool
    that hold any True pixel: per row of tiles, one rectangle for each run of such tiles, clipped to the image.

    The caustic pass shades every pixel it covers; in the demo's front view a box around all the up-facing
    pixels is 475k pixels, the 16-px tiles holding them 216k (175k face up)."""
    h, w = mask.shape
    th, tw = -(-h // tile), -(-w // tile)
    padded = np.zeros((th * tile, tw * tile), bool)
    padded[:h, :w] = mask
    tiles = padded.reshape(th, tile, tw, tile).any(axis=(1, 3))
    edges = np.diff(np.pad(tiles, ((0, 0), (1, 1))).astype(np.int8), axis=1)  # +1 where a run starts, -1 after
    rows, starts = np.nonzero(edges == 1)
    ends = np.nonzero(edges == -1)[1]  # in the same row-major order as the starts
    x, y = starts * tile, rows * tile
    return np.stack([x, y, np.minimum(ends * tile, w) - x, np.minimum(y + tile, h) - y], axis=1).astype(np.int64)


def frustum_planes(view_proj: np.ndarray) -> np.ndarray:
    """(6, 4) inward planes (unit normal, offset) of the view volume of a 4×4 view-projection matrix."""
    m = np.asarray(view_proj, float)
    planes = np.stack([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


class Renderer:
    """Draws frames of the run described by ``info`` (RecordingInfo).

    width, height: pixels. samples: MSAA samples (None: 4 on a hardware GPU, none on llvmpipe, where 4× costs
    about 3× the frame). camera: a preset name (see `camera_rig`) or a callable ``frame -> Camera``.
    detail: "full" mesh, an int d (the mesh clustered on cells of L/d, see `simplified`) or "auto": per fish
    and frame by its size on screen, the coarsest of the full mesh and L/24 … L/4 whose cells project to at
    most PIXEL_ERROR pixels, coarser for all if the frame would exceed the triangle budget (see `bins`).
    static_refresh: seconds between full redraws of the static scene while the camera holds still (None: only
    when the camera moves). caustic_fps: how often a still camera's caustics move on (None: every frame on a
    GPU, SOFTWARE_CAUSTIC_FPS on llvmpipe, where each step is a pass over the sea bed; ``math.inf``: every
    frame). ctx: a moderngl context (default: the offscreen EGL one). mesh_for: species → (mesh, inverse bind
    (18, 4, 4)), by default `fishmotion.mesh`.
    """

    def __init__(self, info, width: int = 1280, height: int = 720, samples: int | None = None, camera="front",
                 ctx=None, mesh_for=None, detail: str = "auto", static_refresh: float | None = None,
                 caustic_fps: float | None = None):
        self.info = info
        self.static_refresh = static_refresh
        self.caustic_fps = caustic_fps
        self.width, self.height = int(width), int(height)
        self.ctx = ctx if ctx is not None else offscreen_context()
        gl_renderer = self.ctx.info.get("GL_RENDERER", "")
        software = "llvmpipe" in gl_renderer or "softpipe" in gl_renderer
        self.samples = min(int((0 if software else 4) if samples is None else samples), self.ctx.max_samples)
        if caustic_fps is None:
            self.caustic_fps = SOFTWARE_CAUSTIC_FPS if software else np.inf
        self.rig = camera if callable(camera) else camera_rig(camera, info, self.width / self.height)
        self.camera: Camera | None = None  # the camera of the last frame drawn
        mesh_for = mesh_for or default_mesh_for
        table = info.table
        species = np.asarray(info.species)
        self.order = np.argsort(species, kind="stable")  # texture row → fish
        self.sorted_species = species[self.order]
        self.n_fish = len(species)
        ctx = self.ctx
        self.fish_prog = _program(ctx, "fish")
        self._scene_progs = {}  # (material, walls, split) → program; see scene.frag
        self.bg_prog = _program(ctx, "background")
        self.bg_vao = ctx.vertex_array(self.bg_prog, [])
        self.caustic_prog = ctx.program(vertex_shader=CAUSTIC_TILES_VERT,
                                        fragment_shader=shader_source("caustic.frag"))
        self.caustic_prog["weight"], self.caustic_prog["ground"] = 1, 2
        self._caustic_vao = self._caustic_vbo = None  # the tiles where caustics fall, made with the split scene
        # per species present, one mesh per detail level; each level is one instanced draw of the fish binned to it
        if detail == "full":
            self.divisions = (0,)
        elif detail == "auto":
            self.divisions = LOD_DIVISIONS
        else:
            self.divisions = (int(detail),)
        self.triangle_budget = TRIANGLE_BUDGET if software else GPU_TRIANGLE_BUDGET
        self.pixel_error = PIXEL_ERROR
        self.slots = np.unique(species)  # species present, in row order
        self.row_slot = np.searchsorted(self.slots, self.sorted_species)
        self.row_length = np.asarray(table.length_m, float)[self.sorted_species]
        self.levels = []  # per slot, per level: (vao, solid indices, all indices)
        self._mesh_buffers = []  # the levels' vertex and index buffers, released with the renderer
        level_tris = np.zeros((len(self.slots), len(self.divisions)), np.int64)
        ibind = np.tile(np.eye(4), (len(self.slots), 18, 1, 1))
        names = ("in_position", "in_normal", "in_colour", "in_joints", "in_weights")
        for k, s in enumerate(self.slots):
            mesh, ibind[k] = mesh_for(table.species[s])
            full = solid_parts(mesh)
            per_level = []
            for j, div in enumerate(self.divisions):
                m = full if div == 0 else simplified(full, table.length_m[s] / div)
                if div:  # clustering folds thin parts (tail, fin bases) over: a coarse body is drawn two-sided
                    m["solid"] = np.zeros(len(m["indices"]), bool)
                order = np.argsort(~m["solid"], kind="stable")  # solid triangles first: drawn with culling
                vbo = ctx.buffer(np.concatenate([np.asarray(m[a], np.float32) for a in ATTRIBUTES], axis=1).tobytes())
                ibo = ctx.buffer(np.asarray(m["indices"][order], np.uint32).tobytes())
                vao = ctx.vertex_array(self.fish_prog, [(vbo, "3f 3f 4f 4f 4f", *names)], index_buffer=ibo,
                                       index_element_size=4)
                self._mesh_buffers += [vbo, ibo]
                per_level.append((vao, 3 * int(m["solid"].sum()), 3 * len(m["indices"])))
                level_tris[k, j] = len(m["indices"])
            self.levels.append(per_level)
        self.level_tris = level_tris
        # the mesh's inverse bind matrices are pure translations (joint frames aligned with the body at rest)
        # for fishmotion's meshes; then skinning needs no 3×3 product per node
        self.ib_rot, self.ib_trans = ibind[:, :, :3, :3], ibind[:, :, :3, 3]
        self.ib_pure = bool(np.allclose(self.ib_rot, np.eye(3), atol=1e-12))
        self.triangles = 0  # fish triangles in the last frame drawn
        self.fish_level = np.full(self.n_fish, -1)  # detail level of each fish in the last frame (-1: off screen)
        rows = max(1, -(-self.n_fish // FISH_PER_ROW))
        self.skin_rows = np.zeros((rows * FISH_PER_ROW, 18, 3, 4), np.float32)
        self.skin = ctx.texture((FISH_PER_ROW * TEXELS_PER_FISH, rows), 4, dtype="f4")
        self.skin.filter = (ctx.NEAREST, ctx.NEAREST)
        self.mean_length = float(np.mean(table.length_m[species])) if self.n_fish else 0.1
        self.scene_vaos = None  # built on the first frame (open water needs to know where the fish are)
        self._fbo = self._yuv = None

    # --- static scene -------------------------------------------------------------------------------------------

    def _scene_program(self, material: int, walls: bool, split: bool):
        key = (material, walls, split)
        if key not in self._scene_progs:
            self._scene_progs[key] = _program(self.ctx, "scene", {"MATERIAL": material, "WALLS": int(walls),
                                                                  "SPLIT": int(split)})
        return self._scene_progs[key]

    def _part(self, verts, material: int, walls: bool = False) -> dict:
        """One part of the static scene, all of one material: its vertices and a vertex array per program."""
        vbo = self.ctx.buffer(np.ascontiguousarray(verts, np.float32).tobytes())
        vaos = {}
        for split in (False, True):
            prog = self._scene_program(material, walls, split)
            vaos[split] = (prog, self.ctx.vertex_array(prog, [(vbo, "3f 3f 4f", "in_position", "in_normal",
                                                                 "in_colour")]))
        return {"vaos": vaos, "cull": walls, "vbo": vbo}

    def _build_scene(self, frame) -> None:
        scene = self.info.scene
        L = self.mean_length
        if scene is not None:
            size = np.asarray(scene.size, float)
            self.surface_y = float(size[1])
            self.fog_density = 0.55 / float(np.max(size))
            self.grid_step = float(np.max(size)) / 12
            # nearest first: the sea bed and rocks hide much of the walls, whose hidden pixels are then not shaded
            self.scene_vaos = [self._part(geometry.seabed(size, scene.seabed.height_at), 1)]
            rocks = geometry.obstacles(list(scene.obstacles))
            if len(rocks):
                self.scene_vaos.append(self._part(rocks, 3))
            self.scene_vaos.append(self._part(geometry.tank_walls(size), 2, walls=True))
        else:
            centre = frame.points[:, 8].mean(axis=0) if self.n_fish else np.zeros(3)
            floor_y = (frame.points[..., 1].min() if self.n_fish else 0.0) - 3 * L
            self.surface_y = float(centre[1] + 8 * L)
            self.fog_density = 1.0 / (60 * L)
            self.grid_step = 2 * L
            self.scene_vaos = [self._part(geometry.floor_grid(centre, 400 * L, floor_y), 2)]
        self.caustic_scale = 2 * np.pi / (2.5 * L) if scene is None else 2 * np.pi / (self.grid_step * 1.3)

    # --- per frame ----------------------------------------------------------------------------------------------

    def skin_matrices(self, frame, rows=None) -> np.ndarray:
        """(R, 18, 3, 4) float32 skin matrices (node world transform @ inverse bind) of the fish at ``rows`` of the
        species order (default: all N)."""
        rows = np.arange(self.n_fish) if rows is None else np.asarray(rows)
        o = self.order[rows]
        trans, rots = joint_frames(self.info.table, self.sorted_species[rows], frame.points[o, 0], frame.rotation[o],
                                   frame.yaw[o], frame.gesture[o])
        slot = self.row_slot[rows]
        out = np.empty(trans.shape[:2] + (3, 4), np.float32)
        out[..., :3] = rots if self.ib_pure else rots @ self.ib_rot[slot]
        out[..., 3] = np.einsum("nkij,nkj->nki", rots, self.ib_trans[slot]) + trans
        return out

    def bins(self, frame, camera: Camera, aspect: float):
        """Fish rows binned by (species, detail level) for this frame: (rows (V,) visible rows of the species
        order, sorted by bin; counts (species present × levels) fish per bin).

        Each fish's length on screen (pixels, from its depth along the view) picks its level (`lod_levels`);
        fish whose bounding sphere lies outside the view are left out. If the levels chosen exceed the triangle
        budget the allowed error grows by a fifth until they fit (or every fish is at the coarsest level)."""
        n_levels = len(self.divisions)
        centre = frame.points[self.order, 8]
        radius = BOUND_RADIUS * self.row_length
        planes = frustum_planes(camera.view_projection(aspect))
        visible = np.all(centre @ planes[:, :3].T + planes[:, 3] >= -radius[:, None], axis=1)
        eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
        forward = (target - eye) / np.linalg.norm(target - eye)
        depth = np.maximum((centre - eye) @ forward, camera.near)
        focal = self.height / 2 / np.tan(np.radians(camera.fov_deg) / 2)
        length_px = self.row_length * focal / depth
        error = self.pixel_error
        while True:
            level = lod_levels(length_px, self.divisions, error) if n_levels > 1 else np.zeros(self.n_fish, int)
            triangles = int(self.level_tris[self.row_slot[visible], level[visible]].sum())
            if triangles <= self.triangle_budget or (level[visible] == n_levels - 1).all():
                break
            error *= 1.2
        key = np.where(visible, self.row_slot * n_levels + level, len(self.slots) * n_levels)
        rows = np.argsort(key, kind="stable")[: int(visible.sum())]
        counts = np.bincount(key[rows], minlength=len(self.slots) * n_levels)
        self.triangles = triangles
        self.fish_level = np.full(self.n_fish, -1)
        self.fish_level[self.order] = np.where(visible, level, -1)
        return rows, counts

    def _uniforms(self, prog, camera: Camera, aspect: float, time: float) -> None:
        vp = camera.view_projection(aspect)
        values = {"view_proj": vp, "inv_view_proj": np.linalg.inv(vp), "eye": camera.eye, "light_dir": LIGHT_DIR,
                  "surface_y": self.surface_y, "fog_density": self.fog_density, "caustic_scale": self.caustic_scale,
                  "time": time, "grid_step": self.grid_step}
        for key, value in values.items():
            if key in prog:
                v = np.asarray(value, np.float32)
                prog[key].write((v.T if v.ndim == 2 else v).tobytes())  # GLSL matrices are column-major

    def _draw_static(self, framebuffer, camera: Camera, aspect: float, time: float, split: bool) -> None:
        """Sea bed, obstacles, walls, then the background where none of them is (everything but the fish) into
        ``framebuffer``, cleared. ``split``: leave the caustics out and write their weight and ground position
        (the scene's second and third attachments) for `_draw_caustics`."""
        ctx = self.ctx
        framebuffer.use()
        framebuffer.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        self._uniforms(self.bg_prog, camera, aspect, time)
        ctx.enable(ctx.DEPTH_TEST)
        for part in self.scene_vaos:
            prog, vao = part["vaos"][split]
            self._uniforms(prog, camera, aspect, time)
            ctx.enable(ctx.CULL_FACE) if part["cull"] else ctx.disable(ctx.CULL_FACE)
            vao.render()
        ctx.disable(ctx.CULL_FACE)
        self.bg_vao.render(vertices=3)  # at the far plane, so only where nothing was drawn
        if split:
            alpha = np.frombuffer(self._weight.read(), np.uint8).reshape(self.height, self.width, 4)[..., 3]
            self._caustic_tiles(caustic_rects(alpha > 0, CAUSTIC_TILE))

    def _caustic_tiles(self, rects: np.ndarray) -> None:
        """The caustic pass's triangles: two per rectangle (x, y, w, h) GL pixels of ``rects`` (R, 4)."""
        for obj in (self._caustic_vao, self._caustic_vbo):
            if obj is not None:
                obj.release()
        self.caustic_rects = rects
        self._caustic_vao = self._caustic_vbo = None
        if len(rects) == 0:
            return
        x0, y0 = rects[:, 0], rects[:, 1]
        x1, y1 = x0 + rects[:, 2], y0 + rects[:, 3]
        corners = np.stack([np.stack([x0, y0], 1), np.stack([x1, y0], 1), np.stack([x1, y1], 1),
                            np.stack([x0, y0], 1), np.stack([x1, y1], 1), np.stack([x0, y1], 1)], axis=1)
        ndc = corners / np.array([self.width, self.height]) * 2 - 1  # (R, 6, 2)
        self._caustic_vbo = self.ctx.buffer(np.asarray(ndc, np.float32).tobytes())
        self._caustic_vao = self.ctx.vertex_array(self.caustic_prog, [(self._caustic_vbo, "2f", "in_position")])

    def _draw_caustics(self, framebuffer, camera: Camera, aspect: float, time: float) -> None:
        """Add this moment's caustics over the split static scene already copied into ``framebuffer``: one pass
        over the tiles with pixels that face up (sea bed, tops of rocks), three texture reads and the pattern
        each."""
        if self._caustic_vao is None:
            return
        ctx = self.ctx
        framebuffer.use()
        self._uniforms(self.caustic_prog, camera, aspect, time)
        self._weight.use(1)
        self._ground.use(2)
        ctx.disable(ctx.DEPTH_TEST)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.ONE, ctx.ONE
        self._caustic_vao.render()
        ctx.disable(ctx.BLEND)

    def _draw_fish(self, frame, camera: Camera, aspect: float) -> None:
        ctx = self.ctx
        ctx.enable(ctx.DEPTH_TEST)
        rows, counts = self.bins(frame, camera, aspect)
        if len(rows) == 0:
            return
        self._uniforms(self.fish_prog, camera, aspect, frame.time)
        self.skin_rows[: len(rows)] = self.skin_matrices(frame, rows)
        lines = -(-len(rows) // FISH_PER_ROW)  # only the texture lines in use this frame
        self.skin.write(self.skin_rows[: lines * FISH_PER_ROW].tobytes(),
                        viewport=(0, 0, FISH_PER_ROW * TEXELS_PER_FISH, lines))
        self.skin.use(0)
        self.fish_prog["skin"] = 0
        first = 0
        for (slot, level), count in zip(np.ndindex(*self.level_tris.shape), counts.tolist()):
            if count == 0:
                continue
            vao, n_solid, n_all = self.levels[slot][level]
            self.fish_prog["first_fish"] = first
            ctx.enable(ctx.CULL_FACE)  # body and eyes are closed and wound outward
            vao.render(vertices=n_solid, instances=count)
            ctx.disable(ctx.CULL_FACE)  # fins: single sheets, seen from both sides
            if n_all > n_solid:
                vao.render(vertices=n_all - n_solid, first=n_solid, instances=count)
            first += count

    def _framebuffers(self):
        if self._fbo is None:
            ctx, size, samples = self.ctx, (self.width, self.height), self.samples
            made = []

            def keep(obj):
                made.append(obj)
                return obj

            def target(*extra, texture=False):
                colour = keep(ctx.texture(size, 4) if texture else ctx.renderbuffer(size, 4, samples=samples))
                depth = keep(ctx.depth_renderbuffer(size, samples=samples))
                if extra:  # and a view of its colour and depth alone, to copy from (copies need matching lists)
                    return keep(ctx.framebuffer([colour, *extra], depth)), keep(ctx.framebuffer([colour], depth))
                return keep(ctx.framebuffer([colour], depth))

            # Without MSAA the static scene also keeps each pixel's caustic weight and ground position, so under a
            # still camera only the caustics are redrawn (`_draw_caustics`); multisampled textures cannot be read
            # that simply, and a GPU with MSAA redraws the whole scene in well under a millisecond anyway.
            self.split = samples <= 1
            if self.split:
                self._weight = keep(ctx.texture(size, 4))
                self._ground = keep(ctx.texture(size, 2, dtype="f4"))
                self._static, self._static_colour = target(self._weight, self._ground)
            # the finished picture lands in a texture, which the YUV pass reads (`yuv420`); every colour target is
            # RGBA8 because llvmpipe copies between unlike formats slowly (RGB8 into RGBA8: ~7 ms more a 720p frame)
            self._fbo, self._lit = target(texture=samples <= 1), target()
            self.resolve = keep(ctx.framebuffer([keep(ctx.texture(size, 4))])) if samples > 1 else self._fbo
            self._picture = self.resolve.color_attachments[0]
            self._targets = made
            self._static_key = self._caustic_key = self._split_key = None
            self._changed = False
        return self._fbo

    def draw(self, frame, camera: Camera | None = None, fish: bool = True):
        """Draw ``frame`` into the renderer's framebuffer (returned).

        The static scene (everything but the fish) is drawn once per camera, without its caustics, into its own
        framebuffer; ``caustic_fps`` times a second (every frame by default) its caustics for the moment are
        added over a copy of it (`_draw_caustics`), and that copy is copied (colour and depth) under the fish
        each frame. A camera that moves every frame gets the whole scene, caustics and all, in one pass."""
        fbo = self._framebuffers()
        if self.scene_vaos is None:
            self._build_scene(frame)
        self.camera = camera = camera or self.rig(frame)
        aspect = self.width / self.height
        key = (camera, None if self.static_refresh is None else int(frame.time // self.static_refresh))
        tick = frame.time if np.isinf(self.caustic_fps) else int(np.floor(frame.time * self.caustic_fps + 1e-9))
        changed = key != self._static_key
        moving, self._changed = changed and self._changed, changed  # changed on this frame and the one before
        self._static_key = key
        if changed and (moving or not self.split):
            self._draw_static(self._lit, camera, aspect, frame.time, split=False)
            self._caustic_key = tick
        elif changed or tick != self._caustic_key:
            if self.split:
                if self._split_key != key:
                    self._draw_static(self._static, camera, aspect, frame.time, split=True)
                    self._split_key = key
                self.ctx.copy_framebuffer(self._lit, self._static_colour)
                self._draw_caustics(self._lit, camera, aspect, frame.time)
            else:
                self._draw_static(self._lit, camera, aspect, frame.time, split=False)
            self._caustic_key = tick
        self.ctx.copy_framebuffer(fbo, self._lit)
        fbo.use()
        if fish and self.n_fish:
            self._draw_fish(frame, camera, aspect)
        return fbo

    def _resolved(self, frame, camera, fish) -> None:
        fbo = self.draw(frame, camera=camera, fish=fish)
        if self.resolve is not fbo:
            self.ctx.copy_framebuffer(self.resolve, fbo)

    def render(self, frame, camera: Camera | None = None, fish: bool = True) -> np.ndarray:
        """The frame as an (height, width, 3) uint8 RGB image, top row first."""
        self._resolved(frame, camera, fish)
        data = self.resolve.read(components=3, alignment=1)  # a new buffer each frame: video writers queue them
        return np.frombuffer(data, np.uint8).reshape(self.height, self.width, 3)[::-1]

    def render_yuv420(self, frame, camera: Camera | None = None, fish: bool = True) -> np.ndarray:
        """The frame as yuv420p, BT.709 limited range: (height * 3 / 2, width) uint8, the Y rows then the U and V
        planes (width / 2 a row), top row first, as PyAV's ``VideoFrame.from_ndarray(…, format="yuv420p")``
        takes it. Converted on the GPU (`fishmotion.render.yuv`); width and height must be even."""
        self._resolved(frame, camera, fish)
        return self.yuv420()

    def yuv420(self) -> np.ndarray:
        """The last frame drawn (by `render` or `render_yuv420`) as yuv420p, as `render_yuv420` gives it."""
        if self._yuv is None:
            from .yuv import Yuv420

            self._yuv = Yuv420(self.ctx, self.width, self.height)
        return self._yuv.convert(self._picture)

    def resize(self, width: int, height: int) -> None:
        """Draw at a new size from the next frame on (a window was resized)."""
        if (int(width), int(height)) != (self.width, self.height):
            self._release_targets()
            self.width, self.height = int(width), int(height)

    def _release_targets(self) -> None:
        for obj in getattr(self, "_targets", []):
            obj.release()
        if self._yuv is not None:
            self._yuv.release()
        self._caustic_tiles(np.zeros((0, 4), np.int64))
        self._targets, self._fbo, self._yuv = [], None, None

    def release(self) -> None:
        """Free the GPU objects: every one this renderer holds (the context itself is shared and stays)."""
        self._release_targets()
        for obj in _gpu_objects(self.__dict__):
            obj.release()  # releasing twice (a vertex array and its buffer both reached) is harmless


def _gpu_objects(value):
    """Every moderngl object (buffers, vertex arrays, programs, textures, framebuffers…) inside value, a renderer's
    attributes: walked through dicts, lists and tuples; the context is not one of them."""
    import moderngl

    kinds = (moderngl.Buffer, moderngl.VertexArray, moderngl.Program, moderngl.Texture, moderngl.Framebuffer,
             moderngl.Renderbuffer)
    if isinstance(value, kinds):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _gpu_objects(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _gpu_objects(v)
