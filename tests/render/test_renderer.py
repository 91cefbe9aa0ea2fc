"""The renderer draws each fish where the recording puts it, from every camera, and the scene around it."""

import numpy as np
import pytest

from fishmotion.render import Camera, Renderer, camera_rig
from fishmotion.render.renderer import simplified

W, H = 320, 180


def changed(with_fish, without, pts, radius=2, threshold=12):
    """For each projected point (M, 2), whether any pixel within ``radius`` differs by more than ``threshold``."""
    diff = np.abs(with_fish.astype(int) - without.astype(int)).max(axis=-1)
    out = []
    for x, y in np.round(pts).astype(int):  # a handful of test points
        patch = diff[max(y - radius, 0): y + radius + 1, max(x - radius, 0): x + radius + 1]
        out.append(patch.size > 0 and patch.max() > threshold)
    return np.array(out)


@pytest.mark.parametrize("camera", ["front", "top", "orbit"])
def test_each_fish_is_drawn_where_the_recording_puts_it(school, camera):
    frame = school.frames[-1]
    r = Renderer(school.info, W, H, camera=camera, samples=0)
    try:
        img = r.render(frame).copy()
        empty = r.render(frame, fish=False).copy()
        cam = r.camera
    finally:
        r.release()
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    body = frame.points[:, [3, 6, 9]]  # behind the head, mid-body, in front of the tail: where the body is thick
    px = cam.project(body, W, H)  # (6, 3, 2)
    inside = (px[..., 0] > 2) & (px[..., 0] < W - 3) & (px[..., 1] > 2) & (px[..., 1] < H - 3)
    assert inside.all()
    hits = changed(img, empty, px.reshape(-1, 2)).reshape(px.shape[:2])
    assert hits.any(axis=1).all(), f"fish not found at their projected bodies: {hits}"
    assert hits.mean() > 0.6
    # and nowhere else much: the fish cover a small part of the picture
    diff = np.abs(img.astype(int) - empty.astype(int)).max(axis=-1) > 12
    assert 0.001 < diff.mean() < 0.2
    # a point well away from every fish is untouched
    far = np.array([[W * 0.02, H * 0.98]])
    assert not changed(img, empty, far)[0]


def test_open_water_motion_frames_the_fish():
    import fishmotion

    rec = fishmotion.simulate_motion("c-turn", seconds=1.0, fps=10)
    r = Renderer(rec.info, W, H, camera="front", samples=0)
    try:
        for frame in (rec.frames[0], rec.frames[-1]):  # the camera follows the fish along its path
            img = r.render(frame).copy()
            empty = r.render(frame, fish=False).copy()
            px = r.camera.project(frame.points[:, [4, 8]], W, H).reshape(-1, 2)
            assert changed(img, empty, px).all()
    finally:
        r.release()


def test_msaa_smooths_edges_but_keeps_the_picture(school):
    frame = school.frames[0]
    plain = Renderer(school.info, W, H, samples=0)
    msaa = Renderer(school.info, W, H, samples=4)
    try:
        a, b = plain.render(frame).astype(int), msaa.render(frame).astype(int)
    finally:
        plain.release()
        msaa.release()
    assert msaa.samples == 4
    assert np.abs(a - b).mean() < 4  # the same scene
    assert (np.abs(a - b).max(axis=-1) > 0).mean() > 0.001  # with edges blended


def test_detail_levels_keep_a_valid_mesh(trout):
    from fishmotion import mesh

    full = mesh.fish_mesh(trout)
    coarse = simplified(full, trout.length_m / 12)
    assert 0 < len(coarse["indices"]) < len(full.indices) / 4
    assert coarse["indices"].max() < len(coarse["positions"])
    # the coarse fish spans the same length as the full one, within one cell
    span = np.ptp(coarse["positions"][:, 0]), np.ptp(full.positions[:, 0])
    assert span[0] == pytest.approx(span[1], abs=trout.length_m / 12)


def test_camera_projects_its_target_to_the_centre():
    cam = Camera((1.0, 2.0, 3.0), (0.2, 0.1, -0.4))
    assert cam.project(np.array([0.2, 0.1, -0.4]), W, H) == pytest.approx([W / 2, H / 2], abs=1e-6)
    # a point right of the view direction lands right of centre; above lands above (smaller row)
    fwd = np.array(cam.target) - np.array(cam.eye)
    right = np.cross(fwd, [0, 1, 0])
    x, y = cam.project(np.array(cam.target) + 0.1 * right / np.linalg.norm(right) + [0, 0.1, 0], W, H)
    assert x > W / 2 and y < H / 2


def test_unknown_camera_is_one_clear_error(school):
    from fishmotion import FishmotionError

    with pytest.raises(FishmotionError, match="unknown camera"):
        camera_rig("side", school.info)
    with pytest.raises(FishmotionError, match="only 6 fish"):
        camera_rig("follow:9", school.info)


def test_follow_camera_keeps_its_fish_in_the_middle(school):
    r = Renderer(school.info, W, H, camera="follow:2", samples=0)
    try:
        for frame in school.frames:
            img = r.render(frame).copy()
            empty = r.render(frame, fish=False).copy()
            mid = r.camera.project(frame.points[2, 8], W, H)
            assert abs(mid[0] - W / 2) < W * 0.2 and abs(mid[1] - H / 2) < H * 0.25
            assert changed(img, empty, mid[None])[0]
    finally:
        r.release()
