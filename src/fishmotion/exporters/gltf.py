"""glTF 2.0 binary (``.glb``) export of a recording: skinned fish, their skeletons animated, and the tank if any.

Layout (glTF 2.0 spec, https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html):
- one mesh per species (`fishmotion.mesh.fish_mesh`), shared by every fish of that species;
- per fish, 18 joint nodes (root at the head tip, 15 spine joints, two pectoral fins) under a node of their own
  (``fishNNN``, no transform: an armature per fish in Blender) and one skin whose inverse bind matrices are shared
  per species; the skinned mesh node (``fishNNN_body``) sits at the scene root with no transform, as the spec asks
  (parent transforms do not move a skinned mesh);
- one animation at the recording's frame times: the root's translation and rotation, and a rotation about the
  joint's up axis for each other joint. A channel whose value never changes is left out and its value stored on the
  node instead (fins that never spread, a fish at rest). All data float32, indices uint16;
- the tank (walls, sea bed) and its obstacles as static meshes when the recording has a scene.

Frames arrive one at a time; only the small per-frame arrays the file needs (time, root pose, 18 joint angles per
fish) are kept, and the file is assembled at ``close`` and renamed into place (`AtomicFile`).
Cost: at most 0.3 KB per fish per frame on disk and ~6 KB of JSON per fish; in memory at least 520 bytes per fish
per frame at once while the file is assembled (peaks measured at 10k fish: 0.90 GB for 31 frames, 1.02 GB for 61);
assembling is NumPy over all fish at once (the joints' quaternions a block of frames at a time), plus one JSON
entry per fish and channel. A run whose file cannot be assembled in the memory
available is refused before it starts (`least_memory`, a lower bound; `exporters.check_disk_room`).
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import FishmotionError
from ..mesh import LEFT_FIN_NODE, N_NODES, RIGHT_FIN_NODE, fish_mesh, inverse_bind_matrices, rest_node_translations
from ..skeleton import joint_local_angles, yaw_matrix
from . import AtomicFile, open_once

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_NODE_NAMES = ("root", *[f"spine{j:02d}" for j in range(1, 16)], "fin_l", "fin_r")
_SAME = 1e-7  # a channel whose values all lie this close to its first is constant
QUAT_FRAMES = 32  # frames whose joint rotations are made at once
GLB_MOST_BYTES = 2**32 - 1  # a .glb's header counts its length in 32 bits (glTF 2.0, "Binary glTF Layout")
# bytes a swimming fish adds to the binary chunk a frame at least: its root's translation (VEC3) and its root's and
# 15 spine joints' rotations (VEC4), float32 (a cruising fish's fins stay still: no channel); and the JSON a fish
# takes at least (its 20 nodes and skin; ~6.1 KB measured, with its channels)
SWIMMING_BYTES_PER_FISH_FRAME = 3 * 4 + 16 * 4 * 4
JSON_LEAST_PER_FISH = 2_000


def matrix_to_quaternion(m):
    """Unit quaternions (..., 4) as glTF stores them (x, y, z, w) from proper rotations (..., 3, 3).

    Shepperd's method: take the largest of w², x², y², z² as the pivot, so no division by a small number.
    """
    m = np.asarray(m, float)
    tr = np.trace(m, axis1=-2, axis2=-1)
    d = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)
    pivot = np.argmax(d, axis=-1)
    # s = 2|q_pivot|; the four candidate formulas, each well conditioned where its pivot is largest
    r = 1.0 + 2.0 * np.take_along_axis(d, pivot[..., None], -1)[..., 0] - tr
    s = np.sqrt(np.maximum(r, 1e-300))
    a, b, c = m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]
    e, f, g = m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1]
    cand = np.stack([
        np.stack([a, b, c, s * s], -1),  # w pivot
        np.stack([s * s, e, f, a], -1),  # x pivot
        np.stack([e, s * s, g, b], -1),  # y pivot
        np.stack([f, g, s * s, c], -1),  # z pivot
    ], -2)
    q = np.take_along_axis(cand, pivot[..., None, None], -2)[..., 0, :] / (2.0 * s[..., None])
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _continuous(q):
    """Flip quaternion signs (T, ..., 4) along time so consecutive ones agree (slerp then takes the short way)."""
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    sign = np.concatenate([np.ones((1,) + q.shape[1:-1]), np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)])
    return q * sign[..., None]


class _Glb:
    """A glTF document under construction: one binary buffer, views and accessors appended to it."""

    def __init__(self):
        self.bin = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": f"fishmotion {__version__}"},
                    "buffers": [], "bufferViews": [], "accessors": [], "meshes": [], "materials": [],
                    "nodes": [], "skins": [], "animations": [], "scenes": [{"nodes": []}], "scene": 0}

    def view(self, data: np.ndarray, target=None) -> int:
        while len(self.bin) % 4:
            self.bin.append(0)
        raw = memoryview(np.ascontiguousarray(data)).cast("B")  # (no copy of a large array's bytes on the way)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)}
        if target is not None:
            v["target"] = target
        self.bin += raw
        self.doc["bufferViews"].append(v)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, view: int, kind: str, ctype: int, count: int, offset: int = 0, normalized=False,
                 bounds: np.ndarray | None = None) -> int:
        a = {"bufferView": view, "componentType": ctype, "count": int(count), "type": kind}
        if offset:
            a["byteOffset"] = int(offset)
        if normalized:
            a["normalized"] = True
        if bounds is not None:
            flat = bounds.reshape(count, -1)
            a["min"] = [v.item() for v in flat.min(axis=0)]
            a["max"] = [v.item() for v in flat.max(axis=0)]
        self.doc["accessors"].append(a)
        return len(self.doc["accessors"]) - 1

    def array(self, data: np.ndarray, kind: str, target=None, bounds=False, normalized=False) -> int:
        """One array in its own view and accessor; componentType from its dtype."""
        ctype = {np.float32: FLOAT, np.uint8: UBYTE, np.uint16: USHORT, np.uint32: UINT}[data.dtype.type]
        count = data.size // _COMPONENTS[kind]
        return self.accessor(self.view(data, target), kind, ctype, count, normalized=normalized,
                             bounds=data if bounds else None)

    def add(self, key: str, item: dict) -> int:
        self.doc[key].append(item)
        return len(self.doc[key]) - 1

    def chunks(self) -> list:
        """The .glb file's bytes in chunks (joined, the binary chunk was held twice more); its header counts them."""
        doc = {k: v for k, v in self.doc.items() if v != []}
        while len(self.bin) % 4:
            self.bin.append(0)
        doc["buffers"] = [{"byteLength": len(self.bin)}]
        text = json.dumps(doc, separators=(",", ":")).encode()
        text += b" " * (-len(text) % 4)  # the JSON chunk is padded with spaces, the binary one with zeros
        total = 12 + 8 + len(text) + 8 + len(self.bin)
        if total > GLB_MOST_BYTES:
            raise FishmotionError(f"{total / 1e9:.3g} GB, past the {GLB_MOST_BYTES:,} bytes a .glb's header can "
                                  "count")
        return [struct.pack("<4sII", b"glTF", 2, total), struct.pack("<I4s", len(text), b"JSON"), text,
                struct.pack("<I4s", len(self.bin), b"BIN\x00"), self.bin]


