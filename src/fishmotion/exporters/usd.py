"""USD export (``.usda`` text, ``.usdc`` / ``.usd`` binary crate) of a recording with UsdSkel: skinned fish whose
skeletons are animated, for usdview, Blender's USD importer, Omniverse, Houdini.

Layout (UsdSkel, https://openusd.org/release/api/_usd_skel__intro.html), stage metadata metersPerUnit = 1, upAxis Y,
timeCodesPerSecond = framesPerSecond = the recording's fps, time code k = frame k:
- ``/World`` (the default prim) holds, per fish, a ``SkelRoot`` ``fishNNN`` with
  - ``skeleton``: a ``Skeleton`` whose 18 joints are named by paths in hierarchy order, parents first (``root``,
    ``root/spine01`` … ``root/spine01/…/spine15``, the fins below their pectoral joint); joint order = the mesh's node
    order, so the mesh's joint indices need no remapping. bindTransforms are the rest world transforms (the inverse of
    `fishmotion.mesh.inverse_bind_matrices`), restTransforms the same as local transforms;
  - ``animation``: a ``SkelAnimation`` bound by ``skel:animationSource``: per frame the 18 joints' local translations
    and rotations (the root's translation and rotation are the fish's pose in the world; the others turn about their
    up axis), unit scales. An attribute whose value never changes is stored once, not per frame;
  - ``body``: the species' mesh, bound to ``skeleton``, with ``primvars:skel:jointIndices`` / ``jointWeights``
    (elementSize 4), an identity ``geomBindTransform`` (the mesh is modelled in the skeleton's rest pose), normals,
    UVs (``primvars:st``) and ``primvars:displayColor`` from the vertex colours (linear, as USD expects).
- the mesh data, skin weights included, is stored once per species, in ``/_species/NAME`` below a ``class`` prim
  (abstract: not drawn) that every fish's ``body`` references, so a tank of 100 trout holds one trout mesh.

Frames are kept as `GlbWriter` keeps them (time, root pose, 18 joint angles per fish; that writer's ``write`` is
reused as is), and the stage is built at ``close`` and exported to a temporary file renamed into place.
Cost: usd-core takes time samples one call each, so closing makes ~2 calls per fish and frame (C++, a few
microseconds each: 0.75 s for 100 fish × 301 frames to ``.usdc``); on disk ~0.55 KB (``.usdc``) or 1–2 KB (``.usda``)
per fish and frame: 10 s at 30 fps of one trout is 180 KB / 570 KB, of a 100-fish tank 16 MB / 28 MB.
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import FishmotionError
from ..mesh import LEFT_FIN_NODE, N_NODES, RIGHT_FIN_NODE, fish_mesh, inverse_bind_matrices
from .gltf import _NODE_NAMES, _SAME, GlbWriter, _continuous

try:
    from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdSkel, Vt
except ImportError:  # an optional extra: the error is raised when a USD file is asked for
    Usd = None

# Values are rounded before writing: 1 µm and 1e-6 of a unit quaternion are far below what a viewer shows, and the
# text file halves in size against full float32 precision.
_DIGITS = 6


def joint_paths(pectoral_joint: int) -> list[str]:
    """The 18 joint paths of a skeleton, in node order (parents first): ``root``, ``root/spine01``, …, the two
    fins below centerline joint ``pectoral_joint`` (node ``pectoral_joint + 1``)."""
    paths = [_NODE_NAMES[0]]
    for n in range(1, LEFT_FIN_NODE):
        paths.append(f"{paths[-1]}/{_NODE_NAMES[n]}")
    parent = paths[pectoral_joint + 1]
    paths += [f"{parent}/{_NODE_NAMES[LEFT_FIN_NODE]}", f"{parent}/{_NODE_NAMES[RIGHT_FIN_NODE]}"]
    return paths


def _parents(pectoral_joint: int) -> np.ndarray:
    """(18,) parent node of each node, −1 for the root."""
    parent = np.arange(N_NODES) - 1
    parent[[LEFT_FIN_NODE, RIGHT_FIN_NODE]] = pectoral_joint + 1
    return parent


# write failures whose system message (strerror) pxr quotes in its errors
_WRITE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EIO)


def _reason(errors, folder: Path) -> str:
    """One short line for a failed export from pxr's errors (`Tf.Error`): the system's reason where one quotes
    it, else a full disk where ``folder``'s is (a failed flush or close can say only "Failed to write bytes"),
    else the first error's own text."""
    texts = [str(getattr(e, "commentary", e)) for e in errors]
    for text in texts:
        for code in _WRITE_ERRNOS:
            if os.strerror(code) in text:
                return os.strerror(code).lower()
    if shutil.disk_usage(folder).free < 1 << 20:
        return os.strerror(errno.ENOSPC).lower()
    first = next((t.strip().splitlines()[0] for t in texts if t.strip()), "")
    return f"usd-core: {first}" if first else "usd-core could not export the stage"


