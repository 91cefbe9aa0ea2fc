"""Turns, climbs and dives: Bezier paths (Eq. 5–7), steering by arc length, key frames (Sec. V)."""

import numpy as np
import pytest

from engine_helpers import segment_lengths
from fishmotion import get_species, simulate_motion
from fishmotion.cli import main
from fishmotion.turns import bezier


def run(motion, fps=60, seconds=4, **kw):
    return simulate_motion(motion, seconds=seconds, fps=fps, **kw)


def path_stage_mask(rec):
    lib = rec.info.library
    return lib.on_path[rec.stack("motion")[:, 0], rec.stack("stage")[:, 0]]


@pytest.mark.parametrize("angle", [30.0, 90.0, 150.0, 180.0])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_c_turn_ends_at_commanded_heading(angle, side):
    rec = run("c-turn", angle=angle, side=side)
    assert rec.stack("motion")[-1, 0] == rec.info.library.id("cruise")  # the turn finished, cruising on
    assert rec.stack("heading_deg")[-1, 0] == pytest.approx(side * angle, abs=0.5)


def test_heading_unwrapped_even_at_one_frame_per_second():
    rec = run("c-turn", fps=1, angle=180.0, side=1.0, seconds=4)
    assert rec.stack("heading_deg")[-1, 0] == pytest.approx(180.0, abs=0.5)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_l_turn_ends_at_right_angle(side):
    rec = run("l-turn", side=side)
    assert rec.stack("heading_deg")[-1, 0] == pytest.approx(90.0 * side, abs=0.5)


@pytest.mark.parametrize("offset", [0.05, 0.2])
def test_s_turn_keeps_heading_and_offsets(offset):
    rec = run("s-turn", offset=offset, side=-1.0, seconds=5)
    pos = rec.stack("position")[-1, 0]
    assert rec.stack("heading_deg")[-1, 0] == pytest.approx(0.0, abs=0.5)
    assert pos[2] == pytest.approx(offset, abs=1e-3)  # to the right: +Z_w for a fish heading +X_w
    assert abs(rec.stack("heading_deg")[:, 0]).max() > 5  # it did swerve on the way


@pytest.mark.parametrize("motion,sign", [("ascend", 1.0), ("descend", -1.0)])
def test_climb_and_dive_end_level_at_height(motion, sign):
    rec = run(motion, height=0.15, seconds=5)
    assert rec.stack("position")[-1, 0, 1] == pytest.approx(sign * 0.15, abs=1e-3)
    pitch = rec.stack("pitch_deg")[:, 0]
    assert pitch[-1] == pytest.approx(0.0, abs=0.5)
    assert (pitch * sign).max() > 10  # it pitched toward the goal on the way


@pytest.mark.parametrize("motion", ["c-turn", "l-turn", "s-turn", "ascend"])
def test_body_frame_origin_stays_on_its_curve_and_the_head_tip_swings_about_it(motion):
    """The body frame's origin (the straight body's head tip) follows r(t); the head tip itself swings off it
    by Eq. 1 at x = 0, A(0)·I (README: the head swings slightly about the path)."""
    sim_rec = run(motion, fps=100)
    on = path_stage_mask(sim_rec)
    on[np.flatnonzero(on)[-1]] = False  # the last path frame may lie past the end, where the fish goes straight on
    assert on.sum() > 50
    pos = sim_rec.stack("position")[on, 0]
    from fishmotion.api import motion_setup

    path = motion_setup(motion).state.path  # the same fish, same start: the same path
    curve = bezier(path, np.linspace(0, 1, 20001))[0]
    dist = np.min(np.linalg.norm(pos[:, None] - curve[None], axis=-1), axis=1)
    assert dist.max() < 5e-5  # 0.05 mm: on the curve (sampling of the reference curve aside)
    from fishmotion.species import SpeciesTable

    a0 = SpeciesTable.of((get_species("rainbow-trout"),)).amplitude_m[0, 0]
    swing = np.linalg.norm(sim_rec.stack("points")[on, 0, 0] - pos, axis=1)
    reach = a0 * sim_rec.stack("intensity")[on, 0]
    assert np.all(swing <= reach + 1e-12)
    assert swing.max() > 0.9 * reach.max()  # it does swing


