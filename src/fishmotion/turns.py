"""Trajectories of turns, climbs and dives: cubic Bezier paths (Eq. 5–7) shaped as in Fig. 7, for many fish.

Control points are built in each fish's body frame at the start of the motion (P0 at the body frame's origin, X_b
forward) from the motion's parameters and the species' flexibility, then mapped to the world:

- C-turn (Fig. 7a): short first edge, long third edge; the heading changes by the angle between the first and the
  third edge; the middle edge, laid at half the turning angle, sets the curvature (a chord 2R·sin(θ/2) of the
  species' turn radius R plus 0.1 L, so a flexible eel turns tighter than a trout; the curve's tightest radius is
  not R itself: README, Turn paths).
- L-turn (Fig. 7b): P1, P2, P3 collinear along the new heading; sharp when P1 = P2, smooth when |P1P2| ≈ |P0P1|.
- S-turn (Fig. 7c): an N-shaped polygon whose first and last edges point the old way: the fish ends offset
  sideways with its heading unchanged. Ascend and descend (Fig. 9) are the same shape in the vertical plane;
  a sharp one runs 4/3 of its height forward (48° at its steepest) instead of 3 L + 2 h (our addition: the tank's
  way out of a pocket shorter than that).
- A turn may climb or dive as it turns (our addition: the paper treats climbs as motions of their own): P2 and P3
  are raised by the height, so the path leaves and ends level, and the heading changes as it would on the level.

The body frame's origin (the head tip of the straight body) follows the curve by arc length (see
`fishmotion.propel`); `arc_table` gives the arc length at uniform Bezier parameter for that inversion.
"""

from __future__ import annotations

from functools import cache

import numba
import numpy as np

from .errors import FishmotionError, option
from .kernels import serial_and_parallel
from .species import SpeciesTable
from .state import ARC_SAMPLES

PARALLEL_ARC_PATHS = 64  # paths from which arc tables are made on every core

TURN_MOTIONS = ("c-turn", "l-turn", "s-turn")
PATH_MOTIONS = (*TURN_MOTIONS, "ascend", "descend")
DEFAULT_ANGLE_DEG = {"c-turn": 120.0, "l-turn": 90.0}
L_TURN_RANGE_DEG = (45.0, 120.0)  # an L-turn's angles (a C-turn's go from 1° to its species' max_turn_deg)
STEEP_REACH = 4.0 / 3.0  # a sharp climb's forward run per metre climbed: its slope at the middle is 1.5·h/reach
MAX_OFFSET_M = 100.0  # sideways offset of an S-turn, or height of a climb or dive
# The most a turn climbs or dives, in body lengths: rising one length, a trout's 120° C-turn pitches to 49°, an eel's
# 180° to 73° (README, Turn paths)
MAX_TURN_RISE_LENGTHS = 1.0