def _usd_matrices(m) -> Vt.Matrix4dArray:
    """Our (…, 4, 4) column-vector matrices as USD stores them (row vectors: the transpose)."""
    return Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.swapaxes(m, -1, -2), dtype=np.float64))


def _species_prototype(stage, path: Sdf.Path, sp):
    """The species' mesh with its skin weights, as a ``class`` prim that every fish's body references."""
    mesh = fish_mesh(sp)
    geom = UsdGeom.Mesh.Define(stage, path)
    geom.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(mesh.positions))
    geom.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(mesh.indices), 3, np.int32)))
    geom.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(mesh.indices.astype(np.int32).ravel()))
    geom.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(mesh.normals))
    geom.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    geom.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)  # a polygon mesh: keep its own normals, do not subdivide
    geom.CreateDoubleSidedAttr(True)  # fins are single sheets
    geom.CreateExtentAttr(UsdGeom.Mesh.ComputeExtent(geom.GetPointsAttr().Get()))
    geom.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set(
        Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(mesh.colors[:, :3])))
    pv = UsdGeom.PrimvarsAPI(geom).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    pv.Set(Vt.Vec2fArray.FromNumpy(mesh.uvs))
    binding = UsdSkel.BindingAPI.Apply(geom.GetPrim())
    binding.CreateJointIndicesPrimvar(False, 4).Set(Vt.IntArray.FromNumpy(mesh.joints.astype(np.int32).ravel()))
    binding.CreateJointWeightsPrimvar(False, 4).Set(Vt.FloatArray.FromNumpy(mesh.weights.ravel()))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))


