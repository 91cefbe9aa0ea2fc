"""The renderer draws each fish where the recording puts it, from every camera, and the scene around it."""

import numpy as np
import pytest

from fishmotion.render import Camera, Renderer, camera_rig
from fishmotion.render.renderer import caustic_rects, simplified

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


def test_orbit_without_a_tank_goes_round_the_fish():
    """For a motion (no tank) orbit was the front view; it goes round the fish once every TURNTABLE_S, at the
    front view's distance, looking at them."""
    import dataclasses

    from fishmotion import simulate_motion
    from fishmotion.render.camera import TURNTABLE_S

    rec = simulate_motion("cruise", seconds=0.1, fps=10)
    frame = rec.frames[0]
    front, orbit = camera_rig("front", rec.info), camera_rig("orbit", rec.info)
    a, b = front(frame), orbit(frame)
    assert np.allclose(a.eye, b.eye) and np.allclose(a.target, b.target)  # at t = 0 they agree
    quarter = orbit(dataclasses.replace(frame, time=frame.time + TURNTABLE_S / 4))
    off_front, off_quarter = np.subtract(a.eye, a.target), np.subtract(quarter.eye, quarter.target)
    assert np.linalg.norm(off_quarter) == pytest.approx(np.linalg.norm(off_front), rel=1e-3)
    u, v = off_front[[0, 2]], off_quarter[[0, 2]]  # seen from above
    assert abs(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v)) < 0.05  # a quarter turn round the vertical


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


def test_lod_levels_pick_the_fine_mesh_near_and_the_coarse_far():
    from fishmotion.render.renderer import LOD_DIVISIONS, lod_levels

    # a fish 200 px long needs cells under 1.5 px: only the full mesh; 1 px long: the coarsest will do
    levels = lod_levels(np.array([200.0, 30.0, 10.0, 1.0]), LOD_DIVISIONS, 1.5)
    assert levels[0] == 0 and levels[-1] == len(LOD_DIVISIONS) - 1
    assert np.all(np.diff(levels) >= 0)  # smaller on screen, never finer
    assert LOD_DIVISIONS[levels[1]] >= 30 / 1.5 or LOD_DIVISIONS[levels[1]] == 0


def test_bins_give_near_fish_finer_meshes_and_drop_fish_out_of_view(school):
    frame = school.frames[-1]
    r = Renderer(school.info, W, H, camera="front", samples=0)
    try:
        r.triangle_budget = 10**9  # detail by distance alone
        cam = r.rig(frame)
        rows, counts = r.bins(frame, cam, W / H)
        assert counts.sum() == len(rows) == school.info.n_fish  # all six in view
        depth = (frame.points[:, 8] - np.asarray(cam.eye)) @ (np.subtract(cam.target, cam.eye))
        near, far = np.argmin(depth), np.argmax(depth)
        assert r.fish_level[near] <= r.fish_level[far]
        # the same school seen from twice as far: every fish as coarse or coarser
        eye = np.asarray(cam.target) + 2.5 * (np.asarray(cam.eye) - np.asarray(cam.target))
        r.bins(frame, Camera(tuple(eye), cam.target, fov_deg=cam.fov_deg), W / H)
        far_levels = r.fish_level.copy()
        r.bins(frame, cam, W / H)
        assert np.all(far_levels >= r.fish_level) and np.any(far_levels > r.fish_level)
        # rows are sorted by (species, level): each draw is one contiguous range
        key = r.row_slot[rows] * len(r.divisions) + r.fish_level[r.order[rows]]
        assert np.all(np.diff(key) >= 0)
        # a camera looking away from the tank sees no fish, and none is drawn
        away = Camera(cam.eye, tuple(2 * np.asarray(cam.eye) - np.asarray(cam.target)), fov_deg=cam.fov_deg)
        rows, counts = r.bins(frame, away, W / H)
        assert len(rows) == 0 and np.all(r.fish_level == -1)
        # a tight budget pushes every fish to coarser levels
        r.triangle_budget = 1
        r.bins(frame, cam, W / H)
        assert np.all(r.fish_level == len(r.divisions) - 1)
    finally:
        r.release()