@pytest.mark.parametrize("motion", ["c-turn", "s-turn", "descend"])
def test_speed_along_curve_is_the_integrators(motion):
    """Distance travelled per step equals u·Δt (arc length), not a uniform step in the Bezier parameter."""
    rec = run(motion, fps=200)  # one step per frame
    on = path_stage_mask(rec)
    pos = rec.stack("position")[:, 0]
    speed = rec.stack("speed")[:, 0]
    both = on[1:] & on[:-1]
    assert both.sum() > 100  # steps along the path, one a frame
    travelled = np.linalg.norm(np.diff(pos, axis=0), axis=1)[both]
    np.testing.assert_allclose(travelled, speed[1:][both] * rec.info.dt, rtol=2e-3)


@pytest.mark.parametrize("motion,angle,reference", [("c-turn", 120.0, 120.0), ("c-turn", 60.0, 120.0),
                                                   ("c-turn", 180.0, 120.0), ("l-turn", None, 90.0),
                                                   ("s-turn", None, None)])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_key_frames_hit_at_key_times(motion, angle, reference, side):
    """At the end of each stage the body holds that stage's key frame: centerline angles × side × angle/reference,
    fins unmirrored."""
    kw = {"angle": angle} if angle else {}
    rec = run(motion, fps=200, side=side, **kw)
    lib = rec.info.library
    mid = lib.id(motion)
    stages = rec.stack("stage")[:, 0]
    on = rec.stack("motion")[:, 0] == mid
    gesture = np.degrees(rec.stack("gesture")[:, 0])
    gain = side * (angle / reference if angle else 1.0)
    for s in range(len(lib.stage_names(mid))):
        last = np.flatnonzero(on & (stages == s))[-1]
        key = np.degrees(lib.gesture[mid, s])
        key[:15] *= gain
        np.testing.assert_allclose(gesture[last], key, atol=1.5)


@pytest.mark.parametrize("motion", ["c-turn", "l-turn", "s-turn", "brake", "glide", "burst"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_every_stage_gets_its_wave_intensity(motion, seed, trout):
    """I(t) reaches each stage's level within its 0.2-beat edge, whatever the tail-beat phase at the start."""
    rec = simulate_motion(motion, seconds=4, fps=200, seed=seed)
    lib = rec.info.library
    m, s = rec.stack("motion")[:, 0], rec.stack("stage")[:, 0]
    intensity = rec.stack("intensity")[:, 0]
    level = lib.intensity[m, s]
    level = np.where(np.isnan(level), trout.burst_intensity, level)
    edge = 0.2 / trout.tail_beat_hz * trout.burst_intensity  # longest edge: 0 → burst
    change = np.flatnonzero((np.diff(m) != 0) | (np.diff(s) != 0)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(m)]])
    checked = 0
    for a, b in zip(starts, ends):
        if rec.times[b - 1] - rec.times[a] > edge + 0.01:
            assert intensity[b - 1] == pytest.approx(level[a], abs=1e-9)
            checked += 1
    assert checked >= 2


def test_new_motion_mid_turn_eases_from_the_current_pose():
    """Interrupting a bent fish with another motion (as the tank does) never flips or snaps the body."""
    from fishmotion import start_motion
    from fishmotion.api import motion_setup

    for follow, kw in (("s-turn", {"side": -1.0}), ("c-turn", {"angle": 30.0}), ("brake", {}), ("cruise", {})):
        sim = motion_setup("c-turn", angle=120.0)
        for _ in range(40):
            sim.step(1 / 200)
        before = sim.frame().gesture[0, :15].sum()
        start_motion(sim.library, sim.table, sim.state, np.ones(1, bool), sim.library.id(follow), **kw)
        sim.step(1 / 200)
        after = sim.frame().gesture[0, :15].sum()
        assert abs(np.degrees(after - before)) < 5.0, follow


