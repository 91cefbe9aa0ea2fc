"""The fish skeleton (Sec. III) and forward kinematics for many fish at once.

Each fish has 17 centerline points: the tip of the head (the body origin), 15 joints, the tip of the tail. The
body between consecutive points is a rigid segment of fixed length: the spine is inextensible, so the body wave and
the gestures only rotate segments about the dorsal axis Y_c, they never stretch or displace them.

Conventions (shapes per fish, N fish):
- ``rotation`` (N, 3, 3): the body frame as a proper rotation whose columns are forward (X_b), up (Y_b) and the
  fish's right (−Z_b) in world coordinates.
- ``yaw`` (N, 16): the direction of each segment in the body frame, radians, positive toward the fish's left
  (Z_b). Segment 0 is the head (tip to joint 0); segment 15 is the caudal fin (last joint to tail tip).
- joint angle θ_j (gesture data): positive bends the body behind joint j toward the fish's left, so
  yaw[s] = wave_yaw[s] − Σ_{j<s} θ_j.

`pose_points` is the hot path (a numba kernel, no trigonometry per segment); `joint_frames` gives every joint's
world transform for exporters and the renderer.
"""

from __future__ import annotations

import numba
import numpy as np

from .species import N_CENTERLINE_JOINTS, N_POINTS, SpeciesTable

N_SEGMENTS = N_POINTS - 1


def _pose_kernel(position, rotation, phase, intensity, gesture, species, sin_ks, cos_ks, amp, seg, points):
    n = position.shape[0]
    for f in numba.prange(n):
        s = species[f]
        # Eq. 1, Z_b = A(x) sin(k x − ω t) with sin(a − b) expanded: one sin/cos per fish, not per point
        cphi = np.cos(phase[f]) * intensity[f]
        sphi = np.sin(phase[f]) * intensity[f]
        has_gesture = False
        for j in range(N_CENTERLINE_JOINTS):
            if gesture[f, j] != 0.0:
                has_gesture = True
        # the fish's frame in locals: the compiler cannot know `points` does not alias it
        px, py, pz = position[f, 0], position[f, 1], position[f, 2]
        fx, fy, fz = rotation[f, 0, 0], rotation[f, 1, 0], rotation[f, 2, 0]
        rx, ry, rz = rotation[f, 0, 2], rotation[f, 1, 2], rotation[f, 2, 2]
        points[f, 0, 0], points[f, 0, 1], points[f, 0, 2] = px, py, pz
        b_fwd = 0.0  # body-frame point: along X_b, and along −Z_b (the fish's right)
        b_right = 0.0
        z_prev = amp[s, 0] * (sin_ks[s, 0] * cphi - cos_ks[s, 0] * sphi)
        bend = 0.0
        for p in range(1, N_POINTS):
            i = p - 1
            z = amp[s, p] * (sin_ks[s, p] * cphi - cos_ks[s, p] * sphi)
            ds = seg[s, i]
            dz = z - z_prev
            z_prev = z
            inv = 1.0 / np.sqrt(ds * ds + dz * dz)
            # segment direction (cos ψ, sin ψ) toward the head, ψ positive to the left: going toward the tail
            # the lateral offset grows by dz (to the left), so sin ψ = −dz / |segment|
            c = ds * inv
            sn = -dz * inv
            if has_gesture:
                if i >= 1:
                    bend += gesture[f, i - 1]
                cb = np.cos(bend)
                sb = np.sin(bend)
                c, sn = c * cb + sn * sb, sn * cb - c * sb  # rotate by −bend
            b_fwd -= ds * c
            b_right += ds * sn
            points[f, p, 0] = px + fx * b_fwd + rx * b_right
            points[f, p, 1] = py + fy * b_fwd + ry * b_right
            points[f, p, 2] = pz + fz * b_fwd + rz * b_right


_pose_serial = numba.njit(cache=True, fastmath=True)(_pose_kernel)
_pose_parallel = numba.njit(cache=True, parallel=True, fastmath=True)(_pose_kernel)
PARALLEL_MIN_FISH = 20_000  # below this, thread start-up costs more than it saves (2 cores, shared machine)