def _material(glb: _Glb, name, rgba=(1.0, 1.0, 1.0, 1.0), roughness=0.6, blend=False) -> int:
    m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(rgba), "metallicFactor": 0.0,
                                                  "roughnessFactor": roughness}, "doubleSided": True}
    if blend:
        m["alphaMode"] = "BLEND"
    return glb.add("materials", m)


def _fish_mesh(glb: _Glb, species, material: int) -> int:
    mesh = fish_mesh(species)
    attrs = {
        "POSITION": glb.array(mesh.positions, "VEC3", ARRAY_BUFFER, bounds=True),
        "NORMAL": glb.array(mesh.normals, "VEC3", ARRAY_BUFFER),
        "TEXCOORD_0": glb.array(mesh.uvs, "VEC2", ARRAY_BUFFER),
        # colours as normalised bytes: a quarter of the float size, finer than an 8-bit display shows anyway
        "COLOR_0": glb.array(np.round(np.clip(mesh.colors, 0, 1) * 255).astype(np.uint8), "VEC4", ARRAY_BUFFER,
                             normalized=True),
        "JOINTS_0": glb.array(mesh.joints.astype(np.uint8), "VEC4", ARRAY_BUFFER),
        "WEIGHTS_0": glb.array(mesh.weights, "VEC4", ARRAY_BUFFER),
    }
    idx = mesh.indices.astype(np.uint16 if mesh.indices.max() < 65535 else np.uint32)
    prim = {"attributes": attrs, "indices": glb.array(idx.ravel(), "SCALAR", ELEMENT_ARRAY_BUFFER),
            "material": material}
    return glb.add("meshes", {"name": species.name, "primitives": [prim]})


