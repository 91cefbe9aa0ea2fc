"""The renderer: one frame of a recording to pixels, on moderngl.

Cost per frame: forward kinematics of the 18 skeleton nodes and the skin matrices in NumPy (vectorised over fish),
one texture upload (54 texels per fish), one instanced draw per species with skinning in the vertex shader, the
static scene (sea bed, walls, obstacles — built once), and an MSAA resolve plus read-back when rendering offscreen.
Fish are drawn in species order: rows of the skin texture are fish sorted by species, so each species' instances
are one contiguous range.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from ..skeleton import joint_frames
from . import geometry
from .camera import Camera, camera_rig
from .context import offscreen_context

TRIANGLE_BUDGET = 30_000  # fish triangles per frame for detail="auto": llvmpipe sets up ~1M triangles/s, on one thread
CLUSTER_DIVISIONS = (24, 16, 12, 10, 8, 6)  # crowd meshes: clustering cells of L/24 … L/6
FISH_PER_ROW = 64  # fish per line of the skin texture (54 texels each; see fish.vert)
TEXELS_PER_FISH = 18 * 3
LIGHT_DIR = np.array([0.3, 1.0, 0.25]) / np.linalg.norm([0.3, 1.0, 0.25])


def shader_source(name: str) -> str:
    """A shader from ``fishmotion/data/shaders`` with ``#include water`` expanded."""
    text = (resources.files("fishmotion") / "data" / "shaders" / name).read_text()
    water = (resources.files("fishmotion") / "data" / "shaders" / "water.glsl").read_text()
    return text.replace("#include water", water)


def _program(ctx, name: str):
    return ctx.program(vertex_shader=shader_source(f"{name}.vert"), fragment_shader=shader_source(f"{name}.frag"))


def default_mesh_for(species):
    """(FishMesh, inverse bind matrices (18, 4, 4)) of a species, from `fishmotion.mesh`."""
    from .. import mesh

    return mesh.fish_mesh(species), np.asarray(mesh.inverse_bind_matrices(species), float)


def simplified(mesh, cell: float) -> dict:
    """A coarser copy of ``mesh`` by vertex clustering on a grid of ``cell`` m in the rest pose.

    llvmpipe sets up triangles on one thread, so a crowd of full meshes (~2500 triangles each) costs more than
    the pixels; a fish 40 pixels long looks nearly the same with a fifth of the triangles. Each cluster keeps
    its first vertex's normal, colour and skin (fins are two-sided sheets, so averaging their normals would
    cancel), at the cluster's mean position.
    """
    pos = np.asarray(mesh.positions, float)
    keys = np.floor(pos / cell).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse)
    mean = np.stack([np.bincount(inverse, pos[:, a]) / counts for a in range(3)], axis=1)
    tris = inverse[np.asarray(mesh.indices)]
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return {"positions": mean, "normals": np.asarray(mesh.normals)[first], "colors": np.asarray(mesh.colors)[first],
            "joints": np.asarray(mesh.joints)[first], "weights": np.asarray(mesh.weights)[first],
            "indices": tris[keep]}


def _mesh_arrays(mesh) -> dict:
    return {k: getattr(mesh, k) for k in ("positions", "normals", "colors", "joints", "weights", "indices")}