def pose_points(table: SpeciesTable, species, position, rotation, phase, intensity, gesture, out=None):
    """World positions of the 17 centerline points of every fish.

    species (N,) int; position (N, 3) m, the head tip; rotation (N, 3, 3); phase (N,) rad, ω t of Eq. 1;
    intensity (N,) I(t) of Eq. 2; gesture (N, 17) joint angles, radians (only the 15 centerline ones bend).
    Returns (N, 17, 3) metres, world frame.
    """
    n = len(position)
    if out is None:
        out = np.empty((n, N_POINTS, 3))
    kernel = _pose_parallel if n >= PARALLEL_MIN_FISH else _pose_serial
    kernel(position, rotation, phase, intensity, gesture, species, *_wave_tables(table), out)
    return out


def _wave_tables(table: SpeciesTable):
    cached = getattr(table, "_wave_cache", None)
    if cached is None:
        ks = table.wavenumber[:, None] * table.points_m
        cached = (np.sin(ks), np.cos(ks), table.amplitude_m, table.segment_m)
        object.__setattr__(table, "_wave_cache", cached)
    return cached


def segment_yaw(table: SpeciesTable, species, phase, intensity, gesture):
    """(N, 16) segment directions ψ in the body frame, radians, positive to the left (body wave plus gesture)."""
    k = table.wavenumber[species][:, None]
    x = table.points_m[species]
    z = intensity[:, None] * table.amplitude_m[species] * np.sin(k * x - phase[:, None])
    yaw = np.arctan2(-np.diff(z, axis=1), table.segment_m[species])
    bend = np.zeros_like(yaw)
    bend[:, 1:] = np.cumsum(gesture[:, :N_CENTERLINE_JOINTS], axis=1)
    return yaw - bend


def yaw_matrix(angle):
    """Rotations about the up axis by ``angle`` (...,) radians, positive turning forward toward the left."""
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(np.shape(angle) + (3, 3))
    m[..., 0, 0] = c
    m[..., 0, 2] = s
    m[..., 1, 1] = 1.0
    m[..., 2, 0] = -s
    m[..., 2, 2] = c
    return m


def joint_local_angles(yaw, gesture):
    """Local rotations about the up axis, radians, of the skeleton's nodes relative to their parents.

    Returns (N, 18): column 0 the root (head tip) relative to the body frame, columns 1–15 the centerline joints
    relative to the previous node, columns 16–17 the left and right pectoral fins relative to their joint (a
    positive fin spread swings the fin outward, so the left fin turns by −spread and the right by +spread).
    """
    out = np.empty(yaw.shape[:-1] + (N_SEGMENTS + 2,))
    out[..., 0] = yaw[..., 0]
    out[..., 1:N_SEGMENTS] = np.diff(yaw, axis=-1)
    out[..., N_SEGMENTS] = -gesture[..., N_CENTERLINE_JOINTS]
    out[..., N_SEGMENTS + 1] = gesture[..., N_CENTERLINE_JOINTS + 1]
    return out


def joint_frames(table: SpeciesTable, species, position, rotation, yaw, gesture):
    """World transforms of the root and all 17 joints.

    Returns (translation (N, 18, 3) m, rotation (N, 18, 3, 3)): node 0 is the root at the head tip oriented
    like the head segment, nodes 1–15 the centerline joints (oriented like the segment behind them, X_c along
    the body toward the head), nodes 16–17 the left and right pectoral fin bases.
    """
    n = len(position)
    seg = table.segment_m[species]  # (N, 16)
    rot = rotation[:, None] @ yaw_matrix(yaw)  # (N, 16, 3, 3): frame of each segment
    step = -seg[..., None] * rot[..., :, 0]  # (N, 16, 3) from a point to the next toward the tail
    points = position[:, None] + np.concatenate([np.zeros((n, 1, 3)), np.cumsum(step, axis=1)], axis=1)
    trans = np.empty((n, N_SEGMENTS + 2, 3))
    rots = np.empty((n, N_SEGMENTS + 2, 3, 3))
    trans[:, :N_SEGMENTS] = points[:, :N_SEGMENTS]
    rots[:, :N_SEGMENTS] = rot
    local = joint_local_angles(yaw, gesture)
    pj = table.pectoral_joint[species] + 1  # node index of the fin's parent joint
    parent_rot = rots[np.arange(n), pj]
    parent_pos = trans[np.arange(n), pj]
    offset = table.pectoral_offset_m[species]
    for node, side in ((N_SEGMENTS, -1.0), (N_SEGMENTS + 1, 1.0)):  # two fins, not a loop over fish
        off = offset * np.array([1.0, 1.0, side])
        trans[:, node] = parent_pos + np.einsum("nij,nj->ni", parent_rot, off)
        rots[:, node] = parent_rot @ yaw_matrix(local[:, node])
    return trans, rots