def _static_mesh(glb: _Glb, name, positions, normals, indices, material) -> int:
    p = np.asarray(positions, np.float32)
    n = np.asarray(normals, np.float32)
    idx = np.asarray(indices).astype(np.uint16 if len(p) < 65535 else np.uint32).ravel()
    prim = {"attributes": {"POSITION": glb.array(p, "VEC3", ARRAY_BUFFER, bounds=True),
                           "NORMAL": glb.array(n, "VEC3", ARRAY_BUFFER)},
            "indices": glb.array(idx, "SCALAR", ELEMENT_ARRAY_BUFFER), "material": material}
    return glb.add("meshes", {"name": name, "primitives": [prim]})


def _unit_box():
    """24 vertices (flat faces) of the cube [−0.5, 0.5]³."""
    pos, nrm, idx = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u, v = np.eye(3)[(axis + 1) % 3], np.eye(3)[(axis + 2) % 3]
            if sign < 0:
                u, v = v, u
            base = len(pos)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append(0.5 * (n + a * u + b * v))
                nrm.append(n)
            idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return np.array(pos), np.array(nrm), np.array(idx)


def _unit_sphere(n_around=24, n_rings=12):
    theta = np.linspace(0.0, np.pi, n_rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, n_around + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    pos = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    k = np.arange(n_rings)[:, None] * (n_around + 1) + np.arange(n_around)[None, :]
    m = n_around + 1
    tris = np.concatenate([np.stack([k, k + m, k + 1], -1)[1:].reshape(-1, 3),  # no triangles with two poles
                           np.stack([k + 1, k + m, k + m + 1], -1)[:-1].reshape(-1, 3)])
    return pos, pos, tris


def _unit_cylinder(n_around=32):
    """Upright cylinder, radius 1, height 1, centred on the origin; flat caps."""
    phi = np.linspace(0.0, 2 * np.pi, n_around + 1)
    ring = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], -1)
    side = np.concatenate([ring + [0, -0.5, 0], ring + [0, 0.5, 0]])
    side_n = np.concatenate([ring, ring])
    m = n_around + 1
    k = np.arange(n_around)
    side_t = np.concatenate([np.stack([k, k + 1, k + m], 1), np.stack([k + 1, k + m + 1, k + m], 1)])
    pos, nrm, tris = [side], [side_n], [side_t]
    base = 2 * m
    for y, up in ((0.5, 1.0), (-0.5, -1.0)):
        cap = np.concatenate([[[0.0, y, 0.0]], ring[:-1] + [0, y, 0]])
        pos.append(cap)
        nrm.append(np.tile([0.0, up, 0.0], (len(cap), 1)))
        fan = np.stack([np.zeros(n_around, int), 1 + k, 1 + (k + 1) % n_around], 1)
        tris.append(base + (fan if up > 0 else fan[:, ::-1]))
        base += len(cap)
    return np.concatenate(pos), np.concatenate(nrm), np.concatenate(tris)


