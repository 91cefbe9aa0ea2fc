"""Turns, climbs and dives: Bezier paths (Eq. 5–7), steering by arc length, key frames (Sec. V)."""

import numpy as np
import pytest

from conftest import segment_lengths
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
def test_head_tip_stays_on_its_curve(motion):
    sim_rec = run(motion, fps=100)
    on = path_stage_mask(sim_rec)
    pos = sim_rec.stack("position")[on, 0]
    from fishmotion.api import motion_setup

    path = motion_setup(motion).state.path  # the same fish, same start: the same path
    curve = bezier(path, np.linspace(0, 1, 20001))[0]
    dist = np.min(np.linalg.norm(pos[:, None] - curve[None], axis=-1), axis=1)
    assert dist.max() < 5e-5  # 0.05 mm: on the curve (sampling of the reference curve aside)


@pytest.mark.parametrize("motion", ["c-turn", "s-turn", "descend"])
def test_speed_along_curve_is_the_integrators(motion):
    """Distance travelled per step equals u·Δt (arc length), not a uniform step in the Bezier parameter."""
    rec = run(motion, fps=200)  # one step per frame
    on = path_stage_mask(rec)
    pos = rec.stack("position")[:, 0]
    speed = rec.stack("speed")[:, 0]
    both = on[1:] & on[:-1]
    travelled = np.linalg.norm(np.diff(pos, axis=0), axis=1)[both]
    np.testing.assert_allclose(travelled, speed[1:][both] * rec.info.dt, rtol=0.02)


def test_key_frames_hit_at_key_times():
    """At the end of each stage the body holds that stage's key frame (scaled by angle and side)."""
    rec = run("c-turn", fps=200, angle=120.0, side=1.0)
    lib = rec.info.library
    cid = lib.id("c-turn")
    motion = rec.stack("motion")[:, 0]
    stage = rec.stack("stage")[:, 0]
    gesture = rec.stack("gesture")[:, 0]
    for s in range(len(lib.stage_names(cid))):
        idx = np.flatnonzero((motion == cid) & (stage == s))
        last = idx[-1]
        np.testing.assert_allclose(np.degrees(gesture[last]), np.degrees(lib.gesture[cid, s]), atol=1.5)


def test_c_turn_bends_body_into_a_c():
    rec = run("c-turn", fps=100, angle=150.0, side=1.0)
    lib = rec.info.library
    names = [lib.stage_names(m)[s] for m, s in zip(rec.stack("motion")[:, 0], rec.stack("stage")[:, 0])]
    bent = np.array([n in ("bend", "tail") for n in names])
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
    "args",
    [
        ["c-turn", "--angle", "0"],
        ["c-turn", "--angle", "200"],
        ["c-turn", "--side", "up"],
        ["ascend", "--height", "-0.1"],
        ["s-turn", "--offset", "0"],
        ["l-turn", "--height", "0.1"],
    ],
)
def test_bad_turn_parameters_exit_2(tmp_path, capsys, args):
    out = tmp_path / "t.csv"
    assert main(["motion", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err
    assert not out.exists() and not list(tmp_path.iterdir())