class UsdWriter(GlbWriter):
    """Sink writing a recording to ``.usda`` / ``.usdc`` / ``.usd`` (see the module docstring); the file's suffix
    picks the encoding (``.usd`` is binary)."""

    animated_bytes = None  # no 4 GiB header as a .glb's
    # bytes a fish's frame holds at least in `build`: as kept (position 12, root quaternion 32, 18 joint angles 72)
    # and the joints' float64 quaternions twice as they are rounded (576 each); measured at 10k fish: ~1,320 more a
    # frame (a 100 s large-10k run asked for ~40 GB and was killed)
    LEAST_MEMORY_PER_FISH_FRAME = 12 + 32 + 72 + 2 * 18 * 4 * 8

    def __init__(self, path: Path):
        if Usd is None:
            raise FishmotionError(f"cannot write {str(path)!r}: USD export needs usd-core; "
                                  "install it with: pip install 'fishmotion[usd]'")
        super().__init__(path)

    def save(self, tmp: Path) -> None:
        stage = self.build()
        try:
            ok = stage.GetRootLayer().Export(str(tmp))
        except Tf.ErrorException as exc:  # its text is every Tf error posted: thousands of lines on a full disk
            raise FishmotionError(f"cannot write {str(self.path)!r}: {_reason(exc.args, tmp.parent)}") from None
        if not ok:
            raise FishmotionError(f"cannot write {str(self.path)!r}: usd-core could not export the stage")

    def build(self) -> Usd.Stage:
        """The recording as an in-memory stage (see the module docstring)."""
        info = self.info
        stage = Usd.Stage.CreateInMemory()
        UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.LinearUnits.meters)
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        fps = float(info.fps)
        n_t = len(self.times)
        stage.SetTimeCodesPerSecond(fps)
        stage.SetFramesPerSecond(fps)
        stage.SetStartTimeCode(0.0)
        stage.SetEndTimeCode(float(n_t - 1))
        world = UsdGeom.Xform.Define(stage, "/World")
        stage.SetDefaultPrim(world.GetPrim())
        stage.GetRootLayer().documentation = f"fishmotion: {info.title or 'recording'}; metres, seconds, Y up"

        # per-frame local joint transforms, (T, N, 18, ...): as the glTF writer's, but USD also wants translations
        half = 0.5 * np.stack(self.angles).astype(float)
        quat = np.zeros(half.shape + (4,))
        quat[..., 1], quat[..., 3] = np.sin(half), np.cos(half)
        quat[:, :, 0] = _continuous(np.stack(self.roots))
        quat = np.round(quat, _DIGITS).astype(np.float32)
        position = np.round(np.stack(self.positions).astype(float), _DIGITS).astype(np.float32)  # (T, N, 3)
        species = np.asarray(info.species)

        # a class prim (abstract: not drawn, skipped by traversals) typed SkelRoot, as UsdSkel wants skin bindings
        # to lie below one
        library = UsdSkel.Root(stage.CreateClassPrim("/_species"))
        library.GetPrim().SetTypeName("SkelRoot")
        prototypes, rest = {}, {}
        for s in np.unique(species):  # once per species
            sp = info.table.species[s]
            prototypes[s] = library.GetPath().AppendChild(Tf.MakeValidIdentifier(sp.name))
            _species_prototype(stage, prototypes[s], sp)
            bind = np.linalg.inv(inverse_bind_matrices(sp).astype(float))  # (18, 4, 4) rest world transforms
            parent = _parents(sp.pectoral_joint)
            local = bind.copy()
            local[1:] = np.linalg.inv(bind[parent[1:]]) @ bind[1:]
            bind, local = np.round(bind, 7), np.round(local, 7)  # 0.1 µm: float32 noise out of the text
            rest[s] = (joint_paths(sp.pectoral_joint), bind, local)

        moves = np.any(np.abs(position - position[0]) > _SAME, axis=(0, 2))  # (N,)
        turns = np.any(np.abs(quat - quat[0]) > _SAME, axis=(0, 2, 3))  # (N,)
        times = [Usd.TimeCode(k) for k in range(n_t)]
        ones = Vt.Vec3hArray.FromNumpy(np.ones((N_NODES, 3), np.float16))
        anims = []
        for f in range(info.n_fish):  # the prims of each fish; their per-frame values are written below
            s = species[f]
            paths, bind, local = rest[s]
            root = UsdSkel.Root.Define(stage, world.GetPath().AppendChild(f"fish{f:03d}"))
            skel = UsdSkel.Skeleton.Define(stage, root.GetPath().AppendChild("skeleton"))
            skel.CreateJointsAttr(Vt.TokenArray(paths))
            skel.CreateBindTransformsAttr(_usd_matrices(bind))
            skel.CreateRestTransformsAttr(_usd_matrices(local))
            anim = UsdSkel.Animation.Define(stage, root.GetPath().AppendChild("animation"))
            anim.CreateJointsAttr(Vt.TokenArray(paths))
            anim.CreateScalesAttr(ones)
            UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
            body = UsdGeom.Mesh.Define(stage, root.GetPath().AppendChild("body"))
            body.GetPrim().GetReferences().AddInternalReference(prototypes[s])
            UsdSkel.BindingAPI.Apply(body.GetPrim()).CreateSkeletonRel().SetTargets([skel.GetPath()])
            anims.append((anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), local[:, :3, 3]))

        # values: a constant attribute gets its default, a changing one a sample per frame (one call each: this is
        # how usd-core takes time samples)
        translations = np.empty((n_t, N_NODES, 3), np.float32)
        with Sdf.ChangeBlock():
            for f, (t_attr, r_attr, rest_t) in enumerate(anims):
                translations[:] = np.round(rest_t, _DIGITS)
                translations[:, 0] = position[:, f]
                if moves[f]:
                    for k, tc in enumerate(times):
                        t_attr.Set(Vt.Vec3fArray.FromNumpy(translations[k]), tc)
                else:
                    t_attr.Set(Vt.Vec3fArray.FromNumpy(translations[0]))
                if turns[f]:
                    for k, tc in enumerate(times):
                        r_attr.Set(Vt.QuatfArray.FromNumpy(quat[k, f]), tc)
                else:
                    r_attr.Set(Vt.QuatfArray.FromNumpy(quat[0, f]))
        return stage