def _scene_nodes(glb: _Glb, scene) -> list[int]:
    """Static nodes for the tank (glass walls, sea bed) and its obstacles; [] for a recording without a tank."""
    size = getattr(scene, "size", None)
    if size is None:
        return []
    size = np.asarray(size, float)
    nodes = []
    glass = _material(glb, "tank glass", (0.6, 0.8, 0.9, 0.15), roughness=0.1, blend=True)
    box_p, box_n, box_i = _unit_box()
    # walls: the box without its top face (the water surface is open)
    sides = np.concatenate([np.arange(0, 12), np.arange(12, 16), np.arange(20, 24)])  # drop the +Y face (16..19)
    keep = np.isin(box_i, sides).reshape(-1, 3).all(axis=1)
    tris = box_i.reshape(-1, 3)[keep]
    used, remap = np.unique(tris, return_inverse=True)
    walls = _static_mesh(glb, "tank", (box_p[used] + 0.5) * size, box_n[used], remap.reshape(-1, 3), glass)
    nodes.append(glb.add("nodes", {"name": "tank", "mesh": walls}))
    bed = getattr(scene, "seabed", None)
    if bed is not None and getattr(bed, "heights", None) is not None:
        h = np.asarray(bed.heights, float)
        nx, nz = h.shape
        x, z = np.meshgrid(np.arange(nx) * bed.dx, np.arange(nz) * bed.dz, indexing="ij")
        pos = np.stack([x, h, z], -1).reshape(-1, 3)
        gx, gz = np.gradient(h, bed.dx, bed.dz)
        nrm = np.stack([-gx, np.ones_like(h), -gz], -1).reshape(-1, 3)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        k = np.arange(nx - 1)[:, None] * nz + np.arange(nz - 1)[None, :]
        tris = np.concatenate([np.stack([k, k + 1, k + nz], -1).reshape(-1, 3),
                               np.stack([k + 1, k + nz + 1, k + nz], -1).reshape(-1, 3)])
        sand = _material(glb, "sea bed", (0.55, 0.47, 0.33, 1.0), roughness=0.9)
        nodes.append(glb.add("nodes", {"name": "seabed", "mesh": _static_mesh(glb, "seabed", pos, nrm, tris, sand)}))
    obstacles = list(getattr(scene, "obstacles", ()) or ())
    if obstacles:
        rock = _material(glb, "obstacle", (0.42, 0.40, 0.36, 1.0), roughness=0.9)
        shapes = {}
        for i, ob in enumerate(obstacles):  # once per obstacle when the file is written
            if ob.shape not in shapes:
                unit = {"box": _unit_box, "sphere": _unit_sphere, "cylinder": _unit_cylinder}[ob.shape]()
                shapes[ob.shape] = _static_mesh(glb, ob.shape, *unit, rock)
            s = np.asarray(ob.size, float)
            scale = {"box": s, "sphere": s, "cylinder": s}[ob.shape]  # unit shapes are sized so size is the scale
            nodes.append(glb.add("nodes", {"name": f"obstacle{i:02d}", "mesh": shapes[ob.shape],
                                           "translation": [float(v) for v in ob.center],
                                           "scale": [float(v) for v in scale]}))
    return nodes