@pytest.mark.parametrize("seed", [0, 3, 4])
def test_c_turn_bends_body_into_a_c(seed):
    rec = run("c-turn", fps=100, angle=150.0, side=1.0, seed=seed)
    lib = rec.info.library
    names = [lib.stage_names(m)[s] for m, s in zip(rec.stack("motion")[:, 0], rec.stack("stage")[:, 0])]
    bent = np.array([n == "bend" for n in names])  # key frame 2 (Fig. 6a): the wave stops, the body is a C
    yaw = rec.stack("yaw")[:, 0]
    bend = yaw[:, 0] - yaw[:, -1]  # head direction relative to the tail's, positive: curved toward the left
    assert np.degrees(bend[bent]).max() > 90
    # a C, not an S: at the deepest bend every joint bends the same way
    k = np.argmax(np.where(bent, bend, -np.inf))
    assert np.all(np.diff(yaw[k]) <= 1e-9)


def test_spine_length_never_changes_in_turns(trout):
    for motion in ("c-turn", "l-turn", "s-turn", "descend"):
        pts = run(motion, fps=100).stack("points")[:, 0]
        np.testing.assert_allclose(segment_lengths(pts).sum(axis=-1), trout.length_m, rtol=1e-9)


def test_flexible_eel_turns_tighter_than_trout():
    def radius(species):
        rec = run("c-turn", angle=180.0, species=species, seconds=6)
        pos = rec.stack("position")[:, 0]
        return np.ptp(pos[:, 2]) / get_species(species).length_m  # lateral extent of the turn, body lengths

    assert radius("european-eel") < radius("rainbow-trout")