def _rotate_about_up(v, angle):
    """Rotate body-frame vectors (K, 3) (forward, up, right) about up by ``angle`` (K,) rad, left positive."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[:, 0] + s * v[:, 2], v[:, 1], -s * v[:, 0] + c * v[:, 2]], axis=-1)


def body_polygon(motion: str, length, turn_radius, side, angle_deg=None, offset_m=None, height_m=None, sharp=False):
    """Control points (K, 4, 3) in the body frame (forward, up, right), metres, P0 at the origin.

    length, turn_radius (K,) m; side (K,) +1 left / −1 right; angle_deg (K,) for c- and l-turns; offset_m (K,)
    sideways offset of an s-turn (default one body length); height_m (K,) of an ascend or descend (default one
    body length; its sign is the motion's), or of a turn: climbed (+) or dived (−) as it turns (default none);
    sharp: an L-turn with P1 = P2, a climb or dive of STEEP_REACH·h forward.
    """
    k = len(length)
    fwd = np.tile([1.0, 0.0, 0.0], (k, 1))
    left = np.tile([0.0, 0.0, -1.0], (k, 1))
    up = np.tile([0.0, 1.0, 0.0], (k, 1))
    L = length[:, None]
    p = np.zeros((k, 4, 3))
    if motion in ("c-turn", "l-turn"):
        theta = np.radians(np.broadcast_to(DEFAULT_ANGLE_DEG[motion] if angle_deg is None else angle_deg, (k,)))
        theta = theta * side
        new = _rotate_about_up(fwd, theta)
        if motion == "c-turn":
            mid = _rotate_about_up(fwd, theta / 2)
            chord = 2.0 * turn_radius * np.abs(np.sin(theta / 2)) + 0.1 * length
            p[:, 1] = 0.3 * L * fwd
            p[:, 2] = p[:, 1] + chord[:, None] * mid
            p[:, 3] = p[:, 2] + 1.5 * L * new
        else:
            p[:, 1] = 1.0 * L * fwd
            p[:, 2] = p[:, 1] + (0.0 if sharp else 1.0) * L * new
            p[:, 3] = p[:, 2] + 1.0 * L * new
    elif motion in ("s-turn", "ascend", "descend"):
        if motion == "s-turn":
            h = np.broadcast_to(length if offset_m is None else offset_m, (k,))
            across = left * side[:, None]
        else:
            h = np.broadcast_to(length if height_m is None else height_m, (k,))
            across = up * (1.0 if motion == "ascend" else -1.0)
        h = np.abs(h)[:, None]
        # forward extent: gentler for larger offsets; a sharp climb or dive runs STEEP_REACH·h (48° at its middle)
        reach = STEEP_REACH * h if sharp and motion != "s-turn" else 3.0 * L + 2.0 * h
        p[:, 1] = reach / 3 * fwd
        p[:, 2] = 2 * reach / 3 * fwd + h * across
        p[:, 3] = reach * fwd + h * across
    else:
        raise FishmotionError(f"motion {motion!r} has no path; path motions: {', '.join(PATH_MOTIONS)}")
    if motion in TURN_MOTIONS and height_m is not None:  # a climbing or diving turn: level at both ends
        rise = np.broadcast_to(np.asarray(height_m, float), (k,))[:, None] * up
        p[:, 2] += rise
        p[:, 3] += rise
    return p


def plan_paths(table: SpeciesTable, species, position, rotation, motion: str, side, angle_deg=None, offset_m=None,
               height_m=None, sharp=False):
    """World control points (K, 4, 3) of ``motion`` for fish at ``position`` (K, 3) with body frames ``rotation``
    (K, 3, 3). Parameters as in `body_polygon`; None takes the default."""
    species = np.asarray(species)
    k = len(species)
    side = np.broadcast_to(np.asarray(side, float), (k,))
    length = table.length_m[species]
    radius = np.array([s.turn_radius for s in table.species])[species] * length
    local = body_polygon(motion, length, radius, side, angle_deg, offset_m, height_m, sharp)
    out = np.empty_like(local)
    _to_world(np.asarray(position, float), np.asarray(rotation, float), local, out)
    return out


@numba.njit(cache=True)
def _to_world(position, rotation, local, out):
    """out[k, p] = position[k] + rotation[k] · local[k, p], for the (K, 4, 3) control points of K fish: NumPy's
    einsum of the same took ~5 ms for the ~12k candidate paths of a 10k tank's decision pass. Summed as that einsum
    sums (x·x + z·z) + y·y here, so paths are what they were to the bit."""
    for k in range(local.shape[0]):
        for p in range(local.shape[1]):
            for i in range(3):
                xz = rotation[k, i, 0] * local[k, p, 0] + rotation[k, i, 2] * local[k, p, 2]
                out[k, p, i] = position[k, i] + (xz + rotation[k, i, 1] * local[k, p, 1])


def bezier(paths, t):
    """Points (K, T, 3) of cubic Beziers ``paths`` (K, 4, 3) at parameters ``t`` (T,) (Eq. 5–6)."""
    t = np.asarray(t)[None, :, None]
    u = 1.0 - t
    p = paths[:, None]
    return u**3 * p[..., 0, :] + 3 * u**2 * t * p[..., 1, :] + 3 * u * t**2 * p[..., 2, :] + t**3 * p[..., 3, :]


def bezier_tangent(paths, t):
    """Tangents T(t) (K, T, 3) of Eq. 7: Σ Q_i B_i,2(t) with Q_i = 3 (P_{i+1} − P_i)."""
    t = np.asarray(t)[None, :, None]
    u = 1.0 - t
    q = 3.0 * np.diff(paths, axis=1)[:, None]
    return u**2 * q[..., 0, :] + 2 * u * t * q[..., 1, :] + t**2 * q[..., 2, :]


def arc_table(paths, samples: int = ARC_SAMPLES, refine: int = 16):
    """(K, samples) arc length at uniform Bezier parameter, metres (first 0, last the path length): the length
    of the polyline through (samples − 1)·refine + 1 points at uniform parameter, up to each sample."""
    paths = np.ascontiguousarray(paths, dtype=float)
    out = np.empty((len(paths), samples))
    # ~13 µs a path: a tank starting motions for thousands of fish at once takes both cores
    (_arc_tables_parallel if len(paths) >= PARALLEL_ARC_PATHS else _arc_tables_serial)(
        paths, _bernstein((samples - 1) * refine), refine, out)
    return out


@cache
def _bernstein(fine: int) -> np.ndarray:
    """(fine + 1, 4) cubic Bernstein weights at t = i / fine, the same for every path (made once, not per point)."""
    t = np.arange(fine + 1) / fine
    u = 1.0 - t
    weights = np.stack([u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t], axis=1)
    weights.flags.writeable = False
    return weights


def _arc_tables(paths, weights, refine, out):
    fine = weights.shape[0] - 1
    for k in numba.prange(paths.shape[0]):
        p = paths[k]
        x0, y0, z0 = p[0, 0], p[0, 1], p[0, 2]
        total = 0.0
        out[k, 0] = 0.0
        for i in range(1, fine + 1):
            b0, b1, b2, b3 = weights[i, 0], weights[i, 1], weights[i, 2], weights[i, 3]
            x = b0 * p[0, 0] + b1 * p[1, 0] + b2 * p[2, 0] + b3 * p[3, 0]
            y = b0 * p[0, 1] + b1 * p[1, 1] + b2 * p[2, 1] + b3 * p[3, 1]
            z = b0 * p[0, 2] + b1 * p[1, 2] + b2 * p[2, 2] + b3 * p[3, 2]
            total += np.sqrt((x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2)
            x0, y0, z0 = x, y, z
            if i % refine == 0:
                out[k, i // refine] = total


_arc_tables_serial, _arc_tables_parallel = serial_and_parallel(_arc_tables)


def check_params(motion: str, max_turn_deg: float, angle_deg=None, offset_m=None, height_m=None,
                 length_m=None) -> None:
    """FishmotionError (one line) for parameters a motion cannot take; length_m: the body length, which bounds the
    height a turn climbs or dives (MAX_TURN_RISE_LENGTHS; unbounded where None)."""
    if angle_deg is not None:
        if motion not in ("c-turn", "l-turn"):
            raise FishmotionError(f"{option('angle')} applies to c-turn and l-turn, not {motion}")
        a = np.asarray(angle_deg, float)
        low, limit = (1.0, max_turn_deg) if motion == "c-turn" else L_TURN_RANGE_DEG
        if not np.all(np.isfinite(a)) or np.any(a < low) or np.any(a > limit):
            raise FishmotionError(
                f"{option('angle')} for {motion} must be between {low:g} and {limit:g} degrees, got {angle_deg}")
    if offset_m is not None:
        if motion != "s-turn":
            raise FishmotionError(f"{option('offset')} applies to s-turn, not {motion}")
        o = np.asarray(offset_m, float)
        if not np.all(np.isfinite(o)) or np.any(o <= 0) or np.any(o > MAX_OFFSET_M):
            raise FishmotionError(f"{option('offset')} must be a distance in metres, above 0 and at most "
                                  f"{MAX_OFFSET_M:g}, got {offset_m}")
    if height_m is not None and motion in TURN_MOTIONS:
        h = np.asarray(height_m, float)
        limit = MAX_OFFSET_M if length_m is None else min(MAX_TURN_RISE_LENGTHS * length_m, MAX_OFFSET_M)
        of_body = "" if length_m is None else f" ({MAX_TURN_RISE_LENGTHS:g} body length)"
        if not np.all(np.isfinite(h)) or np.any(np.abs(h) > limit):
            raise FishmotionError(f"{option('height')} for {motion} (climbed above 0, dived below) must be at "
                                  f"most {limit:g} m either way{of_body}, got {height_m}")
    elif height_m is not None:
        if motion not in ("ascend", "descend"):
            raise FishmotionError(f"{option('height')} applies to ascend, descend, {', '.join(TURN_MOTIONS[:-1])} "
                                  f"and {TURN_MOTIONS[-1]}, not {motion}")
        h = np.asarray(height_m, float)
        if not np.all(np.isfinite(h)) or np.any(h <= 0) or np.any(h > MAX_OFFSET_M):
            raise FishmotionError(f"{option('height')} must be a distance in metres, above 0 and at most "
                                  f"{MAX_OFFSET_M:g}, got {height_m}")