class GlbWriter:
    """Sink writing a recording to a ``.glb`` file (see the module docstring)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.file: AtomicFile | None = None

    # bytes a fish's frame holds at least, all at once, as the file is assembled: as kept (position 12, root
    # quaternion 32, 18 joint angles 72), stacked over the frames (as much again) and as the joints' float32
    # quaternions (288). Peak memory measured at 10k fish: 0.90 GB for 31 frames, 1.02 GB for 61 (1.36 and 1.71
    # before the sixteenth session made the quaternions a block of frames at a time)
    LEAST_MEMORY_PER_FISH_FRAME = 2 * (12 + 32 + 72) + 18 * 4 * 4

    @classmethod
    def animated_bytes(cls, n_fish: int, n_frames: int) -> tuple[int, int] | None:
        """(bytes the file takes at least where every fish swims, the most the format holds): a run past it is
        refused before it starts (large-100k for 10 s made 9 GB of frames and then failed at the end, where a
        run whose fish mostly rest still is)."""
        least = SWIMMING_BYTES_PER_FISH_FRAME * n_fish * n_frames + 4 * n_frames + JSON_LEAST_PER_FISH * n_fish
        return least, GLB_MOST_BYTES

    @classmethod
    def least_memory(cls, n_fish: int, n_frames: int) -> int:
        """A lower bound on the memory that assembling the file of n_fish fish over n_frames frames takes."""
        return cls.LEAST_MEMORY_PER_FISH_FRAME * n_fish * n_frames

    def open(self, info) -> None:
        open_once(self, self.path)
        self.info = info
        self.file = AtomicFile(self.path)
        self.times, self.positions, self.roots, self.angles = [], [], [], []

    def write(self, frame) -> None:
        local = joint_local_angles(frame.yaw, frame.gesture)  # (N, 18)
        root = frame.rotation @ yaw_matrix(local[:, 0])  # the root is oriented like the head segment
        self.times.append(frame.time)
        self.positions.append(np.asarray(frame.points[:, 0], np.float32))  # the head tip: it swings (Eq. 1)
        self.roots.append(matrix_to_quaternion(root))
        self.angles.append(local.astype(np.float32))

    def abort(self) -> None:
        if self.file is not None:
            self.file.discard()
            self.file = None

    def close(self) -> None:
        if self.file is None:
            return
        try:
            if not self.times:
                raise FishmotionError(f"cannot write {str(self.path)!r}: the recording has no frames")
            self.save(self.file.tmp)
            self.file.commit()
        except BaseException:
            self.file.discard()
            raise
        finally:
            self.file = None

    def save(self, tmp: Path) -> None:
        """Write the file's bytes to ``tmp`` (subclasses write other formats from the same frames)."""
        try:
            chunks = self.build().chunks()
        except FishmotionError as exc:  # past the format's size
            raise FishmotionError(f"cannot write {str(self.path)!r}: {exc}; use fewer fish or frames") from None
        with open(tmp, "wb") as fp:
            for chunk in chunks:
                fp.write(chunk)

    def build(self) -> _Glb:
        """The document of the frames written (`_Glb.chunks` are its file's bytes)."""
        info = self.info
        glb = _Glb()
        times = np.asarray(self.times, np.float32) - np.float32(self.times[0])
        n_fish = info.n_fish
        species = np.asarray(info.species)
        translation = np.stack(self.positions)  # (T, N, 3)
        # joint rotations: the root from its matrix, the others about their up axis (Y): q = (0, sin a/2, 0, cos a/2),
        # made in float64 a block of frames at a time (all at once, they took 4× the memory of the file)
        angles, roots = np.stack(self.angles), _continuous(np.stack(self.roots))  # (T, N, 18), (T, N, 4)
        quat = np.empty(angles.shape + (4,), np.float32)
        for t in range(0, len(angles), QUAT_FRAMES):
            half = 0.5 * angles[t:t + QUAT_FRAMES].astype(float)
            block = np.zeros(half.shape + (4,))
            block[..., 1], block[..., 3] = np.sin(half), np.cos(half)
            block[:, :, 0] = roots[t:t + QUAT_FRAMES]
            quat[t:t + QUAT_FRAMES] = block
        del angles, roots

        material = _material(glb, "fish")
        meshes, ibm, rest = {}, {}, {}
        for s in np.unique(species):  # once per species
            sp = info.table.species[s]
            meshes[s] = _fish_mesh(glb, sp, material)
            ibm[s] = glb.array(np.ascontiguousarray(inverse_bind_matrices(sp).transpose(0, 2, 1)), "MAT4")
            t = rest_node_translations(sp)
            local = t.copy()
            local[1:LEFT_FIN_NODE] = t[1:LEFT_FIN_NODE] - t[: LEFT_FIN_NODE - 1]
            local[[LEFT_FIN_NODE, RIGHT_FIN_NODE]] -= t[sp.pectoral_joint + 1]
            rest[s] = (local, sp.pectoral_joint + 1)

        # which channels change: (N,) translation, (N, 18) rotation
        moves = np.any(np.abs(translation - translation[0]) > _SAME, axis=(0, 2))
        turns = np.zeros(quat.shape[1:3], bool)
        for t in range(0, len(quat), QUAT_FRAMES):  # (quat − quat[0] whole: another copy of them)
            turns |= np.any(np.abs(quat[t:t + QUAT_FRAMES] - quat[0]) > _SAME, axis=(0, 3))
        time_acc = glb.array(times, "SCALAR", bounds=True)
        n_t = len(times)
        # all changing channels' values in one view each for translations and rotations, fish by fish
        trans_view = glb.view(np.ascontiguousarray(translation.transpose(1, 0, 2)[moves])) if moves.any() else None
        rot_data = np.ascontiguousarray(quat.transpose(1, 2, 0, 3)[turns])  # (K, T, 4)
        first = quat[0].astype(float)
        del quat
        rot_view = glb.view(rot_data) if turns.any() else None
        del rot_data
        rot_slot = np.cumsum(turns.ravel()).reshape(turns.shape) - 1
        trans_slot = np.cumsum(moves) - 1

        samplers, channels = [], []
        scene_nodes = glb.doc["scenes"][0]["nodes"]
        for f in range(n_fish):  # one JSON entry per fish: its nodes, skin and channels (data is written above)
            s = species[f]
            local, fin_parent = rest[s]
            base = len(glb.doc["nodes"])
            for n in range(N_NODES):
                node = {"name": f"fish{f:03d}_{_NODE_NAMES[n]}",
                        "rotation": [float(v) for v in first[f, n]]}
                t = translation[0, f] if n == 0 else local[n]
                node["translation"] = [float(v) for v in t]
                children = [base + n + 1] if 0 <= n < LEFT_FIN_NODE - 1 else []
                if n == fin_parent:
                    children += [base + LEFT_FIN_NODE, base + RIGHT_FIN_NODE]
                if children:
                    node["children"] = children
                glb.add("nodes", node)
                if turns[f, n]:
                    acc = glb.accessor(rot_view, "VEC4", FLOAT, n_t, offset=int(rot_slot[f, n]) * n_t * 16)
                    samplers.append({"input": time_acc, "output": acc, "interpolation": "LINEAR"})
                    channels.append({"sampler": len(samplers) - 1, "target": {"node": base + n, "path": "rotation"}})
            if moves[f]:
                acc = glb.accessor(trans_view, "VEC3", FLOAT, n_t, offset=int(trans_slot[f]) * n_t * 12)
                samplers.append({"input": time_acc, "output": acc, "interpolation": "LINEAR"})
                channels.append({"sampler": len(samplers) - 1, "target": {"node": base, "path": "translation"}})
            skin = glb.add("skins", {"name": f"fish{f:03d}", "inverseBindMatrices": ibm[s], "skeleton": base,
                                     "joints": list(range(base, base + N_NODES))})
            # the skeleton under a node of its own: Blender's importer makes one armature of every skeleton whose
            # root lies at the scene root (a tank came in as one rig of 1800 bones, "fish099")
            rig = glb.add("nodes", {"name": f"fish{f:03d}", "children": [base]})
            mesh_node = glb.add("nodes", {"name": f"fish{f:03d}_body", "mesh": meshes[s], "skin": skin})
            scene_nodes += [rig, mesh_node]
        if channels:
            glb.add("animations", {"name": info.title or "fishmotion", "samplers": samplers, "channels": channels})
        scene_nodes += _scene_nodes(glb, info.scene)
        glb.doc["asset"]["extras"] = {"fps": float(info.fps), "units": "metres, seconds; Y up"}
        return glb
