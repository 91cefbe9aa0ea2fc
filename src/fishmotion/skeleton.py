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

`pose_points` is the hot path (a numba kernel: one sin/cos per fish, branch-free and in SIMD over a chunk of fish,
the 16 segment normalisations of a fish in SIMD); `pose_now` is the same pose with each motion's gesture evaluated
inside the kernel (bit for bit `pose_points(..., current_gesture(...))`). At 10k cruising fish on our 2-core machine
about a third of the pose is the normalisation, a third writing the 17×3 doubles per fish. `segment_yaw` (a frame's
segment directions) is a kernel too, one sin/cos per fish and vectorised arctangents: 0.7 ms at 10k fish on two
threads (numpy's sines and arctangents took 9 ms). `joint_frames` gives every joint's world transform for exporters
and the renderer.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import PARALLEL_MIN_FISH, serial_and_parallel
from .play import gesture_kernel, gesture_weight
from .species import N_CENTERLINE_JOINTS, N_POINTS, SpeciesTable

N_SEGMENTS = N_POINTS - 1


# Eq. 1 needs sin and cos of each fish's wave phase. libm's are scalar calls (about 20 ns a pair here, a fifth of
# the pose); this fdlibm-style pair (Cody-Waite reduction by π/2, fdlibm's minimax polynomials on [−π/4, π/4]) has
# no calls and no branches, so LLVM vectorises it over a chunk of fish. It agrees with libm to ~2e-16 for
# |x| ≤ SINCOS_LIMIT (q·π/2 stays exact: a 33-bit first constant and q < 2^20); larger phases, after some 11 hours
# of trout tail beats, fall back to libm.
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_INV_PIO2 = 6.36619772367581382433e-01
SINCOS_LIMIT = 1e6  # rad

# fastmath without `reassoc`: reassociation would fold the three-part reduction back into one rounded π/2
_FAST = {"nnan", "ninf", "nsz", "arcp", "contract", "afn"}
_CHUNK = 256  # fish per chunk: their sin/cos in one vectorised pass, scratch that stays in L1


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sincos_scaled(x, scale, sin_out, cos_out):
    """sin_out, cos_out[k] = sin, cos(x[k]) · scale[k] for k < len(x)."""
    for k in range(x.shape[0]):
        q = np.round(x[k] * _INV_PIO2)
        r = ((x[k] - q * _PIO2_1) - q * _PIO2_2) - q * _PIO2_3
        z = r * r
        sn = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        cs = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
        quadrant = np.int64(q) & 3  # sin(r + q π/2): swap for odd q, negate per quadrant
        a = cs if quadrant & 1 else sn
        b = sn if quadrant & 1 else cs
        sin_out[k] = (-a if quadrant & 2 else a) * scale[k]
        cos_out[k] = (-b if (quadrant + 1) & 2 else b) * scale[k]
    for k in range(x.shape[0]):
        if abs(x[k]) > SINCOS_LIMIT:
            sin_out[k] = np.sin(x[k]) * scale[k]
            cos_out[k] = np.cos(x[k]) * scale[k]


# Segment directions need 16 atan2 per fish: libm's (scalar calls, ~25 ns each) made `segment_yaw` most of a frame.
# fdlibm's s_atan.c reduces |y/x| about 0, 1/2, 1, 3/2 or ∞ to within 7/16 and evaluates one odd polynomial; here
# the interval is picked by selects and y/x is never rounded on its own (one division, of the reduced argument), so
# the loop vectorises. Within 1 ulp of libm (about 1e-16 rad for our angles).
_AT0, _AT1, _AT2, _AT3 = 3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01, \
    -1.11111104054623557880e-01
_AT4, _AT5, _AT6, _AT7 = 9.09088713343650656196e-02, -7.69187620504482999495e-02, 6.66107313738753120669e-02, \
    -5.83357013379057348645e-02
_AT8, _AT9, _AT10 = 4.97687799461593236017e-02, -3.65315727442169155270e-02, 1.62858201153657823623e-02
# atan(1/2), atan(1), atan(3/2), π/2 as high and low parts
_ATH0, _ATH1, _ATH2, _ATH3 = 4.63647609000806093515e-01, 7.85398163397448278999e-01, 9.82793723247329054082e-01, \
    1.57079632679489655800e00
_ATL0, _ATL1, _ATL2, _ATL3 = 2.26987774529616870924e-17, 3.06161699786838301793e-17, 1.39033110312309984516e-17, \
    6.12323399573676603587e-17


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy")
def _atan2_right(y, x, out):
    """out[k] = atan2(y[k], x[k]) for x[k] > 0 (a direction in the right half plane), k < len(y)."""
    for k in range(y.shape[0]):
        a, d = abs(y[k]), x[k]
        c, hi, lo = 0.0, 0.0, 0.0  # atan(a/d) = hi + atan((a − c·d) / (d + c·a)), hi = atan(c)
        if a >= 0.4375 * d:
            c, hi, lo = 0.5, _ATH0, _ATL0
        if a >= 0.6875 * d:
            c, hi, lo = 1.0, _ATH1, _ATL1
        if a >= 1.1875 * d:
            c, hi, lo = 1.5, _ATH2, _ATL2
        steep = a >= 2.4375 * d  # atan(a/d) = π/2 + atan(−d/a)
        if steep:
            hi, lo = _ATH3, _ATL3
        r = (-d if steep else a - c * d) / (a if steep else d + c * a)
        z = r * r
        w = z * z
        s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
        s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
        out[k] = math.copysign(hi - ((r * (s1 + s2) - lo) - r), y[k])


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy")
def _yaw_chunk(lo, hi, species, phase, intensity, gesture, kx, sin_kx, cos_kx, amp, seg, yaw):
    """Segment directions of fish lo … hi − 1 into yaw (see `segment_yaw`).

    z = I·A(x)·sin(u) at the 17 points, u = k x − ω t rounded to a double as numpy's formula had it. Not 17 sines:
    each u's rounding error e is taken exactly (TwoSum) and sin(u) = sin(k x − ω t − e) expanded from one sin/cos
    of ω t per fish. That stays within a few ulps of the 17 sines at any phase; the pose's expansion (no e) drifts
    from them by ~1e-16·ω t."""
    m = hi - lo
    sphi = np.empty(m)
    cphi = np.empty(m)
    _sincos_scaled(phase[lo:hi], np.ones(m), sphi, cphi)
    z = np.empty(N_POINTS)
    rise = np.empty((m, N_SEGMENTS))  # −Δz and the segment lengths: atan2's y and x
    run = np.empty((m, N_SEGMENTS))
    for k in range(m):
        f = lo + k
        s, ph, level = species[f], phase[f], intensity[f]
        sp, cp = sphi[k], cphi[k]
        for p in range(N_POINTS):
            x = kx[s, p]
            u = x - ph
            v = u - x
            e = (x - (u - v)) + (-ph - v)  # x − ph = u + e exactly (no `reassoc` in _FAST, so this stays)
            sn = sin_kx[s, p] * cp - cos_kx[s, p] * sp  # sin, cos(x − ph)
            cs = cos_kx[s, p] * cp + sin_kx[s, p] * sp
            z[p] = (level * amp[s, p]) * (sn - e * cs)  # |e| ≤ ulp(ω t): the e² term is below 1e-20
        for i in range(N_SEGMENTS):
            rise[k, i] = -(z[i + 1] - z[i])
            run[k, i] = seg[s, i]
    # a separate output: atan2 in place would fail the vectoriser's run-time alias check
    _atan2_right(rise.reshape(m * N_SEGMENTS), run.reshape(m * N_SEGMENTS), yaw[lo:hi].reshape(m * N_SEGMENTS))
    for f in range(lo, hi):  # minus the gesture's bend, Σ_{j<i} θ_j summed in order as np.cumsum does
        bend = gesture[f, 0]
        yaw[f, 1] -= bend
        for i in range(2, N_SEGMENTS):
            bend += gesture[f, i - 1]
            yaw[f, i] -= bend


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy")
def _pose_chunk(lo, hi, position, rotation, phase, intensity, gesture, g0, bent, species, dsin, dcos, seg, head,
                points):
    """Points of fish lo … hi − 1; gesture[f − g0] the joint angles of fish f, read only where bent[f − lo]."""
    sphi = np.empty(hi - lo)
    cphi = np.empty(hi - lo)
    along = np.empty(N_SEGMENTS)  # per segment, length × (cos ψ, sin ψ): its direction toward the head
    right = np.empty(N_SEGMENTS)
    _sincos_scaled(phase[lo:hi], intensity[lo:hi], sphi, cphi)
    # the bent fish's turns Σ_{j<i} θ_j of segments 1 … 15, summed in order, then their sines and cosines in one
    # vectorised pass (scalar libm calls, 15 a bent fish, were most of a turning tank's pose)
    n_bent = 0
    for k in range(hi - lo):
        n_bent += bent[k]
    turn = np.empty(n_bent * (N_SEGMENTS - 1))
    at = 0
    for k in range(hi - lo):
        if bent[k]:
            bend = 0.0
            for i in range(1, N_SEGMENTS):
                bend += gesture[lo + k - g0, i - 1]
                turn[at] = bend
                at += 1
    sin_turn = np.empty(turn.shape[0])
    cos_turn = np.empty(turn.shape[0])
    _sincos_scaled(turn, np.ones(turn.shape[0]), sin_turn, cos_turn)
    at = 0
    for f in range(lo, hi):
        k = f - lo
        s = species[f]
        # Eq. 1, Z_b = A(x) sin(k x − ω t) with sin(a − b) expanded, differenced between consecutive points:
        # dz = Δ(A sin kx)·cos ωt − Δ(A cos kx)·sin ωt. No loop-carried value, so this loop vectorises
        # (the sqrt and the division most of all).
        cp, sp = cphi[k], sphi[k]
        ds_row, dc_row, seg_row = dsin[s], dcos[s], seg[s]
        for i in range(N_SEGMENTS):
            dz = ds_row[i] * cp - dc_row[i] * sp
            ds = seg_row[i]
            q = ds / np.sqrt(ds * ds + dz * dz)
            # direction (cos ψ, sin ψ) toward the head, ψ positive to the left: going toward the tail the
            # lateral offset grows by dz (to the left), so sin ψ = −dz / |segment|
            along[i] = ds * q
            right[i] = -dz * q
        if bent[k]:  # rotate segment i by −Σ_{j<i} θ_j (gestures add to the wave)
            for i in range(1, N_SEGMENTS):
                if turn[at] != 0.0:
                    cb, sb = cos_turn[at], sin_turn[at]
                    a, r = along[i], right[i]
                    along[i], right[i] = a * cb + r * sb, r * cb - a * sb
                at += 1
        # the fish's frame in locals: the compiler cannot know `points` does not alias it
        px, py, pz = position[f, 0], position[f, 1], position[f, 2]
        fx, fy, fz = rotation[f, 0, 0], rotation[f, 1, 0], rotation[f, 2, 0]
        rx, ry, rz = rotation[f, 0, 2], rotation[f, 1, 2], rotation[f, 2, 2]
        b_fwd = 0.0  # body-frame point: along X_b, and along −Z_b (the fish's right)
        # the head tip swings with Eq. 1 too: Z_b(0, t) = A(0)·sin(−ω t)·I, to the left (so b_right = −Z_b(0, t))
        b_right = head[s] * sp
        points[f, 0, 0], points[f, 0, 1], points[f, 0, 2] = px + rx * b_right, py + ry * b_right, pz + rz * b_right
        for p in range(1, N_POINTS):
            b_fwd -= along[p - 1]
            b_right += right[p - 1]
            points[f, p, 0] = px + fx * b_fwd + rx * b_right
            points[f, p, 1] = py + fy * b_fwd + ry * b_right
            points[f, p, 2] = pz + fz * b_fwd + rz * b_right


def _pose_kernel(position, rotation, phase, intensity, gesture, species, dsin, dcos, seg, head, points):
    n = position.shape[0]
    for c in numba.prange((n + _CHUNK - 1) // _CHUNK):
        lo = c * _CHUNK
        hi = min(n, lo + _CHUNK)
        bent = np.empty(hi - lo, np.bool_)
        for f in range(lo, hi):
            b = False  # in a register: or-ing into bent[f − lo] itself costs a store per joint
            for j in range(N_CENTERLINE_JOINTS):
                b |= gesture[f, j] != 0.0
            bent[f - lo] = b
        _pose_chunk(lo, hi, position, rotation, phase, intensity, gesture, 0, bent, species, dsin, dcos, seg, head,
                    points)


def _yaw_kernel(species, phase, intensity, gesture, kx, sin_kx, cos_kx, amp, seg, yaw):
    n = species.shape[0]
    for c in numba.prange((n + _CHUNK - 1) // _CHUNK):
        lo = c * _CHUNK
        hi = min(n, lo + _CHUNK)
        _yaw_chunk(lo, hi, species, phase, intensity, gesture, kx, sin_kx, cos_kx, amp, seg, yaw)


def _pose_program_kernel(position, rotation, phase, intensity, species, dsin, dcos, seg, head, motion, stage, key,
                         blend, on_path, gain, start, stage_time, path_s, path_arc, stage_path, points):
    n = position.shape[0]
    # no gesture (most fish, cruising): a straight key frame, and either a straight pose at stage entry or a blend
    # that is over (start + (0 − start)·1 is exactly 0), so the entry pose need not be read at all
    keyed = np.zeros(key.shape[:2], np.bool_)
    for m in range(key.shape[0]):
        for s in range(key.shape[1]):
            for j in range(N_CENTERLINE_JOINTS):
                keyed[m, s] |= key[m, s, j] != 0.0
    for c in numba.prange((n + _CHUNK - 1) // _CHUNK):
        lo = c * _CHUNK
        hi = min(n, lo + _CHUNK)
        bent = np.empty(hi - lo, np.bool_)
        for f in range(lo, hi):
            m, s = motion[f], stage[f]
            b = keyed[m, s]
            # the blend is over once MIN_BLEND_S has passed and, where the stage blends along its path, once its
            # blend is done; here a fish on a path stage is simply assumed still blending
            if not b and (blend[m, s] > 0.0 and on_path[m, s]
                          or gesture_weight(stage_time[f], blend[m, s], stage_time[f]) < 1.0):
                for j in range(N_CENTERLINE_JOINTS):
                    b |= start[f, j] != 0.0
            bent[f - lo] = b
        # the gestures of those that have one, into a buffer that stays in L1, not an (N, 17) array
        gesture = np.empty((hi - lo, start.shape[1]))
        for f in range(lo, hi):
            if bent[f - lo]:
                gesture_kernel(motion, stage, key, blend, on_path, gain, start, stage_time, path_s, path_arc,
                               stage_path, gesture[f - lo:f - lo + 1], f)
        _pose_chunk(lo, hi, position, rotation, phase, intensity, gesture, lo, bent, species, dsin, dcos, seg, head,
                    points)


_pose_serial, _pose_parallel = serial_and_parallel(_pose_kernel, fastmath=_FAST, error_model="numpy")
_pose_program_serial, _pose_program_parallel = serial_and_parallel(_pose_program_kernel, error_model="numpy")
_yaw_serial, _yaw_parallel = serial_and_parallel(_yaw_kernel, error_model="numpy")


def pose_points(table: SpeciesTable, species, position, rotation, phase, intensity, gesture, out=None):
    """World positions of the 17 centerline points of every fish.

    species (N,) int; position (N, 3) m, the body frame's origin (the head tip swings A(0)·I·sin(ω t) to its right);
    rotation (N, 3, 3); phase (N,) rad, ω t of Eq. 1;
    intensity (N,) I(t) of Eq. 2; gesture (N, 17) joint angles, radians (only the 15 centerline ones bend).
    Returns (N, 17, 3) metres, world frame.
    """
    n = len(position)
    if out is None:
        out = np.empty((n, N_POINTS, 3))
    kernel = _pose_parallel if n >= PARALLEL_MIN_FISH else _pose_serial
    kernel(position, rotation, phase, intensity, gesture, species, *_wave_tables(table), out)
    return out


def pose_now(table: SpeciesTable, library, state, out=None):
    """`pose_points` of every fish in ``state`` (a `FishState`) with its motion's gesture now
    (`fishmotion.play.current_gesture` of ``library``, a `MotionLibrary`), in one pass that never makes the
    (N, 17) gesture array. Returns (N, 17, 3) metres, world frame, into ``out`` if given."""
    n = state.n
    if out is None:
        out = np.empty((n, N_POINTS, 3))
    kernel = _pose_program_parallel if n >= PARALLEL_MIN_FISH else _pose_program_serial
    kernel(state.position, state.rotation, state.phase, state.intensity, state.species, *_wave_tables(table),
           state.motion, state.stage, library.gesture, library.blend, library.on_path, state.gesture_gain,
           state.gesture_from, state.stage_time, state.path_s, state.path_arc, state.stage_path, out)
    return out


def _wave_tables(table: SpeciesTable):
    cached = getattr(table, "_pose_tables", None)
    if cached is None:
        ks = table.wavenumber[:, None] * table.points_m
        amp = table.amplitude_m
        cached = (np.diff(amp * np.sin(ks), axis=1), np.diff(amp * np.cos(ks), axis=1), table.segment_m,
                  np.ascontiguousarray(amp[:, 0]))
        object.__setattr__(table, "_pose_tables", cached)
    return cached


def _yaw_tables(table: SpeciesTable):
    """(k x, sin k x, cos k x (S, 17), A(x) (S, 17) m, segment lengths (S, 16) m) per species, for `_yaw_kernel`."""
    cached = getattr(table, "_yaw_tables", None)
    if cached is None:
        kx = table.wavenumber[:, None] * table.points_m  # as segment_yaw's numpy formula rounded it
        cached = (kx, np.sin(kx), np.cos(kx), table.amplitude_m, table.segment_m)
        object.__setattr__(table, "_yaw_tables", cached)
    return cached


def segment_yaw(table: SpeciesTable, species, phase, intensity, gesture):
    """(N, 16) segment directions ψ in the body frame, radians, positive to the left (body wave plus gesture).

    species (N,) int; phase (N,) rad; intensity (N,); gesture (N, 17) rad. The wave's ψ = atan2(−Δz, segment
    length) with z of Eq. 1 at the 17 points, less Σ_{j<s} θ_j; within a few ulps (~1e-15 rad) of numpy's
    sin and arctan2 of the same formula (a numba kernel: 16 libm arctangents per fish were most of a frame)."""
    n = len(species)
    yaw = np.empty((n, N_SEGMENTS))
    kernel = _yaw_parallel if n >= PARALLEL_MIN_FISH else _yaw_serial
    kernel(species, phase, intensity, gesture, *_yaw_tables(table), yaw)
    return yaw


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