def test_budget_limited_crowd_still_finds_every_fish(school):
    frame = school.frames[-1]
    r = Renderer(school.info, W, H, camera="front", samples=0)
    try:
        r.triangle_budget = 1  # every fish at the coarsest level
        img = r.render(frame).copy()
        empty = r.render(frame, fish=False).copy()
        px = r.camera.project(frame.points[:, [4, 6, 8]], W, H)
        assert changed(img, empty, px.reshape(-1, 2)).reshape(px.shape[:2]).any(axis=1).all()
    finally:
        r.release()


def test_culled_full_mesh_matches_two_sided_drawing(school):
    from fishmotion import mesh
    from fishmotion.render.renderer import solid_parts

    trout = school.info.table.species[0]
    m = solid_parts(mesh.fish_mesh(trout))
    assert 0.7 < m["solid"].mean() < 1.0  # the body and eyes are closed; the fins are open sheets
    assert np.all(np.diff(m["solid"].astype(int)) <= 0)  # solid triangles first
    frame = school.frames[-1]
    r = Renderer(school.info, W, H, camera="front", samples=0, detail="full")
    try:
        culled = r.render(frame).astype(int)
        r.levels = [[(vao, 0, n_all) for vao, _, n_all in level] for level in r.levels]  # nothing culled
        both = r.render(frame).astype(int)
    finally:
        r.release()
    # back faces of a closed, outward body are never seen, but through a sliver at a silhouette a pixel or two
    # (one pixel of 57,600 in the last frame here, once the head swung with Eq. 1)
    assert (np.abs(culled - both).max(axis=-1) > 2).sum() <= 3


def test_caustics_move_under_a_still_camera(school):
    import dataclasses

    frame = school.frames[-1]
    r = Renderer(school.info, W, H, camera="front", samples=0, caustic_fps=10)
    try:
        a = r.render(frame, fish=False).astype(int)
        same_tick = r.render(dataclasses.replace(frame, time=frame.time + 0.01), fish=False).astype(int)
        later = r.render(dataclasses.replace(frame, time=frame.time + 0.5), fish=False).astype(int)
        rects = r.caustic_rects
    finally:
        r.release()
    assert np.array_equal(a, same_tick)  # 10 times a second: within one tick nothing moves
    moved = np.abs(later - a).max(axis=-1) > 3
    assert moved.mean() > 0.01  # the light on the sea bed moved
    covered = np.zeros((H, W), bool)
    for x, y, w, h in rects:  # OpenGL's bottom-up rows; the read-back is top row first
        covered[H - (y + h): H - y, x: x + w] = True
    assert not (moved & ~covered).any()  # only where caustics fall
    assert covered.mean() < 0.7


def test_split_scene_plus_caustic_pass_matches_the_scene_drawn_whole(school):
    """The cached scene without caustics plus the caustic pass is the picture the one-pass scene shader draws."""
    import dataclasses
    import math

    frame = school.frames[-1]
    still = Renderer(school.info, W, H, camera="front", samples=0, caustic_fps=math.inf)
    whole = Renderer(school.info, W, H, camera="front", samples=0, static_refresh=1e-6)  # redrawn every frame
    try:
        a = still.render(frame, fish=False).astype(int)
        whole.render(dataclasses.replace(frame, time=frame.time - 0.1), fish=False)  # the first redraw is split
        b = whole.render(frame, fish=False).astype(int)  # the scene changed twice running: one pass
    finally:
        still.release()
        whole.release()
    diff = np.abs(a - b).max(axis=-1)
    # the colour is rounded to 8 bits before the caustics are added, and their weight is 8 bits too
    assert diff.mean() < 0.5 and np.percentile(diff, 99) <= 2 and diff.max() <= 12