class Renderer:
    """Draws frames of the run described by ``info`` (RecordingInfo).

    width, height: pixels. samples: MSAA samples (None: 4 on a hardware GPU, none on llvmpipe, where 4× costs
    about 3× the frame). camera: a preset name (see `camera_rig`) or a callable ``frame -> Camera``.
    detail: "full" mesh, an int d (the mesh clustered on cells of L/d, see `simplified`) or "auto" (the finest
    of L/24 … L/6 that keeps all fish within TRIANGLE_BUDGET triangles). static_refresh: seconds between redraws
    of the static scene while the camera holds still (None: only when the camera moves; the caustics then hold
    still too, which on llvmpipe saves most of a frame). ctx: a moderngl context (default: the offscreen EGL
    one). mesh_for: species → (mesh, inverse bind (18, 4, 4)), by default `fishmotion.mesh`.
    """

    def __init__(self, info, width: int = 1280, height: int = 720, samples: int | None = None, camera="front",
                 ctx=None, mesh_for=None, detail: str = "auto", static_refresh: float | None = None):
        self.info = info
        self.static_refresh = static_refresh
        self.width, self.height = int(width), int(height)
        self.ctx = ctx if ctx is not None else offscreen_context()
        gl_renderer = self.ctx.info.get("GL_RENDERER", "")
        software = "llvmpipe" in gl_renderer or "softpipe" in gl_renderer
        self.samples = min(int((0 if software else 4) if samples is None else samples), self.ctx.max_samples)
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
        self.scene_prog = _program(ctx, "scene")
        self.bg_prog = _program(ctx, "background")
        self.bg_vao = ctx.vertex_array(self.bg_prog, [])
        # one mesh per species present; inverse bind matrices gathered per fish row once
        self.draws = []  # (vao, first row, count)
        allowance = TRIANGLE_BUDGET / max(len(species), 1)
        self.triangles = 0  # fish triangles per frame, all species
        ibind = np.tile(np.eye(4), (len(table.species), 18, 1, 1))
        for s in np.unique(species):
            mesh, ib = mesh_for(table.species[s])
            ibind[s] = ib
            m = _mesh_arrays(mesh)
            if detail != "full" and (detail != "auto" or len(m["indices"]) > allowance):
                for div in (CLUSTER_DIVISIONS if detail == "auto" else (int(detail),)):
                    m = simplified(mesh, table.length_m[s] / div)
                    if len(m["indices"]) <= allowance:
                        break
            self.triangles += len(m["indices"]) * int(np.sum(species == s))
            attributes = ("positions", "normals", "colors", "joints", "weights")
            vbo = ctx.buffer(np.concatenate([np.asarray(m[k], np.float32) for k in attributes], axis=1).tobytes())
            ibo = ctx.buffer(np.asarray(m["indices"], np.uint32).tobytes())
            names = ("in_position", "in_normal", "in_colour", "in_joints", "in_weights")
            vao = ctx.vertex_array(self.fish_prog, [(vbo, "3f 3f 4f 4f 4f", *names)], index_buffer=ibo,
                                   index_element_size=4)
            first = int(np.searchsorted(self.sorted_species, s))
            self.draws.append((vao, first, int(np.sum(species == s))))
        ib = ibind[self.sorted_species]  # (N, 18, 4, 4)
        self.ib_rot, self.ib_trans = ib[..., :3, :3], ib[..., :3, 3]
        rows = max(1, -(-self.n_fish // FISH_PER_ROW))
        self.skin_rows = np.zeros((rows * FISH_PER_ROW, 18, 3, 4), np.float32)
        self.skin = ctx.texture((FISH_PER_ROW * TEXELS_PER_FISH, rows), 4, dtype="f4")
        self.skin.filter = (ctx.NEAREST, ctx.NEAREST)
        self.mean_length = float(np.mean(table.length_m[species])) if self.n_fish else 0.1
        self.scene_vaos = None  # built on the first frame (open water needs to know where the fish are)
        self._fbo = None

    # --- static scene -------------------------------------------------------------------------------------------

    def _vao(self, verts):
        vbo = self.ctx.buffer(np.ascontiguousarray(verts, np.float32).tobytes())
        return self.ctx.vertex_array(self.scene_prog, [(vbo, "3f 3f 4f", "in_position", "in_normal", "in_colour")])

    def _build_scene(self, frame) -> None:
        scene = self.info.scene
        L = self.mean_length
        if scene is not None:
            size = np.asarray(scene.size, float)
            self.surface_y = float(size[1])
            self.fog_density = 0.55 / float(np.max(size))
            self.grid_step = float(np.max(size)) / 12
            solid = [geometry.seabed(size, scene.seabed.height_at), geometry.obstacles(list(scene.obstacles))]
            self.scene_vaos = [(self._vao(np.concatenate(solid)), False), (self._vao(geometry.tank_walls(size)), True)]
        else:
            centre = frame.points[:, 8].mean(axis=0) if self.n_fish else np.zeros(3)
            floor_y = (frame.points[..., 1].min() if self.n_fish else 0.0) - 3 * L
            self.surface_y = float(centre[1] + 8 * L)
            self.fog_density = 1.0 / (60 * L)
            self.grid_step = 2 * L
            self.scene_vaos = [(self._vao(geometry.floor_grid(centre, 400 * L, floor_y)), False)]
        self.caustic_scale = 2 * np.pi / (2.5 * L) if scene is None else 2 * np.pi / (self.grid_step * 1.3)

    # --- per frame ----------------------------------------------------------------------------------------------

    def skin_matrices(self, frame) -> np.ndarray:
        """(N, 18, 3, 4) float32 skin matrices (node world transform @ inverse bind), fish in species order."""
        o = self.order
        trans, rots = joint_frames(self.info.table, self.sorted_species, frame.position[o], frame.rotation[o],
                                   frame.yaw[o], frame.gesture[o])
        out = np.empty(trans.shape[:2] + (3, 4), np.float32)
        out[..., :3] = rots @ self.ib_rot
        out[..., 3] = np.einsum("nkij,nkj->nki", rots, self.ib_trans) + trans
        return out

    def _uniforms(self, prog, camera: Camera, aspect: float, time: float) -> None:
        vp = camera.view_projection(aspect)
        values = {"view_proj": vp, "inv_view_proj": np.linalg.inv(vp), "eye": camera.eye, "light_dir": LIGHT_DIR,
                  "surface_y": self.surface_y, "fog_density": self.fog_density, "caustic_scale": self.caustic_scale,
                  "time": time, "grid_step": self.grid_step}
        for key, value in values.items():
            if key in prog:
                v = np.asarray(value, np.float32)
                prog[key].write((v.T if v.ndim == 2 else v).tobytes())  # GLSL matrices are column-major

    def _draw_static(self, framebuffer, camera: Camera, aspect: float, time: float) -> None:
        """Background, sea bed, obstacles and walls (everything but the fish) into ``framebuffer``, cleared."""
        ctx = self.ctx
        framebuffer.use()
        framebuffer.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        for prog in (self.bg_prog, self.scene_prog):
            self._uniforms(prog, camera, aspect, time)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        self.bg_vao.render(vertices=3)
        ctx.enable(ctx.DEPTH_TEST)
        for vao, cull in self.scene_vaos:
            ctx.enable(ctx.CULL_FACE) if cull else ctx.disable(ctx.CULL_FACE)
            vao.render()
        ctx.disable(ctx.CULL_FACE)

    def _draw_fish(self, frame, camera: Camera, aspect: float) -> None:
        ctx = self.ctx
        ctx.enable(ctx.DEPTH_TEST)
        self._uniforms(self.fish_prog, camera, aspect, frame.time)
        self.skin_rows[: self.n_fish] = self.skin_matrices(frame)
        self.skin.write(self.skin_rows.tobytes())
        self.skin.use(0)
        self.fish_prog["skin"] = 0
        for vao, first, count in self.draws:
            self.fish_prog["first_fish"] = first
            vao.render(instances=count)

    def _framebuffers(self):
        if self._fbo is None:
            ctx, size, samples = self.ctx, (self.width, self.height), self.samples

            def target():
                return ctx.framebuffer(ctx.renderbuffer(size, 3, samples=samples),
                                       ctx.depth_renderbuffer(size, samples=samples))

            self._fbo, self._static = target(), target()
            self._static_key = None
            self.resolve = ctx.simple_framebuffer(size, components=3) if samples > 1 else self._fbo
        return self._fbo

    def draw(self, frame, camera: Camera | None = None, fish: bool = True):
        """Draw ``frame`` into the renderer's framebuffer (returned). The static scene is drawn once per camera
        into its own framebuffer and copied (colour and depth) under the fish each frame."""
        fbo = self._framebuffers()
        if self.scene_vaos is None:
            self._build_scene(frame)
        self.camera = camera = camera or self.rig(frame)
        aspect = self.width / self.height
        key = (camera, None if self.static_refresh is None else int(frame.time // self.static_refresh))
        if key != self._static_key:
            self._draw_static(self._static, camera, aspect, frame.time)
            self._static_key = key
        self.ctx.copy_framebuffer(fbo, self._static)
        fbo.use()
        if fish and self.n_fish:
            self._draw_fish(frame, camera, aspect)
        return fbo

    def render(self, frame, camera: Camera | None = None, fish: bool = True) -> np.ndarray:
        """The frame as an (height, width, 3) uint8 RGB image, top row first."""
        fbo = self.draw(frame, camera=camera, fish=fish)
        if self.resolve is not fbo:
            self.ctx.copy_framebuffer(self.resolve, fbo)
        data = self.resolve.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(self.height, self.width, 3)[::-1]

    def resize(self, width: int, height: int) -> None:
        """Draw at a new size from the next frame on (a window was resized)."""
        if (int(width), int(height)) != (self.width, self.height):
            self._release_targets()
            self.width, self.height = int(width), int(height)

    def _release_targets(self) -> None:
        for obj in {id(o): o for o in (self._fbo, getattr(self, "_static", None), getattr(self, "resolve", None))
                    if o is not None}.values():
            obj.release()
        self._fbo = None

    def release(self) -> None:
        """Free the GPU objects (the context itself is shared and stays)."""
        self._release_targets()
        self.skin.release()