@pytest.mark.parametrize(
    "args, message",
    [
        (["c-turn", "--angle", "0"], "--angle for c-turn must be between 1 and 180 degrees, got 0"),
        (["c-turn", "--angle", "200"], "--angle for c-turn must be between 1 and 180 degrees, got 200"),
        (["c-turn", "--side", "up"], "side must be left or right (or 1 or -1), got 'up'"),
        (["ascend", "--height", "-0.1"], "--height must be a distance in metres, above 0 and at most 100, got -0.1"),
        (["s-turn", "--offset", "0"], "--offset must be a distance in metres, above 0 and at most 100, got 0"),
        (["brake", "--height", "0.1"], "--height applies to ascend, descend, c-turn, l-turn and s-turn, not brake"),
        # a turn climbs or dives at most a body length (the trout's 0.105 m) as it turns
        (["l-turn", "--height", "0.2"], "--height for l-turn (climbed above 0, dived below) must be at most "
                                        "0.105 m either way (1 body length), got 0.2"),
        (["c-turn", "--height", "-0.11"], "must be at most 0.105 m either way (1 body length), got -0.11"),
        (["s-turn", "--height", "nan"], "must be at most 0.105 m either way (1 body length), got nan"),
        (["s-turn", "--offset", "1e308"], "--offset must be a distance in metres, above 0 and at most 100, got 1e+308"),
        (["ascend", "--height", "1e200"], "--height must be a distance in metres, above 0 and at most 100, got 1e+200"),
        (["c-turn", "--angle", "nan"], "--angle for c-turn must be between 1 and 180 degrees, got nan"),
    ],
)
def test_bad_turn_parameters_exit_2(tmp_path, capsys, args, message):
    out = tmp_path / "t.csv"
    assert main(["motion", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fishmotion: error: ") and message in err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_starting_motions_by_ids_is_starting_them_by_mask():
    """`start_motion_of` (fish ids in any order, one parameter per listed fish) leaves every field of the state
    exactly as `start_motion` (a mask, one parameter per fish of the state) does."""
    from dataclasses import fields

    from fishmotion import FishState, default_library, heading_rotation
    from fishmotion.play import start_motion, start_motion_of
    from fishmotion.species import SpeciesTable

    rng = np.random.default_rng(3)
    n = 40
    table = SpeciesTable.of((get_species("rainbow-trout"), get_species("goldfish")))
    lib = default_library()
    base = FishState(species=rng.integers(0, 2, n), position=rng.uniform(0, 2, (n, 3)),
                     rotation=heading_rotation(rng.uniform(-np.pi, np.pi, n)), speed=rng.uniform(0.1, 0.3, n))
    for name, extra in (("c-turn", {"angle": rng.uniform(30, 180, n)}),
                        ("s-turn", {"offset": rng.uniform(0.1, 0.3, n)}),
                        ("ascend", {"height": rng.uniform(0.1, 0.4, n)}), ("brake", {})):
        ids = rng.permutation(n)[:15]
        side = np.where(rng.random(n) < 0.5, 1.0, -1.0)
        by_mask, by_ids = base.copy(), base.copy()
        which = np.zeros(n, bool)
        which[ids] = True
        start_motion(lib, table, by_mask, which, lib.id(name), side=side, **extra)
        start_motion_of(lib, table, by_ids, ids, lib.id(name), side=side[ids], **{k: v[ids] for k, v in extra.items()})
        for f in fields(FishState):
            np.testing.assert_array_equal(getattr(by_ids, f.name), getattr(by_mask, f.name), err_msg=f"{name} {f.name}")


def test_control_points_in_the_world_are_position_plus_rotation_times_local_points():
    """`_to_world` against the same sum written in NumPy, term by term ((x·x + z·z) + y·y, the order NumPy's
    einsum took on our machine, so paths stayed bitwise what they were): equal to the bit, and to einsum itself
    within rounding."""
    from fishmotion.turns import _to_world

    rng = np.random.default_rng(2)
    k = 500
    position, rotation, local = rng.normal(size=(k, 3)), rng.normal(size=(k, 3, 3)), rng.normal(size=(k, 4, 3))
    out = np.empty((k, 4, 3))
    _to_world(position, rotation, local, out)
    r, q = rotation[:, None, :, :], local[:, :, None, :]  # (k, 1, i, j) and (k, p, 1, j)
    expected = position[:, None, :] + ((r[..., 0] * q[..., 0] + r[..., 2] * q[..., 2]) + r[..., 1] * q[..., 1])
    np.testing.assert_array_equal(out, expected)
    np.testing.assert_allclose(out, position[:, None, :] + np.einsum("kij,kpj->kpi", rotation, local), rtol=0,
                               atol=1e-14)


@pytest.mark.parametrize("samples, refine", [(65, 16), (9, 3)])
def test_arc_table_is_the_polyline_length_up_to_each_sample(samples, refine):
    """The arc table against its definition written in NumPy (the polyline through (samples − 1)·refine + 1
    points at uniform parameter, summed in order): equal to the bit."""
    from fishmotion.turns import arc_table

    paths = np.random.default_rng(3).normal(size=(40, 4, 3))
    fine = (samples - 1) * refine
    t = (np.arange(fine + 1) / fine)[None, :, None]
    u = 1.0 - t
    p = paths[:, None]
    points = u * u * u * p[..., 0, :] + 3.0 * u * u * t * p[..., 1, :] + 3.0 * u * t * t * p[..., 2, :] + \
        t * t * t * p[..., 3, :]
    d = np.diff(points, axis=1)
    total = np.cumsum(np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + d[..., 2] ** 2), axis=1)
    expected = np.concatenate([np.zeros((len(paths), 1)), total[:, refine - 1::refine]], axis=1)
    np.testing.assert_array_equal(arc_table(paths, samples, refine), expected)


@pytest.mark.parametrize("motion,sign", [("ascend", 1.0), ("descend", -1.0)])
@pytest.mark.parametrize("sharp", [False, True])
def test_a_sharp_climb_or_dive_runs_four_thirds_of_its_height(motion, sign, sharp):
    """A climb (dive) of h runs 3 L + 2 h forward, 23° at its steepest for h = 2 L; a sharp one runs 4/3 h, 48°
    (the tank's way up out of a pocket shorter than a body length or two)."""
    from fishmotion.species import SpeciesTable
    from fishmotion.turns import plan_paths

    table = SpeciesTable.of((get_species("rainbow-trout"),))
    L = float(table.length_m[0])
    h = 1.5 * L
    path = plan_paths(table, [0], np.zeros((1, 3)), np.eye(3)[None], motion, [1.0], height_m=[h], sharp=sharp)
    points = bezier(path, np.linspace(0.0, 1.0, 2001))[0]
    reach = 4.0 / 3.0 * h if sharp else 3.0 * L + 2.0 * h
    assert points[-1] == pytest.approx([reach, sign * h, 0.0], abs=1e-9)
    assert np.all(np.diff(points[:, 0]) > 0)  # always forward
    slope = np.degrees(np.arctan(np.abs(np.diff(points[:, 1]) / np.diff(points[:, 0]))).max())
    assert slope == pytest.approx(np.degrees(np.arctan(1.5 * h / reach)), abs=0.1)  # at t = 1/2: 3/2 h per reach


def _bezier_tangent(p, t):
    """Unit tangent (T, 3) of the cubic Bezier with control points p (4, 3) at t (T,): Eq. 5 differentiated."""
    t = t[:, None]
    d = 3 * (1 - t) ** 2 * (p[1] - p[0]) + 6 * (1 - t) * t * (p[2] - p[1]) + 3 * t**2 * (p[3] - p[2])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("motion", ["c-turn", "l-turn", "s-turn", "ascend", "descend"])
def test_forward_axis_is_the_path_tangent_on_the_path(motion):
    """Eq. 7: on the path X_b stays parallel to the curve's tangent T(t) where the body frame's origin lies."""
    from fishmotion.api import motion_setup

    rec = run(motion, fps=100)
    on = path_stage_mask(rec)
    on[np.flatnonzero(on)[-1]] = False  # the last path frame may lie past the end
    assert on.sum() > 50
    pos, forward = rec.stack("position")[on, 0], rec.stack("rotation")[on, 0][:, :, 0]
    path = motion_setup(motion).state.path[0]
    t = np.linspace(0.0, 1.0, 20001)
    nearest = np.argmin(np.linalg.norm(pos[:, None] - bezier(path[None], t)[0][None], axis=-1), axis=1)
    cos = np.einsum("ij,ij->i", _bezier_tangent(path, t[nearest]), forward)
    assert np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max() < 0.05  # t sampled every 5e-5


def _edges(motion, **kw):
    """The three edges (3, 3) and P3 of a trout's control polygon at the origin heading +X_w, upright."""
    from fishmotion.species import SpeciesTable
    from fishmotion.turns import plan_paths

    table = SpeciesTable.of((get_species("rainbow-trout"),))
    p = plan_paths(table, [0], np.zeros((1, 3)), np.eye(3)[None], motion, [kw.pop("side", 1.0)], **kw)[0]
    return np.diff(p, axis=0), p[3], float(table.length_m[0])


def _heading_deg(v):
    """Heading of v about +Y_w from +X_w, left (toward −Z_w) positive."""
    return np.degrees(np.arctan2(-v[2], v[0]))


@pytest.mark.parametrize("angle,side", [(60.0, 1.0), (120.0, -1.0), (170.0, 1.0)])
def test_c_turn_polygon_has_a_short_first_edge_a_long_last_one_and_turns_between_them(angle, side):
    """Fig. 7a: |P0P1| short, |P2P3| long; the heading turns by the angle between the first and third edges."""
    e, _, _ = _edges("c-turn", angle_deg=[angle], side=side)
    length = np.linalg.norm(e, axis=1)
    assert length[0] < length[2]
    assert _heading_deg(e[0]) == pytest.approx(0.0, abs=1e-9)
    assert _heading_deg(e[2]) == pytest.approx(side * angle, abs=1e-9)
    assert np.allclose(e[:, 1], 0.0)  # a turn in the horizontal plane


@pytest.mark.parametrize("sharp", [False, True])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_l_turn_polygon_has_p1_p2_p3_collinear_along_the_new_heading(sharp, side):
    """Fig. 7b: P1, P2, P3 on one line at 90° from the first edge (P1 = P2 when sharp)."""
    e, _, _ = _edges("l-turn", angle_deg=[90.0], side=side, sharp=sharp)
    assert _heading_deg(e[0]) == pytest.approx(0.0, abs=1e-9)
    assert _heading_deg(e[2]) == pytest.approx(90.0 * side, abs=1e-9)
    assert np.linalg.norm(np.cross(e[1], e[2])) == pytest.approx(0.0, abs=1e-12)  # collinear
    assert (np.linalg.norm(e[1]) == 0.0) == sharp


@pytest.mark.parametrize("motion,axis,sign", [("s-turn", 2, -1.0), ("ascend", 1, 1.0), ("descend", 1, -1.0)])
def test_s_and_pitch_polygons_are_n_shaped_with_first_and_last_edges_the_old_way(motion, axis, sign):
    """Fig. 7c and Fig. 9: the first and last edges point along the old heading, the middle one crosses over by
    the offset (to the left, −Z_w, for an S-turn to the left) or the height; P3 lies that far across."""
    h = 0.07
    e, p3, L = _edges(motion, **({"offset_m": [h]} if motion == "s-turn" else {"height_m": [h]}))
    for edge in (e[0], e[2]):
        assert np.linalg.norm(np.cross(edge, [1.0, 0.0, 0.0])) == pytest.approx(0.0, abs=1e-12)
        assert edge[0] > 0
    assert e[1][axis] == pytest.approx(sign * h, abs=1e-12)
    assert p3 == pytest.approx(np.eye(3)[axis] * sign * h + [3 * L + 2 * h, 0.0, 0.0], abs=1e-12)


def test_brake_plays_its_key_frames_straight_then_bent_with_the_fins_spread():
    """Sec. IV.3, Fig. 5: the wave stops with the body straight, then the body bends and the pectoral fins spread
    (brake.toml's "bend"), then the fish comes to rest in its "stopped" gesture and keeps it."""
    rec = run("brake", fps=200, seconds=4)
    lib = rec.info.library
    mid = lib.id("brake")
    names = lib.stage_names(mid)
    stages = rec.stack("stage")[:, 0]
    on = rec.stack("motion")[:, 0] == mid
    gesture = np.degrees(rec.stack("gesture")[:, 0])
    key = {name: np.degrees(lib.gesture[mid, names.index(name)]) for name in ("prepare", "bend", "stop")}
    assert np.all(key["prepare"] == 0.0) and key["bend"][15:].min() >= 60 and key["stop"][15:].min() >= 60
    for name in ("prepare", "bend", "stop"):
        last = np.flatnonzero(on & (stages == names.index(name)))[-1]
        np.testing.assert_allclose(gesture[last], key[name], atol=1.5, err_msg=name)
    rest = np.flatnonzero(on & (stages == names.index("rest")))
    assert len(rest) > 50 and rec.stack("speed")[rest, 0].max() == 0.0
    np.testing.assert_allclose(gesture[rest], np.broadcast_to(key["stop"], (len(rest), 17)), atol=1.5)


@pytest.mark.parametrize("motion,kw", [("c-turn", {"angle_deg": [120.0]}), ("l-turn", {"angle_deg": [90.0]}),
                                       ("s-turn", {"offset_m": [0.1]})])
@pytest.mark.parametrize("height", [0.06, -0.04])
def test_a_climbing_or_diving_turn_is_the_level_turn_with_p2_and_p3_raised(motion, kw, height):
    """A turn's height lifts P2 and P3 alone: the path leaves and ends level (first and last edges horizontal) and
    its plan view, so the heading it ends at, is the level turn's."""
    level, _, _ = _edges(motion, **kw)
    e, p3, _ = _edges(motion, height_m=[height], **kw)
    flat = _edges(motion, height_m=[0.0], **kw)[0]
    assert np.array_equal(flat, level)  # no height is the level turn, to the bit
    assert e[0][1] == 0.0 and e[2][1] == pytest.approx(0.0, abs=1e-15)  # level at both ends
    assert e[1][1] == pytest.approx(height, abs=1e-15)  # the rise lies in the middle edge
    assert np.allclose(e[:, [0, 2]], level[:, [0, 2]], atol=1e-15)
    assert p3[1] == pytest.approx(height, abs=1e-15)


@pytest.mark.parametrize("motion,angle", [("c-turn", 120.0), ("l-turn", 90.0), ("s-turn", None)])
@pytest.mark.parametrize("height", [0.05, -0.05])
def test_a_turn_given_a_height_climbs_or_dives_it_and_ends_level_at_the_level_turns_heading(motion, angle, height):
    kw = {} if angle is None else {"angle": angle}
    rec = run(motion, height=height, seconds=5, **kw)
    level = run(motion, seconds=5, **kw)
    y = rec.stack("position")[:, 0, 1]
    assert y[-1] == pytest.approx(height, abs=1e-3)  # the path's end height, swum on level
    pitch = rec.stack("pitch_deg")[:, 0]
    assert pitch[-1] == pytest.approx(0.0, abs=0.5)
    assert (np.sign(height) * pitch).max() > 3  # pitched toward it on the way
    assert rec.stack("heading_deg")[-1, 0] == pytest.approx(level.stack("heading_deg")[-1, 0], abs=0.5)