def bt709_yuv420(rgb):
    """Reference yuv420p (BT.709, limited range) of an (H, W, 3) uint8 image: each chroma sample from the mean
    of its 2x2 pixels. (3H/2, W) float, unrounded."""
    f = rgb.astype(float) / 255
    h, w = f.shape[:2]
    k = np.array([0.2126, 0.7152, 0.0722])
    y = 16 + 219 * (f @ k)
    box = f.reshape(h // 2, 2, w // 2, 2, 3).mean(axis=(1, 3))
    luma = box @ k
    u = 128 + 224 * (box[..., 2] - luma) / 1.8556
    v = 128 + 224 * (box[..., 0] - luma) / 1.5748
    return np.concatenate([y.ravel(), u.ravel(), v.ravel()]).reshape(h * 3 // 2, w)


def psnr(a, b):
    mse = np.mean((np.asarray(a, float) - b) ** 2)
    return np.inf if mse == 0 else 10 * np.log10(255**2 / mse)


@pytest.mark.parametrize("size", [(W, H), (W + 6, H + 2)])  # a width that is not a multiple of 8 is padded
def test_yuv420_read_back_is_the_picture_in_bt709(school, size):
    """The GPU's yuv420p planes are the RGB picture converted (BT.709, limited range) to within rounding, and
    within 45 dB of swscale's conversion, which the video writer used before."""
    av = pytest.importorskip("av")
    w, h = size
    frame = school.frames[-1]
    r = Renderer(school.info, w, h, samples=0)
    try:
        rgb = r.render(frame).copy()
        again = r.yuv420()  # the frame just drawn
        planes = r.render_yuv420(frame)
    finally:
        r.release()
    assert planes.shape == (h * 3 // 2, w) and planes.dtype == np.uint8
    assert np.array_equal(planes, again)
    ref = bt709_yuv420(rgb)
    assert np.abs(planes - ref).max() <= 1.0  # rounding, and the 2x2 means summed in another order
    sws = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24").reformat(
        format="yuv420p", dst_colorspace="itu709", dst_color_range="MPEG").to_ndarray()
    assert psnr(planes[:h], sws[:h]) > 55 and psnr(planes[h:], sws[h:]) > 45  # swscale rounds and sites alike


def test_yuv420_of_an_msaa_picture(school):
    frame = school.frames[0]
    r = Renderer(school.info, W, H, samples=4)
    try:
        rgb = r.render(frame).copy()
        planes = r.yuv420()
    finally:
        r.release()
    assert np.abs(planes - bt709_yuv420(rgb)).max() <= 1.0


def test_caustic_rects_cover_the_tiles_that_hold_a_pixel():
    mask = np.zeros((40, 50), bool)
    mask[3, 5] = mask[3, 40] = mask[20:22, 12:30] = mask[39, 49] = True
    rects = caustic_rects(mask, 16)
    covered = np.zeros_like(mask, int)
    for x, y, w, h in rects:
        covered[y: y + h, x: x + w] += 1
    assert covered.max() == 1  # no pixel twice (blending adds)
    assert covered[mask].all()
    assert covered.sum() == 16 * 16 * 2 + 16 * 32 + 8 * 2  # tile row 0: two single tiles; row 1: one run of two;
    # row 2 (8 rows high): the last tile, 2 columns wide
    assert len(caustic_rects(np.zeros((40, 50), bool), 16)) == 0


def test_release_frees_every_gpu_object_it_made(school):
    """Programs, buffers, vertex arrays, textures and framebuffers: none outlives `Renderer.release()`."""
    from fishmotion.render.renderer import _gpu_objects

    r = Renderer(school.info, W, H, samples=4)
    r.render(school.frames[-1])
    r.render_yuv420(school.frames[-1])
    made = list(_gpu_objects(r.__dict__)) + list(_gpu_objects(vars(r._yuv)))
    assert len(made) > 20
    r.release()
    alive = [o for o in made if type(o.mglo).__name__ != "InvalidObject"]
    assert not alive, alive
